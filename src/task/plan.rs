//! Plans, `modeplan.plan/1`: the trajectory a planner found, its mode
//! sequence and how it was found.
use serde::{Deserialize, Serialize};

use super::demos::validate_switch_times;
use super::error::{index, FormatError};
use crate::backends::BackendId;
use crate::solver::Status;

/// Format tag of a plan file.
pub const PLAN_FORMAT: &str = "modeplan.plan/1";

/// Search statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanStats {
    /// Nodes expanded in breadth-first order up to and including the winner.
    pub nodes_expanded: usize,
    /// Total solve time of those nodes, in milliseconds.
    pub solve_ms: f64,
    /// Backend of the winning node.
    pub backend: BackendId,
    /// Solve time of each expanded node, in milliseconds.
    #[serde(default)]
    pub node_ms: Vec<f64>,
}

/// A plan, as written to `modeplan.plan/1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Always [`PLAN_FORMAT`].
    pub format: String,
    /// Status of the winning node's solve.
    pub status: Status,
    /// Mode indices (into the union of the models' modes).
    pub mode_sequence: Vec<usize>,
    /// First step of each mode after the first.
    pub switch_times: Vec<usize>,
    /// `horizon` rows of `k` numbers.
    pub states: Vec<Vec<f64>>,
    /// Objective value.
    pub objective: f64,
    /// Statistics.
    pub stats: PlanStats,
}

impl Plan {
    /// Checks every field: the format tag, at least 2 state
    /// rows of one length k >= 1 with finite numbers, one switch time fewer
    /// than modes (strictly increasing inside `(0, T)`), a finite objective
    /// and finite, non-negative times.
    pub fn validate(&self) -> Result<(), FormatError> {
        if self.format != PLAN_FORMAT {
            return Err(FormatError::invalid(
                "format",
                format!("expected \"{PLAN_FORMAT}\", got \"{}\"", self.format),
            ));
        }
        let t_len = self.states.len();
        if t_len < 2 {
            return Err(FormatError::invalid(
                "states",
                format!("expected at least 2 rows, got {t_len}"),
            ));
        }
        let k = self.states[0].len();
        if k == 0 {
            return Err(FormatError::invalid("states[0]", "must not be empty"));
        }
        for (t, row) in self.states.iter().enumerate() {
            if row.len() != k {
                return Err(FormatError::invalid(
                    index("states", t),
                    format!("expected {k} numbers, got {}", row.len()),
                ));
            }
            if let Some(j) = row.iter().position(|x| !x.is_finite()) {
                return Err(FormatError::invalid(
                    index(&index("states", t), j),
                    "number is not finite",
                ));
            }
        }
        if self.mode_sequence.is_empty() {
            return Err(FormatError::invalid("mode_sequence", "must not be empty"));
        }
        if self.switch_times.len() + 1 != self.mode_sequence.len() {
            return Err(FormatError::invalid(
                "switch_times",
                format!(
                    "expected {} switch times (one fewer than modes), got {}",
                    self.mode_sequence.len() - 1,
                    self.switch_times.len()
                ),
            ));
        }
        validate_switch_times(&self.switch_times, t_len, "switch_times")?;
        if !self.objective.is_finite() {
            return Err(FormatError::invalid("objective", "number is not finite"));
        }
        let time_ok = |v: f64| v.is_finite() && v >= 0.0;
        if !time_ok(self.stats.solve_ms) {
            return Err(FormatError::invalid(
                "stats.solve_ms",
                "expected a finite number >= 0",
            ));
        }
        if let Some(i) = self.stats.node_ms.iter().position(|&v| !time_ok(v)) {
            return Err(FormatError::invalid(
                index("stats.node_ms", i),
                "expected a finite number >= 0",
            ));
        }
        Ok(())
    }
}
