//! `modeplan serve --model MODEL [--model MODEL2 ...] [plan flags]`: a
//! planner that stays up for an external simulation loop.
//!
//! The models are read once; then every line of standard input is one
//! `modeplan.problem/1` document, and every line gets exactly one line on
//! standard output, in order, flushed at once: the `modeplan.plan/1`
//! document of its certified plan (compact JSON), or `{"error": "<one
//! line>"}` when it cannot be planned (not UTF-8, empty, malformed JSON, an
//! invalid problem, a problem the models do not fit, no certified plan, a
//! line over [`MAX_LINE_BYTES`], even a panic inside the planner). A bad line
//! never stops the server; at the end of input it prints a summary on
//! standard error (lines answered, errors, median planning time) and exits 0.
//! Only bad models or flags at start-up, or standard output closing, make it
//! exit 2.
use std::io::{self, BufRead, Write};
use std::panic::{self, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::Instant;

use modeplan::learn::ModeModel;
use modeplan::plan::{self, PlanSettings};
use modeplan::task::PlanningProblem;

use crate::common::{load_models, CliError};
use crate::flags::PlanFlags;

/// Longest input line read, in bytes (a problem at the size limit with a
/// warm start fits many times over); a longer line is skipped to its end
/// and answered with an error.
pub const MAX_LINE_BYTES: usize = 64 << 20;

/// Arguments of `modeplan serve`.
#[derive(clap::Args)]
pub struct Args {
    /// Model files (modeplan.model/1); their modes are taken together.
    #[arg(long = "model", required = true)]
    models: Vec<PathBuf>,
    /// Planning options, the same for every problem.
    #[command(flatten)]
    flags: PlanFlags,
}

/// Answers standard input line by line until it ends.
pub fn run(args: Args) -> Result<(), CliError> {
    let models = load_models(&args.models)?;
    let settings = args.flags.settings()?;
    let summary = serve(
        &models,
        &settings,
        &mut io::stdin().lock(),
        &mut io::stdout().lock(),
    )
    .map_err(|e| CliError::msg(format!("serve: {e}")))?;
    eprintln!("{summary}");
    Ok(())
}

/// What a session answered.
struct Summary {
    lines: u64,
    errors: u64,
    times: Histogram,
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "serve: {} lines answered, {} errors", self.lines, self.errors)?;
        match self.times.median() {
            Some(ms) => write!(f, ", median plan {ms:.1} ms"),
            None => write!(f, ", no plans"),
        }
    }
}

/// One answer per line of `input`, written to `output` and flushed; fails
/// only when reading or writing fails.
fn serve(
    models: &[ModeModel],
    settings: &PlanSettings,
    input: &mut impl BufRead,
    output: &mut impl Write,
) -> io::Result<Summary> {
    let mut summary = Summary {
        lines: 0,
        errors: 0,
        times: Histogram::default(),
    };
    let mut buf = Vec::new();
    loop {
        let answer = match next_line(input, &mut buf)? {
            Next::End => break,
            Next::TooLong => Err(format!("line longer than {MAX_LINE_BYTES} bytes")),
            Next::Line => match std::str::from_utf8(&buf) {
                Ok(text) => answer(models, settings, text, &mut summary.times),
                Err(e) => Err(format!("line is not valid UTF-8: {e}")),
            },
        };
        let line = answer.unwrap_or_else(|reason| {
            summary.errors += 1;
            error_line(&reason)
        });
        output.write_all(line.as_bytes())?;
        output.write_all(b"\n")?;
        output.flush()?;
        summary.lines += 1;
        // One huge line must not keep its buffer for the rest of the session.
        if buf.capacity() > 1 << 20 {
            buf = Vec::new();
        }
    }
    Ok(summary)
}

/// How a read of the next line ended.
enum Next {
    /// A line, in the buffer, without its `\n` (or `\r\n`).
    Line,
    /// A line longer than [`MAX_LINE_BYTES`], skipped to its end.
    TooLong,
    /// End of input.
    End,
}

/// Reads the next line into `buf` (a last line without `\n` counts).
fn next_line(input: &mut impl BufRead, buf: &mut Vec<u8>) -> io::Result<Next> {
    buf.clear();
    let n = io::Read::take(&mut *input, MAX_LINE_BYTES as u64 + 1).read_until(b'\n', buf)?;
    if n == 0 {
        return Ok(Next::End);
    }
    if buf.last() == Some(&b'\n') {
        buf.pop();
        if buf.last() == Some(&b'\r') {
            buf.pop();
        }
        return Ok(Next::Line);
    }
    if buf.len() <= MAX_LINE_BYTES {
        return Ok(Next::Line);
    }
    buf.clear();
    loop {
        let chunk = input.fill_buf()?;
        if chunk.is_empty() {
            break;
        }
        match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => {
                input.consume(i + 1);
                break;
            }
            None => {
                let n = chunk.len();
                input.consume(n);
            }
        }
    }
    Ok(Next::TooLong)
}

/// The plan of one line as compact JSON, or the reason there is none. A
/// panic while parsing or planning becomes a reason too.
fn answer(
    models: &[ModeModel],
    settings: &PlanSettings,
    text: &str,
    times: &mut Histogram,
) -> Result<String, String> {
    if text.trim().is_empty() {
        return Err("empty line: expected a modeplan.problem/1 document".to_string());
    }
    let planned = panic::catch_unwind(AssertUnwindSafe(|| {
        let problem = PlanningProblem::from_json(text).map_err(|e| format!("problem: {e}"))?;
        let start = Instant::now();
        let p = plan::plan(models, &problem, settings).map_err(|e| e.to_string())?;
        times.record(start.elapsed().as_secs_f64() * 1e3);
        serde_json::to_string(&p).map_err(|e| format!("writing the plan: {e}"))
    }));
    planned.unwrap_or_else(|payload| {
        let what = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".to_string());
        Err(format!("internal error: the planner panicked: {what}"))
    })
}

/// `{"error": reason}` on one line.
fn error_line(reason: &str) -> String {
    let reason = reason.replace(['\n', '\r'], " ");
    serde_json::json!({ "error": reason }).to_string()
}

/// Planning times in milliseconds, binned on a log scale (1 % wide bins
/// from 1 µs up, the last one open), so that a session of any length keeps
/// the same memory.
#[derive(Default)]
struct Histogram {
    counts: Vec<u64>,
    total: u64,
}

/// Ratio between the edges of two neighbouring bins.
const BIN_RATIO: f64 = 1.01;
/// Lower edge of the first bin, in milliseconds.
const FIRST_EDGE_MS: f64 = 1e-3;
/// Number of bins: up to about 18 hours.
const BINS: usize = 2500;

impl Histogram {
    fn record(&mut self, ms: f64) {
        if self.counts.is_empty() {
            self.counts = vec![0; BINS];
        }
        let bin = if ms > FIRST_EDGE_MS {
            ((ms / FIRST_EDGE_MS).ln() / BIN_RATIO.ln()) as usize
        } else {
            0
        };
        self.counts[bin.min(BINS - 1)] += 1;
        self.total += 1;
    }

    /// The median, to the width of a bin (its geometric centre).
    fn median(&self) -> Option<f64> {
        if self.total == 0 {
            return None;
        }
        let mut seen = 0;
        let bin = self.counts.iter().position(|&c| {
            seen += c;
            2 * seen >= self.total
        })?;
        Some(FIRST_EDGE_MS * BIN_RATIO.powf(bin as f64 + 0.5))
    }
}
