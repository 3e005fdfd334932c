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
//! - `AlmostOptimal` in between.
//!
//! The two verdicts also need the residual to be large next to the terms
//! it is computed from (`‖Ax‖∞`, and `‖Px‖∞`, `‖A'y‖∞` for the dual: huge
//! multipliers leave residuals at their own rounding level), else the
//! result is `AlmostOptimal`; and a verdict that cannot hold is a
//! `NumericalError`: `PrimalInfeasible` with rows of full rank (they are
//! consistent), `DualInfeasible` with `q = 0` (bounded below by 0).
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

pub use super::small::inf_norm;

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
    let (b_norm, q_norm) = (inf_norm(b), inf_norm(q));
    let mut status = classify(settings, s.res_y, s.res_x, b_norm, q_norm);
    if matches!(status, Status::PrimalInfeasible | Status::DualInfeasible) {
        // A verdict needs residuals that are large next to the terms they
        // are made of (`Ax`, `Px`, `A'y`), not only next to `b` and `q`:
        // huge multipliers leave rounding-level residuals of their own size.
        let ax = inf_norm(&a.mul_vec(&s.x));
        let terms = inf_norm(&p_upper.sym_upper_mul_vec(&s.x)).max(inf_norm(&a.tmul_vec(&s.y)));
        let primal = s.res_y > INFEASIBILITY_TOL * (1.0 + b_norm + ax);
        let dual = s.res_x > INFEASIBILITY_TOL * (1.0 + q_norm + terms);
        status = if primal {
            // Rows of full rank always have a solution: refinement failed.
            if system.rank() == b.len() {
                Status::NumericalError
            } else {
                Status::PrimalInfeasible
            }
        } else if dual {
            // With q = 0 the objective is bounded below by 0.
            if q_norm == 0.0 {
                Status::NumericalError
            } else {
                Status::DualInfeasible
            }
        } else {
            Status::AlmostOptimal
        };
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
