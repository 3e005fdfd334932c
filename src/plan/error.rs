//! Why planning failed.
use thiserror::Error;

use crate::solver::SolveError;

/// Why planning failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlanError {
    /// Bad models, problem or settings.
    #[error("{0}")]
    Invalid(String),
    /// A model could not be lifted.
    #[error("lifting: {0}")]
    Lift(String),
    /// Every node up to the depth limit is infeasible.
    #[error("no feasible plan up to depth {depth} ({nodes} nodes tried; the last: {last})")]
    NoFeasiblePlan {
        /// The depth limit.
        depth: usize,
        /// Nodes tried.
        nodes: usize,
        /// Why the last node tried was infeasible.
        last: String,
    },
    /// The node budget ran out before a feasible node was found.
    #[error("node budget of {budget} nodes exhausted (depth {depth} reached)")]
    NodeBudget {
        /// The budget.
        budget: usize,
        /// Deepest depth searched.
        depth: usize,
    },
    /// The time budget ran out before a feasible node was found.
    #[error("time budget of {budget_ms} ms exhausted after {nodes} nodes (depth {depth} reached)")]
    TimeBudget {
        /// The budget.
        budget_ms: u128,
        /// Nodes tried.
        nodes: usize,
        /// Deepest depth searched.
        depth: usize,
    },
    /// The breadth-first search would build more than
    /// [`MAX_SEQUENCES_PER_DEPTH`](super::MAX_SEQUENCES_PER_DEPTH) mode sequences at one depth.
    #[error("search too large: {sequences} mode sequences at depth {depth} (limit {limit})")]
    SearchTooLarge {
        /// The depth.
        depth: usize,
        /// Sequences at that depth (saturated at `usize::MAX`).
        sequences: usize,
        /// The limit.
        limit: usize,
    },
    /// A node's problem could not be set up.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A term could not be built.
    #[error(transparent)]
    Traj(#[from] crate::traj::TrajError),
    /// An obstacle could not be built.
    #[error(transparent)]
    Obstacle(#[from] crate::traj::ObstacleError),
}

/// A search that returned no certified plan (what [`plan_best_effort`](super::plan_best_effort)
/// answers instead of a plan): why, and the least-bad node's trajectory
/// when the search evaluated one.
///
/// It is an error, never a success: `best_effort` has
/// [`PlanStatus::Infeasible`](crate::task::PlanStatus::Infeasible) and the
/// reason it is not certified, and is for looking at or warm starts only.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{error}")]
pub struct PlanFailure {
    /// Why no plan was certified (for a failed search, the last node's verdict is in it).
    pub error: PlanError,
    /// The least-bad evaluated node (see `plan_best_effort`) as a plan with
    /// status `infeasible`; `None` when the search stopped before any node
    /// returned a complete, finite trajectory (bad input, a setup error, no
    /// point from any solve).
    pub best_effort: Option<Box<crate::task::Plan>>,
}

impl From<PlanError> for PlanFailure {
    fn from(error: PlanError) -> Self {
        PlanFailure {
            error,
            best_effort: None,
        }
    }
}
