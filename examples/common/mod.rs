//! What the experiment examples share: how they report.
use std::process::ExitCode;

use modeplan::experiments::{self, ExperimentError, Results};

/// Prints the table and writes the results JSON to `path`, or prints the
/// error; exit code 0, or 2 on any error.
pub fn report(results: Result<Results, ExperimentError>, path: &str) -> ExitCode {
    let written = results.and_then(|r| {
        print!("{}", experiments::table(&r));
        experiments::write_results(&r, std::path::Path::new(path))
    });
    match written {
        Ok(()) => {
            println!("wrote {path}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
