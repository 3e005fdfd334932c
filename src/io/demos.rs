//! The demonstrations file, `modeplan.demos/1`.
//!
//! Types only here; reading a file goes through [`DemoSet::from_json`], which
//! validates every field and names the offending one on error.
use serde::{Deserialize, Serialize};

/// Format tag of a demonstrations file.
pub const DEMOS_FORMAT: &str = "modeplan.demos/1";

/// A set of demonstrations of one task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoSet {
    /// Always [`DEMOS_FORMAT`].
    pub format: String,
    /// Task name (e.g. `reach`).
    pub task: String,
    /// Feature names; `k = features.len()`.
    pub features: Vec<String>,
    /// Time step in seconds.
    pub dt: f64,
    /// The trajectory cost (sum of squared gripper velocities).
    pub cost: CostSpec,
    /// The demonstrations.
    pub demos: Vec<Demo>,
}

/// The trajectory cost `C` of the paper.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CostSpec {
    /// Features `i` whose squares `sum_t x_t[i]^2` are added (velocity features).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub squared: Vec<usize>,
    /// Features `i` whose squared differences `sum_t (x_{t+1}[i] - x_t[i])^2`
    /// are added (position features).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub differences: Vec<usize>,
}

/// One demonstration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Demo {
    /// `T` rows of `k` numbers.
    pub states: Vec<Vec<f64>>,
    /// Goal constraints (the initial constraint `x_0 = states[0]` is implicit).
    #[serde(default)]
    pub goals: Vec<Goal>,
    /// First step of each mode after the first; `Some(vec![])` is one mode;
    /// `None`: to be inferred by segmentation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub switch_times: Option<Vec<usize>>,
    /// The scripted expert's own mode changes (never read by training).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub expert_switch_times: Option<Vec<usize>>,
}

/// A goal constraint at step `t` (negative `t` counts from the end: -1 is the last step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Goal {
    /// `x_t[features] = value`.
    Point {
        /// Step.
        t: i64,
        /// Feature indices.
        features: Vec<usize>,
        /// Values, one per feature.
        value: Vec<f64>,
    },
    /// `lower <= sum coef * x_t[feature] <= upper` (`equals` sets both).
    Linear {
        /// Step.
        t: i64,
        /// `(feature, coefficient)` pairs.
        terms: Vec<(usize, f64)>,
        /// Equality right-hand side.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        equals: Option<f64>,
        /// Lower bound.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        lower: Option<f64>,
        /// Upper bound.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        upper: Option<f64>,
    },
}
