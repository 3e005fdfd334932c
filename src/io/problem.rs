//! Reading and writing the planning problem file, `modeplan.problem/1` (the type is [`crate::task::PlanningProblem`]).
use super::{json, FormatError};
use crate::task::PlanningProblem;

impl PlanningProblem {
    /// Parses and validates a problem file (errors name the field and index).
    pub fn from_json(text: &str) -> Result<PlanningProblem, FormatError> {
        let value = json::parse_object(text, "a planning problem")?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::{Search, PROBLEM_FORMAT};

    #[test]
    fn a_problem_is_an_object_not_its_fields_in_order() {
        let p = PlanningProblem::new(3, vec![0.0], vec![], vec![], Search::Bfs { max_depth: 1 });
        assert_eq!(PlanningProblem::from_json(&p.to_json()).unwrap(), p);
        let as_array = format!(
            "[\"{PROBLEM_FORMAT}\", 3, [0.0], [], [], [], {{\"max_depth\": 1}}, null, null, null, null]"
        );
        let e = PlanningProblem::from_json(&as_array).unwrap_err().to_string();
        assert!(
            e.contains("a planning problem is a JSON object, got an array"),
            "{e}"
        );
    }
}
