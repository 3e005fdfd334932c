//! The trajectory problem of a mode sequence, shared by training and
//! planning: the initial state, the goals, the cost, a smoothness
//! regulariser, the fixed rows at every pair and each segment's mode rows
//! (hard or as a stiff penalty), with the residuals that say whether a
//! trajectory meets its modes.
use std::ops::Range;

use super::{Layout, TrajError};
use crate::ir::Problem;
use crate::task::{CostSpec, Goal};

/// Default weight of the smoothness regulariser ([`add_smoothness`]) in
/// training and planning.
pub const DEFAULT_REGULARIZATION: f64 = 1e-4;

/// Default weight of the penalty form of the mode constraints
/// ([`TrajectoryQp::weight`]), on rows of unit norm in scaled feature space.
///
/// Learned rows hold on the data only to its noise level, and the rows of
/// consecutive step pairs overlap (pair `t` and pair `t + 1` share `x_{t+1}`),
/// so a learned model's rows, stacked over a trajectory, contain directions
/// that are dependent in exact arithmetic but disagree slightly. Imposed as
/// hard equalities those directions have tiny singular values and force the
/// trajectory arbitrarily far from the data (held-out Pick reconstructions
/// metres off); as a stiff penalty they cost only their disagreement, and
/// the training loss is two orders of magnitude lower than with hard rows.
/// An independent row is met to about the cost's gradient over the weight;
/// the KKT factorisation needs its primal regularisation far below the
/// smallest curvature for such weights (`linalg::KktSettings::rho_rel`).
pub const CONSTRAINT_WEIGHT: f64 = 1e6;

/// Largest mode-constraint residual (unit rows in scaled feature space, so
/// relative to each feature's RMS) of a trajectory that satisfies its modes.
///
/// Learned rows hold on new scenes only approximately: the best plan can
/// leave residuals of a few thousandths whatever the weight, because the
/// rows combine into slightly inconsistent relations; a sequence whose modes cannot be
/// chained leaves residuals orders of magnitude larger. The simulator, not
/// this tolerance, decides whether a plan works.
pub const MODE_TOL: f64 = 1e-2;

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
    /// Features of the initial state left free.
    pub free_initial: &'a [usize],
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
    /// `Some(weight)`: mode rows enter as the penalty
    /// `weight * |W [x_t; x_{t+1}]|^2` ([`CONSTRAINT_WEIGHT`]); `None`: as
    /// hard equality rows. Fixed constraints are always hard.
    pub weight: Option<f64>,
    /// Weight of the acceleration term ([`add_acceleration`]; 0: none).
    pub acceleration: f64,
    /// Boundary rows by mode (see `ModeConstraints::boundary`): they replace
    /// `W` on a segment's last pair when another segment follows. Missing
    /// entries (or a shorter slice) mean `W` holds there too.
    pub boundary: &'a [Option<Vec<Vec<f64>>>],
}

impl<'a> TrajectoryQp<'a> {
    /// The problem on `layout` from `x0` to the `goals` under `cost`, with
    /// the smoothness regulariser at [`DEFAULT_REGULARIZATION`] over the
    /// feature `scales`, mode rows as the penalty [`CONSTRAINT_WEIGHT`], and
    /// no modes, segments, fixed or boundary rows yet (see the `with_*`
    /// methods).
    pub fn new(
        layout: Layout,
        x0: &'a [f64],
        goals: &'a [Goal],
        cost: &'a CostSpec,
        scales: &'a [f64],
    ) -> Self {
        TrajectoryQp {
            layout,
            x0,
            free_initial: &[],
            goals,
            cost,
            reg: DEFAULT_REGULARIZATION,
            scales,
            modes: &[],
            fixed: &[],
            segments: &[],
            weight: Some(CONSTRAINT_WEIGHT),
            acceleration: 0.0,
            boundary: &[],
        }
    }

    /// Mode `segments[i].mode` (an index into `modes`) holds on segment `i`.
    pub fn with_modes(mut self, modes: &'a [Vec<Vec<f64>>], segments: &'a [Segment]) -> Self {
        self.modes = modes;
        self.segments = segments;
        self
    }

    /// Rows that hold at every pair (always hard).
    pub fn with_fixed(mut self, fixed: &'a [Vec<Vec<f64>>]) -> Self {
        self.fixed = fixed;
        self
    }

    /// Boundary rows by mode (see [`TrajectoryQp::boundary`]).
    pub fn with_boundary(mut self, boundary: &'a [Option<Vec<Vec<f64>>>]) -> Self {
        self.boundary = boundary;
        self
    }

    /// The smoothness regulariser's weight (see [`add_smoothness`]).
    pub fn with_regularization(mut self, reg: f64) -> Self {
        self.reg = reg;
        self
    }

    /// The acceleration term's weight (see [`add_acceleration`]).
    pub fn with_acceleration(mut self, weight: f64) -> Self {
        self.acceleration = weight;
        self
    }

    /// `Some(weight)`: mode rows as a penalty; `None`: as hard rows.
    pub fn with_weight(mut self, weight: Option<f64>) -> Self {
        self.weight = weight;
        self
    }

    /// Features of the initial state left free.
    pub fn with_free_initial(mut self, free_initial: &'a [usize]) -> Self {
        self.free_initial = free_initial;
        self
    }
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

/// Adds `weight * sum_t |a_t|^2` over the cost's features: for a feature
/// whose steps the cost sums (a position, `cost.differences`),
/// `a_t = x_{t+1} - 2 x_t + x_{t-1}`; for one whose values it sums (a
/// velocity, `cost.squared`), `a_t = x_{t+1} - x_t`. With it the cheapest motion
/// between two rests speeds up and slows down (the cubic of least
/// acceleration), as a robot under a real controller does, instead of
/// jumping to one constant velocity; the learner fits the weight to the
/// demonstrations.
pub fn add_acceleration(p: &mut Problem, layout: &Layout, cost: &CostSpec, weight: f64) {
    if weight == 0.0 {
        return;
    }
    let v = |t: usize, i: usize| crate::ir::VarId(layout.index(t, i));
    for t in 0..layout.steps.saturating_sub(1) {
        for &i in &cost.squared {
            let e = crate::ir::LinExpr::from_terms([(v(t + 1, i), 1.0), (v(t, i), -1.0)]);
            p.add_squared_cost(&e, weight);
        }
        if t == 0 {
            continue;
        }
        for &i in &cost.differences {
            let e = crate::ir::LinExpr::from_terms([(v(t + 1, i), 1.0), (v(t, i), -2.0), (v(t - 1, i), 1.0)]);
            p.add_squared_cost(&e, weight);
        }
    }
}

impl TrajectoryQp<'_> {
    /// Builds the problem and the mode-row bookkeeping.
    pub fn build(&self) -> Result<(Problem, ModeRows), TrajError> {
        let l = self.layout;
        let mut p = l.new_problem();
        super::add_initial(&mut p, &l, self.x0, self.free_initial)?;
        for g in self.goals {
            super::add_goal(&mut p, &l, g)?;
        }
        super::add_cost(&mut p, &l, self.cost, 0.0)?;
        add_smoothness(&mut p, &l, self.reg, self.scales);
        add_acceleration(&mut p, &l, self.cost, self.acceleration);
        let pairs = 0..l.steps.saturating_sub(1);
        for w in self.fixed {
            self.add_rows(&mut p, w, pairs.clone())?;
        }
        let mut rows = Vec::new();
        for (si, seg) in self.segments.iter().enumerate() {
            let w = self.modes.get(seg.mode).ok_or(TrajError::UnknownMode {
                mode: seg.mode,
                modes: self.modes.len(),
            })?;
            let (inner, last) = self.split(si);
            if let Some((b, t)) = last {
                match self.weight {
                    Some(weight) => self.add_penalty(&mut p, b, t..t + 1, weight)?,
                    None => {
                        self.add_rows(&mut p, b, t..t + 1)?;
                    }
                }
            }
            if let Some(weight) = self.weight {
                self.add_penalty(&mut p, w, inner, weight)?;
                continue;
            }
            for (c, t, id) in self.add_rows(&mut p, w, inner)? {
                rows.push((seg.mode, c, t, id));
            }
        }
        Ok((p, ModeRows { rows }))
    }
}

impl TrajectoryQp<'_> {
    /// Whether `row` at pair `t` weighs only given values: at the first pair,
    /// a row with no `x_{t+1}` part whose `x_t` part lies on features of the
    /// initial state that are fixed (not in `free_initial`). Such a row is a
    /// statement about the observation, not a constraint on the trajectory:
    /// it holds or not whatever the plan does (a replan from a state the
    /// demonstrations never started from breaks it without being wrong), so
    /// it is neither added to the problem nor counted in the residuals.
    pub fn observes_only(&self, row: &[f64], t: usize) -> bool {
        let k = self.layout.features;
        t == 0
            && row.len() == 2 * k
            && row[k..].iter().all(|&c| c == 0.0)
            && row[..k]
                .iter()
                .enumerate()
                .all(|(i, &c)| c == 0.0 || !self.free_initial.contains(&i))
    }

    /// Adds `w`'s rows at `pairs` as hard rows, pair by pair in `w`'s order,
    /// leaving out rows that observe only; returns `(row of w, pair,
    /// linear-row index)` for each row added.
    fn add_rows(
        &self,
        p: &mut Problem,
        w: &[Vec<f64>],
        pairs: Range<usize>,
    ) -> Result<Vec<(usize, usize, usize)>, TrajError> {
        let l = self.layout;
        super::check_mode(&l, w, &pairs)?;
        let mut out = Vec::with_capacity(pairs.len() * w.len());
        for t in pairs {
            for (c, row) in w.iter().enumerate() {
                if !self.observes_only(row, t) {
                    out.push((c, t, super::push_mode_row(p, &l, row, t).index()));
                }
            }
        }
        Ok(out)
    }

    /// Adds `w`'s rows at `pairs` as the penalty of weight `weight`
    /// ([`super::add_mode_penalty`]), leaving out rows that observe only.
    fn add_penalty(
        &self,
        p: &mut Problem,
        w: &[Vec<f64>],
        pairs: Range<usize>,
        weight: f64,
    ) -> Result<(), TrajError> {
        let l = self.layout;
        super::check_mode(&l, w, &pairs)?;
        if pairs.start == 0 && !pairs.is_empty() {
            let kept: Vec<Vec<f64>> = w.iter().filter(|r| !self.observes_only(r, 0)).cloned().collect();
            super::add_mode_penalty(p, &l, &kept, 0..1, weight)?;
            return super::add_mode_penalty(p, &l, w, 1..pairs.end, weight);
        }
        super::add_mode_penalty(p, &l, w, pairs, weight)
    }
}

/// A segment's boundary rows and the pair they hold on.
pub type BoundaryPair<'a> = (&'a [Vec<f64>], usize);

impl TrajectoryQp<'_> {
    /// Largest `|W [x_t; x_{t+1}]|` over the segments' rows and pairs.
    pub fn mode_residual(&self, z: &[f64]) -> f64 {
        self.row_residuals(z)
            .iter()
            .flatten()
            .fold(self.boundary_residual(z), |m: f64, &r| m.max(r))
    }

    /// Where segment `si`'s `W` holds, and its boundary rows with their pair
    /// when it has them (a segment followed by another, a mode with boundary
    /// rows, at least one pair).
    pub fn split(&self, si: usize) -> (Range<usize>, Option<BoundaryPair<'_>>) {
        let seg = &self.segments[si];
        let b = self.boundary.get(seg.mode).and_then(|b| b.as_deref());
        match b {
            Some(b) if si + 1 < self.segments.len() && !seg.pairs.is_empty() => {
                (seg.pairs.start..seg.pairs.end - 1, Some((b, seg.pairs.end - 1)))
            }
            _ => (seg.pairs.clone(), None),
        }
    }

    /// Per mode and row of `W`, the largest `|w [x_t; x_{t+1}]|` over the
    /// pairs where it holds (0 for a mode not used; infinite for NaN or a
    /// short `z`).
    pub fn row_residuals(&self, z: &[f64]) -> Vec<Vec<f64>> {
        let mut out: Vec<Vec<f64>> = self.modes.iter().map(|w| vec![0.0; w.len()]).collect();
        for (si, seg) in self.segments.iter().enumerate() {
            let (Some(w), Some(res)) = (self.modes.get(seg.mode), out.get_mut(seg.mode)) else {
                continue;
            };
            let (inner, _) = self.split(si);
            self.residuals_into(w, inner, z, res);
        }
        out
    }

    /// The largest boundary-row residual.
    pub fn boundary_residual(&self, z: &[f64]) -> f64 {
        let mut worst = 0.0f64;
        for si in 0..self.segments.len() {
            if let (_, Some((b, t))) = self.split(si) {
                let mut res = vec![0.0; b.len()];
                self.residuals_into(b, t..t + 1, z, &mut res);
                worst = res.iter().fold(worst, |m, &r| m.max(r));
            }
        }
        worst
    }

    /// Per row of `w`, the largest residual over `pairs` into `res`, rows
    /// that observe only left out ([`Self::observes_only`]).
    fn residuals_into(&self, w: &[Vec<f64>], pairs: Range<usize>, z: &[f64], res: &mut [f64]) {
        let k = self.layout.features;
        for t in pairs {
            let u = z.get(t * k..(t + 2) * k);
            for (row, r) in w.iter().zip(res.iter_mut()) {
                if self.observes_only(row, t) {
                    continue;
                }
                let v = match u {
                    Some(u) => row.iter().zip(u).map(|(a, b)| a * b).sum::<f64>().abs(),
                    None => f64::INFINITY,
                };
                *r = r.max(if v.is_nan() { f64::INFINITY } else { v });
            }
        }
    }
}

/// Rows rescaled to unit norm in scaled feature space (`|w ⊙ s| = 1`, the
/// `s` repeated for `x_t` and `x_{t+1}`), as training keeps them; zero rows
/// stay zero.
pub fn unit_scaled_rows(w: &[Vec<f64>], scales: &[f64]) -> Vec<Vec<f64>> {
    let k = scales.len().max(1);
    w.iter()
        .map(|r| {
            let n = r
                .iter()
                .enumerate()
                .map(|(j, v)| (v * scales[j % k]).powi(2))
                .sum::<f64>()
                .sqrt();
            if n > 0.0 && n.is_finite() {
                r.iter().map(|v| v / n).collect()
            } else {
                r.clone()
            }
        })
        .collect()
}

/// Each mode's boundary rows (if any), rescaled as [`unit_scaled_rows`].
pub fn unit_scaled_boundaries<'a>(
    boundaries: impl IntoIterator<Item = Option<&'a Vec<Vec<f64>>>>,
    scales: &[f64],
) -> Vec<Option<Vec<Vec<f64>>>> {
    boundaries
        .into_iter()
        .map(|b| b.map(|b| unit_scaled_rows(b, scales)))
        .collect()
}
