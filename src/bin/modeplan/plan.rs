//! `modeplan plan --model MODEL [--model MODEL2 ...] --problem PROBLEM -o PLAN`.
use std::path::PathBuf;

use modeplan::backends::BackendId;
use modeplan::plan::{self, ObstacleForm, PlanSettings};
use modeplan::task::PlanningProblem;

use crate::common::{load_models, write_output, CliError, SegmentLengthsArg};

/// Arguments of `modeplan plan`.
#[derive(clap::Args)]
pub struct Args {
    /// Model files (modeplan.model/1); their modes are taken together.
    #[arg(long = "model", required = true)]
    models: Vec<PathBuf>,
    /// Planning problem (modeplan.problem/1).
    #[arg(long)]
    problem: PathBuf,
    /// Backend for every node [default: chosen from each node's attributes].
    #[arg(long)]
    backend: Option<String>,
    /// Model obstacles with binaries (branch and bound) instead of non-convex constraints (SQP).
    #[arg(long, conflicts_with = "face_obstacles")]
    disjunctive_obstacles: bool,
    /// Model obstacles by the face each point is nearest to leaving through
    /// (one convex QP per round; the stacking experiment's form).
    #[arg(long)]
    face_obstacles: bool,
    /// Total time budget in seconds.
    #[arg(long)]
    time_budget: Option<f64>,
    /// Segment lengths: equal (as FORMATS.md says), or each mode as long as
    /// it lasted in the demonstrations (models trained with durations).
    #[arg(long, value_enum, default_value_t = SegmentLengthsArg::Equal)]
    segment_lengths: SegmentLengthsArg,
    /// Output plan file, `-` for standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: PathBuf,
}

/// Plans and writes the plan.
pub fn run(args: Args) -> Result<(), CliError> {
    let models = load_models(&args.models)?;
    let problem = PlanningProblem::from_path(&args.problem)?;
    let backend = args
        .backend
        .as_deref()
        .map(str::parse::<BackendId>)
        .transpose()
        .map_err(CliError::msg)?;
    let time_budget = match args.time_budget {
        Some(s) if s.is_finite() && s > 0.0 => Some(std::time::Duration::from_secs_f64(s)),
        Some(s) => {
            return Err(CliError::msg(format!(
                "--time-budget must be a positive number of seconds, got {s}"
            )))
        }
        None => None,
    };
    let settings = PlanSettings {
        backend,
        time_budget,
        segment_lengths: args.segment_lengths.into(),
        obstacle_form: if args.disjunctive_obstacles {
            ObstacleForm::Disjunctive
        } else if args.face_obstacles {
            ObstacleForm::Faces
        } else {
            ObstacleForm::Nonconvex
        },
        ..PlanSettings::default()
    };
    let p = plan::plan(&models, &problem, &settings).map_err(CliError::msg)?;
    let text = serde_json::to_string_pretty(&p).map_err(CliError::msg)?;
    write_output(&args.output, &text)?;
    eprintln!(
        "plan: modes {:?}, {} nodes, {:.1} ms, backend {}",
        p.mode_sequence, p.stats.nodes_expanded, p.stats.solve_ms, p.stats.backend
    );
    Ok(())
}
