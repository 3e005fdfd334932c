//! The domain types every layer shares: demonstrations, goals and costs,
//! obstacles and their geometry, planning problems and search specs, plans,
//! and the feature schema.
//!
//! They sit under the learning, planning and simulation layers and import
//! none of them (only [`crate::solver::Status`] and
//! [`crate::backends::BackendId`], the status and backend a plan names).
//! Each type validates itself and names the offending field on error;
//! reading and writing them as files is [`crate::io`]'s job.
pub mod demos;
pub mod error;
pub mod features;
pub mod obstacle;
pub mod plan;
pub mod problem;

pub use demos::{CostSpec, Demo, DemoSet, Goal, DEMOS_FORMAT};
pub use error::FormatError;
pub use obstacle::Obstacle;
pub use plan::{Plan, PlanStats, PlanStatus, PLAN_FORMAT};
pub use problem::{PlanningProblem, Search, MAX_PLAN_VALUES, PROBLEM_FORMAT};
