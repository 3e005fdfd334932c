//! Sequential quadratic programming for problems with non-convex quadratic
//! constraints (obstacle avoidance `-(p - c)'(p - c) <= -r^2`, ...), over
//! any convex QP backend.
//!
//! # Method (Fletcher's Sl1QP with a trust region)
//!
//! - **Start.** The warm start (else `0` clamped into the bounds) is
//!   clamped into the variable bounds and, when it violates a linear row,
//!   projected onto the linear rows and bounds by one QP. Every later
//!   iterate satisfies the linear rows and bounds (they are kept exactly in
//!   the subproblems), so a linear part that the projection finds
//!   infeasible is a proof of infeasibility.
//! - **Subproblem.** At `x`, with multipliers `mu` of the quadratic rows,
//!   minimise `g'd + 1/2 d'Hd + rho * sum s_j` over the step `d` and slacks
//!   `s >= 0`, subject to the linear rows and bounds at `x + d`, the
//!   linearised quadratic rows `c_j(x) + grad c_j(x)'d <= s_j` and the
//!   trust region `|d_i| <= radius` (an infinity-norm box). `H` is the
//!   Hessian of the Lagrangian `P + 2 sum mu_j Q_j`, shifted by `delta I`
//!   (smallest `delta` of `0, 1e-8 s, 1e-7 s, ...` with `s` the largest
//!   diagonal magnitude) until the PSD test of [`crate::ir::convex`] passes,
//!   so the subproblem is convex and any convex backend can solve it.
//! - **Merit and acceptance.** The exact l1 merit
//!   `phi(x) = f(x) + rho * sum max(0, c_j(x))`. A step is accepted when
//!   actual / predicted reduction `>= 0.1`; the radius doubles (up to
//!   `1e6`) when the ratio is `>= 0.75` and the step reaches the boundary,
//!   and shrinks to half the step length when the step is rejected. A
//!   rejected step gets one second-order correction (the subproblem
//!   re-solved with the constraint values at `x + d`) before shrinking.
//! - **Penalty.** `rho` starts at [`SqpOptions::initial_penalty`]; while a
//!   subproblem needs positive slacks, `rho` is multiplied by 10 (at most
//!   three times per iteration, up to `1e9`), and it is kept above
//!   `1.5 max mu`.
//! - **Convergence.** At an accepted point: largest violation
//!   ([`Problem::max_violation`]) `<= feas_tol` and KKT stationarity
//!   `||grad f + A'y + sum mu_j grad c_j + w||_inf <= opt_tol (1 + ||grad f||_inf)`
//!   with the subproblem's multipliers (bound multipliers only at variable
//!   bounds, never for the trust region, which must be inactive), and
//!   `|mu_j c_j(x)| <=` the same. If the predicted reduction vanishes
//!   (`<= 1e-12 (1 + |phi|)`), the step falls below `1e-12 (1 + ||x||_inf)`
//!   or the radius below `1e-10 (1 + ||x||_inf)`, the method stops: at a
//!   feasible point with `Optimal` (KKT met) or `AlmostOptimal`; at an
//!   infeasible one with `PrimalInfeasible`, meaning that the l1 violation
//!   is stationary there (a local certificate, not a proof).
//!
//! SQP is a local method: it returns a local optimum near the start. For
//! non-convex constraints, [`SqpOptions::starts`] > 1 adds deterministic
//! random restarts (seeded, inside the bounds around the start) and keeps
//! the best solved result. `Settings::max_iter` bounds the outer iterations
//! (status `IterationLimit`) and `Settings::time_limit` the wall time
//! (`TimeLimit`); the last accepted iterate is returned in both cases.
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::ir::{Attribute, Attributes, Problem};
use crate::solver::{
    check_problem, Capabilities, Duals, Settings, Solution, SolutionDetails, SolveError, Solver, Status,
    WarmStart,
};

mod model;

use model::{convex_hessian, inf_norm, merit, objective_gradient, quad_violation, StepOutcome};

const NAME: &str = "sqp";
const MAX_RADIUS: f64 = 1e6;
const MAX_PENALTY: f64 = 1e9;
const ACCEPT: f64 = 0.1;
const EXPAND: f64 = 0.75;
/// Relative trust-region radius below which the method has stalled.
const STALL: f64 = 1e-10;

/// The status at a point where no further progress is possible.
fn stalled(p: &Problem, x: &[f64], feas_tol: f64) -> Status {
    if p.max_violation(x) > feas_tol {
        Status::PrimalInfeasible
    } else {
        Status::AlmostOptimal
    }
}

/// Options of the SQP backend. Tolerances are absolute; the effective
/// value is the larger of the option and `Settings::eps_abs`.
#[derive(Debug, Clone, PartialEq)]
pub struct SqpOptions {
    /// Largest constraint violation accepted at a solution.
    pub feas_tol: f64,
    /// KKT stationarity tolerance (relative to `1 + ||grad f||_inf`).
    pub opt_tol: f64,
    /// Initial trust-region radius (infinity norm).
    pub initial_radius: f64,
    /// Initial l1 penalty weight `rho`.
    pub initial_penalty: f64,
    /// Number of starts (1: only the warm / default start).
    pub starts: usize,
    /// Seed of the restart points.
    pub seed: u64,
    /// Half-width of the box around the start in which restarts are drawn.
    pub start_spread: f64,
}

impl SqpOptions {
    /// Checks that every option is in range.
    pub fn validate(&self) -> Result<(), SolveError> {
        let bad = |m: &str| Err(SolveError::InvalidSettings(format!("sqp: {m}")));
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.feas_tol) || !positive(self.opt_tol) {
            return bad("tolerances must be finite and > 0");
        }
        if !positive(self.initial_radius)
            || !positive(self.initial_penalty)
            || !positive(self.start_spread + 1.0)
        {
            return bad("radius and penalty must be finite and > 0, spread finite and >= 0");
        }
        if self.starts == 0 || self.starts > 1000 {
            return bad("starts must be in 1..=1000");
        }
        Ok(())
    }
}

impl Default for SqpOptions {
    fn default() -> Self {
        SqpOptions {
            feas_tol: 1e-8,
            opt_tol: 1e-9,
            initial_radius: 1.0,
            initial_penalty: 10.0,
            starts: 1,
            seed: 0,
            start_spread: 1.0,
        }
    }
}

/// Sequential quadratic programming over the convex backend `S`.
#[derive(Debug, Clone)]
pub struct Sqp<S: Solver> {
    inner: S,
    options: SqpOptions,
}

impl<S: Solver> Sqp<S> {
    /// SQP with default options over `inner`.
    pub fn new(inner: S) -> Self {
        Sqp {
            inner,
            options: SqpOptions::default(),
        }
    }

    /// SQP with the given options.
    pub fn with_options(inner: S, options: SqpOptions) -> Self {
        Sqp { inner, options }
    }

    /// The options.
    pub fn options(&self) -> &SqpOptions {
        &self.options
    }
}

/// The registry's constructor: over the convex backend, with its options.
pub(super) fn build(options: &super::BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
    let inner = super::convex_inner(super::BackendId::Sqp, options)?;
    Ok(Box::new(Sqp::with_options(inner, options.sqp.clone())))
}

/// Default limit on SQP (outer) iterations.
pub const DEFAULT_MAX_ITER: usize = 100;

impl<S: Solver> Sqp<S> {
    fn inner_settings(&self, settings: &Settings, deadline: Option<Instant>) -> Option<Settings> {
        let mut s = settings.clone();
        s.max_iter = None; // the inner backend's own limit
        s.verbose = false;
        if let Some(d) = deadline {
            let left = d.checked_duration_since(Instant::now())?;
            if left.is_zero() {
                return None;
            }
            s.time_limit = Some(left);
        }
        Some(s)
    }

    /// One SQP run from `x0` (already validated).
    fn run(
        &self,
        p: &Problem,
        x0: Vec<f64>,
        mu0: Vec<f64>,
        settings: &Settings,
        deadline: Option<Instant>,
    ) -> Result<(Status, Vec<f64>, Duals, usize), SolveError> {
        let n = p.num_vars();
        let opts = &self.options;
        let feas_tol = opts.feas_tol.max(settings.eps_abs);
        let opt_tol = opts.opt_tol.max(settings.eps_abs);
        let mut x: Vec<f64> = x0
            .iter()
            .zip(p.vars())
            .map(|(&v, var)| v.clamp(var.lower, var.upper))
            .collect();
        let empty = Duals::default();
        if p.linear().iter().any(|r| r.violation(&x) > feas_tol) {
            let Some(s) = self.inner_settings(settings, deadline) else {
                return Ok((Status::TimeLimit, x, empty, 0));
            };
            match model::project(&self.inner, p, &x, &s)? {
                Ok(px) => {
                    x = px
                        .iter()
                        .zip(p.vars())
                        .map(|(&v, var)| v.clamp(var.lower, var.upper))
                        .collect()
                }
                Err(status) => return Ok((status, x, empty, 0)),
            }
        }
        let mut mu = mu0;
        let mut rho = opts.initial_penalty.max(1.5 * inf_norm(&mu));
        let mut radius = opts.initial_radius.max(1e-8);
        let mut duals = empty;
        let mut failures = 0;
        let max_iter = settings.max_iter_or(DEFAULT_MAX_ITER);
        for iter in 1..=max_iter {
            let Some(s) = self.inner_settings(settings, deadline) else {
                return Ok((Status::TimeLimit, x, duals, iter - 1));
            };
            let hess = convex_hessian(p, &mu);
            let grad = objective_gradient(p, &x);
            let constants: Vec<f64> = p.quadratic().iter().map(|q| q.eval(&x) - q.rhs).collect();
            let mut outcome = model::step(&self.inner, p, &x, &hess, &grad, radius, rho, &constants, &s)?;
            // Steering: raise rho while the subproblem needs slacks and a
            // larger rho reduces them (by 10% at least); otherwise the
            // linearisation is infeasible in the trust region and rho stays.
            for _ in 0..3 {
                let StepOutcome::Ok(st) = &outcome else { break };
                if st.slack <= feas_tol || rho >= MAX_PENALTY {
                    break;
                }
                let higher = (rho * 10.0).min(MAX_PENALTY);
                let retry = model::step(&self.inner, p, &x, &hess, &grad, radius, higher, &constants, &s)?;
                match retry {
                    StepOutcome::Ok(r) if r.slack < 0.9 * st.slack => {
                        rho = higher;
                        outcome = StepOutcome::Ok(r);
                    }
                    _ => break,
                }
            }
            let step = match outcome {
                StepOutcome::Ok(st) => st,
                StepOutcome::Failed(Status::TimeLimit) => return Ok((Status::TimeLimit, x, duals, iter)),
                StepOutcome::Failed(_) => {
                    // The subproblem is bounded and feasible by construction: a
                    // failure is numerical. Retry in a smaller region; in a tiny
                    // region, the iterate is as good as it gets.
                    failures += 1;
                    radius *= 0.25;
                    if radius <= STALL * (1.0 + inf_norm(&x)) {
                        return Ok((stalled(p, &x, feas_tol), x, duals, iter));
                    }
                    if failures > 5 {
                        return Ok((Status::NumericalError, x, duals, iter));
                    }
                    continue;
                }
            };
            failures = 0;
            rho = rho.max(1.5 * inf_norm(&step.quad_duals)).min(MAX_PENALTY);
            let phi = merit(p, &x, rho);
            let pred = rho * quad_violation(p, &x) - step.model;
            let dnorm = inf_norm(&step.d);
            let on_boundary = dnorm >= 0.99 * radius;
            let xscale = 1.0 + inf_norm(&x);
            let trial: Vec<f64> = x.iter().zip(&step.d).map(|(a, b)| a + b).collect();
            let mut accepted: Option<Vec<f64>> = None;
            if pred <= 1e-12 * (1.0 + phi.abs()) || dnorm <= 1e-12 * xscale {
                // No model decrease: x is stationary for the merit (within rounding).
                accepted = Some(trial);
            } else {
                let ratio = (phi - merit(p, &trial, rho)) / pred;
                if ratio >= ACCEPT {
                    if ratio >= EXPAND && on_boundary {
                        radius = (2.0 * radius).min(MAX_RADIUS);
                    }
                    accepted = Some(trial);
                } else {
                    // Second-order correction: re-linearise with the constraint values at x + d.
                    let soc: Vec<f64> = p
                        .quadratic()
                        .iter()
                        .map(|q| {
                            let g = q.gradient(&x).iter().map(|&(i, c)| c * step.d[i]).sum::<f64>();
                            q.eval(&trial) - q.rhs - g
                        })
                        .collect();
                    if let StepOutcome::Ok(c) =
                        model::step(&self.inner, p, &x, &hess, &grad, radius, rho, &soc, &s)?
                    {
                        let corrected: Vec<f64> = x.iter().zip(&c.d).map(|(a, b)| a + b).collect();
                        if (phi - merit(p, &corrected, rho)) / pred >= ACCEPT {
                            accepted = Some(corrected);
                        }
                    }
                    if accepted.is_none() {
                        radius = 0.5 * dnorm;
                    }
                }
            }
            match accepted {
                Some(xn) => {
                    x = xn
                        .iter()
                        .zip(p.vars())
                        .map(|(&v, var)| v.clamp(var.lower, var.upper))
                        .collect();
                    mu.clone_from(&step.quad_duals);
                    duals = Duals {
                        linear: step.lin_duals.clone(),
                        quadratic: step.quad_duals.clone(),
                        bounds: step.bound_duals.clone(),
                    };
                    let viol = p.max_violation(&x);
                    let (res, gnorm) = model::stationarity(p, &x, &step, feas_tol.sqrt());
                    let stationary = res <= opt_tol * (1.0 + gnorm) && !on_boundary;
                    if viol <= feas_tol && stationary && step.slack <= feas_tol {
                        return Ok((Status::Optimal, x, duals, iter));
                    }
                    if dnorm <= 1e-12 * xscale {
                        let st = if viol > feas_tol {
                            Status::PrimalInfeasible
                        } else if stationary {
                            Status::Optimal
                        } else {
                            Status::AlmostOptimal
                        };
                        return Ok((st, x, duals, iter));
                    }
                }
                None if radius <= STALL * xscale => {
                    return Ok((stalled(p, &x, feas_tol), x, duals, iter));
                }
                None => {}
            }
        }
        debug_assert_eq!(x.len(), n);
        Ok((Status::IterationLimit, x, duals, max_iter))
    }
}

/// What SQP accepts over a convex backend that accepts `inner`: the inner
/// attributes but the discrete ones (and any the inner backend takes only
/// with a linear cost), plus convex and non-convex quadratic
/// constraints (linearised in the subproblems), when the inner backend
/// takes a quadratic cost, linear inequalities and bounds (which the
/// subproblems need); nothing otherwise. The cost need not be convex.
pub(crate) fn capabilities_over(inner_caps: Capabilities) -> Capabilities {
    let inner = inner_caps.supported;
    // The subproblems have a quadratic cost: what the inner backend takes
    // only with a linear one is left out.
    let linear_only = inner_caps.linear_cost_only;
    let needed = [
        Attribute::QuadraticCost,
        Attribute::LinearInequalities,
        Attribute::VariableBounds,
    ];
    let mut supported = Attributes::empty();
    if needed.iter().all(|a| inner.contains(*a)) {
        for a in inner.iter() {
            if !matches!(
                a,
                Attribute::BinaryVariables | Attribute::Complementarity | Attribute::Indicators
            ) && !linear_only.contains(a)
            {
                supported.insert(a);
            }
        }
        supported.insert(Attribute::ConvexQuadraticConstraints);
        supported.insert(Attribute::NonconvexQuadraticConstraints);
    }
    Capabilities {
        supported,
        needs_convex_cost: false,
        linear_cost_only: Attributes::empty(),
    }
}

fn rank(s: Status) -> u8 {
    match s {
        Status::Optimal => 0,
        Status::AlmostOptimal => 1,
        _ => 2,
    }
}

impl<S: Solver> Solver for Sqp<S> {
    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        capabilities_over(self.inner.capabilities())
    }

    fn solve(
        &self,
        problem: &Problem,
        settings: &Settings,
        warm: Option<&WarmStart>,
    ) -> Result<Solution, SolveError> {
        check_problem(self, problem, settings, warm)?;
        let opts = &self.options;
        opts.validate()?;
        let start = Instant::now();
        let deadline = settings.time_limit.map(|t| start + t);
        let n = problem.num_vars();
        let x0: Vec<f64> = match warm {
            Some(w) if w.x.len() == n => w.x.clone(),
            _ => problem
                .vars()
                .iter()
                .map(|v| 0.0_f64.clamp(v.lower, v.upper))
                .collect(),
        };
        let mq = problem.quadratic().len();
        let mu0: Vec<f64> = match warm {
            Some(w) if w.duals.quadratic.len() == mq && w.duals.quadratic.iter().all(|m| m.is_finite()) => {
                w.duals.quadratic.iter().map(|m| m.max(0.0)).collect()
            }
            _ => vec![0.0; mq],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        let mut best: Option<(Status, Vec<f64>, Duals)> = None;
        let mut iterations = 0;
        for k in 0..opts.starts {
            let xs: Vec<f64> = if k == 0 {
                x0.clone()
            } else {
                x0.iter()
                    .zip(problem.vars())
                    .map(|(&c, v)| {
                        let lo = (c - opts.start_spread).max(v.lower);
                        let hi = (c + opts.start_spread).min(v.upper);
                        if hi > lo {
                            rng.random_range(lo..=hi)
                        } else {
                            lo
                        }
                    })
                    .collect()
            };
            let (status, x, duals, it) = self.run(problem, xs, mu0.clone(), settings, deadline)?;
            iterations += it;
            let better = match &best {
                None => true,
                Some((bs, bx, _)) => {
                    rank(status) < rank(*bs)
                        || (rank(status) == rank(*bs)
                            && rank(status) < 2
                            && problem.objective_value(&x) < problem.objective_value(bx))
                }
            };
            if better {
                best = Some((status, x, duals));
            }
            if status == Status::TimeLimit || deadline.is_some_and(|d| Instant::now() >= d) {
                break;
            }
        }
        let (status, x, duals) = best.unwrap_or((Status::NumericalError, Vec::new(), Duals::default()));
        let objective = if x.len() == n {
            problem.objective_value(&x)
        } else {
            f64::NAN
        };
        Ok(Solution {
            status,
            x,
            duals,
            objective,
            iterations,
            solve_time: start.elapsed(),
            backend: NAME,
            details: SolutionDetails::None,
        })
    }
}
