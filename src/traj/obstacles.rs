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
//! Constraints hold at the steps only: a straight move between two steps
//! can cut a corner, so callers inflate obstacles by the step length they
//! allow when that matters.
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
    center: Vec<f64>,
    half: Vec<f64>,
    sphere: Option<f64>,
}

fn shape(layout: &Layout, o: &Obstacle) -> Result<Shape, ObstacleError> {
    let (features, center, half, sphere) = match o {
        Obstacle::Box {
            features,
            center,
            half_extents,
        } => (features, center, half_extents.clone(), None),
        Obstacle::Sphere {
            features,
            center,
            radius,
        } => (features, center, vec![*radius; features.len()], Some(*radius)),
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
    for &f in features {
        layout.check_feature("obstacle", f)?;
    }
    Ok(Shape {
        features: features.clone(),
        center: center.clone(),
        half,
        sphere,
    })
}

/// Adds the non-convex quadratic form of `o` at every step in `steps`.
pub fn add_obstacle_nonconvex(
    p: &mut Problem,
    layout: &Layout,
    o: &Obstacle,
    steps: std::ops::Range<usize>,
) -> Result<Vec<QuadId>, ObstacleError> {
    let s = shape(layout, o)?;
    if steps.end > layout.steps {
        return Err(TrajError::StepOutOfRange {
            what: "obstacle steps",
            t: steps.end as i64,
            steps: layout.steps,
        }
        .into());
    }
    let d = s.features.len() as f64;
    let mut ids = Vec::new();
    for t in steps {
        // -sum w_i (x_i - c_i)^2 <= -rhs with w_i = 1 (sphere) or 1/h_i^2 (box).
        let mut e = QuadExpr::new();
        let mut konst = 0.0;
        for (j, &f) in s.features.iter().enumerate() {
            let v = VarId(layout.index(t, f));
            let w = if s.sphere.is_some() {
                1.0
            } else {
                1.0 / (s.half[j] * s.half[j])
            };
            let c = s.center[j];
            e.add_quad(v, v, -w);
            e.linear.add_term(v, 2.0 * w * c);
            konst -= w * c * c;
        }
        let rhs = match s.sphere {
            Some(r) => r * r,
            None => d,
        };
        ids.push(p.add_quadratic_constraint(&e, -rhs - konst));
    }
    Ok(ids)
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
    if steps.end > layout.steps {
        return Err(TrajError::StepOutOfRange {
            what: "obstacle steps",
            t: steps.end as i64,
            steps: layout.steps,
        }
        .into());
    }
    let mut zs = Vec::new();
    let mut rows = Vec::new();
    for t in steps {
        let mut any = LinExpr::new();
        for (j, &f) in s.features.iter().enumerate() {
            let v = VarId(layout.index(t, f));
            let (c, h) = (s.center[j], s.half[j]);
            let lo = p.add_binary("");
            p.add_indicator(lo, true, LinExpr::from(v).le(c - h));
            let hi = p.add_binary("");
            p.add_indicator(hi, true, LinExpr::from(v).ge(c + h));
            any += lo;
            any += hi;
            zs.push(lo);
            zs.push(hi);
        }
        rows.push(p.add_constraint(any.ge(1.0)));
    }
    Ok((zs, rows))
}
