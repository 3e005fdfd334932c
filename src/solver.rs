//! The solver trait, settings, solutions and statuses shared by every backend.
//!
//! # Dual sign convention (all backends)
//!
//! Duals are the multipliers `y` of the Lagrangian
//! `L(x, y) = 1/2 x'Px + q'x + sum_i y_i a_i'x + sum_j mu_j (x'Q_j x + a_j'x) + sum_v w_v x_v`,
//! so that at an optimum `Px + q + A'y + sum_j mu_j (2 Q_j x + a_j) + w = 0`, with
//! - linear range `l <= a'x <= u`: `y > 0` when the upper side is active,
//!   `y < 0` when the lower side is active, `y = 0` when inactive (any sign
//!   for an equality);
//! - quadratic `x'Qx + a'x <= b`: `mu >= 0`;
//! - variable bounds: `w_v > 0` at the upper bound, `w_v < 0` at the lower.
//!
//! This is the convention of OSQP; Clarabel's cone duals are mapped to it.
use std::time::Duration;

use thiserror::Error;

use crate::ir::{Attribute, Attributes, IrError, Problem};

/// Solver settings shared by every backend. Backend-specific settings live
/// in the backend's own struct.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Absolute feasibility / optimality tolerance.
    pub eps_abs: f64,
    /// Relative tolerance.
    pub eps_rel: f64,
    /// Iteration limit (interior-point, ADMM or SQP iterations; B&B nodes
    /// use `node_limit`). `None`: the backend's own default (see
    /// [`Settings::max_iter_or`]).
    pub max_iter: Option<usize>,
    /// Wall-clock limit for one solve.
    pub time_limit: Option<Duration>,
    /// Print backend progress to stderr.
    pub verbose: bool,
    /// Branch and bound: node limit.
    pub node_limit: usize,
    /// Branch and bound: absolute optimality gap.
    pub mip_gap_abs: f64,
    /// Branch and bound: relative optimality gap.
    pub mip_gap_rel: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            eps_abs: 1e-8,
            eps_rel: 1e-8,
            max_iter: None,
            time_limit: None,
            verbose: false,
            node_limit: 100_000,
            mip_gap_abs: 1e-6,
            mip_gap_rel: 1e-6,
        }
    }
}

impl Settings {
    /// The iteration limit, or `default` when none is set.
    pub fn max_iter_or(&self, default: usize) -> usize {
        self.max_iter.unwrap_or(default)
    }

    /// Checks that every setting is in range.
    pub fn validate(&self) -> Result<(), SolveError> {
        let bad = |m: &str| Err(SolveError::InvalidSettings(m.to_string()));
        if !(self.eps_abs.is_finite() && self.eps_abs >= 0.0) {
            return bad("eps_abs must be finite and >= 0");
        }
        if !(self.eps_rel.is_finite() && self.eps_rel >= 0.0) {
            return bad("eps_rel must be finite and >= 0");
        }
        if self.eps_abs == 0.0 && self.eps_rel == 0.0 {
            return bad("eps_abs and eps_rel cannot both be 0");
        }
        if self.max_iter == Some(0) {
            return bad("max_iter must be >= 1");
        }
        if self.node_limit == 0 {
            return bad("node_limit must be >= 1");
        }
        let gap_ok = |g: f64| g.is_finite() && g >= 0.0;
        if !gap_ok(self.mip_gap_abs) || !gap_ok(self.mip_gap_rel) {
            return bad("MIP gaps must be finite and >= 0");
        }
        Ok(())
    }
}

/// The outcome of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Status {
    /// Solved to the requested tolerance (for B&B: proven optimal within the gap).
    Optimal,
    /// Solved to a reduced tolerance.
    AlmostOptimal,
    /// The constraints cannot all hold.
    PrimalInfeasible,
    /// The objective is unbounded below (or the dual is infeasible).
    DualInfeasible,
    /// The iteration limit stopped the solve; `x` is the last iterate (for
    /// B&B: the incumbent, if any).
    IterationLimit,
    /// The time limit stopped the solve.
    TimeLimit,
    /// Branch and bound hit its node limit; `x` is the incumbent, if any.
    NodeLimit,
    /// The backend failed numerically.
    NumericalError,
}

impl Status {
    /// Optimal or almost optimal: `x` may be used.
    pub fn is_solved(self) -> bool {
        matches!(self, Status::Optimal | Status::AlmostOptimal)
    }

    /// The status as written in files (`optimal`, `primal_infeasible`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Optimal => "optimal",
            Status::AlmostOptimal => "almost_optimal",
            Status::PrimalInfeasible => "primal_infeasible",
            Status::DualInfeasible => "dual_infeasible",
            Status::IterationLimit => "iteration_limit",
            Status::TimeLimit => "time_limit",
            Status::NodeLimit => "node_limit",
            Status::NumericalError => "numerical_error",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Dual values, one per constraint handle (see the module docs for signs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Duals {
    /// One per linear constraint ([`crate::ir::LinId::index`]).
    pub linear: Vec<f64>,
    /// One per quadratic constraint ([`crate::ir::QuadId::index`]).
    pub quadratic: Vec<f64>,
    /// One per variable (bound multipliers; 0 for free variables).
    pub bounds: Vec<f64>,
}

/// The result of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The outcome.
    pub status: Status,
    /// The primal point (the last iterate when not solved; may be empty
    /// when the backend produced none).
    pub x: Vec<f64>,
    /// Duals (empty vectors when the backend produced none, e.g. for an infeasible problem).
    pub duals: Duals,
    /// Objective value at `x`.
    pub objective: f64,
    /// Iterations (B&B: nodes explored; SQP: outer iterations).
    pub iterations: usize,
    /// Wall time of the solve.
    pub solve_time: Duration,
    /// Name of the backend that produced it.
    pub backend: &'static str,
    /// Best proven lower bound on the objective (B&B), when known.
    pub bound: Option<f64>,
    /// Rank found for the equality constraints (the `kkt` backend).
    pub equality_rank: Option<usize>,
}

impl Solution {
    /// A solution with the given status and no data.
    pub fn empty(status: Status, backend: &'static str) -> Self {
        Solution {
            status,
            x: Vec::new(),
            duals: Duals::default(),
            objective: f64::NAN,
            iterations: 0,
            solve_time: Duration::ZERO,
            backend,
            bound: None,
            equality_rank: None,
        }
    }

    /// True when the solve reached (almost) optimality.
    pub fn is_solved(&self) -> bool {
        self.status.is_solved()
    }
}

/// A starting point for a solve.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct WarmStart {
    /// Primal guess.
    pub x: Vec<f64>,
    /// Dual guess (may be empty).
    pub duals: Duals,
}

/// Why a solve could not start. Outcomes of a solve are [`Status`]es, not errors.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SolveError {
    /// The problem is malformed.
    #[error("invalid problem: {0}")]
    Invalid(#[from] IrError),
    /// The backend cannot handle an attribute of the problem.
    #[error("backend `{backend}` does not support {attribute}")]
    Unsupported {
        /// Backend name.
        backend: &'static str,
        /// The attribute it lacks.
        attribute: Attribute,
    },
    /// The backend exists but its cargo feature is off.
    #[error("backend `{backend}` is not compiled in (enable cargo feature `{feature}`)")]
    NotCompiled {
        /// Backend name.
        backend: &'static str,
        /// The feature that enables it.
        feature: &'static str,
    },
    /// No backend is known by that name.
    #[error("unknown backend `{0}`")]
    UnknownBackend(String),
    /// A setting is out of range.
    #[error("invalid settings: {0}")]
    InvalidSettings(String),
    /// The warm start has the wrong size or non-finite values.
    #[error("invalid warm start: {0}")]
    InvalidWarmStart(String),
    /// The backend refused the data during setup.
    #[error("backend `{backend}` setup failed: {reason}")]
    Setup {
        /// Backend name.
        backend: &'static str,
        /// What it said.
        reason: String,
    },
}

/// What a backend can solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capabilities {
    /// Attributes the backend accepts.
    pub supported: Attributes,
    /// Whether the objective must be convex.
    pub needs_convex_cost: bool,
}

/// A solver backend.
pub trait Solver: Send + Sync {
    /// The backend's name (`kkt`, `clarabel`, ...).
    fn name(&self) -> &'static str;

    /// What it can solve.
    fn capabilities(&self) -> Capabilities;

    /// Solves `problem`. Implementations call [`check_problem`] first.
    fn solve(
        &self,
        problem: &Problem,
        settings: &Settings,
        warm_start: Option<&WarmStart>,
    ) -> Result<Solution, SolveError>;
}

/// Validation every backend runs before solving: settings, problem data,
/// attributes against capabilities, convexity when required, warm start size.
pub fn check_problem(
    solver: &dyn Solver,
    problem: &Problem,
    settings: &Settings,
    warm_start: Option<&WarmStart>,
) -> Result<(), SolveError> {
    settings.validate()?;
    problem.validate()?;
    let caps = solver.capabilities();
    if let Some(attribute) = problem.attributes().first_missing(&caps.supported) {
        return Err(SolveError::Unsupported {
            backend: solver.name(),
            attribute,
        });
    }
    if caps.needs_convex_cost {
        problem.validate_convex_cost()?;
    }
    if let Some(w) = warm_start {
        if !w.x.is_empty() && w.x.len() != problem.num_vars() {
            return Err(SolveError::InvalidWarmStart(format!(
                "x has {} entries, problem has {} variables",
                w.x.len(),
                problem.num_vars()
            )));
        }
        if w.x.iter().any(|v| !v.is_finite()) {
            return Err(SolveError::InvalidWarmStart("x has a non-finite entry".into()));
        }
    }
    Ok(())
}
