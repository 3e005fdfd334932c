//! `modeplan demos --task TASK --n N --seed S [--ideal | --noise SIGMA] -o FILE`.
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
    /// Idealised experts: straight constant-velocity phases of nominal
    /// length, no lag, no noise (default: realistic experts).
    #[arg(long)]
    ideal: bool,
    /// Observation noise of the realistic experts (standard deviation: m on
    /// positions, the same number on the finger opening and grasp signal;
    /// 0 allowed).
    #[arg(
        long,
        value_name = "SIGMA",
        conflicts_with = "ideal",
        allow_negative_numbers = true
    )]
    noise: Option<f64>,
    /// Output file, `-` for standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: PathBuf,
}

/// Runs the task's scripted expert in its simulator and writes the demonstrations.
pub fn run(args: Args) -> Result<(), CliError> {
    if args.n == 0 {
        return Err(CliError::msg("--n must be at least 1"));
    }
    let style = if args.ideal {
        envs::ExpertStyle::ideal()
    } else {
        envs::ExpertStyle {
            noise: args.noise.unwrap_or(envs::style::DEFAULT_NOISE),
            ..envs::ExpertStyle::default()
        }
    };
    let set = envs::make_demos_with(&args.task, args.n, args.seed, &style).map_err(CliError::msg)?;
    write_output(&args.output, &set.to_json()?)?;
    eprintln!("wrote {} {} demonstrations", set.demos.len(), set.task);
    Ok(())
}
