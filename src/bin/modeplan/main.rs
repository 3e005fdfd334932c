//! The `modeplan` command line (see `FORMATS.md`).
//!
//! Each subcommand lives in its own file with an `Args` struct (clap) and a
//! `run(Args) -> Result<(), CliError>`; adding one is a variant of
//! [`Command`] and a line in [`main`]. Errors print as `error: <one-line
//! reason>` and exit with code 2.
mod common;
#[cfg(feature = "sim")]
mod demos;
#[cfg(feature = "sim")]
mod eval;
mod flags;
mod plan;
#[cfg(feature = "sim")]
mod reproduce;
mod segment;
mod serve;
mod solve;
mod train;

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
    /// Learn mode constraints from demonstrations.
    Train(train::Args),
    /// Plan with learned models.
    Plan(plan::Args),
    /// Solve an LP-format (QP / MIQP) problem.
    Solve(solve::Args),
    /// Execute plans in the simulator and print the success.
    #[cfg(feature = "sim")]
    Eval(eval::Args),
    /// The paper's three experiments, end to end.
    #[cfg(feature = "sim")]
    Reproduce(reproduce::Args),
    /// Plan one problem per line of standard input, answering one line each.
    Serve(serve::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        #[cfg(feature = "sim")]
        Command::Demos(args) => demos::run(args),
        Command::Segment(args) => segment::run(args),
        Command::Train(args) => train::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Solve(args) => solve::run(args),
        #[cfg(feature = "sim")]
        Command::Eval(args) => eval::run(args),
        #[cfg(feature = "sim")]
        Command::Reproduce(args) => reproduce::run(args),
        Command::Serve(args) => serve::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
