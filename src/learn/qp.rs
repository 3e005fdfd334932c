//! The trajectory QP of a model on given segments, its solution, and the
//! adjoint solve that differentiates the solution with respect to the mode
//! constraint matrices (one KKT factorisation serves both).
use std::ops::Range;

use crate::io::demos::{CostSpec, Goal};
use crate::ir::Problem;
use crate::linalg::{KktSettings, KktSystem};
use crate::traj::{self, Layout};

use super::LearnError;

/// Residual above which an equality trajectory QP counts as infeasible
/// (relative to `1 + max |b|`). Learned rows are exact only to
/// [`super::init::NULL_REL`] of the data's scale, so rows that are
/// dependent in exact arithmetic may disagree at that level; ten times it is
/// still far below any physical tolerance (0.1 mm on metre-scale data).
pub const FEASIBILITY_TOL: f64 = 1e-4;

/// One segment of a trajectory: `mode` holds on the step pairs `pairs`.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Index into the constraint sets passed alongside.
    pub mode: usize,
    /// Step pairs `(t, t + 1)` for `t` in the range.
    pub pairs: Range<usize>,
}

/// The pieces of a trajectory QP.
pub struct TrajectoryQp<'a> {
    /// Layout.
    pub layout: Layout,
    /// Initial state.
    pub x0: &'a [f64],
    /// Goals.
    pub goals: &'a [Goal],
    /// Cost.
    pub cost: &'a CostSpec,
    /// Smoothness regulariser weight, see [`add_smoothness`].
    pub reg: f64,
    /// Per-feature scales used by the regulariser.
    pub scales: &'a [f64],
    /// Constraint matrices by mode.
    pub modes: &'a [Vec<Vec<f64>>],
    /// Constraint matrices that hold at every pair.
    pub fixed: &'a [Vec<Vec<f64>>],
    /// Which mode holds where.
    pub segments: &'a [Segment],
}

/// Row bookkeeping: which rows of the problem belong to which mode and pair.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRows {
    /// `(mode, row of W, pair t, linear-row index)` for every mode row.
    pub rows: Vec<(usize, usize, usize, usize)>,
}

/// Adds `reg * sum_t sum_i ((x_{t+1,i} - x_{t,i}) / s_i)^2`: with the
/// initial state fixed this makes every trajectory QP strictly convex on
/// its feasible set while pulling only towards smooth trajectories (not
/// towards zero).
pub fn add_smoothness(p: &mut Problem, layout: &Layout, reg: f64, scales: &[f64]) {
    if reg == 0.0 {
        return;
    }
    for t in 0..layout.steps.saturating_sub(1) {
        for (i, &s) in scales.iter().enumerate().take(layout.features) {
            let w = 2.0 * reg / (s * s);
            let (a, b) = (layout.index(t, i), layout.index(t + 1, i));
            p.add_objective_p(a, a, w);
            p.add_objective_p(b, b, w);
            p.add_objective_p(a, b, -w);
        }
    }
}

impl TrajectoryQp<'_> {
    /// Builds the problem and the mode-row bookkeeping.
    pub fn build(&self) -> Result<(Problem, ModeRows), LearnError> {
        let l = self.layout;
        let mut p = l.new_problem();
        traj::add_initial(&mut p, &l, self.x0)?;
        for g in self.goals {
            traj::add_goal(&mut p, &l, g)?;
        }
        traj::add_cost(&mut p, &l, self.cost, 0.0)?;
        add_smoothness(&mut p, &l, self.reg, self.scales);
        let pairs = 0..l.steps.saturating_sub(1);
        for w in self.fixed {
            traj::add_mode(&mut p, &l, w, pairs.clone())?;
        }
        let mut rows = Vec::new();
        for seg in self.segments {
            let w = self.modes.get(seg.mode).ok_or(LearnError::Invalid(format!(
                "segment uses mode {} of {}",
                seg.mode,
                self.modes.len()
            )))?;
            let ids = traj::add_mode(&mut p, &l, w, seg.pairs.clone())?;
            let c = w.len();
            for (n, id) in ids.into_iter().enumerate() {
                rows.push((seg.mode, n % c.max(1), seg.pairs.start + n / c.max(1), id.index()));
            }
        }
        Ok((p, ModeRows { rows }))
    }
}

/// A solved equality trajectory QP, ready for adjoint solves.
pub struct SolvedQp {
    system: KktSystem,
    /// The solution `z`.
    pub z: Vec<f64>,
    /// The equality duals `nu` (crate sign convention: `Pz + q + A'nu = 0`).
    pub nu: Vec<f64>,
    /// Rank of the equality rows.
    pub rank: usize,
}

/// Solves an equality-only QP through one KKT factorisation.
pub fn solve_equality(p: &Problem) -> Result<SolvedQp, LearnError> {
    p.validate().map_err(|e| LearnError::Invalid(e.to_string()))?;
    let a = p.linear_csc();
    let b: Vec<f64> = p.linear().iter().map(|r| r.upper).collect();
    let system = KktSystem::new(&p.p_upper_csc(), &a, &KktSettings::default())
        .map_err(|e| LearnError::Numerical(e.to_string()))?;
    let mq: Vec<f64> = p.objective().q.iter().map(|v| -v).collect();
    let s = system
        .solve(&mq, &b)
        .map_err(|e| LearnError::Numerical(e.to_string()))?;
    let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if s.res_y.is_nan() || s.res_y > FEASIBILITY_TOL * scale || s.x.iter().any(|v| !v.is_finite()) {
        return Err(LearnError::Infeasible { residual: s.res_y });
    }
    let rank = system.rank();
    Ok(SolvedQp {
        system,
        z: s.x,
        nu: s.y,
        rank,
    })
}

impl SolvedQp {
    /// Solves `K [dz; dnu] = -[g; 0]` (the OptNet adjoint) with the forward factorisation.
    pub fn adjoint(&self, g: &[f64]) -> Result<(Vec<f64>, Vec<f64>), LearnError> {
        let mg: Vec<f64> = g.iter().map(|v| -v).collect();
        let zeros = vec![0.0; self.nu.len()];
        let s = self
            .system
            .solve(&mg, &zeros)
            .map_err(|e| LearnError::Numerical(e.to_string()))?;
        Ok((s.x, s.y))
    }
}
