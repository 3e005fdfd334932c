//! The `modeplan` command line (see `FORMATS.md`).
//!
//! Each subcommand lives in its own file with an `Args` struct (clap) and a
//! `run(Args) -> Result<(), CliError>`; adding one is a variant of
//! [`Command`] and a line in [`main`]. Errors print as `error: <one-line
//! reason>` and exit with code 2.
mod common;
#[cfg(feature = "sim")]
mod demos;
mod segment;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Learn constraint-based task-and-motion planning models from demonstrations, and plan with them.
#[derive(Parser)]
#[command(name = "modeplan", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Expert demonstrations from a built-in simulator.
    #[cfg(feature = "sim")]
    Demos(demos::Args),
    /// Fill in the switch times of every demonstration by segmentation.
    Segment(segment::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        #[cfg(feature = "sim")]
        Command::Demos(args) => demos::run(args),
        Command::Segment(args) => segment::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
