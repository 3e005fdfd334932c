//! Learning mode constraints from demonstrations (paper section IV):
//! gradient descent on `L = sum_k ||x^k - x̂^k(W)||_2` through the argmin of
//! each demonstration's trajectory QP.
use thiserror::Error;

pub mod init;
pub mod model;
pub mod qp;
mod train;

pub use model::{ModeConstraints, ModeModel, TrainingInfo, MODEL_FORMAT};
pub use train::{reconstruct, train, Init, TrainOutcome, TrainSettings};

/// Why learning failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LearnError {
    /// Bad demonstrations or settings.
    #[error("{0}")]
    Invalid(String),
    /// A trajectory term could not be built.
    #[error(transparent)]
    Traj(#[from] crate::traj::TrajError),
    /// A training QP has no solution (its constraints contradict each other).
    #[error("training QP infeasible (constraint residual {residual:.2e})")]
    Infeasible {
        /// Residual of the equality rows.
        residual: f64,
    },
    /// The linear algebra failed.
    #[error("numerical failure: {0}")]
    Numerical(String),
}
