//! Errors of the simulated worlds.
use thiserror::Error;

/// Why a world refused a request.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EnvError {
    /// A control vector had the wrong number of entries.
    #[error("control has {got} entries, expected {expected}")]
    ControlLength {
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// A control entry was NaN, infinite or outside its range.
    #[error("control[{index}] = {value} is outside [{lower}, {upper}] or not finite")]
    ControlOutOfRange {
        /// Entry index.
        index: usize,
        /// Offending value.
        value: f64,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A state (plan row) had the wrong length or a non-finite entry.
    #[error("state row {row}: {reason}")]
    InvalidState {
        /// Row index in the trajectory.
        row: usize,
        /// What is wrong.
        reason: String,
    },
    /// A trajectory had the wrong number of rows.
    #[error("trajectory has {got} rows, expected {expected}")]
    PlanLength {
        /// Expected number of rows (the trial's horizon).
        expected: usize,
        /// Given number of rows.
        got: usize,
    },
    /// An unknown task name.
    #[error("unknown task `{0}` (known: reach, multireach, pick, pick-obstacle, block2d-pick, block2d-push, block2d-stack)")]
    UnknownTask(String),
    /// The task exists but cannot be used for this request.
    #[error("task `{task}` {reason}")]
    Unsupported {
        /// Task name.
        task: String,
        /// Why.
        reason: String,
    },
    /// An argument out of its domain (e.g. zero goals).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// The scripted expert failed on every redraw of a scene.
    #[error("expert failed on task `{task}` after {attempts} attempts")]
    ExpertFailed {
        /// Task name.
        task: String,
        /// Number of scenes tried.
        attempts: usize,
    },
    /// Drawing or encoding a picture failed.
    #[error("render: {0}")]
    Render(String),
}
