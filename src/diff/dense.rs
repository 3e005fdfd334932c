//! The dense active-set forward path (module docs of [`crate::diff`]):
//! for small dense QPs with a positive definite `P`, one Cholesky of `P`
//! and of `A P⁻¹ A'` ([`DenseKkt`]) serves every active-set iteration (a
//! side entering or leaving costs `O(n²)`), and the final factorisation is
//! the one the backward and forward-mode passes use.
use faer::Mat;

use super::qp::{worst, Active, DenseMode, DiffQp, DiffSettings, Factor, Parts, Side};
use super::DiffError;
use crate::ir::Problem;
use crate::linalg::eqp::{classify, inf_norm};
use crate::linalg::DenseKkt;
use crate::solver::Status;

/// Fewest variables for [`DenseMode::Auto`] to try the dense path.
pub const DENSE_MIN_N: usize = 24;
/// Most variables for the dense path (its memory is `O(n²)`).
pub const DENSE_MAX_N: usize = 1000;
/// [`DenseMode::Auto`] tries the dense path when the stored entries of `P`
/// (upper triangle) and of the linear rows are at least this fraction of
/// the dense `n(n+1)/2 + m n`.
pub const DENSE_FILL: f64 = 0.2;

/// Whether [`DiffQp::solve`] tries the dense path first.
pub(crate) fn applies(problem: &Problem, mode: DenseMode) -> bool {
    let n = problem.num_vars();
    match mode {
        DenseMode::Never => false,
        DenseMode::Always => n <= DENSE_MAX_N,
        DenseMode::Auto => {
            if !(DENSE_MIN_N..=DENSE_MAX_N).contains(&n) {
                return false;
            }
            let m = problem.linear().len();
            let stored = problem.objective().p_upper.len()
                + problem.linear().iter().map(|r| r.coeffs.len()).sum::<usize>();
            let full = n * (n + 1) / 2 + m * n;
            stored as f64 >= DENSE_FILL * full as f64
        }
    }
}

/// The row and the value of an inequality side.
fn side_row(problem: &Problem, act: Active) -> (Vec<f64>, f64) {
    let n = problem.num_vars();
    let mut g = vec![0.0; n];
    match act {
        Active::Row(i, s) => {
            let row = &problem.linear()[i];
            for &(c, v) in &row.coeffs {
                g[c] += v;
            }
            (g, if s == Side::Lower { row.lower } else { row.upper })
        }
        Active::Bound(v, s) => {
            let var = &problem.vars()[v];
            g[v] = 1.0;
            (g, if s == Side::Lower { var.lower } else { var.upper })
        }
    }
}

/// `Ok(None)`: the dense path does not apply (`P` not positive definite,
/// dependent rows, no verified optimum within `settings.active_set_iter`
/// changes); the caller goes on with the sparse paths, which also report
/// the rank of dependent rows and classify infeasible problems.
pub(crate) fn solve(problem: &Problem, settings: &DiffSettings) -> Result<Option<DiffQp>, DiffError> {
    let n = problem.num_vars();
    let rows = problem.linear();
    let has_inequalities = rows.iter().any(|r| !r.is_equality())
        || problem
            .vars()
            .iter()
            .any(|v| v.lower.is_finite() || v.upper.is_finite());
    if has_inequalities && settings.active_set_iter == 0 {
        return Ok(None);
    }
    let mut p = Mat::<f64>::zeros(n, n);
    for &(i, j, v) in &problem.objective().p_upper {
        p[(i, j)] += v;
        if i != j {
            p[(j, i)] += v;
        }
    }
    let eq: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].is_equality()).collect();
    let mut a = Mat::<f64>::zeros(eq.len(), n);
    for (r, &i) in eq.iter().enumerate() {
        for &(c, v) in &rows[i].coeffs {
            a[(r, c)] += v;
        }
    }
    let mut kkt = match DenseKkt::new(p, a, settings.kkt.max_refine) {
        Ok(k) => k,
        Err(_) => return Ok(None),
    };
    let mut active: Vec<Active> = eq.iter().map(|&i| Active::Row(i, Side::Equality)).collect();
    let mut b: Vec<f64> = eq.iter().map(|&i| rows[i].upper).collect();
    let num_eq = active.len();
    let q = &problem.objective().q;
    let rx: Vec<f64> = q.iter().map(|v| -v).collect();
    let q_norm = inf_norm(q);
    // Iterates come from the equality-only solution in O((n + m) k + k³);
    // a candidate optimum is solved again from scratch with refinement and
    // checked again before it is accepted.
    let base = kkt.base(&rx, &b)?;
    let mut refine = false;
    let mut changes = 0;
    while changes <= settings.active_set_iter {
        let (x, y, steps) = if refine {
            let s = kkt.solve(&rx, &b)?;
            let status = classify(&settings.solver, s.res_y, s.res_x, inf_norm(&b), q_norm);
            if status != Status::Optimal {
                return Ok(None);
            }
            (s.x, s.y, s.steps)
        } else {
            let (x, y) = kkt.iterate(&base, &b[num_eq..])?;
            (x, y, 0)
        };
        let w = worst(problem, &active, &x, &y, settings);
        if w.wrong_sign.is_none() && w.violated.is_none() && !refine {
            refine = true;
            continue;
        }
        refine = false;
        changes += 1;
        match (w.wrong_sign, w.violated) {
            (None, None) => {
                let parts = Parts {
                    status: Status::Optimal,
                    x,
                    y,
                    steps,
                };
                return Ok(Some(DiffQp::finish_with(
                    problem,
                    active,
                    Factor::Dense(kkt),
                    parts,
                    "dense-active-set",
                )));
            }
            (Some((r, _)), _) if r >= num_eq => {
                if kkt.remove_row(r - num_eq).is_err() {
                    return Ok(None);
                }
                active.remove(r);
                b.remove(r);
            }
            (Some(_), _) => return Ok(None),
            (None, Some((act, _))) => {
                let (g, value) = side_row(problem, act);
                if kkt.push_row(g).is_err() {
                    return Ok(None);
                }
                active.push(act);
                b.push(value);
            }
        }
    }
    Ok(None)
}
