//! Demonstrations: the sets, the goals and the trajectory cost of `modeplan.demos/1`.
//!
//! Types and their validation only; reading and writing files is `crate::io`'s.
use serde::{Deserialize, Serialize};

use super::error::{index, join, FormatError};

/// Format tag of a demonstrations file.
pub const DEMOS_FORMAT: &str = "modeplan.demos/1";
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
        let states = join(path, "states");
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
        let goals = join(path, "goals");
        for (g, goal) in self.goals.iter().enumerate() {
            goal.validate(k, t_len, &index(&goals, g))?;
        }
        for (key, list) in [
            ("switch_times", &self.switch_times),
            ("expert_switch_times", &self.expert_switch_times),
        ] {
            if let Some(list) = list {
                validate_switch_times(list, t_len, &join(path, key))?;
            }
        }
        Ok(())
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
                join(path, "t"),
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
                let fpath = join(path, "features");
                if features.is_empty() {
                    return Err(FormatError::invalid(fpath, "must name at least one feature"));
                }
                for (i, &f) in features.iter().enumerate() {
                    check_feature(f, index(&fpath, i))?;
                }
                let vpath = join(path, "value");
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
                let tpath = join(path, "terms");
                if terms.is_empty() {
                    return Err(FormatError::invalid(tpath, "must have at least one term"));
                }
                for (i, &(f, c)) in terms.iter().enumerate() {
                    check_feature(f, index(&index(&tpath, i), 0))?;
                    check_finite(c, index(&index(&tpath, i), 1))?;
                }
                for (key, x) in [("equals", equals), ("lower", lower), ("upper", upper)] {
                    if let Some(x) = x {
                        check_finite(*x, join(path, key))?;
                    }
                }
                match (equals, lower, upper) {
                    (Some(_), None, None) => {}
                    (Some(_), _, _) => {
                        return Err(FormatError::invalid(
                            join(path, "equals"),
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
                            join(path, "lower"),
                            format!("lower bound {l} is above upper bound {u}"),
                        ))
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }
}
