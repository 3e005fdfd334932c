//! The screens ([`PlanSettings::screen`](super::PlanSettings::screen)):
//! cheap tests that skip a node before its full solve.
//!
//! Two are structural, computed once per search from the modes' rows:
//!
//! - **Transitions that cannot switch.** For every transition `a -> b` the
//!   search may take, a three-step window (one pair in `a`, one in `b`,
//!   the fixed rows on both, every feature but the constant free) is
//!   solved; when even that window breaks a mode row beyond
//!   [`MODE_TOL`](crate::traj::MODE_TOL), no trajectory can switch from
//!   `a` to `b`, and a sequence holding the pair is skipped. (A carry that
//!   ends holding the block cannot hand over to an approach that starts
//!   with the gripper open: no release was demonstrated.) A `b` with
//!   boundary rows is never ruled out this way (its single pair could be
//!   its last, where only those hold).
//! - **Goal relevance.** An equality goal that the initial state does not
//!   meet needs a mode that can change it: one whose rows (with the fixed
//!   rows) do not pin `g(x_{t+1}) - g(x_t)` to zero. A sequence without
//!   such a mode is skipped. Goals on features the plan chooses in the
//!   initial state (`free_initial`) are not used.
//!
//! The third is the node's equality relaxation (`Context::relax`).
use std::collections::HashSet;

use super::node::Context;
use super::transitions::Graph;
use super::PlanError;
use crate::linalg::small::{norm, orthonormal_basis};
use crate::task::Goal;
use crate::traj::{self, Layout, Segment};

/// Relative distance from a mode's row space below which a goal's change
/// counts as pinned by the mode.
const PINNED_TOL: f64 = 1e-6;

/// The structural screens of one search.
#[derive(Debug, Clone, Default)]
pub(super) struct Screens {
    /// Transitions no trajectory can take.
    pub blocked: HashSet<(usize, usize)>,
    /// Per goal the initial state does not meet: whether each mode can change it.
    pub movers: Vec<Vec<bool>>,
}

impl Screens {
    /// The screens of `ctx`'s problem over the transitions of `graph`.
    pub fn new(ctx: &Context<'_>, graph: &Graph) -> Result<Screens, PlanError> {
        let mut blocked = HashSet::new();
        for (a, next) in graph.next.iter().enumerate() {
            for &b in next {
                if !window_switches(ctx, a, b)? {
                    blocked.insert((a, b));
                }
            }
        }
        Ok(Screens {
            blocked,
            movers: goal_movers(ctx),
        })
    }

    /// Whether a sequence passes both screens.
    pub fn passes(&self, seq: &[usize]) -> bool {
        seq.windows(2).all(|w| !self.blocked.contains(&(w[0], w[1])))
            && self
                .movers
                .iter()
                .all(|m| seq.iter().any(|&s| m.get(s).copied().unwrap_or(true)))
    }
}

/// Whether one pair in mode `a` followed by one in `b` can meet both modes'
/// rows (module docs).
fn window_switches(ctx: &Context<'_>, a: usize, b: usize) -> Result<bool, PlanError> {
    let prep = &ctx.prep;
    if prep.boundary.get(b).is_some_and(|x| x.is_some()) {
        return Ok(true);
    }
    let k = prep.k;
    // Every feature free but the constant (when the models have one).
    let free: Vec<usize> = (0..k).filter(|&i| Some(i) != prep.constant).collect();
    let segments = [Segment { mode: a, pairs: 0..1 }, Segment { mode: b, pairs: 1..2 }];
    let qp = ctx.trajectory_qp(Layout::new(3, k), &segments, &[], &free);
    let (p, _) = qp.build()?;
    let sol = crate::backends::SolveRequest::new(&p)
        .settings(&ctx.settings.solver)
        .fallback(crate::backends::Fallback::ConvexAfterKkt)
        .solve()?;
    // Only a solved window rules a transition out.
    Ok(!(sol.is_solved() && sol.x.len() >= 3 * k && qp.mode_residual(&sol.x) > traj::MODE_TOL))
}

/// For each equality goal the initial state does not meet (and that names
/// no free initial feature), whether each mode can change it.
fn goal_movers(ctx: &Context<'_>) -> Vec<Vec<bool>> {
    let prep = &ctx.prep;
    let k = prep.k;
    let x0 = &ctx.problem.initial;
    let free = &ctx.problem.free_initial;
    let mut functionals: Vec<Vec<f64>> = Vec::new();
    let mut add = |g: Vec<f64>, target: f64| {
        let named_free = free.iter().any(|&f| g.get(f).is_some_and(|c| *c != 0.0));
        let at_start: f64 = g.iter().zip(x0).map(|(c, x)| c * x).sum();
        if !named_free && (at_start - target).abs() > 1e-6 * (1.0 + target.abs()) {
            functionals.push(g);
        }
    };
    // The equality goals: a point goal per feature, or a linear one.
    for goal in &ctx.equality_goals {
        match goal {
            Goal::Point { features, value, .. } => {
                for (&f, &v) in features.iter().zip(value) {
                    if f < k {
                        let mut g = vec![0.0; k];
                        g[f] = 1.0;
                        add(g, v);
                    }
                }
            }
            Goal::Linear { terms, equals, .. } => {
                let mut g = vec![0.0; k];
                for &(f, c) in terms {
                    if f < k {
                        g[f] += c;
                    }
                }
                add(g, equals.unwrap_or(0.0));
            }
        }
    }
    // In scaled coordinates (a raw functional r is r * s there).
    let s = &prep.scales;
    let scaled = |r: &[f64]| -> Vec<f64> { r.iter().enumerate().map(|(j, v)| v * s[j % k]).collect() };
    let fixed: Vec<Vec<f64>> = prep.fixed.iter().flatten().map(|r| scaled(r)).collect();
    let bases: Vec<Vec<Vec<f64>>> = prep
        .modes
        .iter()
        .map(|w| {
            let rows: Vec<Vec<f64>> = w.iter().map(|r| scaled(r)).chain(fixed.iter().cloned()).collect();
            orthonormal_basis(&rows)
        })
        .collect();
    functionals
        .iter()
        .map(|g| {
            // The change g(x_{t+1}) - g(x_t).
            let mut d: Vec<f64> = g.iter().map(|c| -c).chain(g.iter().copied()).collect();
            d = scaled(&d);
            let n0 = norm(&d);
            bases
                .iter()
                .map(|q| {
                    let mut r = d.clone();
                    for u in q {
                        let c: f64 = r.iter().zip(u).map(|(a, b)| a * b).sum();
                        r.iter_mut().zip(u).for_each(|(a, b)| *a -= c * b);
                    }
                    norm(&r) > PINNED_TOL * n0
                })
                .collect()
        })
        .collect()
}
