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

/// The half-space of the free space that the point `q` (the obstacle's
/// coordinates, relative ones already subtracted) leaves `o` through most
/// directly: for a box the nearest face, for a sphere the tangent plane at
/// the projection of `q` (the `+` first axis at the centre). Returned as
/// `(n, b)`, meaning `n' q >= b`. A convex restriction of the free space
/// around `q`, exact on that face.
pub fn separating_halfspace(o: &Obstacle, q: &[f64]) -> (Vec<f64>, f64) {
    separating_halfspace_of(o, &[q])
}

/// As [`separating_halfspace`] for several points that must all be on the
/// free side (the two ends of a straight move): for a box the face that
/// needs the smallest largest shift of the points, for a sphere the tangent
/// plane at the projection of their mean.
pub fn separating_halfspace_of(o: &Obstacle, points: &[&[f64]]) -> (Vec<f64>, f64) {
    let (_, center, half) = o.axes();
    let d = center.len();
    let mut n = vec![0.0; d];
    match o {
        Obstacle::Box { .. } => {
            // Face (j, side): side * (q_j - c_j) >= h_j.
            let shift = |j: usize, side: f64| {
                points
                    .iter()
                    .map(|q| (half[j] - side * (q.get(j).copied().unwrap_or(0.0) - center[j])).max(0.0))
                    .fold(0.0, f64::max)
            };
            let faces = (0..d).flat_map(|j| [(j, -1.0), (j, 1.0)]);
            let (j, side) = faces
                .min_by(|a, b| shift(a.0, a.1).total_cmp(&shift(b.0, b.1)))
                .unwrap_or((0, 1.0));
            if let Some(v) = n.get_mut(j) {
                *v = side;
            }
            let b = side * center.get(j).copied().unwrap_or(0.0) + half.get(j).copied().unwrap_or(0.0);
            (n, b)
        }
        Obstacle::Sphere { radius, .. } => {
            let m = points.len().max(1) as f64;
            let dir: Vec<f64> = (0..d)
                .map(|j| {
                    points
                        .iter()
                        .map(|q| q.get(j).copied().unwrap_or(0.0))
                        .sum::<f64>()
                        / m
                        - center[j]
                })
                .collect();
            let len = dir.iter().map(|v| v * v).sum::<f64>().sqrt();
            if len > 1e-12 * radius.max(1e-300) {
                n.iter_mut().zip(&dir).for_each(|(a, v)| *a = v / len);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_point_leaves_through_its_nearest_face() {
        let b = Obstacle::cuboid(vec![0, 1], vec![1.0, 0.0], vec![0.2, 0.5]);
        // Nearer the left face than the others.
        assert_eq!(separating_halfspace(&b, &[0.9, 0.1]), (vec![-1.0, 0.0], -0.8));
        // Nearer the top.
        assert_eq!(separating_halfspace(&b, &[1.0, 0.45]), (vec![0.0, 1.0], 0.5));
    }

    #[test]
    fn a_move_gets_the_face_both_ends_need_least_shifting() {
        let b = Obstacle::cuboid(vec![0, 1], vec![1.0, 0.0], vec![0.2, 0.5]);
        // From left of the box to over its right part: going over the top
        // costs 0.1 (the first end) against 0.25 and more for the sides.
        let (n, c) = separating_halfspace_of(&b, &[&[0.75, 0.4], &[1.1, 0.45]]);
        assert_eq!((n, c), (vec![0.0, 1.0], 0.5));
        // Both ends already beyond the right face: that face, no shift.
        let (n, c) = separating_halfspace_of(&b, &[&[1.3, 0.0], &[1.25, 0.3]]);
        assert_eq!((n, c), (vec![1.0, 0.0], 1.2));
    }

    #[test]
    fn a_sphere_gives_its_tangent_plane() {
        let s = Obstacle::sphere(vec![0, 1], vec![0.0, 0.0], 1.0);
        let (n, c) = separating_halfspace(&s, &[0.0, 0.5]);
        assert_eq!((n, c), (vec![0.0, 1.0], 1.0));
        // At the centre: the first axis.
        let (n, c) = separating_halfspace(&s, &[0.0, 0.0]);
        assert_eq!((n, c), (vec![1.0, 0.0], 1.0));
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
