//! Obstacle constraints on a feature point (2 or 3 features per step).
//!
//! Two forms:
//! - [`add_obstacle_nonconvex`] (for SQP): a sphere as
//!   `(p - c)'(p - c) >= r^2`; a box as the outside of its circumscribed
//!   ellipsoid `sum_i ((p_i - c_i) / h_i)^2 >= d` (`d` = 2 or 3), which
//!   contains the box (conservative near the faces).
//! - [`add_obstacle_bigm`] (for branch and bound): a box as a disjunction
//!   over its faces with one binary per face and step (`z = 1` implies the
//!   point lies beyond that face, and at least one `z` is 1); a sphere by its
//!   bounding box (conservative near the corners).
//!
//! Each constraint holds at one point of the trajectory ([`Along`]): a step,
//! or a point between two consecutive steps (a straight move between two
//! clear steps can still cut through an obstacle; the planner checks
//! `PlanSettings::checks_per_move` points of every move too).
use thiserror::Error;

use super::{Layout, TrajError};
use crate::ir::{LinExpr, LinId, Problem, QuadExpr, QuadId, VarId};
use crate::task::Obstacle;

/// Why an obstacle could not be added.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ObstacleError {
    /// Bad features or step range.
    #[error(transparent)]
    Traj(#[from] TrajError),
    /// Wrong number of features (2 or 3 needed) or mismatched lengths.
    #[error("obstacle: {0}")]
    Shape(String),
}

struct Shape {
    features: Vec<usize>,
    relative_to: Vec<usize>,
    center: Vec<f64>,
    half: Vec<f64>,
    sphere: Option<f64>,
}

fn shape(layout: &Layout, o: &Obstacle) -> Result<Shape, ObstacleError> {
    let (features, center, half) = o.axes();
    let sphere = match o {
        Obstacle::Sphere { radius, .. } => Some(*radius),
        Obstacle::Box { .. } => None,
    };
    if !(2..=3).contains(&features.len()) {
        return Err(ObstacleError::Shape(format!(
            "needs 2 or 3 features, got {}",
            features.len()
        )));
    }
    if center.len() != features.len() || half.len() != features.len() {
        return Err(ObstacleError::Shape(format!(
            "{} features but center has {} and extents {} numbers",
            features.len(),
            center.len(),
            half.len()
        )));
    }
    if center.iter().chain(&half).any(|v| !v.is_finite()) || half.iter().any(|&h| h <= 0.0) {
        return Err(ObstacleError::Shape(
            "center and extents must be finite, extents > 0".into(),
        ));
    }
    let relative_to = o.relative_to();
    if !relative_to.is_empty() && relative_to.len() != features.len() {
        return Err(ObstacleError::Shape(format!(
            "{} features but relative_to has {} numbers",
            features.len(),
            relative_to.len()
        )));
    }
    for &f in features.iter().chain(relative_to) {
        layout.check_feature("obstacle", f)?;
    }
    Ok(Shape {
        features: features.to_vec(),
        relative_to: relative_to.to_vec(),
        center: center.to_vec(),
        half,
        sphere,
    })
}

/// Where on the trajectory an obstacle constraint holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Along {
    /// The point of step `t`.
    Step(usize),
    /// `Between(t, q, n)`: the point `q / n` of the way from step `t` to
    /// step `t + 1` (`0 < q < n`): a straight move between two steps can
    /// cut through an obstacle both steps are clear of.
    Between(usize, usize, usize),
}

impl Along {
    fn check(self, layout: &Layout) -> Result<(), ObstacleError> {
        let end = match self {
            Along::Step(t) => t + 1,
            Along::Between(t, q, n) => {
                if q == 0 || q >= n {
                    return Err(ObstacleError::Shape(format!(
                        "a point between two steps needs 0 < q < n, got q = {q}, n = {n}"
                    )));
                }
                t + 2
            }
        };
        check_steps(layout, &(0..end))
    }

    /// The point's coordinate for feature `f`, as an affine expression.
    fn coordinate(self, layout: &Layout, f: usize) -> LinExpr {
        let mut e = LinExpr::new();
        match self {
            Along::Step(t) => {
                e.add_term(VarId(layout.index(t, f)), 1.0);
            }
            Along::Between(t, q, n) => {
                let w = q as f64 / n as f64;
                e.add_term(VarId(layout.index(t, f)), 1.0 - w);
                e.add_term(VarId(layout.index(t + 1, f)), w);
            }
        }
        e
    }

    /// Coordinate `j` of shape `s`'s point (minus the feature it is
    /// relative to, if any).
    fn axis(self, layout: &Layout, s: &Shape, j: usize) -> LinExpr {
        let mut e = self.coordinate(layout, s.features[j]);
        if let Some(&r) = s.relative_to.get(j) {
            e -= self.coordinate(layout, r);
        }
        e
    }

    /// The point's value of feature `f` in a row-major trajectory of `k`
    /// features per step (`None` past its end).
    pub fn value(self, x: &[f64], k: usize, f: usize) -> Option<f64> {
        match self {
            Along::Step(t) => x.get(t * k + f).copied(),
            Along::Between(t, q, n) => {
                let w = q as f64 / n as f64;
                Some((1.0 - w) * x.get(t * k + f)? + w * x.get((t + 1) * k + f)?)
            }
        }
    }
}

/// Adds the non-convex quadratic form of `o` at every step in `steps`.
pub fn add_obstacle_nonconvex(
    p: &mut Problem,
    layout: &Layout,
    o: &Obstacle,
    steps: std::ops::Range<usize>,
) -> Result<Vec<QuadId>, ObstacleError> {
    let s = shape(layout, o)?;
    check_steps(layout, &steps)?;
    steps
        .map(|t| nonconvex_point(p, layout, &s, Along::Step(t)))
        .collect()
}

/// A step range (end exclusive) must lie inside the layout; a range is
/// checked whole, before anything is added.
fn check_steps(layout: &Layout, steps: &std::ops::Range<usize>) -> Result<(), ObstacleError> {
    if steps.end > layout.steps {
        return Err(TrajError::StepOutOfRange {
            what: "obstacle steps",
            t: steps.end as i64,
            steps: layout.steps,
        }
        .into());
    }
    Ok(())
}

/// Adds the non-convex quadratic form of `o` at one point of the trajectory.
pub fn add_obstacle_nonconvex_at(
    p: &mut Problem,
    layout: &Layout,
    o: &Obstacle,
    at: Along,
) -> Result<QuadId, ObstacleError> {
    nonconvex_point(p, layout, &shape(layout, o)?, at)
}

fn nonconvex_point(p: &mut Problem, layout: &Layout, s: &Shape, at: Along) -> Result<QuadId, ObstacleError> {
    at.check(layout)?;
    // -sum w_i (x_i - c_i)^2 <= -rhs with w_i = 1 (sphere) or 1/h_i^2 (box).
    let mut e = QuadExpr::new();
    for j in 0..s.features.len() {
        let w = if s.sphere.is_some() {
            1.0
        } else {
            1.0 / (s.half[j] * s.half[j])
        };
        let mut d = at.axis(layout, s, j);
        d.constant -= s.center[j];
        e.add_square(&d, -w);
    }
    let rhs = match s.sphere {
        Some(r) => r * r,
        None => s.features.len() as f64,
    };
    Ok(p.add_quadratic_constraint(&e, -rhs))
}

/// Adds `n' q >= b` for the obstacle's point `q` at `at` (see
/// [`separating_halfspace`]).
pub fn add_obstacle_halfspace_at(
    p: &mut Problem,
    layout: &Layout,
    o: &Obstacle,
    at: Along,
    halfspace: &(Vec<f64>, f64),
) -> Result<LinId, ObstacleError> {
    let (e, b) = halfspace_expr(layout, o, at, halfspace)?;
    Ok(p.add_constraint(e.ge(b)))
}

/// Adds `n' q + s >= b` for the obstacle's point `q` at `at`, with a new
/// slack `s >= 0` that costs `weight * s`: the half-space of
/// [`add_obstacle_halfspace_at`] as an exact (L1) penalty, met whenever it
/// can be at a cost below `weight` per unit of violation. Returns the slack.
pub fn add_obstacle_halfspace_elastic_at(
    p: &mut Problem,
    layout: &Layout,
    o: &Obstacle,
    at: Along,
    halfspace: &(Vec<f64>, f64),
    weight: f64,
) -> Result<VarId, ObstacleError> {
    if !(weight.is_finite() && weight > 0.0) {
        return Err(ObstacleError::Shape(format!(
            "an elastic half-space needs a finite weight > 0, got {weight}"
        )));
    }
    let (e, b) = halfspace_expr(layout, o, at, halfspace)?;
    let slack = p.add_var("", 0.0, f64::INFINITY);
    p.add_linear_objective(LinExpr::from(slack) * weight);
    p.add_constraint((e + slack).ge(b));
    Ok(slack)
}

/// `n' q` for the obstacle's point `q` at `at`, and `b`.
fn halfspace_expr(
    layout: &Layout,
    o: &Obstacle,
    at: Along,
    (n, b): &(Vec<f64>, f64),
) -> Result<(LinExpr, f64), ObstacleError> {
    let s = shape(layout, o)?;
    at.check(layout)?;
    if n.len() != s.features.len() || n.iter().chain([b]).any(|v| !v.is_finite()) {
        return Err(ObstacleError::Shape(format!(
            "half-space needs {} finite coefficients",
            s.features.len()
        )));
    }
    let mut e = LinExpr::new();
    for (j, &a) in n.iter().enumerate() {
        if a != 0.0 {
            e += at.axis(layout, &s, j) * a;
        }
    }
    Ok((e, *b))
}

/// Adds the big-M (indicator) disjunctive form of `o` at every step in `steps`.
/// Returns the binaries added, step by step, `2 d` per step.
pub fn add_obstacle_bigm(
    p: &mut Problem,
    layout: &Layout,
    o: &Obstacle,
    steps: std::ops::Range<usize>,
) -> Result<(Vec<VarId>, Vec<LinId>), ObstacleError> {
    let s = shape(layout, o)?;
    check_steps(layout, &steps)?;
    let mut zs = Vec::new();
    let mut rows = Vec::new();
    for t in steps {
        let (z, r) = bigm_point(p, layout, &s, Along::Step(t))?;
        zs.extend(z);
        rows.push(r);
    }
    Ok((zs, rows))
}

/// Adds the disjunctive form of `o` at one point: one binary per face
/// (`2 d`), and the row that makes at least one of them 1.
pub fn add_obstacle_bigm_at(
    p: &mut Problem,
    layout: &Layout,
    o: &Obstacle,
    at: Along,
) -> Result<(Vec<VarId>, LinId), ObstacleError> {
    bigm_point(p, layout, &shape(layout, o)?, at)
}

fn bigm_point(
    p: &mut Problem,
    layout: &Layout,
    s: &Shape,
    at: Along,
) -> Result<(Vec<VarId>, LinId), ObstacleError> {
    at.check(layout)?;
    let mut zs = Vec::new();
    let mut any = LinExpr::new();
    for j in 0..s.features.len() {
        let (c, h) = (s.center[j], s.half[j]);
        let lo = p.add_binary("");
        p.add_indicator(lo, true, at.axis(layout, s, j).le(c - h));
        let hi = p.add_binary("");
        p.add_indicator(hi, true, at.axis(layout, s, j).ge(c + h));
        any += lo;
        any += hi;
        zs.push(lo);
        zs.push(hi);
    }
    Ok((zs, p.add_constraint(any.ge(1.0))))
}

#[cfg(test)]
mod tests {
    use super::*;

    // Solved by the default convex backend (clarabel; without it only the
    // equality-only `kkt` is compiled, which takes no inequality).
    #[cfg(feature = "clarabel")]
    #[test]
    fn an_elastic_face_is_met_when_meeting_it_costs_less_than_its_weight() {
        // min x0^2 + x1^2 (+ w s) with x1 + s >= 1: meeting the face costs
        // x1 = 1, i.e. 1; breaking it by s costs (1 - s)^2 + w s, least at
        // s = 1 - w / 2 while w < 2.
        let l = Layout::new(2, 2);
        let o = Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![1.0, 1.0]);
        let face = (vec![1.0, 0.0], 1.0);
        for (w, x1, slack) in [(10.0, 1.0, 0.0), (1.0, 0.5, 0.5)] {
            let mut p = l.new_problem();
            for i in 0..l.len() {
                p.add_squared_cost(LinExpr::from(VarId(i)), 1.0);
            }
            let s = add_obstacle_halfspace_elastic_at(&mut p, &l, &o, Along::Step(1), &face, w).unwrap();
            let sol = crate::backends::SolveRequest::new(&p).solve().unwrap();
            assert!(sol.is_solved(), "{:?}", sol.status);
            assert!(
                (sol.x[l.index(1, 0)] - x1).abs() < 1e-6,
                "w {w}: x1 {}",
                sol.x[l.index(1, 0)]
            );
            assert!(
                (sol.x[s.index()] - slack).abs() < 1e-6,
                "w {w}: slack {}",
                sol.x[s.index()]
            );
        }
        let mut p = l.new_problem();
        for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(add_obstacle_halfspace_elastic_at(&mut p, &l, &o, Along::Step(1), &face, w).is_err());
        }
        assert!(
            add_obstacle_halfspace_elastic_at(&mut p, &l, &o, Along::Step(1), &(vec![1.0], 1.0), 1.0)
                .is_err()
        );
    }

    #[test]
    fn relative_points_and_bad_shapes() {
        let l = Layout::new(3, 4);
        let o = Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![0.1, 0.1]).relative(vec![2, 3]);
        // The point of step 1 is x[0..2] - x[2..4].
        let x = [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0];
        assert_eq!(o.point(|f| Along::Step(1).value(&x, 4, f)), Some(vec![0.5, 1.5]));
        let mut p = l.new_problem();
        assert!(add_obstacle_halfspace_at(&mut p, &l, &o, Along::Step(1), &(vec![1.0, 0.0], 0.1)).is_ok());
        assert!(add_obstacle_halfspace_at(&mut p, &l, &o, Along::Step(1), &(vec![1.0], 0.1)).is_err());
        assert!(
            add_obstacle_halfspace_at(&mut p, &l, &o, Along::Between(1, 4, 4), &(vec![1.0, 0.0], 0.1))
                .is_err()
        );
        assert!(add_obstacle_halfspace_at(&mut p, &l, &o, Along::Step(3), &(vec![1.0, 0.0], 0.1)).is_err());
        let short = Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![0.1, 0.1]).relative(vec![2]);
        assert!(
            add_obstacle_halfspace_at(&mut p, &l, &short, Along::Step(1), &(vec![1.0, 0.0], 0.1)).is_err()
        );
    }
}
