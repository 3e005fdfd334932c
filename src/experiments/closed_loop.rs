//! Disturbed conditions, open loop against closed loop on the same trials.
use std::time::Duration;

use rayon::prelude::*;

use super::{bootstrap_ci, median, ConditionResult, ExperimentError};
use crate::envs::{self, Disturbance, LoopSettings, Task};
use crate::learn::ModeModel;
use crate::plan::{self, PlanSettings, Progress};
use crate::task::{Plan, PlanningProblem};

/// Time budget of one replan in the closed loop.
pub const REPLAN_BUDGET: Duration = Duration::from_millis(500);

/// One disturbed condition, run open loop and closed loop on the same trials.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopComparison {
    /// The open loop: the first plan executed to the end.
    pub open: ConditionResult,
    /// The closed loop: the same first plan, replanned from the observed state.
    pub closed: ConditionResult,
    /// Median wall time of one replan (ms), over every replan of every trial.
    pub median_replan_ms: f64,
    /// Median replans per trial.
    pub median_replans: f64,
    /// Replans that failed (the previous plan was kept), over all trials.
    pub failed_replans: usize,
}

/// One trial's open and closed runs: (score, plan ms, nodes) each, replan
/// times, failed replans, a planning failure's reason.
type LoopRun = ([(f64, f64, f64); 2], Vec<f64>, usize, Option<String>);

/// Plans each of `trials` seeded trials of `task` once, then executes the
/// plan under `disturbance` (seeded by the trial) open loop and closed loop
/// (replanning with [`plan::replan`] under [`REPLAN_BUDGET`] as `loop_settings`
/// say), in parallel, deterministically up to the replans' time budget.
/// A trial whose first plan fails scores 0 in both.
pub fn evaluate_loop(
    task: Task,
    models: &[ModeModel],
    (trials, seed): (usize, u64),
    settings: &PlanSettings,
    disturbance: Option<Disturbance>,
    loop_settings: &LoopSettings,
    progress: Option<&indicatif::ProgressBar>,
) -> Result<LoopComparison, ExperimentError> {
    evaluate_loop_cached(
        task,
        models,
        (trials, seed),
        settings,
        (disturbance, loop_settings),
        progress,
        None,
    )
}

/// [`evaluate_loop`], taking each trial's first plan from `cache` when it
/// holds it and keeping the plans it makes there ([`super::PlanCache`]).
pub fn evaluate_loop_cached(
    task: Task,
    models: &[ModeModel],
    (trials, seed): (usize, u64),
    settings: &PlanSettings,
    (disturbance, loop_settings): (Option<Disturbance>, &LoopSettings),
    progress: Option<&indicatif::ProgressBar>,
    cache: Option<&super::PlanCache>,
) -> Result<LoopComparison, ExperimentError> {
    if trials == 0 {
        return Err(ExperimentError::Invalid("trials must be at least 1".into()));
    }
    loop_settings.validate()?;
    plan::check_segment_lengths(models, settings.segment_lengths)?;
    let replan_settings = PlanSettings {
        time_budget: Some(
            settings
                .time_budget
                .map_or(REPLAN_BUDGET, |b| b.min(REPLAN_BUDGET)),
        ),
        ..settings.clone()
    };
    let scope = super::cache::scope(cache, task, models, settings);
    let runs: Vec<Result<LoopRun, ExperimentError>> = (0..trials as u64)
        .into_par_iter()
        .map(|i| {
            let s = seed.wrapping_add(i);
            let trial = envs::sample_trial(task, s)?;
            let out = match super::cache::first_plan(scope.as_ref(), s, models, &trial.problem, settings) {
                (Ok(p), ms) => {
                    let nodes = p.stats.nodes_expanded as f64;
                    let open = envs::execute_loop(&trial, &p, disturbance, s, loop_settings, None)?;
                    let mut extra_nodes = 0usize;
                    let mut replanner =
                        |problem: &PlanningProblem, prev: &Plan, t: usize, observed: &[f64]| {
                            let progress = Progress::warm(prev, t, observed);
                            let r = plan::replan(models, problem, progress, &replan_settings);
                            if let Ok(p) = &r {
                                extra_nodes += p.stats.nodes_expanded;
                            }
                            r.ok()
                        };
                    let closed =
                        envs::execute_loop(&trial, &p, disturbance, s, loop_settings, Some(&mut replanner))?;
                    let replan_total: f64 = closed.replan_ms.iter().sum();
                    (
                        [
                            (open.outcome.score, ms, nodes),
                            (
                                closed.outcome.score,
                                ms + replan_total,
                                nodes + extra_nodes as f64,
                            ),
                        ],
                        closed.replan_ms,
                        closed.failed_replans,
                        None,
                    )
                }
                (Err(e), ms) => ([(0.0, ms, f64::NAN); 2], Vec::new(), 0, Some(format!("{s}: {e}"))),
            };
            if let Some(b) = progress {
                b.inc(1);
            }
            Ok(out)
        })
        .collect();
    let mut per: [(Vec<f64>, Vec<f64>, Vec<f64>); 2] = Default::default();
    let (mut replan_ms, mut replans, mut failed, mut failures) = (Vec::new(), Vec::new(), 0, Vec::new());
    for r in runs {
        let (both, ms, f, why) = r?;
        for (j, (score, t, n)) in both.into_iter().enumerate() {
            per[j].0.push(score);
            per[j].1.push(t);
            if n.is_finite() {
                per[j].2.push(n);
            }
        }
        replans.push(ms.len() as f64);
        replan_ms.extend(ms);
        failed += f;
        failures.extend(why);
    }
    let (search, form) = (
        Some(super::search_name(task, settings)?),
        super::obstacle_form_name(task, settings)?,
    );
    let condition = |j: usize, per: &mut (Vec<f64>, Vec<f64>, Vec<f64>)| ConditionResult {
        task: task.name().to_string(),
        goals: super::goals_of(task),
        trials,
        success: per.0.iter().sum::<f64>() / per.0.len() as f64,
        ci95: bootstrap_ci(&per.0, seed),
        max_plan_ms: per.1.iter().copied().reduce(f64::max),
        median_plan_ms: median(&mut per.1),
        max_nodes: per.2.iter().copied().reduce(f64::max),
        median_nodes: median(&mut per.2),
        failures: failures.clone(),
        search: search.clone(),
        obstacle_form: form.clone(),
        r#loop: Some(if j == 0 { "open" } else { "closed" }.to_string()),
        disturbance: disturbance.map(|d| d.name().to_string()),
        plans: Vec::new(),
        median_mip_gap: None,
        backends: Default::default(),
    };
    let [mut a, mut b] = per;
    Ok(LoopComparison {
        open: condition(0, &mut a),
        closed: condition(1, &mut b),
        median_replan_ms: median(&mut replan_ms),
        median_replans: median(&mut replans),
        failed_replans: failed,
    })
}

/// The disturbed conditions `reproduce` runs: each test task's
/// disturbances, multireach with 8 goals.
pub fn disturbed_conditions() -> Vec<(Task, Disturbance)> {
    [
        Task::Multireach { goals: 8 },
        Task::PickObstacle,
        Task::Block2dStack,
    ]
    .into_iter()
    .flat_map(|t| Disturbance::of_task(t).into_iter().map(move |d| (t, d)))
    .collect()
}

/// The table of disturbed conditions: open and closed loop side by side.
pub fn loop_table(rows: &[LoopComparison]) -> String {
    let mut s = format!(
        "{:<34} {:>6} {:>22} {:>22} {:>8} {:>10}\n",
        "disturbed condition", "trials", "open loop [95% CI]", "closed loop [95% CI]", "replans", "replan ms"
    );
    for c in rows {
        let name = match c.closed.goals {
            Some(g) => format!(
                "{} ({g} goals) / {}",
                c.closed.task,
                c.closed.disturbance.as_deref().unwrap_or("none")
            ),
            None => format!(
                "{} / {}",
                c.closed.task,
                c.closed.disturbance.as_deref().unwrap_or("none")
            ),
        };
        let cell = |r: &ConditionResult| format!("{:.3} [{:.3}, {:.3}]", r.success, r.ci95[0], r.ci95[1]);
        s += &format!(
            "{:<34} {:>6} {:>22} {:>22} {:>8} {:>10.2}\n",
            name,
            c.closed.trials,
            cell(&c.open),
            cell(&c.closed),
            c.median_replans,
            c.median_replan_ms
        );
    }
    s
}

/// The closed-loop figure: the first of trials `seed .. seed + 20` of
/// multireach with 8 goals pushed (`push`) that the open loop fails and the
/// closed loop succeeds, its gripper position over time, open against
/// closed, with the goals and the step of the push. `Ok(false)`: no such trial.
pub fn closed_loop_png(
    models: &[ModeModel],
    seed: u64,
    path: &std::path::Path,
) -> Result<bool, ExperimentError> {
    let task = Task::Multireach { goals: 8 };
    let settings = PlanSettings::default();
    let replan_settings = PlanSettings {
        time_budget: Some(REPLAN_BUDGET),
        ..settings.clone()
    };
    let loop_settings = LoopSettings::for_task(task);
    let d = Some(Disturbance::Push);
    for s in seed..seed + 20 {
        let trial = envs::sample_trial(task, s)?;
        let Ok(p) = plan::plan(models, &trial.problem, &settings) else {
            continue;
        };
        let open = envs::execute_loop(&trial, &p, d, s, &loop_settings, None)?;
        let mut replanner = |problem: &PlanningProblem, prev: &Plan, t: usize, observed: &[f64]| {
            let progress = Progress::warm(prev, t, observed);
            plan::replan(models, problem, progress, &replan_settings).ok()
        };
        let closed = envs::execute_loop(&trial, &p, d, s, &loop_settings, Some(&mut replanner))?;
        if open.outcome.success || !closed.outcome.success {
            continue;
        }
        let marks: Vec<(usize, usize, f64)> = trial
            .problem
            .goals
            .iter()
            .filter_map(|g| match g {
                crate::task::Goal::Point { t, value, .. } => Some((*t as usize, value.clone())),
                _ => None,
            })
            .flat_map(|(t, v)| (0..3).map(move |axis| (axis, t, v[axis])))
            .collect();
        let orange = plotters::style::RGBColor(230, 140, 30);
        let blue = plotters::style::RGBColor(40, 90, 200);
        super::figures::trajectories_png(
            &format!(
                "Multireach, 8 goals, gripper pushed at step {} (trial {s}): open loop {:.3}, closed loop {:.3}",
                open.disturbed_at.unwrap_or(0),
                open.outcome.score,
                closed.outcome.score
            ),
            &[
                ("open loop", &open.outcome.states, orange),
                ("closed loop (replanned every step)", &closed.outcome.states, blue),
            ],
            &[(0, "grip_x (m)"), (1, "grip_y (m)"), (2, "grip_z (m)")],
            (&marks, open.disturbed_at),
            path,
        )?;
        return Ok(true);
    }
    Ok(false)
}
