//! [`solve_lp_text`]: read CPLEX LP text, solve it, and report the result
//! as a `modeplan.solution/1` JSON value (../shared/FORMATS.md).
use serde_json::{json, Map, Value};
use thiserror::Error;

use super::{read_lp, LpError};
use crate::backends::{self, BackendId};
use crate::solver::{SolveError, Status};

/// Why an LP file could not be solved (statuses such as infeasible are
/// results, not errors).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LpSolveError {
    /// The text is not a valid (supported) LP file.
    #[error(transparent)]
    Lp(#[from] LpError),
    /// No backend could take the problem.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

/// Reads `text` (CPLEX LP), solves it with `backend` (else the chooser's
/// pick) and default settings, and returns
/// `{"format": "modeplan.solution/1", "status", "objective", "x": {name: value},
/// "backend", "proven_optimal", "solve_ms"}`. The objective is in the
/// file's sense (`Maximize` included); `objective` is null and `x` empty
/// when the backend returned no point. `proven_optimal` is true only for
/// status `optimal` from a backend that proves optimality (every backend
/// but `sqp`, whose optimum is local).
pub fn solve_lp_text(text: &str, backend: Option<BackendId>) -> Result<Value, LpSolveError> {
    let model = read_lp(text)?;
    let p = &model.problem;
    let id = match backend {
        Some(b) => b,
        None => backends::choose(p)?,
    };
    let sol = backends::SolveRequest::new(p).backend(id).solve()?;
    let has_x = sol.x.len() == p.num_vars();
    let sign = if model.maximize { -1.0 } else { 1.0 };
    let objective = if has_x && sol.objective.is_finite() {
        json!(sign * sol.objective)
    } else {
        Value::Null
    };
    let mut x = Map::new();
    if has_x {
        for (name, v) in model.var_names.iter().zip(&sol.x) {
            x.insert(name.clone(), if v.is_finite() { json!(v) } else { Value::Null });
        }
    }
    Ok(json!({
        "format": "modeplan.solution/1",
        "status": sol.status.as_str(),
        "objective": objective,
        "x": x,
        "backend": sol.backend,
        "proven_optimal": sol.status == Status::Optimal && id != BackendId::Sqp,
        "solve_ms": sol.solve_time.as_secs_f64() * 1e3,
    }))
}
