//! Learning mode constraints from demonstrations (paper section IV):
//! gradient descent on `L = sum_k ||x^k - x̂^k(W)||_2` through the argmin of
//! each demonstration's trajectory QP.
use thiserror::Error;

pub mod init;
pub mod model;
pub mod qp;
mod train;

pub use init::NullRule;
pub use model::{ModeConstraints, ModeModel, TrainingInfo, MODEL_FORMAT};
pub use train::{reconstruct, reconstruct_with, train, Init, TrainOutcome, TrainSettings};

/// Name of a feature that is 1 in every state (the 2-D block world has
/// one): with it the homogeneous rows `W [x_t; x_{t+1}] = 0` can hold
/// offsets (a pushing gripper 8 cm behind the block's centre, a carried
/// block 10 cm under the gripper). [`continuity`] keeps it constant.
pub const CONSTANT_FEATURE: &str = "one";

/// Continuity `p_{t+1} - p_t - v_t = 0` for every feature pair named
/// `{obj}_{axis}` / `{obj}_v{axis}` (forward velocities), as the fixed
/// constraint the paper gives in Pick+Push, and `c_{t+1} = c_t` for the
/// [`CONSTANT_FEATURE`].
pub fn continuity(features: &[String]) -> ModeConstraints {
    let k = features.len();
    let mut w = Vec::new();
    for (vi, name) in features.iter().enumerate() {
        let Some((obj, axis)) = name.rsplit_once('_') else {
            continue;
        };
        let Some(ax) = axis.strip_prefix('v') else {
            continue;
        };
        let pos = format!("{obj}_{ax}");
        if let Some(pi) = features.iter().position(|f| *f == pos) {
            let mut row = vec![0.0; 2 * k];
            row[pi] = 1.0;
            row[vi] = 1.0;
            row[k + pi] = -1.0;
            let n = 3f64.sqrt();
            row.iter_mut().for_each(|v| *v /= n);
            w.push(row);
        }
    }
    // A constant feature stays constant.
    if let Some(i) = features.iter().position(|f| f == CONSTANT_FEATURE) {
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
    #[error("training QP infeasible (constraint residual {residual:.2e})")]
    Infeasible {
        /// Residual of the equality rows.
        residual: f64,
    },
    /// The linear algebra failed.
    #[error("numerical failure: {0}")]
    Numerical(String),
}
