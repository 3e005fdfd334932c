//! The planning problem file, `modeplan.problem/1`.
use serde::{Deserialize, Serialize};

use super::demos::{CostSpec, Goal};

/// Format tag of a planning problem file.
pub const PROBLEM_FORMAT: &str = "modeplan.problem/1";

/// A planning problem: initial state, goals, obstacles, and how to search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanningProblem {
    /// Always [`PROBLEM_FORMAT`].
    pub format: String,
    /// Number of steps `T` of the plan.
    pub horizon: usize,
    /// The initial state `x_0` (k numbers).
    pub initial: Vec<f64>,
    /// Goal constraints, as in the demonstrations.
    #[serde(default)]
    pub goals: Vec<Goal>,
    /// Obstacles the named feature points must stay out of.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// High-level search.
    pub search: Search,
    /// Trajectory cost; when absent the model's cost is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<CostSpec>,
}

/// An obstacle: the point formed by `features` must stay outside the shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "lowercase")]
pub enum Obstacle {
    /// An axis-aligned box.
    Box {
        /// Feature indices forming the point (2 or 3).
        features: Vec<usize>,
        /// Box centre.
        center: Vec<f64>,
        /// Half side lengths.
        half_extents: Vec<f64>,
    },
    /// A sphere (a disc in 2-D).
    Sphere {
        /// Feature indices forming the point (2 or 3).
        features: Vec<usize>,
        /// Centre.
        center: Vec<f64>,
        /// Radius.
        radius: f64,
    },
}

/// The high-level search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Search {
    /// Breadth-first over mode sequences up to this depth.
    Bfs {
        /// Maximum number of modes in a sequence.
        max_depth: usize,
    },
    /// A fixed mode sequence (no high-level search).
    Sequence {
        /// Mode indices.
        sequence: Vec<usize>,
    },
}
