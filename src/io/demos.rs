//! The demonstrations file, `modeplan.demos/1`.
//!
//! Types only here; reading a file goes through [`DemoSet::from_json`], which
//! validates every field and names the offending one on error.
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::json::{self, index, Obj};
use super::FormatError;

/// Format tag of a demonstrations file.
pub const DEMOS_FORMAT: &str = "modeplan.demos/1";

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
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| FormatError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json(&text)
    }

    /// Validates and writes the set as JSON (fields in format order, one
    /// state row per line).
    pub fn to_json(&self) -> Result<String, FormatError> {
        self.validate()?;
        let value = serde_json::to_value(self)
            .map_err(|e| FormatError::invalid("", format!("cannot be written: {e}")))?;
        Ok(json::to_pretty_ordered(&value, FIELD_ORDER))
    }

    /// Number of features `k`.
    pub fn num_features(&self) -> usize {
        self.features.len()
    }

    /// Checks every field against the format (see [`DemoSet::from_json`]);
    /// the error names the first offending field.
    pub fn validate(&self) -> Result<(), FormatError> {
        if self.format != DEMOS_FORMAT {
            return Err(FormatError::invalid(
                "format",
                format!("expected \"{DEMOS_FORMAT}\", got \"{}\"", self.format),
            ));
        }
        if self.features.is_empty() {
            return Err(FormatError::invalid("features", "must name at least one feature"));
        }
        for (i, name) in self.features.iter().enumerate() {
            if self.features[..i].contains(name) {
                return Err(FormatError::invalid(
                    index("features", i),
                    format!("duplicate feature name \"{name}\""),
                ));
            }
        }
        let k = self.features.len();
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(FormatError::invalid(
                "dt",
                format!("expected a positive finite time step, got {}", self.dt),
            ));
        }
        self.cost.validate(k)?;
        if self.demos.is_empty() {
            return Err(FormatError::invalid(
                "demos",
                "expected at least one demonstration",
            ));
        }
        for (d, demo) in self.demos.iter().enumerate() {
            demo.validate(k, &index("demos", d))?;
        }
        Ok(())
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
    /// Checks that the cost names at least one feature and only features `< k`.
    pub fn validate(&self, k: usize) -> Result<(), FormatError> {
        if self.squared.is_empty() && self.differences.is_empty() {
            return Err(FormatError::invalid(
                "cost",
                "names no feature: give `squared` and/or `differences`",
            ));
        }
        for (name, list) in [("squared", &self.squared), ("differences", &self.differences)] {
            for (i, &f) in list.iter().enumerate() {
                if f >= k {
                    return Err(FormatError::invalid(
                        index(&format!("cost.{name}"), i),
                        format!("feature index {f} out of range (k = {k})"),
                    ));
                }
            }
        }
        Ok(())
    }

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
    /// Number of steps `T`.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// Whether the demonstration has no steps.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// Checks the demonstration against `k` features; `path` locates it in
    /// error messages (e.g. `demos[2]`).
    pub fn validate(&self, k: usize, path: &str) -> Result<(), FormatError> {
        let states = json::join(path, "states");
        let t_len = self.states.len();
        if t_len < 2 {
            return Err(FormatError::invalid(
                &states,
                format!("expected at least 2 rows, got {t_len}"),
            ));
        }
        for (t, row) in self.states.iter().enumerate() {
            if row.len() != k {
                return Err(FormatError::invalid(
                    index(&states, t),
                    format!("expected {k} numbers, got {}", row.len()),
                ));
            }
            if let Some(j) = row.iter().position(|x| !x.is_finite()) {
                return Err(FormatError::invalid(
                    index(&index(&states, t), j),
                    "number is not finite",
                ));
            }
        }
        let goals = json::join(path, "goals");
        for (g, goal) in self.goals.iter().enumerate() {
            goal.validate(k, t_len, &index(&goals, g))?;
        }
        for (key, list) in [
            ("switch_times", &self.switch_times),
            ("expert_switch_times", &self.expert_switch_times),
        ] {
            if let Some(list) = list {
                validate_switch_times(list, t_len, &json::join(path, key))?;
            }
        }
        Ok(())
    }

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

/// Checks that switch times are strictly increasing and inside `(0, T)`.
pub fn validate_switch_times(list: &[usize], t_len: usize, path: &str) -> Result<(), FormatError> {
    for (i, &s) in list.iter().enumerate() {
        if s == 0 || s >= t_len {
            return Err(FormatError::invalid(
                index(path, i),
                format!("switch time {s} is not inside (0, {t_len})"),
            ));
        }
        if i > 0 && s <= list[i - 1] {
            return Err(FormatError::invalid(
                index(path, i),
                format!(
                    "switch time {s} is not after the previous one ({}): switch times must be strictly increasing",
                    list[i - 1]
                ),
            ));
        }
    }
    Ok(())
}

impl Goal {
    /// The step `t` as written (negative counts from the end).
    pub fn step(&self) -> i64 {
        match self {
            Goal::Point { t, .. } | Goal::Linear { t, .. } => *t,
        }
    }

    /// The step as an index into a demonstration of `t_len` steps, if it is inside `[-T, T)`.
    pub fn resolved_step(&self, t_len: usize) -> Option<usize> {
        let t = self.step();
        let len = i64::try_from(t_len).ok()?;
        let r = if t < 0 { t + len } else { t };
        if (0..len).contains(&r) {
            usize::try_from(r).ok()
        } else {
            None
        }
    }

    /// Checks the goal against `k` features and `t_len` steps.
    pub fn validate(&self, k: usize, t_len: usize, path: &str) -> Result<(), FormatError> {
        if self.resolved_step(t_len).is_none() {
            return Err(FormatError::invalid(
                json::join(path, "t"),
                format!("step {} outside [-{t_len}, {t_len})", self.step()),
            ));
        }
        let check_feature = |f: usize, at: String| {
            if f >= k {
                Err(FormatError::invalid(
                    at,
                    format!("feature index {f} out of range (k = {k})"),
                ))
            } else {
                Ok(())
            }
        };
        let check_finite = |x: f64, at: String| {
            if x.is_finite() {
                Ok(())
            } else {
                Err(FormatError::invalid(at, "number is not finite"))
            }
        };
        match self {
            Goal::Point { features, value, .. } => {
                let fpath = json::join(path, "features");
                if features.is_empty() {
                    return Err(FormatError::invalid(fpath, "must name at least one feature"));
                }
                for (i, &f) in features.iter().enumerate() {
                    check_feature(f, index(&fpath, i))?;
                }
                let vpath = json::join(path, "value");
                if value.len() != features.len() {
                    return Err(FormatError::invalid(
                        vpath,
                        format!(
                            "expected {} numbers (one per feature), got {}",
                            features.len(),
                            value.len()
                        ),
                    ));
                }
                for (i, &x) in value.iter().enumerate() {
                    check_finite(x, index(&vpath, i))?;
                }
            }
            Goal::Linear {
                terms,
                equals,
                lower,
                upper,
                ..
            } => {
                let tpath = json::join(path, "terms");
                if terms.is_empty() {
                    return Err(FormatError::invalid(tpath, "must have at least one term"));
                }
                for (i, &(f, c)) in terms.iter().enumerate() {
                    check_feature(f, index(&index(&tpath, i), 0))?;
                    check_finite(c, index(&index(&tpath, i), 1))?;
                }
                for (key, x) in [("equals", equals), ("lower", lower), ("upper", upper)] {
                    if let Some(x) = x {
                        check_finite(*x, json::join(path, key))?;
                    }
                }
                match (equals, lower, upper) {
                    (Some(_), None, None) => {}
                    (Some(_), _, _) => {
                        return Err(FormatError::invalid(
                            json::join(path, "equals"),
                            "cannot be combined with `lower` or `upper`",
                        ))
                    }
                    (None, None, None) => {
                        return Err(FormatError::invalid(
                            path,
                            "a linear goal needs `equals`, `lower` or `upper`",
                        ))
                    }
                    (None, Some(l), Some(u)) if l > u => {
                        return Err(FormatError::invalid(
                            json::join(path, "lower"),
                            format!("lower bound {l} is above upper bound {u}"),
                        ))
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }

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
