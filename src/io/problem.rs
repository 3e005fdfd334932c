//! Reading and writing the planning problem file, `modeplan.problem/1` (the type is [`crate::task::PlanningProblem`]).
use super::{json, FormatError};
use crate::task::PlanningProblem;

impl PlanningProblem {
    /// Parses and validates a problem file (errors name the field and index).
    pub fn from_json(text: &str) -> Result<PlanningProblem, FormatError> {
        let value = json::parse(text)?;
        let p: PlanningProblem =
            serde_json::from_value(value).map_err(|e| FormatError::invalid("", e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// Reads, parses and validates a problem file.
    pub fn from_path(path: impl AsRef<std::path::Path>) -> Result<PlanningProblem, FormatError> {
        Self::from_json(&super::read_text(path.as_ref())?)
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
