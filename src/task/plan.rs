//! Plans, `modeplan.plan/1`: the trajectory a planner found, its mode
//! sequence and how it was found.
use serde::{Deserialize, Serialize};

use super::demos::validate_switch_times;
use super::error::{index, FormatError};
use crate::backends::BackendId;
use crate::solver::Status;

/// Format tag of a plan file.
pub const PLAN_FORMAT: &str = "modeplan.plan/1";

/// A plan's `status`: how the solve of its node ended, and whether the plan
/// is certified feasible.
///
/// *Certified feasible* means that the planner's own check of the returned
/// trajectory passed, whatever the solver said: every state finite, every
/// constraint of the node's problem met to `plan::FEASIBILITY_TOL`, every
/// mode row to `traj::MODE_TOL`, and no checked point inside an obstacle
/// (see `plan::Verdict::Feasible`). The check is the certificate; the status
/// only says how the solve ended. So a certified plan can have the status of
/// a solve stopped by a limit ([`IterationLimit`](Self::IterationLimit),
/// [`TimeLimit`](Self::TimeLimit), [`NodeLimit`](Self::NodeLimit)): its
/// last iterate or incumbent passed the check, but it need not be optimal.
/// Every status but [`Infeasible`](Self::Infeasible) is certified.
///
/// Serialised as the solver's statuses are (`"optimal"`, `"almost_optimal"`,
/// `"iteration_limit"`, `"time_limit"`, `"node_limit"`), and `"infeasible"`:
///
/// ```
/// use modeplan::task::PlanStatus;
/// assert_eq!(serde_json::to_string(&PlanStatus::IterationLimit).unwrap(), "\"iteration_limit\"");
/// let s: PlanStatus = serde_json::from_str("\"infeasible\"").unwrap();
/// assert!(!s.is_certified());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum PlanStatus {
    /// Certified; the solve ended optimal (branch and bound: proven within its gap).
    Optimal,
    /// Certified; the solve ended optimal to a reduced tolerance.
    AlmostOptimal,
    /// Certified; the solve stopped at its iteration limit and its last
    /// iterate passed the check (not necessarily optimal).
    IterationLimit,
    /// Certified; the solve stopped at its time limit and its last iterate
    /// passed the check (not necessarily optimal).
    TimeLimit,
    /// Certified; branch and bound stopped at its node limit and its
    /// incumbent passed the check (not necessarily optimal).
    NodeLimit,
    /// Not certified feasible: the check failed (a best-effort plan, written
    /// only on request and never as a success).
    Infeasible,
}

impl PlanStatus {
    /// Every status, in declaration order.
    pub const ALL: [PlanStatus; 6] = [
        PlanStatus::Optimal,
        PlanStatus::AlmostOptimal,
        PlanStatus::IterationLimit,
        PlanStatus::TimeLimit,
        PlanStatus::NodeLimit,
        PlanStatus::Infeasible,
    ];

    /// The status of a certified plan whose solve ended with `status`, or
    /// `None` for a solver status that leaves no point to certify (primal or
    /// dual infeasible, numerical error).
    pub fn certified(status: Status) -> Option<PlanStatus> {
        match status {
            Status::Optimal => Some(PlanStatus::Optimal),
            Status::AlmostOptimal => Some(PlanStatus::AlmostOptimal),
            Status::IterationLimit => Some(PlanStatus::IterationLimit),
            Status::TimeLimit => Some(PlanStatus::TimeLimit),
            Status::NodeLimit => Some(PlanStatus::NodeLimit),
            _ => None,
        }
    }

    /// Whether the plan is certified feasible (every status but
    /// [`Infeasible`](Self::Infeasible)).
    pub fn is_certified(self) -> bool {
        self != PlanStatus::Infeasible
    }

    /// The status as written in files (`optimal`, ..., `infeasible`).
    pub fn as_str(self) -> &'static str {
        match self {
            PlanStatus::Optimal => Status::Optimal.as_str(),
            PlanStatus::AlmostOptimal => Status::AlmostOptimal.as_str(),
            PlanStatus::IterationLimit => Status::IterationLimit.as_str(),
            PlanStatus::TimeLimit => Status::TimeLimit.as_str(),
            PlanStatus::NodeLimit => Status::NodeLimit.as_str(),
            PlanStatus::Infeasible => "infeasible",
        }
    }
}

impl std::fmt::Display for PlanStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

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
    /// Branch and bound's relative gap on the winning node,
    /// `(objective - bound) / max(|objective|, 1e-12)` (0 when proven
    /// optimal within the gap requested; absent for other backends).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mip_gap: Option<f64>,
    /// Nodes skipped by the screen before their full solve
    /// ([`crate::plan::PlanSettings::screen`]), or as the same as an
    /// earlier node ([`crate::plan::PlanSettings::merge_same_modes`]); they
    /// are not in `nodes_expanded`.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub nodes_screened: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A plan, as written to `modeplan.plan/1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Always [`PLAN_FORMAT`].
    pub format: String,
    /// How the node's solve ended; [`PlanStatus::Infeasible`] for a
    /// best-effort plan that is not certified feasible.
    pub status: PlanStatus,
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
    /// Why the plan is not certified feasible (its node's verdict); written
    /// for best-effort plans only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

impl Plan {
    /// Checks every field: the format tag (any [`PlanStatus`], `infeasible`
    /// included, is valid), at least 2 state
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

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(status: PlanStatus) -> Plan {
        Plan {
            format: PLAN_FORMAT.into(),
            status,
            mode_sequence: vec![0],
            switch_times: vec![],
            states: vec![vec![0.0], vec![1.0]],
            objective: 1.0,
            stats: PlanStats {
                nodes_expanded: 1,
                solve_ms: 0.1,
                backend: BackendId::Kkt,
                node_ms: vec![0.1],
                mip_gap: None,
                nodes_screened: 0,
            },
            reason: None,
        }
    }

    #[test]
    fn every_status_round_trips_as_its_name() {
        for s in PlanStatus::ALL {
            let text = serde_json::to_string(&s).unwrap();
            assert_eq!(text, format!("\"{}\"", s.as_str()));
            assert_eq!(serde_json::from_str::<PlanStatus>(&text).unwrap(), s);
            assert_eq!(s.is_certified(), s != PlanStatus::Infeasible);
            // A whole plan too, and it validates.
            let p = plan(s);
            p.validate().unwrap();
            let back: Plan = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
            assert_eq!(back, p);
        }
        assert!(serde_json::from_str::<PlanStatus>("\"Optimal\"").is_err());
    }

    #[test]
    fn certified_statuses_keep_the_solver_text() {
        let mut certified = 0;
        for s in Status::ALL {
            match PlanStatus::certified(s) {
                Some(p) => {
                    // The text a plan file had when its status was the solver's.
                    assert_eq!(
                        serde_json::to_string(&p).unwrap(),
                        serde_json::to_string(&s).unwrap()
                    );
                    assert!(p.is_certified());
                    certified += 1;
                }
                None => assert!(matches!(
                    s,
                    Status::PrimalInfeasible | Status::DualInfeasible | Status::NumericalError
                )),
            }
        }
        assert_eq!(certified, PlanStatus::ALL.len() - 1);
    }

    #[test]
    fn a_reason_is_written_only_when_there_is_one() {
        let p = plan(PlanStatus::Optimal);
        assert!(!serde_json::to_string(&p).unwrap().contains("reason"));
        let p = Plan {
            reason: Some("constraint violation 1.0e0".into()),
            ..plan(PlanStatus::Infeasible)
        };
        let text = serde_json::to_string(&p).unwrap();
        assert!(
            text.contains("\"reason\":\"constraint violation 1.0e0\""),
            "{text}"
        );
        assert!(text.contains("\"status\":\"infeasible\""), "{text}");
    }
}
