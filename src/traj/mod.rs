//! Trajectory problems: a layout of `T` steps by `k` features (variable
//! `x[t * k + i]`) and builders that add the initial state, goals, mode and
//! fixed constraints, the velocity cost and obstacles to a [`Problem`].
//!
//! A mode constraint matrix `W` has `2k` columns: weights on `x_t` then on
//! `x_{t+1}`. Applied on the step range `a..b` it adds, for every pair
//! `(t, t + 1)` with `a <= t < b`, the rows `W [x_t; x_{t+1}] = 0`.
use std::ops::Range;

use thiserror::Error;

use crate::ir::{LinId, Problem};
use crate::task::{CostSpec, Goal};

mod obstacles;
mod qp;
pub use obstacles::{
    add_obstacle_bigm, add_obstacle_bigm_at, add_obstacle_halfspace_at, add_obstacle_halfspace_elastic_at,
    add_obstacle_nonconvex, add_obstacle_nonconvex_at, Along, ObstacleError,
};
pub use qp::{
    add_acceleration, add_smoothness, unit_scaled_boundaries, unit_scaled_rows, BoundaryPair, ModeRows,
    Segment, TrajectoryQp, CONSTRAINT_WEIGHT, DEFAULT_REGULARIZATION, MODE_TOL,
};

/// Why a trajectory term could not be added.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum TrajError {
    /// A step outside the horizon.
    #[error("{what}: step {t} outside a horizon of {steps} steps")]
    StepOutOfRange {
        /// Which term.
        what: &'static str,
        /// The step given (negative counts from the end).
        t: i64,
        /// Horizon.
        steps: usize,
    },
    /// A feature index `>= k`.
    #[error("{what}: feature {feature} out of range (k = {k})")]
    FeatureOutOfRange {
        /// Which term.
        what: &'static str,
        /// The index.
        feature: usize,
        /// Number of features.
        k: usize,
    },
    /// Lengths that do not match.
    #[error("{what}: expected {expected} numbers, got {got}")]
    Length {
        /// Which term.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A NaN or infinite number.
    #[error("{what}: non-finite number")]
    NonFinite {
        /// Which term.
        what: &'static str,
    },
    /// A segment names a mode that is not among the modes given.
    #[error("segment uses mode {mode} of {modes}")]
    UnknownMode {
        /// The mode index.
        mode: usize,
        /// How many modes there are.
        modes: usize,
    },
    /// A goal with neither `equals` nor a bound.
    #[error("goal at step {t}: a linear goal needs `equals`, `lower` or `upper`")]
    EmptyGoal {
        /// Its step.
        t: i64,
    },
}

/// `T` steps by `k` features; variable `t * k + i` is feature `i` at step `t`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Number of steps `T`.
    pub steps: usize,
    /// Number of features `k`.
    pub features: usize,
}

impl Layout {
    /// A layout of `steps` by `features`.
    pub fn new(steps: usize, features: usize) -> Self {
        Layout { steps, features }
    }

    /// Variable index of feature `i` at step `t`.
    pub fn index(&self, t: usize, i: usize) -> usize {
        t * self.features + i
    }

    /// Number of variables `T k`.
    pub fn len(&self) -> usize {
        self.steps * self.features
    }

    /// True when the layout has no variables.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Resolves a possibly negative step (`-1` is the last).
    pub fn resolve_step(&self, what: &'static str, t: i64) -> Result<usize, TrajError> {
        let steps = self.steps as i64;
        let r = if t < 0 { steps + t } else { t };
        if r < 0 || r >= steps {
            return Err(TrajError::StepOutOfRange {
                what,
                t,
                steps: self.steps,
            });
        }
        Ok(r as usize)
    }

    fn check_feature(&self, what: &'static str, feature: usize) -> Result<(), TrajError> {
        if feature >= self.features {
            return Err(TrajError::FeatureOutOfRange {
                what,
                feature,
                k: self.features,
            });
        }
        Ok(())
    }

    /// A problem with the layout's `T k` free variables.
    pub fn new_problem(&self) -> Problem {
        let mut p = Problem::new();
        p.add_free_vars(self.len());
        p
    }

    /// Rows `T x k` of a flat trajectory vector.
    pub fn to_rows(&self, x: &[f64]) -> Vec<Vec<f64>> {
        x.chunks(self.features.max(1))
            .take(self.steps)
            .map(|c| c.to_vec())
            .collect()
    }
}

fn finite(what: &'static str, v: &[f64]) -> Result<(), TrajError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(TrajError::NonFinite { what })
    }
}

/// Adds `x_0 = x0`, except for the features in `free`: one row per fixed
/// feature, in feature order (a free feature gets none, so an
/// equality-only problem stays one).
pub fn add_initial(
    p: &mut Problem,
    layout: &Layout,
    x0: &[f64],
    free: &[usize],
) -> Result<Vec<LinId>, TrajError> {
    if x0.len() != layout.features {
        return Err(TrajError::Length {
            what: "initial state",
            expected: layout.features,
            got: x0.len(),
        });
    }
    finite("initial state", x0)?;
    Ok((0..layout.features)
        .filter(|i| !free.contains(i))
        .map(|i| p.add_linear_raw(vec![(layout.index(0, i), 1.0)], x0[i], x0[i]))
        .collect())
}

/// Adds a goal (a point or a linear relation at one step).
pub fn add_goal(p: &mut Problem, layout: &Layout, goal: &Goal) -> Result<Vec<LinId>, TrajError> {
    match goal {
        Goal::Point { t, features, value } => {
            let s = layout.resolve_step("goal", *t)?;
            if features.len() != value.len() {
                return Err(TrajError::Length {
                    what: "goal value",
                    expected: features.len(),
                    got: value.len(),
                });
            }
            finite("goal value", value)?;
            let mut ids = Vec::with_capacity(features.len());
            for (&f, &v) in features.iter().zip(value) {
                layout.check_feature("goal", f)?;
                ids.push(p.add_linear_raw(vec![(layout.index(s, f), 1.0)], v, v));
            }
            Ok(ids)
        }
        Goal::Linear {
            t,
            terms,
            equals,
            lower,
            upper,
        } => {
            let s = layout.resolve_step("goal", *t)?;
            let (lo, hi) = match (equals, lower, upper) {
                (Some(e), _, _) => (*e, *e),
                (None, None, None) => return Err(TrajError::EmptyGoal { t: *t }),
                (None, l, u) => (l.unwrap_or(f64::NEG_INFINITY), u.unwrap_or(f64::INFINITY)),
            };
            if lo.is_nan() || hi.is_nan() || (lo.is_infinite() && lo > 0.0) || (hi.is_infinite() && hi < 0.0)
            {
                return Err(TrajError::NonFinite { what: "goal bound" });
            }
            let mut coeffs = Vec::with_capacity(terms.len());
            for &(f, c) in terms {
                layout.check_feature("goal", f)?;
                finite("goal coefficient", &[c])?;
                coeffs.push((layout.index(s, f), c));
            }
            Ok(vec![p.add_linear_raw(coeffs, lo, hi)])
        }
    }
}

/// Rows of `2k` finite numbers, pairs inside the horizon.
pub(crate) fn check_mode(layout: &Layout, w: &[Vec<f64>], pairs: &Range<usize>) -> Result<(), TrajError> {
    let k = layout.features;
    for row in w {
        if row.len() != 2 * k {
            return Err(TrajError::Length {
                what: "mode constraint row",
                expected: 2 * k,
                got: row.len(),
            });
        }
        finite("mode constraint", row)?;
    }
    if pairs.end + 1 > layout.steps && !pairs.is_empty() {
        return Err(TrajError::StepOutOfRange {
            what: "mode pairs",
            t: pairs.end as i64,
            steps: layout.steps,
        });
    }
    Ok(())
}

/// Adds `W [x_t; x_{t+1}] = 0` for every `t` in `pairs` (the pair `(t, t+1)`
/// must lie in the horizon). Rows are added step by step, `W`'s rows in
/// order, so row `c` at step `t` is the `(t - pairs.start) * C + c`-th id.
pub fn add_mode(
    p: &mut Problem,
    layout: &Layout,
    w: &[Vec<f64>],
    pairs: Range<usize>,
) -> Result<Vec<LinId>, TrajError> {
    check_mode(layout, w, &pairs)?;
    let mut ids = Vec::with_capacity(pairs.len() * w.len());
    for t in pairs {
        for row in w {
            ids.push(push_mode_row(p, layout, row, t));
        }
    }
    Ok(ids)
}

/// Adds `row [x_t; x_{t+1}] = 0` (a row [`check_mode`] accepted).
pub(crate) fn push_mode_row(p: &mut Problem, layout: &Layout, row: &[f64], t: usize) -> LinId {
    let k = layout.features;
    let coeffs: Vec<(usize, f64)> = row
        .iter()
        .enumerate()
        .filter(|(_, &c)| c != 0.0)
        .map(|(j, &c)| (t * k + j, c))
        .collect();
    p.add_linear_raw(coeffs, 0.0, 0.0)
}

/// Adds `weight * sum_t |W [x_t; x_{t+1}]|^2` to the objective for every
/// `t` in `pairs`: the penalty form of [`add_mode`]. It equals the hard
/// constraint up to `O(1 / weight)`, and rows that are dependent in exact
/// arithmetic but, being learned from data, disagree at the data's noise
/// level cost only that disagreement instead of forcing the trajectory away
/// (see `learn::qp`).
pub fn add_mode_penalty(
    p: &mut Problem,
    layout: &Layout,
    w: &[Vec<f64>],
    pairs: Range<usize>,
    weight: f64,
) -> Result<(), TrajError> {
    let k = layout.features;
    check_mode(layout, w, &pairs)?;
    finite("mode constraint weight", &[weight])?;
    // 2 * weight * W'W (the objective is 1/2 x'Px), upper triangle.
    let n = 2 * k;
    let mut h = vec![0.0; n * n];
    for row in w {
        for i in 0..n {
            for j in i..n {
                h[i * n + j] += 2.0 * weight * row[i] * row[j];
            }
        }
    }
    for t in pairs {
        for i in 0..n {
            for j in i..n {
                let v = h[i * n + j];
                if v != 0.0 {
                    p.add_objective_p(t * k + i, t * k + j, v);
                }
            }
        }
    }
    Ok(())
}

/// Adds the trajectory cost: `sum_t x_t[i]^2` for `squared` features,
/// `sum_t (x_{t+1}[i] - x_t[i])^2` for `differences`, plus `reg * |x|^2`
/// (a small `reg > 0` makes every training QP strictly convex).
pub fn add_cost(p: &mut Problem, layout: &Layout, cost: &CostSpec, reg: f64) -> Result<(), TrajError> {
    finite("regulariser", &[reg])?;
    for &i in &cost.squared {
        layout.check_feature("cost", i)?;
    }
    for &i in &cost.differences {
        layout.check_feature("cost", i)?;
    }
    for t in 0..layout.steps {
        for &i in &cost.squared {
            p.add_objective_p(layout.index(t, i), layout.index(t, i), 2.0);
        }
        if t + 1 < layout.steps {
            for &i in &cost.differences {
                let (a, b) = (layout.index(t, i), layout.index(t + 1, i));
                let e = crate::ir::LinExpr::from_terms([(p_var(a), 1.0), (p_var(b), -1.0)]);
                p.add_squared_cost(&e, 1.0);
            }
        }
    }
    if reg != 0.0 {
        for v in 0..layout.len() {
            p.add_objective_p(v, v, 2.0 * reg);
        }
    }
    Ok(())
}

fn p_var(i: usize) -> crate::ir::VarId {
    crate::ir::VarId(i)
}

/// Equal-length segments: the `(pairs)` ranges of `m` modes over `steps`
/// steps (`steps - 1` pairs), as planning uses them. Switch times are the
/// starts of modes after the first.
pub fn equal_segments(steps: usize, m: usize) -> Vec<Range<usize>> {
    let pairs = steps.saturating_sub(1);
    let m = m.max(1);
    (0..m).map(|j| (j * pairs / m)..((j + 1) * pairs / m)).collect()
}

/// How long the planner makes each mode's segment.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum SegmentLengths {
    /// All segments equally long (the paper's choice, and FORMATS.md's
    /// default).
    #[default]
    Equal,
    /// Each mode's segment as long as its share of the demonstrations
    /// ([`crate::learn::ModeConstraints::duration`]), the shares of a
    /// sequence rescaled to fill the horizon.
    Demonstrated,
}

impl SegmentLengths {
    /// The pair ranges of a sequence of modes with the given durations
    /// over `steps` steps; `Err(i)`: the sequence's `i`-th mode has no
    /// duration (with [`SegmentLengths::Demonstrated`]).
    pub fn ranges(self, steps: usize, durations: &[Option<f64>]) -> Result<Vec<Range<usize>>, usize> {
        match self {
            SegmentLengths::Equal => Ok(equal_segments(steps, durations.len())),
            SegmentLengths::Demonstrated => {
                let w: Vec<f64> = durations
                    .iter()
                    .enumerate()
                    .map(|(i, d)| d.ok_or(i))
                    .collect::<Result<_, _>>()?;
                Ok(weighted_segments(steps, &w))
            }
        }
    }

    /// Parses `equal` or `demonstrated`.
    pub fn parse(s: &str) -> Option<SegmentLengths> {
        match s {
            "equal" => Some(SegmentLengths::Equal),
            "demonstrated" => Some(SegmentLengths::Demonstrated),
            _ => None,
        }
    }
}

/// Pair ranges of `weights.len()` consecutive segments over `steps` steps,
/// each as long as its weight's share (cumulative rounding, at least one
/// pair each while there are enough pairs; equal segments when a weight is
/// not positive and finite).
pub fn weighted_segments(steps: usize, weights: &[f64]) -> Vec<Range<usize>> {
    let m = weights.len().max(1);
    let total: f64 = weights.iter().sum();
    let pairs = steps.saturating_sub(1);
    if weights.is_empty() || pairs < m || weights.iter().any(|w| !(w.is_finite() && *w > 0.0)) {
        return equal_segments(steps, m);
    }
    let mut out = Vec::with_capacity(m);
    let (mut start, mut acc) = (0usize, 0.0);
    for (j, w) in weights.iter().enumerate() {
        acc += w;
        let end = if j + 1 == m {
            pairs
        } else {
            ((pairs as f64 * acc / total).round() as usize).clamp(start + 1, pairs - (m - 1 - j))
        };
        out.push(start..end);
        start = end;
    }
    out
}

/// Pair ranges of the modes of a demo from its switch times (`[]` = one mode).
pub fn segments_from_switches(steps: usize, switch_times: &[usize]) -> Vec<Range<usize>> {
    let pairs = steps.saturating_sub(1);
    let mut bounds = vec![0];
    bounds.extend(switch_times.iter().map(|&s| s.min(pairs)));
    bounds.push(pairs);
    bounds.windows(2).map(|w| w[0]..w[1]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_segments_follow_the_weights() {
        assert_eq!(
            weighted_segments(50, &[14.0, 4.0, 16.0, 4.0, 11.0]),
            vec![0..14, 14..18, 18..34, 34..38, 38..49]
        );
        // Shares, not counts: the same split of a longer horizon.
        assert_eq!(weighted_segments(99, &[0.25, 0.75]), vec![0..25, 25..98]);
        // Every segment keeps at least one pair.
        assert_eq!(weighted_segments(4, &[1e-9, 1.0, 1e-9]), vec![0..1, 1..2, 2..3]);
        // Bad weights fall back to equal segments.
        assert_eq!(weighted_segments(9, &[1.0, f64::NAN]), equal_segments(9, 2));
        assert_eq!(weighted_segments(9, &[1.0, 0.0]), equal_segments(9, 2));
    }

    #[test]
    fn the_acceleration_term_sums_squared_second_differences() {
        // Feature 0 is a position (the cost sums its steps), feature 1 a
        // velocity (the cost sums its values), feature 2 neither.
        let l = Layout::new(5, 3);
        let cost = CostSpec {
            squared: vec![1],
            differences: vec![0],
        };
        let mut p = l.new_problem();
        add_acceleration(&mut p, &l, &cost, 2.5);
        let rows: [[f64; 3]; 5] = [
            [0.0, 1.0, 7.0],
            [1.0, 3.0, 1.0],
            [4.0, 2.0, 0.0],
            [9.0, 2.0, 5.0],
            [16.0, 6.0, 2.0],
        ];
        let z: Vec<f64> = rows.iter().flatten().copied().collect();
        // Position t^2: every second difference is 2 (three of them); the
        // velocity's steps are 2, -1, 0, 4.
        let expected = 2.5 * (3.0 * 4.0 + (4.0 + 1.0 + 0.0 + 16.0));
        assert!(
            (p.objective_value(&z) - expected).abs() < 1e-12,
            "{}",
            p.objective_value(&z)
        );
        // Weight 0 adds nothing.
        let mut q = l.new_problem();
        add_acceleration(&mut q, &l, &cost, 0.0);
        assert_eq!(q.objective_value(&z), 0.0);
    }

    #[test]
    fn goal_steps_resolve_and_reject() {
        let l = Layout::new(10, 3);
        assert_eq!(l.resolve_step("g", -1).unwrap(), 9);
        assert_eq!(l.resolve_step("g", 0).unwrap(), 0);
        assert!(l.resolve_step("g", 10).is_err());
        assert!(l.resolve_step("g", -11).is_err());
        let mut p = l.new_problem();
        let g = Goal::Point {
            t: -1,
            features: vec![0, 5],
            value: vec![1.0, 2.0],
        };
        assert!(matches!(
            add_goal(&mut p, &l, &g),
            Err(TrajError::FeatureOutOfRange { feature: 5, .. })
        ));
    }

    #[test]
    fn mode_rows_touch_consecutive_steps() {
        let l = Layout::new(4, 2);
        let mut p = l.new_problem();
        let w = vec![vec![1.0, 0.0, -1.0, 0.0]];
        let ids = add_mode(&mut p, &l, &w, 0..3).unwrap();
        assert_eq!(ids.len(), 3);
        assert_eq!(p.linear()[2].coeffs, vec![(4, 1.0), (6, -1.0)]);
        assert!(add_mode(&mut p, &l, &w, 0..4).is_err());
    }

    #[test]
    fn rows_on_the_given_initial_state_alone_are_not_constraints() {
        // Row 0 weighs only x_t's feature 1 ("x_t[1] = 0"); row 1 is a law
        // across the pair ("x_{t+1}[0] = x_t[0]").
        let l = Layout::new(3, 2);
        let w = vec![vec![vec![0.0, 1.0, 0.0, 0.0], vec![1.0, 0.0, -1.0, 0.0]]];
        let segs = [Segment { mode: 0, pairs: 0..2 }];
        let cost = CostSpec::default();
        let scales = [1.0, 1.0];
        // The observation breaks row 0: x_0[1] = 0.5.
        let x0 = [1.0, 0.5];
        let qp = TrajectoryQp::new(l, &x0, &[], &cost, &scales)
            .with_modes(&w, &segs)
            .with_weight(None);
        let (p, rows) = qp.build().unwrap();
        // 2 initial rows; pair 0: row 1 only; pair 1: both.
        assert_eq!(p.linear().len(), 2 + 1 + 2);
        assert_eq!(
            rows.rows.iter().map(|r| (r.1, r.2)).collect::<Vec<_>>(),
            vec![(1, 0), (0, 1), (1, 1)]
        );
        // A trajectory from the observation that meets the rows from then on.
        let z = [1.0, 0.5, 1.0, 0.0, 1.0, 0.0];
        assert_eq!(qp.row_residuals(&z), vec![vec![0.0, 0.0]]);
        assert_eq!(qp.mode_residual(&z), 0.0);
        // Breaking row 0 at pair 1 counts.
        let z = [1.0, 0.5, 1.0, 0.25, 1.0, 0.0];
        assert_eq!(qp.row_residuals(&z), vec![vec![0.25, 0.0]]);
        // With feature 1 of the initial state free the row constrains it.
        let free = [1];
        let qp = qp.with_free_initial(&free);
        let (p, _) = qp.build().unwrap();
        assert_eq!(p.linear().len(), 1 + 2 + 2);
        assert_eq!(
            qp.row_residuals(&[1.0, 0.5, 1.0, 0.0, 1.0, 0.0]),
            vec![vec![0.5, 0.0]]
        );
        // The penalty form leaves it out too: no objective term on x_0[1].
        let qp = TrajectoryQp::new(l, &x0, &[], &cost, &scales)
            .with_modes(&w, &segs)
            .with_regularization(0.0);
        let (p, _) = qp.build().unwrap();
        let mut bumped = [1.0, 0.5, 1.0, 0.0, 1.0, 0.0];
        let base = p.objective_value(&bumped);
        bumped[1] = 3.0;
        assert_eq!(p.objective_value(&bumped), base);
    }

    #[test]
    fn segments() {
        assert_eq!(equal_segments(21, 4), vec![0..5, 5..10, 10..15, 15..20]);
        assert_eq!(segments_from_switches(10, &[3, 7]), vec![0..3, 3..7, 7..9]);
        assert_eq!(segments_from_switches(10, &[]), vec![0..9]);
    }
}
