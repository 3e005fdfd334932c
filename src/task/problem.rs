//! Planning problems, `modeplan.problem/1`: initial state, goals, obstacles and the search.
//!
//! Types and their validation only; reading files is `crate::io`'s.
use serde::{Deserialize, Serialize};

use super::demos::{CostSpec, Goal};
use super::error::FormatError;
use super::obstacle::Obstacle;

/// Format tag of a planning problem file.
pub const PROBLEM_FORMAT: &str = "modeplan.problem/1";

/// Largest `horizon × k` (numbers in a plan's trajectory) a problem may
/// ask for: a node's trajectory QP has this many variables, so the limit
/// bounds the memory of one solve (a few hundred MB at the limit).
pub const MAX_PLAN_VALUES: usize = 1_000_000;

/// A planning problem: initial state, goals, obstacles, and how to search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanningProblem {
    /// Always [`PROBLEM_FORMAT`].
    pub format: String,
    /// Number of steps `T` of the plan.
    pub horizon: usize,
    /// The initial state `x_0` (k numbers).
    pub initial: Vec<f64>,
    /// Features of `x_0` left free (their `initial` numbers are ignored):
    /// forward velocities are the first step's control, which the plan
    /// chooses. Default: none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub free_initial: Vec<usize>,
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
    /// States to start the node solves from (`horizon` rows of `k`
    /// numbers; e.g. a previous plan's states after the executed steps).
    /// A warm start changes where a local solver (the SQP of the obstacle
    /// rounds) begins, and which obstacle points are imposed from the first
    /// round; it never changes what is certified.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<Vec<Vec<f64>>>,
    /// The names of the `k` features (required with `lift`); when given,
    /// each model's features are matched to them by name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub features: Option<Vec<String>>,
    /// `{"block": ["orange", "pink"]}`: every model whose object features
    /// are named `block_*` is lifted to one copy of each of its modes per
    /// listed object (`orange_*`, `pink_*`), every other object held
    /// stationary (the paper's footnote 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lift: Option<std::collections::BTreeMap<String, Vec<String>>>,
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

impl PlanningProblem {
    /// A problem in the current format, planned with the model's cost.
    pub fn new(
        horizon: usize,
        initial: Vec<f64>,
        goals: Vec<Goal>,
        obstacles: Vec<Obstacle>,
        search: Search,
    ) -> PlanningProblem {
        PlanningProblem {
            free_initial: Vec::new(),
            format: PROBLEM_FORMAT.to_string(),
            horizon,
            initial,
            goals,
            obstacles,
            search,
            cost: None,
            warm_start: None,
            features: None,
            lift: None,
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), FormatError> {
        if self.format != PROBLEM_FORMAT {
            return Err(FormatError::invalid(
                "format",
                format!("expected \"{PROBLEM_FORMAT}\", got \"{}\"", self.format),
            ));
        }
        if self.horizon < 2 {
            return Err(FormatError::invalid(
                "horizon",
                format!("must be at least 2, got {}", self.horizon),
            ));
        }
        let k = self.initial.len();
        if k == 0 {
            return Err(FormatError::invalid("initial", "must not be empty"));
        }
        if self.horizon.checked_mul(k).is_none_or(|n| n > MAX_PLAN_VALUES) {
            return Err(FormatError::invalid(
                "horizon",
                format!(
                    "problem too large: horizon {} × {k} features = {} values (limit {MAX_PLAN_VALUES})",
                    self.horizon,
                    (self.horizon as u128) * (k as u128)
                ),
            ));
        }
        if let Some(i) = self.initial.iter().position(|v| !v.is_finite()) {
            return Err(FormatError::invalid(
                format!("initial[{i}]"),
                "number is not finite",
            ));
        }
        if let Some(&f) = self.free_initial.iter().find(|&&f| f >= k) {
            return Err(FormatError::invalid(
                "free_initial",
                format!("feature index {f} out of range (k = {k})"),
            ));
        }
        for (i, g) in self.goals.iter().enumerate() {
            g.validate(k, self.horizon, &format!("goals[{i}]"))?;
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let at = |f: &str| format!("obstacles[{i}].{f}");
            let (features, center, ext) = o.axes();
            if !(2..=3).contains(&features.len()) {
                return Err(FormatError::invalid(
                    at("features"),
                    format!("needs 2 or 3 features, got {}", features.len()),
                ));
            }
            if let Some(&f) = features.iter().find(|&&f| f >= k) {
                return Err(FormatError::invalid(
                    at("features"),
                    format!("feature index {f} out of range (k = {k})"),
                ));
            }
            if center.len() != features.len() {
                return Err(FormatError::invalid(
                    at("center"),
                    format!("expected {} numbers, got {}", features.len(), center.len()),
                ));
            }
            let rel = o.relative_to();
            if !rel.is_empty() && rel.len() != features.len() {
                return Err(FormatError::invalid(
                    at("relative_to"),
                    format!("expected {} numbers, got {}", features.len(), rel.len()),
                ));
            }
            if let Some(&f) = rel.iter().find(|&&f| f >= k) {
                return Err(FormatError::invalid(
                    at("relative_to"),
                    format!("feature index {f} out of range (k = {k})"),
                ));
            }
            if let Some(&f) = rel.iter().find(|&&f| features.contains(&f)) {
                return Err(FormatError::invalid(
                    at("relative_to"),
                    format!("feature {f} is also one of the obstacle's features"),
                ));
            }
            if matches!(o, Obstacle::Box { .. }) && ext.len() != features.len() {
                return Err(FormatError::invalid(
                    at("half_extents"),
                    format!("expected {} numbers, got {}", features.len(), ext.len()),
                ));
            }
            if center.iter().any(|v| !v.is_finite()) || ext.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(FormatError::invalid(
                    at("center"),
                    "centre must be finite and sizes finite and > 0",
                ));
            }
        }
        match &self.search {
            Search::Bfs { max_depth } if *max_depth == 0 => {
                return Err(FormatError::invalid("search.max_depth", "must be at least 1"))
            }
            Search::Sequence { sequence } if sequence.is_empty() => {
                return Err(FormatError::invalid("search.sequence", "must not be empty"))
            }
            _ => {}
        }
        if let Some(c) = &self.cost {
            if let Some(&f) = c.squared.iter().chain(&c.differences).find(|&&f| f >= k) {
                return Err(FormatError::invalid(
                    "cost",
                    format!("feature index {f} out of range (k = {k})"),
                ));
            }
        }
        if let Some(names) = &self.features {
            if names.len() != k {
                return Err(FormatError::invalid(
                    "features",
                    format!("expected {k} names (one per initial number), got {}", names.len()),
                ));
            }
            if let Some((i, n)) = names
                .iter()
                .enumerate()
                .find(|(i, n)| n.is_empty() || names[..*i].contains(n))
            {
                return Err(FormatError::invalid(
                    format!("features[{i}]"),
                    format!("name `{n}` is empty or repeated"),
                ));
            }
        }
        if let Some(lift) = &self.lift {
            let Some(names) = &self.features else {
                return Err(FormatError::invalid(
                    "lift",
                    "needs `features` (the names to lift to)",
                ));
            };
            for (prefix, objects) in lift {
                let at = format!("lift.{prefix}");
                if prefix.is_empty() || objects.is_empty() {
                    return Err(FormatError::invalid(at, "needs a name and at least one object"));
                }
                for (j, o) in objects.iter().enumerate() {
                    if objects[..j].contains(o) {
                        return Err(FormatError::invalid(at, format!("object `{o}` is listed twice")));
                    }
                    if !names.iter().any(|n| n.starts_with(&format!("{o}_"))) {
                        return Err(FormatError::invalid(at, format!("no feature is named `{o}_*`")));
                    }
                }
            }
        }
        if let Some(w) = &self.warm_start {
            if w.len() != self.horizon {
                return Err(FormatError::invalid(
                    "warm_start",
                    format!("expected {} rows (the horizon), got {}", self.horizon, w.len()),
                ));
            }
            for (t, row) in w.iter().enumerate() {
                if row.len() != k {
                    return Err(FormatError::invalid(
                        format!("warm_start[{t}]"),
                        format!("expected {k} numbers, got {}", row.len()),
                    ));
                }
                if let Some(i) = row.iter().position(|v| !v.is_finite()) {
                    return Err(FormatError::invalid(
                        format!("warm_start[{t}][{i}]"),
                        "number is not finite",
                    ));
                }
            }
        }
        Ok(())
    }
}
