//! Reading and writing the demonstrations file, `modeplan.demos/1` (the types are in [`crate::task::demos`]).
use std::path::Path;

use serde_json::Value;

use super::json::{self, index, Obj};
use super::FormatError;
use crate::task::demos::{CostSpec, Demo, DemoSet, Goal, DEMOS_FORMAT};

/// The order fields are written in (as in `FORMATS.md`).
const FIELD_ORDER: &[&str] = &[
    "format",
    "task",
    "features",
    "dt",
    "cost",
    "demos",
    "states",
    "goals",
    "switch_times",
    "expert_switch_times",
    "t",
    "value",
    "terms",
    "equals",
    "lower",
    "upper",
    "squared",
    "differences",
];

impl DemoSet {
    /// Parses and validates a `modeplan.demos/1` document.
    ///
    /// Malformed JSON, wrong types, missing required fields (including
    /// `cost`) and inconsistent values are errors naming the field and index,
    /// e.g. `demos[2].states[5]: expected 6 numbers, got 5`. Unknown extra
    /// fields are ignored (the format allows additions).
    pub fn from_json(text: &str) -> Result<DemoSet, FormatError> {
        let value = json::parse(text)?;
        let set = Self::from_value(&value)?;
        set.validate()?;
        Ok(set)
    }

    /// Reads, parses and validates a demonstrations file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<DemoSet, FormatError> {
        Self::from_json(&super::read_text(path.as_ref())?)
    }

    /// Validates and writes the set as JSON (fields in format order, one
    /// state row per line).
    pub fn to_json(&self) -> Result<String, FormatError> {
        self.validate()?;
        let value = serde_json::to_value(self)
            .map_err(|e| FormatError::invalid("", format!("cannot be written: {e}")))?;
        Ok(json::to_pretty_ordered(&value, FIELD_ORDER))
    }

    fn from_value(v: &Value) -> Result<DemoSet, FormatError> {
        let top = Obj::new(v, "")?;
        let format = json::string(top.required("format")?, "format")?;
        if format != DEMOS_FORMAT {
            return Err(FormatError::invalid(
                "format",
                format!("expected \"{DEMOS_FORMAT}\", got \"{format}\""),
            ));
        }
        let task = json::string(top.required("task")?, "task")?;
        let features = json::array(top.required("features")?, "features")?
            .iter()
            .enumerate()
            .map(|(i, x)| json::string(x, &index("features", i)))
            .collect::<Result<Vec<_>, _>>()?;
        let dt = json::number(top.required("dt")?, "dt")?;
        let cost = match top.optional("cost") {
            Some(c) => CostSpec::from_value(c, "cost")?,
            None => {
                return Err(FormatError::invalid(
                    "cost",
                    "required field is missing: the trajectory cost, e.g. \
                     {\"squared\": [3, 4, 5]} or {\"differences\": [0, 1, 2]}",
                ))
            }
        };
        let demos = json::array(top.required("demos")?, "demos")?
            .iter()
            .enumerate()
            .map(|(d, x)| Demo::from_value(x, &index("demos", d)))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(DemoSet {
            format,
            task,
            features,
            dt,
            cost,
            demos,
        })
    }
}

impl CostSpec {
    fn from_value(v: &Value, path: &str) -> Result<CostSpec, FormatError> {
        let obj = Obj::new(v, path)?;
        let list = |key: &str| match obj.optional(key) {
            Some(x) => json::indices(x, &obj.path(key)),
            None => Ok(Vec::new()),
        };
        Ok(CostSpec {
            squared: list("squared")?,
            differences: list("differences")?,
        })
    }
}

impl Demo {
    fn from_value(v: &Value, path: &str) -> Result<Demo, FormatError> {
        let obj = Obj::new(v, path)?;
        let states_path = obj.path("states");
        let states = json::array(obj.required("states")?, &states_path)?
            .iter()
            .enumerate()
            .map(|(t, row)| json::numbers(row, &index(&states_path, t)))
            .collect::<Result<Vec<_>, _>>()?;
        let goals = match obj.optional("goals") {
            Some(g) => {
                let goals_path = obj.path("goals");
                json::array(g, &goals_path)?
                    .iter()
                    .enumerate()
                    .map(|(i, x)| Goal::from_value(x, &index(&goals_path, i)))
                    .collect::<Result<Vec<_>, _>>()?
            }
            None => Vec::new(),
        };
        let times = |key: &str| {
            obj.optional(key)
                .map(|x| json::indices(x, &obj.path(key)))
                .transpose()
        };
        Ok(Demo {
            states,
            goals,
            switch_times: times("switch_times")?,
            expert_switch_times: times("expert_switch_times")?,
        })
    }
}

impl Goal {
    fn from_value(v: &Value, path: &str) -> Result<Goal, FormatError> {
        let obj = Obj::new(v, path)?;
        let t = json::integer(obj.required("t")?, &obj.path("t"))?;
        if obj.has("features") {
            let features = json::indices(obj.required("features")?, &obj.path("features"))?;
            let value = json::numbers(obj.required("value")?, &obj.path("value"))?;
            return Ok(Goal::Point { t, features, value });
        }
        if obj.has("terms") {
            let tpath = obj.path("terms");
            let terms = json::array(obj.required("terms")?, &tpath)?
                .iter()
                .enumerate()
                .map(|(i, pair)| {
                    let at = index(&tpath, i);
                    match json::array(pair, &at)? {
                        [f, c] => Ok((
                            json::index_value(f, &index(&at, 0))?,
                            json::number(c, &index(&at, 1))?,
                        )),
                        other => Err(FormatError::invalid(
                            at,
                            format!(
                                "expected a [feature, coefficient] pair, got {} values",
                                other.len()
                            ),
                        )),
                    }
                })
                .collect::<Result<Vec<_>, _>>()?;
            let bound = |key: &str| {
                obj.optional(key)
                    .map(|x| json::number(x, &obj.path(key)))
                    .transpose()
            };
            return Ok(Goal::Linear {
                t,
                terms,
                equals: bound("equals")?,
                lower: bound("lower")?,
                upper: bound("upper")?,
            });
        }
        Err(FormatError::invalid(
            path,
            "expected `features` and `value` (a point goal) or `terms` (a linear goal)",
        ))
    }
}

#[cfg(test)]
mod tests;
