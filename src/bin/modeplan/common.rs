//! What every subcommand shares: the error type and writing outputs.
use std::fmt;
use std::io::Write;
use std::path::Path;

use modeplan::io::FormatError;
use modeplan::segment::SegmentError;

/// A failed command: a one-line reason, printed as `error: <reason>`.
#[derive(Debug)]
pub struct CliError(String);

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Keep the reason on one line whatever the source says.
        f.write_str(&self.0.replace('\n', " "))
    }
}

impl CliError {
    /// An error from anything printable.
    pub fn msg(e: impl fmt::Display) -> Self {
        CliError(e.to_string())
    }
}

impl From<FormatError> for CliError {
    fn from(e: FormatError) -> Self {
        CliError(e.to_string())
    }
}

impl From<SegmentError> for CliError {
    fn from(e: SegmentError) -> Self {
        CliError(e.to_string())
    }
}

/// Writes `text` to `path`, or to standard output if `path` is `-`.
pub fn write_output(path: &Path, text: &str) -> Result<(), CliError> {
    let result = if path == Path::new("-") {
        let mut out = std::io::stdout().lock();
        out.write_all(text.as_bytes()).and_then(|()| out.flush())
    } else {
        std::fs::write(path, text)
    };
    result.map_err(|source| {
        CliError::from(FormatError::Io {
            path: path.to_path_buf(),
            source,
        })
    })
}

/// A progress bar on stderr when it is a terminal.
#[cfg(feature = "sim")]
pub fn progress(len: u64, what: &str) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template(&format!("{what} {{bar:30}} {{pos}}/{{len}} {{msg}}"))
    {
        b.set_style(style);
    }
    Some(b)
}

/// Reads and validates model files; a bad file's reason names the file.
pub fn load_models(paths: &[std::path::PathBuf]) -> Result<Vec<modeplan::learn::ModeModel>, CliError> {
    paths
        .iter()
        .map(|p| {
            modeplan::learn::ModeModel::from_path(p).map_err(|e| match e {
                FormatError::Io { .. } => CliError::from(e),
                e => CliError::msg(format!("{}: {e}", p.display())),
            })
        })
        .collect()
}

/// `--segment-lengths`: how long the planner makes each mode's segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SegmentLengthsArg {
    /// All segments equally long (the paper's choice).
    Equal,
    /// Each mode as long as it lasted in the demonstrations.
    Demonstrated,
}

impl From<SegmentLengthsArg> for modeplan::plan::SegmentLengths {
    fn from(a: SegmentLengthsArg) -> Self {
        match a {
            SegmentLengthsArg::Equal => modeplan::plan::SegmentLengths::Equal,
            SegmentLengthsArg::Demonstrated => modeplan::plan::SegmentLengths::Demonstrated,
        }
    }
}
