//! `modeplan reproduce [--trials N] [--out DIR]`: the paper's three
//! experiments end to end, with the models trained on the fly.
use std::path::PathBuf;
use std::time::Instant;

use modeplan::envs::{self, Task};
use modeplan::experiments::{self, figures, Results, RESULTS_FORMAT};

use crate::common::{write_output, CliError};

/// Arguments of `modeplan reproduce`.
#[derive(clap::Args)]
pub struct Args {
    /// Trials per condition.
    #[arg(long, default_value_t = 100)]
    trials: usize,
    /// Seed of the demonstrations and the trials.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output directory (results.json and the figures).
    #[arg(long, default_value = "results")]
    out: PathBuf,
}

/// Trains, evaluates every condition, prints the table, writes results and figures.
pub fn run(args: Args) -> Result<(), CliError> {
    if args.trials == 0 {
        return Err(CliError::msg("--trials must be at least 1"));
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| CliError::msg(format!("cannot create {}: {e}", args.out.display())))?;
    let start = Instant::now();
    eprintln!("training the models from the built-in experts...");
    let models = experiments::train_all(args.seed);
    eprintln!("trained in {:.1} s", start.elapsed().as_secs_f64());
    // The trained models, for `modeplan plan`, `eval` and `serve`.
    let shipped = [
        ("reach", models.reach.as_ref().ok()),
        ("pick", models.pick.as_ref().ok()),
        ("block2d-pick", models.block2d.as_ref().ok().map(|m| &m.0)),
        ("block2d-push", models.block2d.as_ref().ok().map(|m| &m.1)),
    ];
    for (name, m) in shipped {
        if let Some(m) = m {
            write_output(
                &args.out.join(format!("{name}.model.json")),
                &(m.to_json() + "\n"),
            )?;
        }
    }
    for (name, r) in [
        ("reach", models.reach.as_ref().err()),
        ("pick", models.pick.as_ref().err()),
        ("block2d pick / push", models.block2d.as_ref().err()),
    ] {
        if let Some(e) = r {
            eprintln!("training {name} failed: {e}");
        }
    }
    let mut results = Results {
        format: RESULTS_FORMAT.into(),
        conditions: Vec::new(),
    };
    let mut ready: Vec<(Task, Vec<modeplan::learn::ModeModel>)> = Vec::new();
    // The disturbed conditions start from the undisturbed condition's plans.
    let cache = experiments::PlanCache::new();
    for (task, task_models) in experiments::conditions(&models) {
        let label = match task {
            Task::Multireach { goals } => format!("multireach x{goals}"),
            t => t.name().to_string(),
        };
        let prepared = match task_models
            .map_err(|e| format!("training failed: {e}"))
            .and_then(|m| experiments::prepare_models(task, &m).map_err(|e| e.to_string()))
        {
            Ok(m) => m,
            Err(reason) => {
                eprintln!("{label:<18} not run: {reason}");
                results
                    .conditions
                    .push(experiments::failed_condition(task, args.trials, &reason));
                continue;
            }
        };
        let r = crate::eval::evaluate_with_progress(
            task,
            &prepared,
            (args.trials, args.seed),
            &modeplan::plan::PlanSettings::default(),
            &format!("{label:<18}"),
            Some(&cache),
        )?;
        eprintln!("{label:<18} success {:.3}", r.success);
        results.conditions.push(r);
        ready.push((task, prepared));
    }
    print!("{}", experiments::table(&results));
    let loops = disturbed(&ready, &args, &cache)?;
    print!("{}", experiments::loop_table(&loops));
    for c in &loops {
        results.conditions.push(c.open.clone());
        results.conditions.push(c.closed.clone());
    }
    println!("total time {:.1} s", start.elapsed().as_secs_f64());
    let json = serde_json::to_string_pretty(&results).map_err(CliError::msg)? + "\n";
    write_output(&args.out.join("results.json"), &json)?;
    figures::success_png(&results, &args.out.join("fig5_success.png")).map_err(CliError::msg)?;
    if let Ok(reach) = &models.reach {
        figures::constraints_png(
            reach,
            &args.out.join("fig4_reach_constraints.png"),
            "Learned mode constraints for Reach",
        )
        .map_err(CliError::msg)?;
    }
    // Figure 6: the first successful Pick+Push trial among the first ten.
    let stack = match &models.block2d {
        Ok((a, b)) => {
            experiments::prepare_models(Task::Block2dStack, &[a.clone(), b.clone()]).map_err(CliError::msg)?
        }
        Err(_) => Vec::new(),
    };
    let settings = modeplan::plan::PlanSettings::default();
    let tries = if stack.is_empty() {
        0
    } else {
        args.trials.min(10) as u64
    };
    for i in 0..tries {
        let trial = envs::sample_trial(Task::Block2dStack, args.seed + i).map_err(CliError::msg)?;
        if let Ok(p) = modeplan::plan::plan(&stack, &trial.problem, &settings) {
            let outcome = envs::execute(&trial, &p.states).map_err(CliError::msg)?;
            if outcome.success {
                envs::render_png(&trial, &outcome.states, &args.out.join("fig6_pick_push.png"))
                    .map_err(CliError::msg)?;
                break;
            }
        }
    }
    // Figure 7: a pushed multireach trial, open loop against closed loop.
    if let Some((_, reach)) = ready.iter().find(|(t, _)| *t == (Task::Multireach { goals: 8 })) {
        experiments::closed_loop_png(reach, args.seed, &args.out.join("fig7_closed_loop.png"))
            .map_err(CliError::msg)?;
    }
    eprintln!("wrote {}", args.out.display());
    Ok(())
}

/// The disturbed conditions, open loop against closed loop on the same trials.
fn disturbed(
    ready: &[(Task, Vec<modeplan::learn::ModeModel>)],
    args: &Args,
    cache: &experiments::PlanCache,
) -> Result<Vec<experiments::LoopComparison>, CliError> {
    let mut out = Vec::new();
    for (task, d) in experiments::disturbed_conditions() {
        let Some((_, models)) = ready.iter().find(|(t, _)| *t == task) else {
            continue;
        };
        let label = format!("{} / {}", task.name(), d.name());
        let bar = crate::common::progress(args.trials as u64, &format!("{label:<18}"));
        let started = Instant::now();
        let c = experiments::evaluate_loop_cached(
            task,
            models,
            (args.trials, args.seed),
            &modeplan::plan::PlanSettings::default(),
            (Some(d), &modeplan::envs::LoopSettings::for_task(task)),
            bar.as_ref(),
            Some(cache),
        )
        .map_err(CliError::msg)?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        eprintln!(
            "{label:<30} open {:.3}  closed {:.3}  ({:.1} s)",
            c.open.success,
            c.closed.success,
            started.elapsed().as_secs_f64()
        );
        out.push(c);
    }
    Ok(out)
}
