//! A short active-set loop over the KKT factorisation for convex QPs with
//! inequalities (module docs of [`crate::diff`]). Every exit is a verified
//! KKT point; when none is found the caller falls back to a backend.
use super::qp::{eqp_on, worst, Active, DiffQp, DiffSettings, Side};
use super::DiffError;
use crate::ir::Problem;
use crate::solver::Status;

/// `Ok(None)`: no verified optimum within `settings.active_set_iter` changes.
pub(crate) fn solve(problem: &Problem, settings: &DiffSettings) -> Result<Option<DiffQp>, DiffError> {
    if settings.active_set_iter == 0 {
        return Ok(None);
    }
    let mut active: Vec<Active> = (0..problem.linear().len())
        .filter(|&i| problem.linear()[i].is_equality())
        .map(|i| Active::Row(i, Side::Equality))
        .collect();
    let num_eq = active.len();
    let p = problem.p_upper_csc();
    for _ in 0..=settings.active_set_iter {
        let e = match eqp_on(problem, &p, &active, settings) {
            Ok(e) => e,
            Err(DiffError::Linalg(_)) => return Ok(None),
            Err(other) => return Err(other),
        };
        if !e.status.is_solved() {
            // Inconsistent equalities make the whole problem infeasible.
            if active.len() == num_eq && e.status == Status::PrimalInfeasible {
                return Err(DiffError::NotOptimal(Status::PrimalInfeasible));
            }
            return Ok(None);
        }
        let w = worst(problem, &active, &e.x, &e.y, settings);
        match (w.wrong_sign, w.violated) {
            (None, None) => return Ok(Some(DiffQp::finish(problem, active, e, "kkt-active-set"))),
            (Some((r, _)), _) if r >= num_eq => {
                active.remove(r);
            }
            (Some(_), _) => return Ok(None),
            (None, Some((act, _))) => active.push(act),
        }
    }
    Ok(None)
}
