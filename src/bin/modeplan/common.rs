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
