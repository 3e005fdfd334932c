//! The SQP subproblem: the convexified Lagrangian Hessian, the
//! linearised trust-region QP with l1 slacks, the merit function and the
//! KKT residual.
use crate::ir::convex::{check_psd, PsdCheck};
use crate::ir::Problem;
use crate::solver::{Settings, SolveError, Solver, Status};

/// Data of one subproblem solve.
pub(super) struct Step {
    pub(super) d: Vec<f64>,
    pub(super) lin_duals: Vec<f64>,
    pub(super) quad_duals: Vec<f64>,
    pub(super) bound_duals: Vec<f64>,
    pub(super) slack: f64,
    /// Model value `g'd + 1/2 d'Hd + rho sum max(0, c + grad c'd)`.
    pub(super) model: f64,
}

pub(super) enum StepOutcome {
    Ok(Step),
    Failed(Status),
}

pub(super) use crate::linalg::inf_norm;

/// `P x + q` (full symmetric product from the upper triangle).
pub(super) fn objective_gradient(p: &Problem, x: &[f64]) -> Vec<f64> {
    let o = p.objective();
    let mut g = o.q.clone();
    for &(i, j, v) in &o.p_upper {
        if i == j {
            g[i] += v * x[i];
        } else {
            g[i] += v * x[j];
            g[j] += v * x[i];
        }
    }
    g
}

/// `sum max(0, c_j(x))` over the quadratic rows.
pub(super) fn quad_violation(p: &Problem, x: &[f64]) -> f64 {
    p.quadratic().iter().map(|q| (q.eval(x) - q.rhs).max(0.0)).sum()
}

pub(super) fn merit(p: &Problem, x: &[f64], rho: f64) -> f64 {
    p.objective_value(x) + rho * quad_violation(p, x)
}

/// The Lagrangian Hessian (upper triangle) shifted until PSD.
pub(super) fn convex_hessian(p: &Problem, mu: &[f64]) -> Vec<(usize, usize, f64)> {
    let n = p.num_vars();
    let mut h: Vec<(usize, usize, f64)> = p.objective().p_upper.clone();
    for (row, &m) in p.quadratic().iter().zip(mu) {
        if m > 0.0 {
            h.extend(row.q_upper.iter().map(|&(i, j, v)| (i, j, 2.0 * m * v)));
        }
    }
    let mut diag = vec![0.0; n];
    let mut offsum = vec![0.0; n];
    for &(i, j, v) in &h {
        if i == j {
            diag[i] += v;
        } else {
            offsum[i] += v.abs();
            offsum[j] += v.abs();
        }
    }
    let scale = diag.iter().fold(1.0_f64, |m, d| m.max(d.abs()));
    let mut delta = 0.0;
    for k in 0..12 {
        let mut shifted = h.clone();
        if delta > 0.0 {
            shifted.extend((0..n).map(|i| (i, i, delta)));
        }
        if matches!(check_psd(n, &shifted), PsdCheck::Psd) {
            return shifted;
        }
        delta = scale * 1e-8 * 10f64.powi(k);
    }
    // Gershgorin: diag + shift >= sum |off| makes the matrix diagonally dominant.
    let shift = (0..n).map(|i| offsum[i] - diag[i]).fold(0.0_f64, f64::max) + 1e-8 * scale;
    h.extend((0..n).map(|i| (i, i, shift)));
    h
}

/// Projects `x0` onto the linear rows and bounds.
pub(super) fn project<S: Solver>(
    inner: &S,
    p: &Problem,
    x0: &[f64],
    settings: &Settings,
) -> Result<Result<Vec<f64>, Status>, SolveError> {
    let mut sub = Problem::new();
    for (i, v) in p.vars().iter().enumerate() {
        sub.add_var("", v.lower, v.upper);
        sub.add_objective_p(i, i, 1.0);
        sub.add_objective_q(i, -x0[i]);
    }
    for r in p.linear() {
        sub.add_linear_raw(r.coeffs.clone(), r.lower, r.upper);
    }
    let sol = inner.solve(&sub, settings, None)?;
    if sol.is_solved() && sol.x.len() == p.num_vars() {
        Ok(Ok(sol.x))
    } else {
        Ok(Err(match sol.status {
            Status::PrimalInfeasible => Status::PrimalInfeasible,
            Status::TimeLimit => Status::TimeLimit,
            _ => Status::NumericalError,
        }))
    }
}

/// Builds and solves the subproblem at `x`. `shift` holds the constant
/// terms of the linearised rows when they differ from `c_j(x)` (second-order correction).
#[allow(clippy::too_many_arguments)]
pub(super) fn step<S: Solver>(
    inner: &S,
    p: &Problem,
    x: &[f64],
    hess: &[(usize, usize, f64)],
    grad: &[f64],
    radius: f64,
    rho: f64,
    constants: &[f64],
    settings: &Settings,
) -> Result<StepOutcome, SolveError> {
    let n = p.num_vars();
    let mq = p.quadratic().len();
    let mut sub = Problem::new();
    for (i, v) in p.vars().iter().enumerate() {
        let up = (v.upper - x[i]).min(radius).max(0.0);
        let lo = (v.lower - x[i]).max(-radius).min(0.0);
        sub.add_var("", lo, up);
        sub.add_objective_q(i, grad[i]);
    }
    for j in 0..mq {
        sub.add_var("", 0.0, f64::INFINITY);
        sub.add_objective_q(n + j, rho);
    }
    for &(i, j, v) in hess {
        sub.add_objective_p(i, j, v);
    }
    sub.objective.psd_by_construction = true;
    for r in p.linear() {
        let ax = r.eval(x);
        sub.add_linear_raw(r.coeffs.clone(), r.lower - ax, r.upper - ax);
    }
    let grads: Vec<Vec<(usize, f64)>> = p.quadratic().iter().map(|q| q.gradient(x)).collect();
    for (j, g) in grads.iter().enumerate() {
        let mut coeffs = g.clone();
        coeffs.push((n + j, -1.0));
        sub.add_linear_raw(coeffs, f64::NEG_INFINITY, -constants[j]);
    }
    let sol = inner.solve(&sub, settings, None)?;
    if !sol.is_solved() || sol.x.len() != n + mq || sol.x.iter().any(|v| !v.is_finite()) {
        return Ok(StepOutcome::Failed(sol.status));
    }
    let d = sol.x[..n].to_vec();
    let ml = p.linear().len();
    let lin_duals = sol
        .duals
        .linear
        .get(..ml)
        .map_or_else(|| vec![0.0; ml], <[f64]>::to_vec);
    let quad_duals = sol
        .duals
        .linear
        .get(ml..ml + mq)
        .map_or_else(|| vec![0.0; mq], |v| v.iter().map(|m| m.max(0.0)).collect());
    let bound_duals = sol
        .duals
        .bounds
        .get(..n)
        .map_or_else(|| vec![0.0; n], <[f64]>::to_vec);
    let mut model: f64 = grad.iter().zip(&d).map(|(g, d)| g * d).sum();
    for &(i, j, v) in hess {
        model += if i == j {
            0.5 * v * d[i] * d[i]
        } else {
            v * d[i] * d[j]
        };
    }
    let lin_viol: f64 = grads
        .iter()
        .enumerate()
        .map(|(j, g)| (constants[j] + g.iter().map(|&(i, c)| c * d[i]).sum::<f64>()).max(0.0))
        .sum();
    model += rho * lin_viol;
    let slack = sol.x[n..].iter().map(|s| s.max(0.0)).sum();
    Ok(StepOutcome::Ok(Step {
        d,
        lin_duals,
        quad_duals,
        bound_duals,
        slack,
        model,
    }))
}

/// KKT residual at `x` for the step's multipliers: the larger of
/// stationarity and complementarity of the quadratic rows, and
/// `||grad f||_inf`. Bound multipliers count only at a variable bound
/// (never for the trust region).
pub(super) fn stationarity(p: &Problem, x: &[f64], step: &Step, tol: f64) -> (f64, f64) {
    let grad = objective_gradient(p, x);
    let gnorm = inf_norm(&grad);
    let mut r = grad;
    for (row, &y) in p.linear().iter().zip(&step.lin_duals) {
        for &(i, c) in &row.coeffs {
            r[i] += y * c;
        }
    }
    for (row, &m) in p.quadratic().iter().zip(&step.quad_duals) {
        for (i, c) in row.gradient(x) {
            r[i] += m * c;
        }
    }
    for ((ri, w), (v, xi)) in r.iter_mut().zip(&step.bound_duals).zip(p.vars().iter().zip(x)) {
        let at_bound = (*w > 0.0 && v.upper - xi <= tol) || (*w < 0.0 && xi - v.lower <= tol);
        if at_bound {
            *ri += w;
        }
    }
    let comp = p
        .quadratic()
        .iter()
        .zip(&step.quad_duals)
        .map(|(q, m)| (m * (q.eval(x) - q.rhs)).abs())
        .fold(0.0, f64::max);
    (inf_norm(&r).max(comp), gnorm)
}
