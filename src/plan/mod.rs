//! Planning with learned modes (paper section III): breadth-first search
//! over mode sequences; each node is a trajectory optimisation with the
//! initial state, the goals, the node's modes on equal-length segments (or,
//! with [`SegmentLengths::Demonstrated`], segments as long as the modes
//! lasted in the demonstrations), the
//! models' fixed constraints and the obstacles; the first feasible node in
//! breadth-first order wins.
//!
//! The parts: [`settings`](PlanSettings) (with `validate()`), model
//! preparation (`prepare`: the models' rows as one node problem's inputs),
//! node evaluation (`node`: one mode sequence's trajectory optimisation and
//! its [`Verdict`]), the lazy obstacle rounds (`rounds`), the search
//! (`search`: [`plan`], [`plan_best_effort`]) and lifting ([`lift`]).
//!
//! A plan is returned only when it is *certified feasible*: the planner's
//! own check of the trajectory its solver returned (every constraint, mode
//! row and obstacle, whatever the solver's status; `node`'s documentation
//! says exactly what). When no node passes, [`plan`] is an error, and
//! [`plan_best_effort`] adds the least-bad node's trajectory, as a plan with
//! status [`PlanStatus::Infeasible`](crate::task::PlanStatus::Infeasible),
//! to its [`PlanFailure`].
mod error;
mod faces;
mod lift;
mod node;
mod prepare;
mod replan;
mod rounds;
mod screen;
mod search;
mod settings;
mod transitions;

pub use crate::traj::SegmentLengths;
pub use error::{PlanError, PlanFailure};
pub use lift::{lift, match_models};
pub use node::Verdict;
pub use prepare::{check_segment_lengths, SAME_MODE_ANGLE};
pub use replan::{replan, Progress, REPLAN_SEARCH_NODES};
pub use search::{plan, plan_best_effort, sequences};
pub use settings::{ObstacleForm, PlanSettings, SearchOrder};
pub use transitions::{Graph, Transitions};

/// Largest constraint violation of a feasible node's trajectory (in the
/// features' own units).
pub const FEASIBILITY_TOL: f64 = 1e-5;

/// Rounds of lazy obstacle constraints per node.
pub const MAX_OBSTACLE_ROUNDS: usize = 8;

/// Largest number of mode sequences the breadth-first search builds for
/// one depth (`m (m - 1)^(d - 1)` for `m` modes at depth `d`); a deeper or
/// wider search is refused with [`PlanError::SearchTooLarge`].
pub const MAX_SEQUENCES_PER_DEPTH: usize = 100_000;
