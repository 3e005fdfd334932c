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
//! or the midpoint of two consecutive steps (a straight move between two
//! clear steps can still cut through an obstacle; the planner checks the
//! midpoints too).
use thiserror::Error;

use super::{Layout, TrajError};
use crate::io::problem::Obstacle;
use crate::ir::{LinExpr, LinId, Problem, QuadExpr, QuadId, VarId};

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
    /// The midpoint of steps `t` and `t + 1` (a straight move between two
    /// steps can cut through an obstacle both steps are clear of).
    Midpoint(usize),
}

impl Along {
    fn check(self, layout: &Layout) -> Result<(), ObstacleError> {
        let end = match self {
            Along::Step(t) => t + 1,
            Along::Midpoint(t) => t + 2,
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
            Along::Midpoint(t) => {
                e.add_term(VarId(layout.index(t, f)), 0.5);
                e.add_term(VarId(layout.index(t + 1, f)), 0.5);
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
            Along::Midpoint(t) => Some(0.5 * (x.get(t * k + f)? + x.get((t + 1) * k + f)?)),
        }
    }

    /// The point's coordinates for `features` in a row-major trajectory.
    pub fn point(self, x: &[f64], k: usize, features: &[usize]) -> Option<Vec<f64>> {
        features.iter().map(|&f| self.value(x, k, f)).collect()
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

/// The half-space of the free space that the point `q` (the obstacle's
/// coordinates, relative ones already subtracted) leaves `o` through most
/// directly: for a box the nearest face, for a sphere the tangent plane at
/// the projection of `q` (the `+` first axis at the centre). Returned as
/// `(n, b)`, meaning `n' q >= b`. A convex restriction of the free space
/// around `q`, exact on that face.
pub fn separating_halfspace(o: &Obstacle, q: &[f64]) -> (Vec<f64>, f64) {
    let (_, center, half) = o.axes();
    let d: Vec<f64> = q.iter().zip(center).map(|(v, c)| v - c).collect();
    let mut n = vec![0.0; d.len()];
    match o {
        Obstacle::Box { .. } => {
            let exit = |j: usize| half[j] - d[j].abs();
            let j = (0..d.len())
                .min_by(|&a, &b| exit(a).total_cmp(&exit(b)))
                .unwrap_or(0);
            if let Some(v) = n.get_mut(j) {
                *v = if d[j] < 0.0 { -1.0 } else { 1.0 };
            }
            let b =
                n.iter().zip(center).map(|(a, c)| a * c).sum::<f64>() + half.get(j).copied().unwrap_or(0.0);
            (n, b)
        }
        Obstacle::Sphere { radius, .. } => {
            let len = d.iter().map(|v| v * v).sum::<f64>().sqrt();
            if len > 1e-12 * radius.max(1e-300) {
                n.iter_mut().zip(&d).for_each(|(a, v)| *a = v / len);
            } else if let Some(v) = n.first_mut() {
                *v = 1.0;
            }
            let b = n.iter().zip(center).map(|(a, c)| a * c).sum::<f64>() + radius;
            (n, b)
        }
    }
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
    let s = shape(layout, o)?;
    at.check(layout)?;
    let (n, b) = halfspace;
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
    Ok(p.add_constraint(e.ge(*b)))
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
