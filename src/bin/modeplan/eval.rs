//! `modeplan eval --task TASK --model MODEL --trials N --seed S
//! [--closed-loop [--replan-every N]] [--disturbance NAME]`.
use std::path::PathBuf;

use modeplan::envs::{Disturbance, LoopSettings, Task};
use modeplan::experiments::{self, Results, RESULTS_FORMAT};
use modeplan::learn::ModeModel;

use crate::common::{load_models, progress, write_output, CliError};

/// Arguments of `modeplan eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Test task: multireach, pick-obstacle or block2d-stack.
    #[arg(long)]
    task: String,
    /// Goals per multireach trial.
    #[arg(long, default_value_t = 1)]
    goals: usize,
    /// Model files; 2-D one-block models are lifted to the two-block world.
    #[arg(long = "model", required = true)]
    models: Vec<PathBuf>,
    /// Trials.
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Seed of the first trial.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    obstacles: crate::flags::ObstacleFlags,
    #[command(flatten)]
    search: crate::flags::SearchFlags,
    /// Replan from the observed state while executing (see `--replan-every`).
    #[arg(long)]
    closed_loop: bool,
    /// With `--closed-loop`: replan every N steps as well [default: every
    /// step for multireach; for pick-obstacle and block2d-stack only at the
    /// plan's mode switches, when the goals move and when the observed state
    /// departs from the plan by more than 1 cm, which every task also does].
    #[arg(long, requires = "closed_loop")]
    replan_every: Option<usize>,
    /// A seeded disturbance: push or gain (multireach), block-shift or
    /// mat-shift (pick-obstacle), nudge-orange or pink-shift (block2d-stack).
    #[arg(long)]
    disturbance: Option<String>,
    /// Output file for the results JSON, `-` for standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE", default_value = "-")]
    output: PathBuf,
}

/// Plans and executes the trials, prints the success.
pub fn run(args: Args) -> Result<(), CliError> {
    let task = match Task::parse(&args.task).map_err(CliError::msg)? {
        Task::Multireach { .. } => {
            if args.goals == 0 {
                return Err(CliError::msg("--goals must be at least 1"));
            }
            Task::Multireach { goals: args.goals }
        }
        t @ (Task::PickObstacle | Task::Block2dStack) => t,
        t => {
            return Err(CliError::msg(format!(
                "`{}` is a training task; evaluate on multireach, pick-obstacle or block2d-stack",
                t.name()
            )))
        }
    };
    if args.trials == 0 {
        return Err(CliError::msg("--trials must be at least 1"));
    }
    let models = load_models(&args.models)?;
    let models = experiments::prepare_models(task, &models).map_err(CliError::msg)?;
    let mut settings = modeplan::plan::PlanSettings::default();
    args.obstacles.apply(&mut settings);
    args.search.apply(&mut settings);
    let disturbance = args
        .disturbance
        .as_deref()
        .map(Disturbance::parse)
        .transpose()
        .map_err(CliError::msg)?;
    if let Some(d) = disturbance.filter(|d| !d.applies_to(task)) {
        let names: Vec<&str> = Disturbance::of_task(task).iter().map(|d| d.name()).collect();
        return Err(CliError::msg(format!(
            "disturbance `{}` is not one of {}'s ({})",
            d.name(),
            task.name(),
            names.join(", ")
        )));
    }
    if args.replan_every == Some(0) {
        return Err(CliError::msg("--replan-every must be at least 1"));
    }
    let r = if args.closed_loop || disturbance.is_some() {
        let mut loop_settings = LoopSettings::for_task(task);
        if args.replan_every.is_some() {
            loop_settings.replan_every = args.replan_every;
        }
        let bar = progress(args.trials as u64, "trials");
        let c = experiments::evaluate_loop(
            task,
            &models,
            (args.trials, args.seed),
            &settings,
            disturbance,
            &loop_settings,
            bar.as_ref(),
        )
        .map_err(CliError::msg)?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        if args.closed_loop {
            eprintln!(
                "open loop on the same trials: {:.3}; replans per trial (median) {}, median replan {:.2} ms, {} failed (previous plan kept)",
                c.open.success, c.median_replans, c.median_replan_ms, c.failed_replans
            );
            c.closed
        } else {
            c.open
        }
    } else {
        evaluate_with_progress(task, &models, (args.trials, args.seed), &settings, "trials", None)?
    };
    let results = Results {
        format: RESULTS_FORMAT.into(),
        conditions: vec![r],
    };
    eprint!("{}", experiments::table(&results));
    write_output(
        &args.output,
        &(serde_json::to_string_pretty(&results).map_err(CliError::msg)? + "\n"),
    )
}

/// Evaluates one condition with a progress bar (shared with `reproduce`).
pub fn evaluate_with_progress(
    task: Task,
    models: &[ModeModel],
    (trials, seed): (usize, u64),
    settings: &modeplan::plan::PlanSettings,
    label: &str,
    cache: Option<&experiments::PlanCache>,
) -> Result<experiments::ConditionResult, CliError> {
    let bar = progress(trials as u64, label);
    let r = experiments::evaluate_cached(task, models, (trials, seed), settings, bar.as_ref(), cache)
        .map_err(CliError::msg)?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(r)
}
