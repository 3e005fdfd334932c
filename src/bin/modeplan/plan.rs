//! `modeplan plan --model MODEL [--model MODEL2 ...] --problem PROBLEM -o PLAN [--best-effort]`.
//!
//! Only a plan certified feasible (see [`modeplan::plan`]) is written as a
//! success. Otherwise the command exits 2 with a one-line reason and writes
//! nothing; with `--best-effort` it writes the least-bad node's plan, with
//! `"status": "infeasible"`, and still exits 2.
use std::path::{Path, PathBuf};

use modeplan::plan::{self, PlanFailure};
use modeplan::task::{Plan, PlanningProblem};

use crate::common::{load_models, write_output, CliError};
use crate::flags::PlanFlags;

/// Arguments of `modeplan plan`.
#[derive(clap::Args)]
pub struct Args {
    /// Model files (modeplan.model/1); their modes are taken together.
    #[arg(long = "model", required = true)]
    models: Vec<PathBuf>,
    /// Planning problem (modeplan.problem/1).
    #[arg(long)]
    problem: PathBuf,
    /// Planning options.
    #[command(flatten)]
    flags: PlanFlags,
    /// When no plan is certified feasible, write the least-bad node's
    /// trajectory anyway, with `"status": "infeasible"` and its `reason`
    /// (the exit status is non-zero all the same).
    #[arg(long)]
    best_effort: bool,
    /// Output plan file, `-` for standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: PathBuf,
}

/// Plans and writes the plan.
pub fn run(args: Args) -> Result<(), CliError> {
    let models = load_models(&args.models)?;
    let problem = PlanningProblem::from_path(&args.problem)?;
    let settings = args.flags.settings()?;
    let p = match plan::plan_best_effort(&models, &problem, &settings) {
        Ok(p) => p,
        Err(f) => return Err(failed(f, args.best_effort, &args.output)),
    };
    write_plan(&args.output, &p)?;
    eprintln!(
        "plan: modes {:?}, {} nodes, {:.1} ms, backend {}",
        p.mode_sequence, p.stats.nodes_expanded, p.stats.solve_ms, p.stats.backend
    );
    Ok(())
}

/// Writes a plan file.
fn write_plan(output: &Path, p: &Plan) -> Result<(), CliError> {
    write_output(output, &serde_json::to_string_pretty(p).map_err(CliError::msg)?)
}

/// The error of a search that certified no plan. Nothing is written unless
/// `best_effort` asks for the least-bad node's plan (status `infeasible`);
/// the command fails either way.
fn failed(f: PlanFailure, best_effort: bool, output: &Path) -> CliError {
    match (best_effort, f.best_effort) {
        (false, _) => CliError::msg(f.error),
        (true, None) => CliError::msg(format!(
            "{}; no node returned a trajectory to write (--best-effort)",
            f.error
        )),
        (true, Some(p)) => match write_plan(output, &p) {
            Ok(()) => CliError::msg(format!(
                "{}; wrote the least-bad plan, not certified feasible (status infeasible), to {}",
                f.error,
                if output == Path::new("-") {
                    "standard output".to_string()
                } else {
                    output.display().to_string()
                }
            )),
            Err(e) => e,
        },
    }
}
