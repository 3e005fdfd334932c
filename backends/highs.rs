//! HiGHS backend: LPs, convex QPs and MILPs, via the highs crate (2.4),
//! behind the cargo feature `highs`.
//!
//! # Build
//!
//! highs-sys builds the HiGHS C++ source it bundles (1.16) with cmake and
//! generates its bindings with bindgen, which needs libclang: `apt-get
//! install -y cmake libclang-dev`. The first build takes a few minutes.
//!
//! # What it solves
//!
//! Linear programs (dual simplex), convex QPs (HiGHS's active-set QP
//! solver; `P` need only be positive semidefinite) and MILPs (HiGHS's
//! branch and cut, binaries as integer columns). HiGHS does not solve
//! MIQPs: binaries are declared [`Capabilities::linear_cost_only`], so a
//! problem with binaries and a quadratic cost is refused as
//! `Unsupported { attribute: QuadraticCost }` (the chooser sends it to
//! `bnb`, which can run its relaxations on this backend). Quadratic
//! constraints, complementarity and indicators are not accepted.
//!
//! # Mapping
//!
//! The linear ranges become HiGHS rows as they are (`l <= a'x <= u` with
//! infinite sides), the bounds column bounds, the upper triangle of `P`
//! the lower triangle of HiGHS's Hessian (HiGHS's objective is also
//! `1/2 x'Px + q'x`). HiGHS's duals satisfy `Px + q - A'y - z = 0`; they
//! are negated to the crate's convention ([`crate::solver`]). A MILP's
//! solution has no duals (empty vectors, as for `bnb`).
//!
//! Statuses: optimal (for a MILP: within [`HighsOptions`]' gaps) →
//! `Optimal`; infeasible → `PrimalInfeasible`; unbounded →
//! `DualInfeasible`; HiGHS's "unbounded or infeasible" is settled by a
//! second solve of the feasibility problem (zero cost, no presolve); time
//! and iteration limits → `TimeLimit` / `IterationLimit`, with HiGHS's
//! point when it has one (a MILP's incumbent); anything else (a HiGHS
//! error included) → `NumericalError`. HiGHS's QP solver may call an
//! unbounded QP optimal (HiGHS issue #847): an optimal continuous point
//! is checked (finite, feasible, and stationary with HiGHS's duals), and
//! one that fails is `NumericalError`, never `Optimal`.
//!
//! Settings: `eps_abs` sets the primal and dual feasibility tolerances (at
//! least 1e-10, HiGHS's smallest); `time_limit` HiGHS's time limit (the
//! time left when HiGHS starts; none left: `TimeLimit` without a solve);
//! `max_iter` the simplex, QP, IPM and PDLP iteration limits of a
//! continuous problem (a MILP's tree is bounded by the time limit only);
//! `verbose` HiGHS's `output_flag` (off: HiGHS prints nothing). HiGHS runs
//! on one thread (its schedulers are per thread: every instance asks for
//! the same count). `iterations` is the sum of HiGHS's simplex, QP, IPM
//! and PDLP iteration counts (for a MILP: the LP iterations of its tree).
//! A warm start's `x` is handed to a MILP as its starting solution (HiGHS
//! keeps it when it is feasible) and is not used otherwise. Options:
//! [`HighsOptions`] (`BackendOptions::highs`).
use std::ffi::CStr;
use std::time::{Duration, Instant};

use ::highs::{
    ColProblem, HessianFormat, HighsModelStatus, HighsOptionValue, HighsSolutionStatus, Model, Row,
    SolvedModel,
};

use super::{BackendId, BackendOptions, HighsOptions};
use crate::ir::{CscMatrix, Problem, VarKind};
use crate::solver::{
    check_problem, Capabilities, Duals, Settings, Solution, SolveError, Solver, Status, WarmStart,
};

/// The HiGHS backend.
#[derive(Debug, Clone, Default)]
pub struct HighsSolver {
    options: HighsOptions,
}

/// The registry's constructor.
pub(super) fn build(options: &BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
    Ok(Box::new(HighsSolver {
        options: options.highs.clone(),
    }))
}

const NAME: &str = "highs";

/// HiGHS's smallest primal and dual feasibility tolerance.
const MIN_TOLERANCE: f64 = 1e-10;

fn setup(reason: String) -> SolveError {
    SolveError::Setup {
        backend: NAME,
        reason,
    }
}

/// Sets one HiGHS option (a refusal is a setup error: every value set
/// here is in HiGHS's range).
fn set<V: HighsOptionValue>(m: &mut Model, name: &str, value: V) -> Result<(), SolveError> {
    m.try_set_option(name, value)
        .map_err(|_| setup(format!("HiGHS refused the option `{name}`")))
}

/// The HiGHS model of `problem`: with its cost, or with a zero objective
/// (`cost` false: the feasibility problem).
fn model(problem: &Problem, cost: bool) -> Result<Model, SolveError> {
    let n = problem.num_vars();
    let a = problem.linear_csc();
    let p = &problem.objective().p_upper;
    // HiGHS indexes with 32-bit integers (the crate panics beyond them).
    let too_big = [n, problem.linear().len(), a.nnz(), p.len()]
        .iter()
        .any(|&k| i32::try_from(k).is_err());
    if too_big {
        return Err(setup(
            "the problem is too large for HiGHS's 32-bit indices".into(),
        ));
    }
    let mut pb = ColProblem::new();
    let rows: Vec<Row> = problem
        .linear()
        .iter()
        .map(|r| pb.add_row(r.lower..=r.upper))
        .collect();
    for (j, v) in problem.vars().iter().enumerate() {
        let c = if cost { problem.objective().q[j] } else { 0.0 };
        let entries = a.col(j).map(|(r, value)| (rows[r], value));
        match v.kind {
            VarKind::Continuous => pb.add_column(c, v.lower..=v.upper, entries),
            VarKind::Binary => pb.add_integer_column(c, v.lower..=v.upper, entries),
        }
    }
    let mut m = Model::try_new(pb).map_err(|s| setup(format!("HiGHS refused the model ({s:?})")))?;
    if cost && !p.is_empty() {
        // The upper triangle of P, transposed: HiGHS's lower triangle.
        let lower: Vec<(usize, usize, f64)> = p.iter().map(|&(i, j, v)| (j, i, v)).collect();
        let h = CscMatrix::from_triplets(n, n, &lower);
        m.try_pass_hessian(
            HessianFormat::Triangular,
            (0..n).map(|c| h.col(c).filter(|&(_, v)| v != 0.0)),
        )
        .map_err(|e| setup(e.to_string()))?;
    }
    Ok(m)
}

/// Settings and options for one run, with `left` the time left.
fn configure(
    m: &mut Model,
    settings: &Settings,
    options: &HighsOptions,
    left: Option<Duration>,
    mip: bool,
) -> Result<(), SolveError> {
    set(m, "output_flag", settings.verbose)?;
    set(m, "log_to_console", settings.verbose)?;
    set(m, "threads", 1i32)?;
    let presolve: &CStr = if options.presolve { c"choose" } else { c"off" };
    set(m, "presolve", presolve)?;
    let tol = settings.eps_abs.max(MIN_TOLERANCE);
    set(m, "primal_feasibility_tolerance", tol)?;
    set(m, "dual_feasibility_tolerance", tol)?;
    if let Some(left) = left {
        set(m, "time_limit", left.as_secs_f64())?;
    }
    if mip {
        set(m, "mip_abs_gap", options.mip_gap_abs)?;
        set(m, "mip_rel_gap", options.mip_gap_rel)?;
    } else if let Some(k) = settings.max_iter {
        let k = i32::try_from(k).unwrap_or(i32::MAX);
        for name in [
            "simplex_iteration_limit",
            "qp_iteration_limit",
            "ipm_iteration_limit",
            "pdlp_iteration_limit",
        ] {
            set(m, name, k)?;
        }
    }
    Ok(())
}

/// The time left of the limit, `Err(())` when none is.
fn time_left(settings: &Settings, start: Instant) -> Result<Option<Duration>, ()> {
    match settings.time_limit {
        None => Ok(None),
        Some(limit) => match limit.checked_sub(start.elapsed()) {
            Some(left) if !left.is_zero() => Ok(Some(left)),
            _ => Err(()),
        },
    }
}

/// What a run ended with, before "unbounded or infeasible" is settled.
enum Outcome {
    Status(Status),
    UnboundedOrInfeasible,
}

fn outcome(s: HighsModelStatus) -> Outcome {
    Outcome::Status(match s {
        HighsModelStatus::Optimal => Status::Optimal,
        HighsModelStatus::Infeasible => Status::PrimalInfeasible,
        HighsModelStatus::Unbounded => Status::DualInfeasible,
        HighsModelStatus::UnboundedOrInfeasible => return Outcome::UnboundedOrInfeasible,
        HighsModelStatus::ReachedTimeLimit => Status::TimeLimit,
        HighsModelStatus::ReachedIterationLimit => Status::IterationLimit,
        _ => Status::NumericalError,
    })
}

/// A HiGHS iteration count (0 when HiGHS has none).
fn count(s: &SolvedModel, name: &CStr) -> usize {
    s.int_info_value(name)
        .ok()
        .and_then(|v| usize::try_from(v).ok())
        .unwrap_or(0)
}

impl HighsSolver {
    /// Settles HiGHS's "unbounded or infeasible": the feasibility problem
    /// (zero cost, no presolve) is feasible exactly when the problem is
    /// unbounded.
    fn unbounded_or_infeasible(
        &self,
        problem: &Problem,
        settings: &Settings,
        start: Instant,
    ) -> Result<Status, SolveError> {
        let Ok(left) = time_left(settings, start) else {
            return Ok(Status::TimeLimit);
        };
        let mut m = model(problem, false)?;
        let options = HighsOptions {
            presolve: false,
            ..self.options.clone()
        };
        configure(&mut m, settings, &options, left, !problem.binaries().is_empty())?;
        Ok(match m.try_solve().map(|s| outcome(s.status())) {
            Ok(Outcome::Status(Status::Optimal)) => Status::DualInfeasible,
            Ok(Outcome::Status(s @ (Status::PrimalInfeasible | Status::TimeLimit))) => s,
            _ => Status::NumericalError,
        })
    }
}

impl Solver for HighsSolver {
    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        BackendId::Highs.capabilities()
    }

    fn solve(
        &self,
        problem: &Problem,
        settings: &Settings,
        warm: Option<&WarmStart>,
    ) -> Result<Solution, SolveError> {
        check_problem(self, problem, settings, warm)?;
        self.options.validate()?;
        let start = Instant::now();
        crate::solver::check_binary_bounds(problem, NAME)?;
        let n = problem.num_vars();
        let mip = !problem.binaries().is_empty();
        let done = |status: Status| {
            let mut out = Solution::empty(status, NAME);
            out.solve_time = start.elapsed();
            out
        };
        let mut m = model(problem, true)?;
        let Ok(left) = time_left(settings, start) else {
            return Ok(done(Status::TimeLimit));
        };
        configure(&mut m, settings, &self.options, left, mip)?;
        if let Some(w) = warm.filter(|w| mip && w.x.len() == n) {
            // A hint: HiGHS keeps it as the first incumbent when it is feasible.
            let _ = m.try_set_solution(Some(&w.x), None, None, None);
        }
        let Ok(solved) = m.try_solve() else {
            return Ok(done(Status::NumericalError));
        };
        let status = match outcome(solved.status()) {
            Outcome::Status(s) => s,
            Outcome::UnboundedOrInfeasible => self.unbounded_or_infeasible(problem, settings, start)?,
        };
        let mut out = done(status);
        out.iterations = [
            c"simplex_iteration_count",
            c"qp_iteration_count",
            c"ipm_iteration_count",
            c"pdlp_iteration_count",
        ]
        .iter()
        .map(|name| count(&solved, name))
        .sum();
        let has_point = solved.primal_solution_status() != HighsSolutionStatus::None;
        let keep = match status {
            Status::Optimal => true,
            Status::TimeLimit | Status::IterationLimit | Status::NumericalError => has_point,
            _ => false,
        };
        if keep {
            let sol = solved.get_solution();
            out.x = sol.columns().to_vec();
            if !mip && status == Status::Optimal {
                out.duals = Duals {
                    linear: sol.dual_rows().iter().map(|y| -y).collect(),
                    quadratic: Vec::new(),
                    bounds: sol.dual_columns().iter().map(|z| -z).collect(),
                };
            }
            out.objective = problem.objective_value(&out.x);
            if !mip && status == Status::Optimal && !stationary(problem, &out, settings) {
                // HiGHS's QP solver can call an unbounded QP optimal (its
                // issue #847): an "optimal" point whose duals do not make
                // it stationary is not passed on as one.
                out.status = Status::NumericalError;
                out.duals = Duals::default();
            }
        }
        out.solve_time = start.elapsed();
        Ok(out)
    }
}

/// Whether `out` (an optimal point and its duals, the crate's signs) is
/// finite, feasible and stationary: `|Px + q + A'y + w|_inf` within
/// `max(eps_abs, 1e-6)` of the scale `1 + |q|_inf + |Px|_inf`.
fn stationary(problem: &Problem, out: &Solution, settings: &Settings) -> bool {
    let x = &out.x;
    if x.len() != problem.num_vars() || !out.objective.is_finite() || x.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let tol = settings.eps_abs.max(1e-6);
    if problem.max_violation(x) > tol * (1.0 + x.iter().fold(0.0f64, |m, v| m.max(v.abs()))) {
        return false;
    }
    let obj = problem.objective();
    let mut px = vec![0.0; x.len()];
    for &(i, j, v) in &obj.p_upper {
        px[i] += v * x[j];
        if i != j {
            px[j] += v * x[i];
        }
    }
    let inf = |v: &[f64]| v.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let scale = 1.0 + inf(&obj.q) + inf(&px);
    let a = problem.linear_csc();
    let (y, w) = (&out.duals.linear, &out.duals.bounds);
    (0..x.len()).all(|j| {
        let ay: f64 = a.col(j).map(|(r, v)| v * y.get(r).copied().unwrap_or(0.0)).sum();
        let r = px[j] + obj.q[j] + ay + w.get(j).copied().unwrap_or(0.0);
        r.abs() <= tol * scale
    })
}
