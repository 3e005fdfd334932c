//! `modeplan demos --task TASK --n N --seed S -o FILE`.
use std::path::PathBuf;

use modeplan::envs;

use crate::common::{write_output, CliError};

/// Arguments of `modeplan demos`.
#[derive(clap::Args)]
pub struct Args {
    /// Training task: reach, pick, block2d-pick or block2d-push.
    #[arg(long)]
    task: String,
    /// Number of demonstrations.
    #[arg(long, default_value_t = 5)]
    n: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output file, `-` for standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: PathBuf,
}

/// Runs the task's scripted expert in its simulator and writes the demonstrations.
pub fn run(args: Args) -> Result<(), CliError> {
    if args.n == 0 {
        return Err(CliError::msg("--n must be at least 1"));
    }
    let set = envs::make_demos(&args.task, args.n, args.seed).map_err(CliError::msg)?;
    write_output(&args.output, &set.to_json()?)?;
    eprintln!("wrote {} {} demonstrations", set.demos.len(), set.task);
    Ok(())
}
