//! `modeplan segment FILE [--segments K | --threshold E] -o FILE`.
use std::path::PathBuf;

use clap::ValueEnum;
use modeplan::segment::{segment_demos, Abscissa, Method, SegmentCount, SegmentSettings};
use modeplan::task::DemoSet;

use crate::common::{write_output, CliError};

/// Arguments of `modeplan segment`.
#[derive(clap::Args)]
pub struct Args {
    /// Demonstrations file (modeplan.demos/1).
    file: PathBuf,
    /// Number of segments of every demo [default: chosen by a BIC criterion over the set].
    #[arg(long, value_name = "K", conflicts_with = "threshold")]
    segments: Option<usize>,
    /// Use the fewest segments whose root-mean-square residual is at most E in
    /// every demo (normalised units: with --abscissa time each feature is
    /// divided by its range, so 0.01 is 1% of a range).
    #[arg(long, value_name = "E")]
    threshold: Option<f64>,
    /// Segmentation algorithm.
    #[arg(long, value_enum, default_value_t = MethodArg::Optimal)]
    method: MethodArg,
    /// What each segment's lines are drawn against.
    #[arg(long, value_enum, default_value_t = AbscissaArg::Path)]
    abscissa: AbscissaArg,
    /// Largest number of segments tried by the automatic choice and --threshold.
    #[arg(long, value_name = "N", default_value_t = 12)]
    max_segments: usize,
    /// Minimum number of steps per segment (at least 2).
    #[arg(long, value_name = "L", default_value_t = 2)]
    min_len: usize,
    /// Output file, `-` for standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: PathBuf,
}

/// The abscissas, as named on the command line.
#[derive(Clone, Copy, ValueEnum)]
enum AbscissaArg {
    /// The length of the path travelled: a straight motion is one segment
    /// whatever its speed profile.
    Path,
    /// Time (the paper's piecewise-linear fit): speed changes split too.
    Time,
}

/// The algorithms, as named on the command line.
#[derive(Clone, Copy, ValueEnum)]
enum MethodArg {
    /// Exact minimum error by dynamic programming.
    Optimal,
    /// Greedy splitting (the paper's method).
    TopDown,
    /// Greedy merging.
    BottomUp,
}

/// Reads the demonstrations, segments them with one shared number of
/// segments, and writes them back with `switch_times` filled in.
pub fn run(args: Args) -> Result<(), CliError> {
    let mut set = DemoSet::from_path(&args.file)?;
    let count = match (args.segments, args.threshold) {
        (Some(k), _) => SegmentCount::Fixed(k),
        (None, Some(e)) => SegmentCount::Threshold(e),
        (None, None) => SegmentCount::Auto,
    };
    let settings = SegmentSettings {
        method: match args.method {
            MethodArg::Optimal => Method::Optimal,
            MethodArg::TopDown => Method::TopDown,
            MethodArg::BottomUp => Method::BottomUp,
        },
        count,
        abscissa: match args.abscissa {
            AbscissaArg::Path => Abscissa::Path,
            AbscissaArg::Time => Abscissa::Time,
        },
        max_segments: args.max_segments,
        min_len: args.min_len,
        ..SegmentSettings::default()
    };
    let result = segment_demos(&mut set, &settings)?;
    write_output(&args.output, &set.to_json()?)?;
    let worst = result.rms.iter().cloned().fold(0.0, f64::max);
    eprintln!(
        "segmented {} demos into {} segments each (largest residual {worst:.3e} in normalised units)",
        set.demos.len(),
        result.num_segments
    );
    Ok(())
}
