//! Solving an equality-constrained QP `min 1/2 x'Px + q'x  s.t.  Ax = b`
//! with one factorisation of its KKT matrix, and classifying the outcome.
//!
//! # Statuses
//!
//! After refinement, with `r_p = ‖Ax − b‖∞` and `r_d = ‖Px + q + A'y‖∞`:
//! - `Optimal` when `r_p <= eps_abs + eps_rel ‖b‖∞` and
//!   `r_d <= eps_abs + eps_rel ‖q‖∞`;
//! - `PrimalInfeasible` when `r_p > INFEASIBILITY_TOL · (1 + ‖b‖∞)`
//!   (inconsistent rows: refinement cannot reduce the residual);
//! - `DualInfeasible` when `r_d > INFEASIBILITY_TOL · (1 + ‖q‖∞)`: a direction
//!   free of cost and constraints along which `q` pulls (unbounded below);
//! - `AlmostOptimal` in between;
//! - `NumericalError` in place of `PrimalInfeasible` when the rows have full
//!   rank (they are then consistent: refinement failed, not the problem).
//!
//! A direction free of cost and constraints with no component of `q` on it
//! leaves the optimum non-unique: the result is `Optimal` with the solution
//! whose component along that direction is zero (the regularised,
//! minimum-norm choice).
use crate::ir::CscMatrix;
use crate::solver::{Settings, Status};

use super::kkt::{KktSettings, KktSystem};
use super::LinalgError;

/// Residual (relative to `1 + ‖b‖∞` or `1 + ‖q‖∞`) above which the problem
/// is declared primal infeasible / unbounded.
pub const INFEASIBILITY_TOL: f64 = 1e-6;

/// A solved equality QP with its factorised KKT system.
#[derive(Debug, Clone, PartialEq)]
pub struct Eqp {
    /// The factorisation (reusable for further solves with the same matrix).
    pub system: KktSystem,
    /// The outcome (see the module docs).
    pub status: Status,
    /// The primal solution.
    pub x: Vec<f64>,
    /// Multipliers, `Px + q + A'y = 0`.
    pub y: Vec<f64>,
    /// `‖Ax − b‖∞`.
    pub res_p: f64,
    /// `‖Px + q + A'y‖∞`.
    pub res_d: f64,
    /// Refinement steps taken.
    pub steps: usize,
}

/// `‖v‖∞`.
pub fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, a| m.max(a.abs()))
}

/// The status of a refined equality-QP solve (see the module docs).
pub fn classify(settings: &Settings, res_p: f64, res_d: f64, b_norm: f64, q_norm: f64) -> Status {
    if !(res_p.is_finite() && res_d.is_finite()) {
        return Status::NumericalError;
    }
    if res_p <= settings.eps_abs + settings.eps_rel * b_norm
        && res_d <= settings.eps_abs + settings.eps_rel * q_norm
    {
        Status::Optimal
    } else if res_p > INFEASIBILITY_TOL * (1.0 + b_norm) {
        Status::PrimalInfeasible
    } else if res_d > INFEASIBILITY_TOL * (1.0 + q_norm) {
        Status::DualInfeasible
    } else {
        Status::AlmostOptimal
    }
}

/// Factorises the KKT matrix of `(P, A)` and solves for `(q, b)`.
pub fn solve_eqp(
    p_upper: &CscMatrix,
    q: &[f64],
    a: &CscMatrix,
    b: &[f64],
    kkt: &KktSettings,
    settings: &Settings,
) -> Result<Eqp, LinalgError> {
    let system = KktSystem::new(p_upper, a, kkt)?;
    let rx: Vec<f64> = q.iter().map(|v| -v).collect();
    let s = system.solve(&rx, b)?;
    let mut status = classify(settings, s.res_y, s.res_x, inf_norm(b), inf_norm(q));
    // Rows of full rank always have a solution: a primal residual that
    // refinement could not remove is then a numerical failure (e.g. huge
    // multipliers whose rounding stalls the refinement), not infeasibility.
    if status == Status::PrimalInfeasible && system.rank() == b.len() {
        status = Status::NumericalError;
    }
    Ok(Eqp {
        system,
        status,
        x: s.x,
        y: s.y,
        res_p: s.res_y,
        res_d: s.res_x,
        steps: s.steps,
    })
}
