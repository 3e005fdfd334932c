//! The training QP (the trajectory QP of [`crate::traj::TrajectoryQp`] on a
//! demonstration's segments), solved and differentiated by the diff layer
//! ([`crate::diff`]): one KKT factorisation serves the solution and the
//! OptNet adjoint.
//!
//! A backward pass the diff layer refuses (the solution is not unique along
//! a direction the loss sees: [`DiffError::NotUnique`]) is no gradient:
//! [`gradients`] says so with `None`, and the learner leaves that
//! demonstration out of the step and counts it
//! ([`super::TrainOutcome::uncertified_gradients`]).
use crate::diff::{DenseMode, DiffError, DiffQp, DiffSettings, Gradients};
use crate::ir::Problem;
use crate::solver::Settings;

use super::LearnError;

/// Residual above which an equality trajectory QP counts as infeasible
/// (relative to `1 + max |b|`). Learned rows are exact only to
/// [`super::init::NULL_REL`] of the data's scale, so rows that are
/// dependent in exact arithmetic may disagree at that level; ten times it is
/// still far below any physical tolerance (0.1 mm on metre-scale data).
pub const EQUALITY_RESIDUAL_TOL: f64 = 1e-4;

/// The diff layer's settings for training QPs: solved (equality-only, one
/// sparse KKT factorisation) to [`EQUALITY_RESIDUAL_TOL`].
fn settings() -> DiffSettings {
    DiffSettings {
        solver: Settings {
            eps_abs: EQUALITY_RESIDUAL_TOL,
            eps_rel: EQUALITY_RESIDUAL_TOL,
            ..Settings::default()
        },
        dense: DenseMode::Never,
        ..DiffSettings::default()
    }
}

/// Solves an equality-only training QP, keeping its factorisation for
/// [`gradients`]. A QP whose rows contradict each other beyond
/// [`EQUALITY_RESIDUAL_TOL`] is [`LearnError::Infeasible`].
pub fn solve_equality(p: &Problem) -> Result<DiffQp, LearnError> {
    p.validate().map_err(|e| LearnError::Invalid(e.to_string()))?;
    let qp = DiffQp::solve(p, &settings()).map_err(|e| match e {
        DiffError::NotOptimal(status) => LearnError::Infeasible {
            detail: format!("its KKT solve ended {}", status.as_str()),
        },
        e => LearnError::Numerical(e.to_string()),
    })?;
    if qp.x().iter().any(|v| !v.is_finite()) {
        return Err(LearnError::Numerical("training QP solution is not finite".into()));
    }
    // The stiff penalty terms of the mode rows make the KKT matrix
    // ill-conditioned: the adjoint is held to the forward solve's residual.
    Ok(qp.with_backward_tol(EQUALITY_RESIDUAL_TOL))
}

/// The gradients of a loss with `dl_dz = ∂ℓ/∂z` at the solution of `qp`;
/// `None` when the diff layer cannot certify them (module docs).
pub fn gradients(qp: &DiffQp, dl_dz: &[f64]) -> Result<Option<Gradients>, LearnError> {
    match qp.backward(dl_dz) {
        Ok(g) => Ok(Some(g)),
        Err(DiffError::NotUnique { .. }) => Ok(None),
        Err(e) => Err(LearnError::Numerical(e.to_string())),
    }
}
