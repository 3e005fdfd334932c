//! The solution of a training QP (the trajectory QP of [`crate::traj::TrajectoryQp`]
//! on a demonstration's segments) and the adjoint solve that differentiates
//! it with respect to the mode constraint matrices (one KKT factorisation
//! serves both).
use crate::ir::Problem;
use crate::linalg::{KktSettings, KktSystem};

use super::LearnError;

/// Residual above which an equality trajectory QP counts as infeasible
/// (relative to `1 + max |b|`). Learned rows are exact only to
/// [`super::init::NULL_REL`] of the data's scale, so rows that are
/// dependent in exact arithmetic may disagree at that level; ten times it is
/// still far below any physical tolerance (0.1 mm on metre-scale data).
pub const EQUALITY_RESIDUAL_TOL: f64 = 1e-4;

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
    if s.res_y.is_nan() || s.res_y > EQUALITY_RESIDUAL_TOL * scale || s.x.iter().any(|v| !v.is_finite()) {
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
