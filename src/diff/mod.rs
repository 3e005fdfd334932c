//! Implicit differentiation of convex QP solutions (OptNet-style KKT adjoint).
//!
//! For `min 1/2 z'Pz + q'z  s.t.  Az = b, Gz <= h` at a solution
//! `(z, ν, λ)` and a loss gradient `g = ∂ℓ/∂z`, the backward pass solves the
//! symmetric reduced KKT system on the active set `S` (equalities plus active
//! inequality sides and bounds, all treated as equalities `A_S z = b_S`):
//!
//! ```text
//! [ P    A_S' ] [ d_z ]   [ -g ]
//! [ A_S  0    ] [ w   ] = [  0 ]
//! ```
//!
//! and then `∂ℓ/∂q = d_z`, `∂ℓ/∂P = ½(d_z z' + z d_z')`,
//! `∂ℓ/∂a_r = w_r z + y_r d_z` and `∂ℓ/∂b_r = −w_r` for every active row `r`
//! with multiplier `y_r`; inactive rows get zero. (This is qpth's system; the
//! `G` gradient printed in the OptNet paper, eq. 8, has a spurious `D(λ)`.)
//!
//! # Where the factorisation comes from
//!
//! [`DiffQp::solve`] does the forward solve itself. A small dense problem
//! ([`DenseMode::Auto`]: `DENSE_MIN_N..=DENSE_MAX_N` variables and at least
//! [`DENSE_FILL`] of the dense entries stored; the qpth-style problems) with
//! a positive definite `P` is first solved by the *dense active-set path*:
//! one dense Cholesky of `P` and of `A P⁻¹ A'` ([`crate::linalg::DenseKkt`]),
//! then the same add-most-violated / drop-most-wrongly-signed loop as below,
//! where a side entering or leaving the working set costs `O(n²)` (a
//! Schur-complement update) instead of a refactorisation; its verified
//! optimum keeps that factorisation for the derivatives. When `P` is not
//! positive definite, rows are dependent (the dense factorisation refuses
//! them rather than regularising) or no verified optimum is found, the
//! problem goes on to the sparse paths, which report the rank and classify
//! infeasible problems. An equality-only problem
//! is solved by one factorisation of its KKT matrix (the same code as the
//! `kkt` backend) and the backward and forward-mode passes reuse it. A
//! problem with inequalities is first tried with a short active-set loop
//! over the same factorisation code: starting from the equalities, drop the
//! active side with the most wrongly signed multiplier, else add the most
//! violated inactive side, until the equality QP on the active set is a
//! verified KKT point (primal feasible, multipliers of the right sign, with
//! the tolerances below — for a convex QP that is the optimum). After
//! `active_set_iter` changes without success, or when an intermediate system
//! fails, the problem goes to a convex backend from the registry (clarabel
//! by default); [`DiffQp::from_solution`] then rebuilds
//! the active set from the duals and *polishes*: it solves the equality QP
//! on the active set with one factorisation, checks that the polished point
//! is primal and dual feasible, and keeps that factorisation for the
//! derivatives. The solution's `backend` says which path produced it:
//! `dense-active-set`, `kkt` (equality-only), `kkt-active-set`, or
//! `polished` (a backend's solution polished on its active set).
//!
//! # Active set rule
//!
//! An inequality side (linear range side or variable bound) with multiplier
//! `λ >= 0` (the crate's sign convention mapped to the side) and slack
//! `s >= 0` is active when `λ > active_tol · (1 + max λ)` and `λ > s`.
//! A *weakly active* side (`λ` and `s` both below that tolerance) is treated
//! as inactive: the gradient is the one of the problem without it (a
//! one-sided derivative). Polishing fails with [`DiffError::ActiveSet`] when
//! the polished point violates an inactive side by more than
//! `polish_tol · (1 + |bound|)` or a multiplier has the wrong sign by more
//! than `polish_tol · (1 + max λ)`.
//!
//! # Degenerate cases
//!
//! Redundant active rows make the KKT matrix singular: the regularised
//! factorisation with iterative refinement of [`crate::linalg::KktSystem`]
//! still gives finite gradients (the adjoint `w` is the regularised,
//! minimum-norm one) and [`DiffQp::rank`] reports the rank found. A solution
//! that is not optimal is an error ([`DiffError::NotOptimal`]); so is a
//! backward system that cannot be solved to `BACKWARD_TOL` (or the
//! tolerance given by [`DiffQp::with_backward_tol`]; the solution is not
//! unique along a direction the loss sees, or the system is too
//! ill-conditioned to tell: [`DiffError::NotUnique`]).
//!
//! # Example: a batch of equality QPs and the gradient of a shared row
//!
//! ```
//! use modeplan::diff::{self, DiffSettings};
//! use modeplan::ir::Problem;
//!
//! // Two problems sharing the coefficient w of `x0 + w x1 = 1`.
//! let w = 0.5;
//! let targets = [[1.0, 1.0], [0.0, 2.0]];
//! let problems: Vec<Problem> = (0..2)
//!     .map(|_| {
//!         let mut p = Problem::new();
//!         let x = p.add_free_vars(2);
//!         p.add_squared_cost(&(x[0] + 0.0), 1.0);
//!         p.add_squared_cost(&(x[1] + 0.0), 1.0);
//!         p.add_constraint((x[0] + w * x[1]).eq(1.0)); // LinId 0
//!         p
//!     })
//!     .collect();
//! // loss_i = |x - target_i|^2, evaluated in parallel with the solves.
//! let items = diff::solve_and_differentiate(&problems, &DiffSettings::default(), |i, x| {
//!     let d: Vec<f64> = x.iter().zip(&targets[i]).map(|(a, b)| a - b).collect();
//!     (d.iter().map(|v| v * v).sum(), d.iter().map(|v| 2.0 * v).collect())
//! })
//! .unwrap();
//! assert_eq!(items[0].qp.rank(), 1);
//! let grads: Vec<_> = items.into_iter().map(|it| it.grads).collect();
//! // dl/dw summed over the batch: the coefficient of x1 in row 0.
//! let g = diff::sum_shared(&grads, 1, |_, g| vec![g.row_coeff(0, 1)]).unwrap();
//! assert!(g[0].is_finite());
//! ```
mod active_set;
mod batch;
mod dense;
mod grad;
mod qp;

pub use batch::{backward_batch, solve_and_differentiate, solve_batch, sum_shared, BatchItem};
pub use dense::{DENSE_FILL, DENSE_MAX_N, DENSE_MIN_N};
pub use grad::{BoundGradient, Gradients, Perturbation, RowGradient};
pub use qp::{DenseMode, DiffQp, DiffSettings, Side};

use thiserror::Error;

use crate::ir::Attribute;
use crate::linalg::LinalgError;
use crate::solver::{SolveError, Status};

/// Residual of the backward / forward solve (relative to `1 + ‖rhs‖∞`)
/// above which the derivative is refused.
pub const BACKWARD_TOL: f64 = 1e-8;

/// Why a derivative could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DiffError {
    /// The forward solve could not start.
    #[error("solve failed: {0}")]
    Solve(#[from] SolveError),
    /// The linear algebra failed.
    #[error("linear algebra failed: {0}")]
    Linalg(#[from] LinalgError),
    /// The solution is not optimal: no derivative exists.
    #[error("solution is not optimal (status {0})")]
    NotOptimal(Status),
    /// The problem has content the differentiation layer does not handle.
    #[error("cannot differentiate a problem with {0}")]
    Unsupported(Attribute),
    /// An input has the wrong size or a non-finite entry.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    /// Polishing on the active set rebuilt from the duals failed.
    #[error("active set could not be confirmed: {0}")]
    ActiveSet(String),
    /// The adjoint system is inconsistent: the solution is not unique along
    /// a direction the loss depends on.
    #[error("solution is not unique along a direction the loss sees (residual {residual:e})")]
    NotUnique {
        /// Residual after refinement.
        residual: f64,
    },
}
