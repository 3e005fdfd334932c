//! Reading and writing a model file, `modeplan.model/1` (the type is [`crate::learn::ModeModel`]).
use super::FormatError;
use crate::learn::ModeModel;

impl ModeModel {
    /// Parses and validates a model file.
    pub fn from_json(text: &str) -> Result<ModeModel, FormatError> {
        // An object, not its fields in order; then parsed from the text, so
        // that errors keep their line and column.
        super::json::parse_object(text, "a model")?;
        let m: ModeModel = serde_json::from_str(text).map_err(|e| FormatError::Json(e.to_string()))?;
        m.validate()?;
        Ok(m)
    }

    /// Reads and validates a model file.
    pub fn from_path(path: &std::path::Path) -> Result<ModeModel, FormatError> {
        Self::from_json(&super::read_text(path)?)
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
