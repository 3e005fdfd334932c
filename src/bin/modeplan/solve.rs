//! `modeplan solve FILE.lp [--backend NAME]`: solve a CPLEX LP file (QP / MIQP).
use std::path::PathBuf;

use modeplan::backends::BackendId;
use modeplan::io::{solve_lp_text, FormatError};

use crate::common::{write_output, CliError};

/// Arguments of `modeplan solve`.
#[derive(clap::Args)]
pub struct Args {
    /// The problem in CPLEX LP format.
    file: PathBuf,
    /// Backend [default: chosen from the problem's attributes].
    #[arg(long)]
    backend: Option<String>,
    /// Output file, `-` for standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE", default_value = "-")]
    output: PathBuf,
}

/// Reads, solves and prints `modeplan.solution/1`.
pub fn run(args: Args) -> Result<(), CliError> {
    let text = std::fs::read_to_string(&args.file).map_err(|source| {
        CliError::from(FormatError::Io {
            path: args.file.clone(),
            source,
        })
    })?;
    let backend = args
        .backend
        .as_deref()
        .map(str::parse::<BackendId>)
        .transpose()
        .map_err(CliError::msg)?;
    let v =
        solve_lp_text(&text, backend).map_err(|e| CliError::msg(format!("{}: {e}", args.file.display())))?;
    write_output(
        &args.output,
        &(serde_json::to_string(&v).map_err(CliError::msg)? + "\n"),
    )
}
