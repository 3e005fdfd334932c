//! Learning mode constraints from demonstrations (paper section IV):
//! gradient descent on `L = sum_k ||x^k - x̂^k(W)||_2` through the argmin of
//! each demonstration's trajectory QP.
use thiserror::Error;

use crate::task::features;

mod accel;
mod compat;
pub mod init;
mod joint;
mod loss;
pub mod model;
mod optimise;
pub mod qp;
mod reconstruct;
mod select;
mod settings;
mod sparse;
mod train;

pub use accel::{AccelerationFit, WEIGHTS as ACCELERATION_WEIGHTS};
pub use init::NullRule;
pub use model::{ModeConstraints, ModeModel, TrainingInfo, MODEL_FORMAT};
pub use reconstruct::{reconstruct, reconstruct_with};
pub use select::{Selection, SelectionReport, MIN_GAIN};
pub use settings::{Init, Optimiser, TrainOutcome, TrainSettings};
pub use train::train;

/// Continuity `p_{t+1} - p_t - v_t = 0` for every feature pair named
/// `{obj}_{axis}` / `{obj}_v{axis}` (forward velocities), as the fixed
/// constraint the paper gives in Pick+Push, and `c_{t+1} = c_t` for the
/// [`CONSTANT_FEATURE`](crate::task::features::CONSTANT_FEATURE).
pub fn continuity(features: &[String]) -> ModeConstraints {
    let k = features.len();
    let mut w = Vec::new();
    for (pi, vi) in features::position_velocity_pairs(features) {
        let mut row = vec![0.0; 2 * k];
        row[pi] = 1.0;
        row[vi] = 1.0;
        row[k + pi] = -1.0;
        let n = 3f64.sqrt();
        row.iter_mut().for_each(|v| *v /= n);
        w.push(row);
    }
    // A constant feature stays constant.
    if let Some(i) = features::constant_feature(features) {
        let mut row = vec![0.0; 2 * k];
        row[i] = std::f64::consts::FRAC_1_SQRT_2;
        row[k + i] = -std::f64::consts::FRAC_1_SQRT_2;
        w.push(row);
    }
    ModeConstraints {
        name: "continuity".into(),
        w,
        spectrum: None,
        boundary: None,
        duration: None,
    }
}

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
    #[error("training QP infeasible ({detail})")]
    Infeasible {
        /// How it showed.
        detail: String,
    },
    /// The linear algebra failed.
    #[error("numerical failure: {0}")]
    Numerical(String),
}
