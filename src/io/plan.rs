//! Reading a plan file, `modeplan.plan/1` (the type is [`crate::task::Plan`]).
use super::json;
use super::FormatError;
use crate::backends::BackendId;
use crate::solver::Status;
use crate::task::{Plan, PlanStatus};

impl Plan {
    /// Parses and validates a plan file (errors name the field and index).
    pub fn from_json(text: &str) -> Result<Plan, FormatError> {
        let value = json::parse_object(text, "a plan")?;
        // The enums' own messages would not name their field.
        if let Some(s) = value.get("status").and_then(|v| v.as_str()) {
            if serde_json::from_value::<PlanStatus>(s.into()).is_err() {
                // A solver status that leaves no point to certify is no plan's.
                let why = if serde_json::from_value::<Status>(s.into()).is_ok() {
                    " (a solver status no plan has: a plan that is not certified feasible has \"infeasible\")"
                } else {
                    ""
                };
                return Err(FormatError::invalid(
                    "status",
                    format!("unknown status \"{s}\"{why}"),
                ));
            }
        }
        if let Some(s) = value.pointer("/stats/backend").and_then(|v| v.as_str()) {
            if s.parse::<BackendId>().is_err() {
                return Err(FormatError::invalid(
                    "stats.backend",
                    format!("unknown backend \"{s}\""),
                ));
            }
        }
        let p: Plan = serde_json::from_value(value).map_err(|e| FormatError::invalid("", e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// Reads, parses and validates a plan file.
    pub fn from_path(path: impl AsRef<std::path::Path>) -> Result<Plan, FormatError> {
        Self::from_json(&super::read_text(path.as_ref())?)
    }
}
