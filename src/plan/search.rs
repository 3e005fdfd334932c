//! The search over mode sequences, depth by depth (shortest first), or a
//! fixed sequence; within a depth the sequences are screened
//! ([`PlanSettings::screen`], `screen.rs`) and taken in the settings'
//! [`SearchOrder`]; the first certified node in that order wins.
//! Which sequences a depth holds is the settings' [`Transitions`](super::Transitions) rule.
use std::time::Instant;

use rayon::prelude::*;

use super::node::{Context, NodeResult, Verdict};
use super::prepare::Prepared;
use super::screen::Screens;
use super::transitions::Graph;
use super::{PlanError, PlanFailure, PlanSettings, SearchOrder, MAX_SEQUENCES_PER_DEPTH};
use crate::learn::ModeModel;
use crate::task::{Goal, Plan, PlanStats, PlanStatus, PlanningProblem, Search, PLAN_FORMAT};
use crate::traj::Layout;

/// Mode sequences of length `d` over `m` modes, no mode twice in a row, in lexicographic order.
pub fn sequences(m: usize, d: usize) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = vec![Vec::new()];
    for _ in 0..d {
        let mut next = Vec::with_capacity(out.len() * m);
        for s in &out {
            for j in 0..m {
                if s.last() != Some(&j) {
                    let mut t = s.clone();
                    t.push(j);
                    next.push(t);
                }
            }
        }
        out = next;
    }
    out
}

/// Plans for `problem` with the union of the models' modes (mode `i` of
/// model 1 is mode `modes(model 0) + i`, and so on).
///
/// The plan is the first certified feasible node in breadth-first order
/// ([`Verdict::Feasible`](super::Verdict::Feasible)); its status is never
/// [`PlanStatus::Infeasible`]. When no node is certified the answer is an
/// error; [`plan_best_effort`] gives the least-bad node as well.
pub fn plan(
    models: &[ModeModel],
    problem: &PlanningProblem,
    settings: &PlanSettings,
) -> Result<Plan, PlanError> {
    plan_best_effort(models, problem, settings).map_err(|f| f.error)
}

/// [`plan`], and when no node is certified feasible, the least-bad
/// evaluated node as well: the error's
/// [`best_effort`](PlanFailure::best_effort) is its trajectory as a plan
/// with status [`PlanStatus::Infeasible`] and its verdict as `reason`.
///
/// The least-bad node is the one with a complete, finite trajectory and the
/// smallest shortfall: fewest checked points inside an obstacle beyond the
/// tolerance, then the smallest of max(constraint violation /
/// [`FEASIBILITY_TOL`](super::FEASIBILITY_TOL), mode residual /
/// [`MODE_TOL`](crate::traj::MODE_TOL)); the first in breadth-first order
/// on a tie. Its `stats` count every node tried. `Ok` is the same plan
/// [`plan`] returns, and only a certified one.
pub fn plan_best_effort(
    models: &[ModeModel],
    problem: &PlanningProblem,
    settings: &PlanSettings,
) -> Result<Plan, PlanFailure> {
    search(models, problem, settings, (None, false))
}

/// [`plan_best_effort`]; with `given`, a fixed sequence's segments are
/// these pair ranges (one per mode, consecutive, covering every pair)
/// instead of the settings' rule; with `observed`, the initial state is an
/// observation, which may lie inside an obstacle (a replan's).
pub(super) fn search(
    models: &[ModeModel],
    problem: &PlanningProblem,
    settings: &PlanSettings,
    (given, observed): (Option<Vec<std::ops::Range<usize>>>, bool),
) -> Result<Plan, PlanFailure> {
    settings.validate()?;
    problem
        .validate()
        .map_err(|e| PlanError::Invalid(format!("problem: {e}")))?;
    let models = &*super::match_models(models, problem)?;
    let prep = Prepared::new(models, problem, settings.segment_lengths, observed)?;
    // No single solve may outlast the whole budget.
    let mut node_settings = settings.clone();
    if let Some(b) = settings.time_budget {
        node_settings.solver.time_limit = Some(settings.solver.time_limit.map_or(b, |t| t.min(b)));
    }
    let layout = Layout::new(problem.horizon, prep.k);
    let ctx = Context {
        problem,
        prep,
        settings: &node_settings,
        layout,
        deadline: settings.time_budget.map(|b| Instant::now() + b),
        seed: problem.warm_start.as_ref().map(|w| w.concat()),
        given,
        equality_goals: problem
            .goals
            .iter()
            .filter(|g| !matches!(g, Goal::Linear { equals: None, .. }))
            .cloned()
            .collect(),
    };
    let start = Instant::now();
    // A replan resumes a task: it may start with any mode.
    let graph = Graph::new(models, settings.transitions, observed);
    let (depths, fixed_seq): (Vec<usize>, Option<Vec<usize>>) = match &problem.search {
        Search::Sequence { sequence } => {
            if sequence.is_empty() {
                return Err(PlanError::Invalid("search.sequence is empty".into()).into());
            }
            if let Some(&bad) = sequence.iter().find(|&&m| m >= ctx.prep.modes.len()) {
                return Err(PlanError::Invalid(format!(
                    "search.sequence names mode {bad}, the models have {}",
                    ctx.prep.modes.len()
                ))
                .into());
            }
            if sequence.len() >= problem.horizon {
                return Err(PlanError::Invalid(format!(
                    "search.sequence has {} modes, a horizon of {} steps allows at most {}",
                    sequence.len(),
                    problem.horizon,
                    problem.horizon - 1
                ))
                .into());
            }
            (vec![sequence.len()], Some(sequence.clone()))
        }
        Search::Bfs { max_depth } => {
            // Both depths were checked to be at least 1 (`PlanSettings::validate`,
            // `PlanningProblem::validate`).
            let d = settings.max_depth.unwrap_or(*max_depth);
            // A segment needs at least one step pair: deeper is never searched.
            let d = d.min(problem.horizon - 1);
            for depth in 1..=d {
                let count = graph.count(depth);
                if count > MAX_SEQUENCES_PER_DEPTH {
                    return Err(PlanError::SearchTooLarge {
                        depth,
                        sequences: count,
                        limit: MAX_SEQUENCES_PER_DEPTH,
                    }
                    .into());
                }
            }
            ((1..=d).collect(), None)
        }
    };
    let max_depth = *depths.last().unwrap_or(&1);
    let screens = if settings.screen && fixed_seq.is_none() {
        Some(Screens::new(&ctx, &graph)?)
    } else {
        None
    };
    let mut node_ms = Vec::new();
    let mut screened = 0usize;
    let same = settings.merge_same_modes.then(|| ctx.prep.representatives());
    // The first sequence screened out: when no node was solved, the
    // best-effort answer solves it after all.
    let mut first_screened: Option<Vec<usize>> = None;
    let mut last = String::from("none (horizon too short)");
    // The least-bad node so far, for a best-effort plan.
    let mut best: Option<(Vec<usize>, NodeResult)> = None;
    for d in depths {
        if d + 1 > problem.horizon {
            break; // a segment needs at least one step pair
        }
        let mut seqs = match &fixed_seq {
            Some(s) => vec![s.clone()],
            None => graph.sequences(d),
        };
        // Sequences that differ only by modes with the same relations are
        // one node: the first in breadth-first order is solved.
        if let (Some(same), None) = (&same, &fixed_seq) {
            let before = seqs.len();
            let mut seen = std::collections::HashSet::new();
            seqs.retain(|s| seen.insert(s.iter().map(|&m| same[m]).collect::<Vec<_>>()));
            screened += before - seqs.len();
        }
        // The screens (structural, then the equality relaxation) and the
        // best-first order; `screens` is `None` for a fixed sequence.
        let mut last_screened: Option<(Vec<usize>, &str)> = None;
        if let Some(sc) = &screens {
            let (pass, out): (Vec<Vec<usize>>, Vec<Vec<usize>>) =
                seqs.into_iter().partition(|s| sc.passes(s));
            screened += out.len();
            if first_screened.is_none() {
                first_screened = out.first().cloned();
            }
            if let Some(s) = out.last() {
                last_screened = Some((
                    s.clone(),
                    "a transition no window can take, or no mode moves a goal",
                ));
            }
            seqs = pass;
        }
        let screen = screens.is_some() && ctx.has_relaxation();
        let order = settings.order == SearchOrder::BestFirst && fixed_seq.is_none() && seqs.len() > 1;
        if screen || order {
            let relaxed: Vec<Result<Option<f64>, PlanError>> = if settings.parallel {
                seqs.par_iter().map(|s| ctx.relax(s)).collect()
            } else {
                seqs.iter().map(|s| ctx.relax(s)).collect()
            };
            let mut kept: Vec<(Option<f64>, Vec<usize>)> = Vec::with_capacity(seqs.len());
            for (s, r) in seqs.into_iter().zip(relaxed) {
                let r = r?;
                if screen && r.is_none() {
                    screened += 1;
                    if first_screened.is_none() {
                        first_screened = Some(s.clone());
                    }
                    last_screened = Some((s, "its equality relaxation breaks a mode row"));
                } else {
                    kept.push((r, s));
                }
            }
            if order {
                // Stable: ties (and unscreened failures, last) keep breadth-first order.
                kept.sort_by(|a, b| match (a.0, b.0) {
                    (Some(x), Some(y)) => x.total_cmp(&y),
                    (a, b) => b.is_some().cmp(&a.is_some()),
                });
            }
            seqs = kept.into_iter().map(|(_, s)| s).collect();
        }
        if let Some((s, why)) = last_screened {
            last = format!("{s:?}: screened out ({why})");
        }
        let capped = settings.node_budget.is_some_and(|b| {
            let left = b.saturating_sub(node_ms.len());
            let cut = seqs.len() > left;
            seqs.truncate(left);
            cut
        });
        // Nodes are not started once the budget is spent; only the nodes
        // before the first unstarted one count (search order).
        let over = || settings.time_budget.is_some_and(|b| start.elapsed() > b);
        let results: Vec<Result<NodeResult, PlanError>> = if settings.parallel {
            // In chunks of a few nodes per thread, stopping after the chunk
            // that holds a certified node: the same winner and counts as in
            // sequential order.
            let chunk = 2 * rayon::current_num_threads().max(1);
            let mut v = Vec::new();
            for part in seqs.chunks(chunk) {
                let all: Vec<Option<Result<NodeResult, PlanError>>> =
                    part.par_iter().map(|s| (!over()).then(|| ctx.eval(s))).collect();
                let n = all.len();
                let started: Vec<Result<NodeResult, PlanError>> = all.into_iter().map_while(|r| r).collect();
                let stop = started.len() < n
                    || started
                        .iter()
                        .any(|r| r.is_err() || matches!(r, Ok(x) if x.certified.is_some()));
                v.extend(started);
                if stop {
                    break;
                }
            }
            v
        } else {
            let mut v = Vec::new();
            for s in &seqs {
                if over() {
                    break;
                }
                let r = ctx.eval(s);
                let stop = matches!(&r, Ok(n) if n.certified.is_some());
                v.push(r);
                if stop {
                    break;
                }
            }
            v
        };
        for (s, r) in seqs.iter().zip(results) {
            let r = r?;
            node_ms.push(r.ms);
            last = format!("{s:?}: {}", r.verdict);
            if let Some(status) = r.certified {
                return Ok(to_plan(&ctx, s, r, status, None, (node_ms, screened))?);
            }
            let better = match (
                &r.shortfall,
                best.as_ref().and_then(|(_, b)| b.shortfall.as_ref()),
            ) {
                (Some(a), Some(b)) => a.cmp(b).is_lt(),
                (a, b) => a.is_some() && b.is_none(),
            };
            if better {
                best = Some((s.clone(), r));
            }
        }
        if capped {
            let error = PlanError::NodeBudget {
                budget: settings.node_budget.unwrap_or(0),
                depth: d,
            };
            return Err(failure(&ctx, error, best, (node_ms, screened)));
        }
        if let Some(b) = settings.time_budget {
            if over() {
                let error = PlanError::TimeBudget {
                    budget_ms: b.as_millis(),
                    nodes: node_ms.len(),
                    depth: d,
                };
                return Err(failure(&ctx, error, best, (node_ms, screened)));
            }
        }
    }
    let error = PlanError::NoFeasiblePlan {
        depth: max_depth,
        nodes: node_ms.len(),
        last,
    };
    if best.is_none() {
        if let Some(s) = first_screened {
            let r = ctx.eval(&s)?;
            node_ms.push(r.ms);
            if let Some(status) = r.certified {
                // The screen passed over a plan: it is one all the same.
                return Ok(to_plan(&ctx, &s, r, status, None, (node_ms, screened))?);
            }
            if r.shortfall.is_some() {
                best = Some((s, r));
            }
        }
    }
    Err(failure(&ctx, error, best, (node_ms, screened)))
}

/// The plan of the node `r` of sequence `seq`, with the solve times of
/// every node tried (`node_ms`, `r`'s last) and the number screened out.
fn to_plan(
    ctx: &Context<'_>,
    seq: &[usize],
    r: NodeResult,
    status: PlanStatus,
    reason: Option<String>,
    (node_ms, nodes_screened): (Vec<f64>, usize),
) -> Result<Plan, PlanError> {
    Ok(Plan {
        format: PLAN_FORMAT.to_string(),
        status,
        mode_sequence: seq.to_vec(),
        switch_times: ctx.ranges(seq).iter().skip(1).map(|r| r.start).collect(),
        states: ctx.layout.to_rows(&r.states),
        objective: r.objective,
        stats: PlanStats {
            nodes_expanded: node_ms.len(),
            solve_ms: node_ms.iter().sum(),
            backend: r.backend.parse().map_err(PlanError::Solve)?,
            node_ms,
            mip_gap: r.mip_gap,
            nodes_screened,
        },
        reason,
    })
}

/// A failed search's answer: `error`, with the least-bad node `best` (if
/// any) as a plan with status `infeasible` whose reason is its verdict.
fn failure(
    ctx: &Context<'_>,
    error: PlanError,
    best: Option<(Vec<usize>, NodeResult)>,
    node_ms: (Vec<f64>, usize),
) -> PlanFailure {
    let best_effort = best.and_then(|(seq, r)| {
        let reason = match r.verdict {
            Verdict::SolverStatus(_) => format!("{seq:?}: {}", r.verdict),
            v => format!("{seq:?}: {v} (the solve ended {})", r.status),
        };
        // A node whose backend has no name has no trajectory either.
        to_plan(ctx, &seq, r, PlanStatus::Infeasible, Some(reason), node_ms).ok()
    });
    PlanFailure {
        error,
        best_effort: best_effort.map(Box::new),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequences_skip_repeats() {
        assert_eq!(sequences(2, 3), vec![vec![0, 1, 0], vec![1, 0, 1]]);
        assert_eq!(sequences(3, 2).len(), 6);
        assert_eq!(sequences(3, 1).len(), 3);
    }
}
