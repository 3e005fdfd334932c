//! `modeplan train FILE [--constraints-per-mode C] [--epochs E] -o MODEL`.
use std::path::PathBuf;

use modeplan::learn::{self, Init, Optimiser, TrainSettings};
use modeplan::segment::{segment_demos, SegmentCount, SegmentSettings};
use modeplan::task::DemoSet;

use crate::common::{write_output, CliError, SegmentLengthsArg};

/// Arguments of `modeplan train`.
#[derive(clap::Args)]
pub struct Args {
    /// Demonstrations file (modeplan.demos/1); segmented first when it has no switch times.
    file: PathBuf,
    /// Constraints per mode [default: from the singular-value gap of each mode's data].
    #[arg(long, value_name = "C")]
    constraints_per_mode: Option<usize>,
    /// Largest number of epochs.
    #[arg(long, value_name = "E", default_value_t = 300)]
    epochs: usize,
    /// Adam step size.
    #[arg(long, default_value_t = 2e-3)]
    learning_rate: f64,
    /// The optimiser: Adam, or L-BFGS with a line search (argmin).
    #[arg(long, value_enum, default_value_t = OptimiserArg::Adam)]
    optimiser: OptimiserArg,
    /// Start from random rows instead of the data-driven start.
    #[arg(long)]
    random_init: bool,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Number of modes when the file has no switch times [default: chosen automatically].
    #[arg(long, value_name = "K")]
    segments: Option<usize>,
    /// Give continuity p_{t+1} = p_t + v_t (for every `x`/`vx` feature pair) as a fixed constraint.
    #[arg(long)]
    fixed_continuity: bool,
    /// Features the task is unchanged by shifting together, comma-separated
    /// names (e.g. `grip_x,block_x`); repeat for several groups.
    #[arg(long = "invariant", value_name = "FEATURES")]
    invariants: Vec<String>,
    /// How each mode's rows are chosen: the sparse relations the data meet to within their noise (default), or read off its spectrum.
    #[arg(long, value_enum, default_value_t = NullRuleArg::Noise)]
    null_rule: NullRuleArg,
    /// How each mode's number of constraints is chosen.
    #[arg(long, value_enum, default_value_t = SelectionArg::Spectrum)]
    selection: SelectionArg,
    /// Add one invariance group per axis of the position features
    /// (`grip_x,block_x`, `grip_y,block_y`, ...).
    #[arg(long)]
    translation_invariance: bool,
    /// The planner's segment lengths the model is made compatible with.
    #[arg(long, value_enum, default_value_t = SegmentLengthsArg::Equal)]
    segment_lengths: SegmentLengthsArg,
    /// Output model file, `-` for standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: PathBuf,
}

/// `--optimiser`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OptimiserArg {
    /// Adam with `--learning-rate`.
    Adam,
    /// L-BFGS with a backtracking line search.
    Lbfgs,
}

/// `--null-rule`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum NullRuleArg {
    /// Singular values below 1e-5 of the largest.
    Relative,
    /// Up to the spectrum's last clear gap below 1e-3 of the largest.
    Gap,
    /// The sparse relations (at most 4 columns) the data meet to within their noise.
    Noise,
}

/// `--selection`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SelectionArg {
    /// Read off each mode's spectrum by `--null-rule`.
    Spectrum,
    /// Coordinate descent on the leave-one-demonstration-out reconstruction loss.
    HeldOut,
}

/// Feature indices of each `--invariant` group.
fn invariant_groups(groups: &[String], features: &[String]) -> Result<Vec<Vec<usize>>, CliError> {
    groups
        .iter()
        .map(|g| {
            g.split(',')
                .map(|name| {
                    let name = name.trim();
                    features.iter().position(|f| f == name).ok_or_else(|| {
                        CliError::msg(format!(
                            "--invariant: unknown feature `{name}` (the demonstrations have {})",
                            features.join(", ")
                        ))
                    })
                })
                .collect()
        })
        .collect()
}

/// Trains a model and writes it.
pub fn run(args: Args) -> Result<(), CliError> {
    let mut set = DemoSet::from_path(&args.file)?;
    let fixed = if args.fixed_continuity {
        vec![modeplan::learn::continuity(&set.features)]
    } else {
        Vec::new()
    };
    let settings = TrainSettings {
        epochs: args.epochs,
        learning_rate: args.learning_rate,
        optimiser: match args.optimiser {
            OptimiserArg::Adam => Optimiser::Adam,
            OptimiserArg::Lbfgs => Optimiser::Lbfgs,
        },
        constraints_per_mode: args.constraints_per_mode,
        init: if args.random_init {
            Init::Random
        } else {
            Init::DataDriven
        },
        seed: args.seed,
        fixed,
        progress: true,
        segment_lengths: args.segment_lengths.into(),
        invariances: invariant_groups(&args.invariants, &set.features)?,
        selection: match args.selection {
            SelectionArg::Spectrum => learn::Selection::Spectrum,
            SelectionArg::HeldOut => learn::Selection::HeldOut,
        },
        translation_invariance: args.translation_invariance,
        null_rule: match args.null_rule {
            NullRuleArg::Relative => learn::NullRule::Relative,
            NullRuleArg::Gap => learn::NullRule::Gap,
            NullRuleArg::Noise => learn::NullRule::Noise,
        },
        ..TrainSettings::default()
    };
    // Options are checked before segmentation reports anything: bad input
    // gets one line.
    settings.validate_for(set.features.len()).map_err(CliError::msg)?;
    let missing = set.demos.iter().filter(|d| d.switch_times.is_none()).count();
    if missing > 0 {
        if missing != set.demos.len() {
            return Err(CliError::msg(
                "some demos have switch_times and some do not: segment all or none",
            ));
        }
        let settings = SegmentSettings {
            count: args.segments.map_or(SegmentCount::Auto, SegmentCount::Fixed),
            ..SegmentSettings::default()
        };
        let seg = segment_demos(&mut set, &settings)?;
        eprintln!("segmented into {} modes", seg.num_segments);
    }
    let out = learn::train(&set, &settings).map_err(CliError::msg)?;
    write_output(&args.output, &out.model.to_json())?;
    let counts: Vec<usize> = out.model.modes.iter().map(|m| m.w.len()).collect();
    if let Some(r) = &out.selection {
        eprintln!(
            "held-out loss {:.5} with no mode rows, {:.5} with {:?} ({} evaluations)",
            r.initial_loss, r.loss, r.counts, r.evaluations
        );
    }
    eprintln!(
        "trained {} modes ({counts:?} constraints) on {} demos: loss {:.5} -> {:.5}",
        out.model.modes.len(),
        set.demos.len(),
        out.loss_curve.first().copied().unwrap_or(f64::NAN),
        out.model.training.as_ref().map_or(f64::NAN, |t| t.final_loss)
    );
    if out.uncertified_gradients > 0 {
        eprintln!(
            "{} demonstration gradients were not certified (a training QP's solution is not unique along a direction the loss sees) and were left out of their steps",
            out.uncertified_gradients
        );
    }
    if let Some(l) = out.rejected_loss {
        eprintln!(
            "the descent reached loss {l:.5} with rows the demonstrations cannot be re-planned with; kept the starting rows"
        );
    }
    Ok(())
}
