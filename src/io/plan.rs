//! Reading a plan file, `modeplan.plan/1` (the type is [`crate::task::Plan`]).
use super::json;
use super::FormatError;
use crate::task::Plan;

impl Plan {
    /// Parses and validates a plan file (errors name the field and index).
    pub fn from_json(text: &str) -> Result<Plan, FormatError> {
        let value = json::parse(text)?;
        let p: Plan = serde_json::from_value(value).map_err(|e| FormatError::invalid("", e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// Reads, parses and validates a plan file.
    pub fn from_path(path: impl AsRef<std::path::Path>) -> Result<Plan, FormatError> {
        Self::from_json(&super::read_text(path.as_ref())?)
    }
}
