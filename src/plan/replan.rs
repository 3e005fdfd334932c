//! Replanning from an observed state (closed-loop execution): the rest of
//! the horizon, the goals still ahead and the rest of the mode sequence,
//! warm-started from the previous plan.
use std::ops::Range;
use std::time::{Duration, Instant};

use super::search::search;
use super::{PlanError, PlanFailure, PlanSettings};
use crate::learn::ModeModel;
use crate::task::{Goal, Plan, PlanningProblem, Search};

/// Most nodes the search of a replan (attempt 4 of [`replan`]) solves.
pub const REPLAN_SEARCH_NODES: usize = 20;

/// Where execution stands when it replans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress<'a> {
    /// The plan being executed (covering the whole horizon).
    pub plan: &'a Plan,
    /// Steps executed: the observed state is row `t` (`0 < t < horizon - 1`
    /// leaves something to plan; `t = 0` replans from the start).
    pub t: usize,
    /// The observed state at step `t` (`k` numbers).
    pub observed: &'a [f64],
    /// Start from the previous plan's remaining rows (`true`, the closed
    /// loop's choice); `false` plans the same nodes cold, for comparison.
    pub warm_start: bool,
}

impl<'a> Progress<'a> {
    /// Progress at step `t` with the observed state, warm-started from `plan`
    /// (what the closed loop does).
    pub fn warm(plan: &'a Plan, t: usize, observed: &'a [f64]) -> Progress<'a> {
        Progress {
            plan,
            t,
            observed,
            warm_start: true,
        }
    }
}

/// Plans the rest of `problem` from the observed state of `progress` and
/// returns a plan over the whole horizon: the previous plan's rows before
/// step `t` (the work already done), then the new trajectory from the
/// observed state. `problem` is the whole-horizon problem as it stands now
/// (its goals may have moved since the previous plan).
///
/// The sub-problem has the `horizon - t` steps left, the observed state as
/// its initial state (with the problem's free initial features), the goals
/// still ahead (steps after `t`), the obstacles and the cost, and the
/// previous plan's remaining rows as its warm start (the observed state may
/// lie inside an obstacle's grown box; only the steps after it are planned
/// and checked). The nodes, in order,
/// until one is certified:
/// 1. the current mode and those after it, with the previous plan's switch
///    times held;
/// 2. the same modes on segments by the settings' rule over the steps left;
/// 3. resuming from each earlier mode of the sequence in turn (the latest
///    first), for a disturbance that undid a mode's work (a block moved
///    away from the gripper that was about to grasp it);
/// 4. when the problem asks for a search, the search itself over the steps
///    left, solving at most [`REPLAN_SEARCH_NODES`] nodes (fewer when
///    `settings.node_budget` says so) and *not* cut by the time budget:
///    its screens and nodes are bounded by count, so whether a replan
///    finds a plan does not depend on the machine's speed.
///
/// `settings.time_budget` bounds attempts 1 to 3 (no attempt starts once
/// it is spent, and the search then does not run). A failure is the last
/// attempt's, and the caller keeps executing its previous plan.
pub fn replan(
    models: &[ModeModel],
    problem: &PlanningProblem,
    progress: Progress<'_>,
    settings: &PlanSettings,
) -> Result<Plan, PlanFailure> {
    let Progress {
        plan: prev,
        t,
        observed,
        warm_start,
    } = progress;
    let horizon = problem.horizon;
    if prev.states.len() != horizon {
        return Err(invalid(format!(
            "the previous plan has {} rows, the problem's horizon is {horizon}",
            prev.states.len()
        )));
    }
    if t + 1 >= horizon {
        return Err(invalid(format!(
            "step {t} leaves no step to plan in a horizon of {horizon}"
        )));
    }
    if observed.len() != problem.initial.len() {
        return Err(invalid(format!(
            "the observed state has {} numbers, the problem has {} features",
            observed.len(),
            problem.initial.len()
        )));
    }
    if prev.mode_sequence.is_empty() || prev.switch_times.len() + 1 != prev.mode_sequence.len() {
        return Err(invalid(
            "the previous plan's modes and switch times do not match".into(),
        ));
    }
    let mut sub = sub_problem(problem, prev, t, observed);
    if !warm_start {
        sub.warm_start = None;
    }
    // The previous plan's segments as pair ranges; the current one holds pair t.
    let bounds: Vec<usize> = std::iter::once(0)
        .chain(prev.switch_times.iter().copied())
        .chain(std::iter::once(horizon - 1))
        .collect();
    let current = bounds
        .windows(2)
        .position(|w| t < w[1])
        .unwrap_or(prev.mode_sequence.len() - 1);
    let held: Vec<Range<usize>> = (current..prev.mode_sequence.len())
        .map(|i| bounds[i].max(t) - t..bounds[i + 1] - t)
        .collect();
    let seq = &prev.mode_sequence;
    let fixed = |s: &[usize]| PlanningProblem {
        search: Search::Sequence { sequence: s.to_vec() },
        ..sub.clone()
    };
    let mut attempts: Vec<(PlanningProblem, Option<Vec<Range<usize>>>)> =
        vec![(fixed(&seq[current..]), Some(held))];
    if sub.horizon > seq.len() - current {
        attempts.push((fixed(&seq[current..]), None));
    }
    for j in (0..current).rev() {
        if seq.len() - j < sub.horizon {
            attempts.push((fixed(&seq[j..]), None));
        }
    }
    let fixed_attempts = attempts.len();
    if matches!(problem.search, Search::Bfs { .. }) {
        attempts.push((sub.clone(), None));
    }
    let deadline = settings.time_budget.map(|b| Instant::now() + b);
    let mut nodes = Vec::new();
    let mut last = None;
    for (i, (p, given)) in attempts.into_iter().enumerate() {
        let mut s = settings.clone();
        if let Some(d) = deadline {
            let left = d.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            s.time_budget = Some(left.max(Duration::from_micros(1)));
        }
        if i >= fixed_attempts {
            // The search: bounded by nodes, not by time (see the docs).
            s.time_budget = None;
            s.node_budget = Some(
                settings
                    .node_budget
                    .map_or(REPLAN_SEARCH_NODES, |b| b.min(REPLAN_SEARCH_NODES)),
            );
        }
        match search(models, &p, &s, (given, true)) {
            Ok(new) => return Ok(join(prev, t, current, new, &nodes)),
            Err(f) => {
                if let Some(b) = &f.best_effort {
                    nodes.extend_from_slice(&b.stats.node_ms);
                }
                last = Some(f);
            }
        }
    }
    Err(last.unwrap_or_else(|| {
        let budget_ms = settings.time_budget.map_or(0, |b| b.as_millis());
        PlanFailure::from(PlanError::TimeBudget {
            budget_ms,
            nodes: nodes.len(),
            depth: 0,
        })
    }))
}

fn invalid(m: String) -> PlanFailure {
    PlanError::Invalid(format!("replan: {m}")).into()
}

/// The problem left at step `t`: `horizon - t` steps from the observed
/// state, the goals after `t` shifted to the new steps, and the previous
/// plan's rows from `t` (the first replaced by the observation) as the
/// warm start.
fn sub_problem(problem: &PlanningProblem, prev: &Plan, t: usize, observed: &[f64]) -> PlanningProblem {
    let horizon = problem.horizon;
    // Goals after step t, their steps counted from t (those counted from
    // the end stay as they are: the end is the same).
    let goals = problem
        .goals
        .iter()
        .filter(|g| g.resolved_step(horizon).is_some_and(|at| at > t))
        .map(|g| {
            let mut g = g.clone();
            let step = match &mut g {
                Goal::Point { t, .. } | Goal::Linear { t, .. } => t,
            };
            if *step >= 0 {
                *step -= t as i64;
            }
            g
        })
        .collect();
    let mut warm: Vec<Vec<f64>> = prev.states[t..].to_vec();
    warm[0] = observed.to_vec();
    PlanningProblem {
        horizon: horizon - t,
        initial: observed.to_vec(),
        goals,
        warm_start: Some(warm),
        ..problem.clone()
    }
}

/// The whole-horizon plan: `prev`'s rows before `t` and modes before the
/// current one (`current`), then `new` (planned from step `t`); a first new
/// mode equal to the current one continues its segment.
fn join(prev: &Plan, t: usize, current: usize, new: Plan, earlier_nodes: &[f64]) -> Plan {
    let mut states = prev.states[..t].to_vec();
    states.extend(new.states);
    let start = if current == 0 {
        0
    } else {
        prev.switch_times[current - 1]
    };
    let mut modes = prev.mode_sequence[..current].to_vec();
    let mut switches = prev.switch_times[..current.saturating_sub(1)].to_vec();
    let mut new_modes: &[usize] = &new.mode_sequence;
    if current > 0 {
        switches.push(start);
    }
    if t > start {
        // The current mode ran from `start` to `t`.
        modes.push(prev.mode_sequence[current]);
        if new_modes.first() == prev.mode_sequence.get(current) {
            new_modes = &new_modes[1..];
        } else {
            switches.push(t);
        }
    }
    modes.extend_from_slice(new_modes);
    switches.extend(new.switch_times.iter().map(|s| s + t));
    let mut node_ms = earlier_nodes.to_vec();
    node_ms.extend(&new.stats.node_ms);
    Plan {
        mode_sequence: modes,
        switch_times: switches,
        states,
        stats: crate::task::PlanStats {
            nodes_expanded: node_ms.len(),
            solve_ms: node_ms.iter().sum(),
            node_ms,
            ..new.stats
        },
        ..new
    }
}
