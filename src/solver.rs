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

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::ir::{Attribute, Attributes, Expression, IrError, Problem, VarId};

/// Solver settings shared by every backend. Backend-specific options live
/// in [`crate::backends::BackendOptions`].
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Absolute feasibility / optimality tolerance.
    pub eps_abs: f64,
    /// Relative tolerance.
    pub eps_rel: f64,
    /// Iteration limit (interior-point, ADMM or SQP iterations; B&B nodes
    /// use `BnbOptions::node_limit`). `None`: the backend's own default (see
    /// [`Settings::max_iter_or`]).
    pub max_iter: Option<usize>,
    /// Wall-clock limit for one solve.
    pub time_limit: Option<Duration>,
    /// Print backend progress to stderr.
    pub verbose: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            eps_abs: 1e-8,
            eps_rel: 1e-8,
            max_iter: None,
            time_limit: None,
            verbose: false,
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
        Ok(())
    }
}

/// The outcome of a solve.
///
/// Serialised as the strings of [`Status::as_str`]:
///
/// ```
/// use modeplan::solver::Status;
/// assert_eq!(serde_json::to_string(&Status::AlmostOptimal).unwrap(), "\"almost_optimal\"");
/// let s: Status = serde_json::from_str("\"node_limit\"").unwrap();
/// assert_eq!(s, Status::NodeLimit);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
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
    /// Every status, in declaration order.
    pub const ALL: [Status; 8] = [
        Status::Optimal,
        Status::AlmostOptimal,
        Status::PrimalInfeasible,
        Status::DualInfeasible,
        Status::IterationLimit,
        Status::TimeLimit,
        Status::NodeLimit,
        Status::NumericalError,
    ];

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
    /// What only some backends report (see [`Solution::bound`],
    /// [`Solution::equality_rank`]).
    pub details: SolutionDetails,
}

/// Backend-specific results of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub enum SolutionDetails {
    /// Nothing beyond the common fields.
    #[default]
    None,
    /// The direct KKT solve (`kkt`, and the active-set systems of [`crate::diff`]).
    Kkt {
        /// Rank found for the equality constraints.
        equality_rank: usize,
    },
    /// Branch and bound (`bnb`).
    BranchAndBound {
        /// Best proven lower bound on the objective, when known.
        bound: Option<f64>,
        /// Relaxations solved (the same as `Solution::iterations`).
        nodes: usize,
        /// `objective - bound` when both are known (at most the gap
        /// requested in `BnbOptions` for `Optimal`).
        gap: Option<f64>,
    },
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
            details: SolutionDetails::None,
        }
    }

    /// True when the solve reached (almost) optimality.
    pub fn is_solved(&self) -> bool {
        self.status.is_solved()
    }

    /// Best proven lower bound on the objective (branch and bound), when known.
    pub fn bound(&self) -> Option<f64> {
        match self.details {
            SolutionDetails::BranchAndBound { bound, .. } => bound,
            _ => None,
        }
    }

    /// Rank found for the equality constraints (the `kkt` backend).
    pub fn equality_rank(&self) -> Option<usize> {
        match self.details {
            SolutionDetails::Kkt { equality_rank } => Some(equality_rank),
            _ => None,
        }
    }

    /// The value of variable `v` in `x` (`NaN` when `x` has no such entry,
    /// e.g. for an infeasible problem).
    ///
    /// ```
    /// use modeplan::ir::Problem;
    /// let mut p = Problem::new();
    /// let x = p.add_free_var();
    /// let y = p.add_free_var();
    /// p.add_squared_cost(x - 1.0, 1.0);
    /// p.add_squared_cost(y + 2.0, 1.0);
    /// let s = modeplan::backends::solve(&p).unwrap();
    /// assert!((s.value(x) - 1.0).abs() < 1e-9 && (s.value(y) + 2.0).abs() < 1e-9);
    /// // expressions are evaluated at the solution with `eval`
    /// assert!((s.eval(&(x + y)) + 1.0).abs() < 1e-9);
    /// assert!((s.eval(&(x * y)) + 2.0).abs() < 1e-9);
    /// ```
    pub fn value(&self, v: VarId) -> f64 {
        self.x.get(v.index()).copied().unwrap_or(f64::NAN)
    }

    /// The value of a variable, linear or quadratic expression at `x`
    /// (`NaN` when `x` lacks one of its variables).
    pub fn eval<E: Expression + ?Sized>(&self, e: &E) -> f64 {
        e.eval_at(&self.x)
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
    /// Attributes of `supported` that the backend accepts only with a
    /// linear objective (no [`Attribute::QuadraticCost`]): HiGHS solves
    /// MILPs but not MIQPs. Empty for most backends.
    pub linear_cost_only: Attributes,
}

impl Capabilities {
    /// The first attribute of `attributes` that keeps the backend from
    /// taking a problem with them: the first one outside `supported`, else
    /// the quadratic cost when it comes with an attribute of
    /// `linear_cost_only`; `None` when the backend takes them.
    ///
    /// ```
    /// use modeplan::ir::{Attribute, Attributes};
    /// use modeplan::solver::Capabilities;
    /// use Attribute::{BinaryVariables as BIN, LinearInequalities as LI, QuadraticCost as QC};
    /// let caps = Capabilities {
    ///     supported: Attributes::of(&[QC, LI, BIN]),
    ///     needs_convex_cost: true,
    ///     linear_cost_only: Attributes::of(&[BIN]),
    /// };
    /// assert_eq!(caps.first_missing(&Attributes::of(&[LI, BIN])), None); // a MILP
    /// assert_eq!(caps.first_missing(&Attributes::of(&[QC, LI])), None); // a QP
    /// assert_eq!(caps.first_missing(&Attributes::of(&[QC, BIN])), Some(QC)); // a MIQP
    /// ```
    pub fn first_missing(&self, attributes: &Attributes) -> Option<Attribute> {
        attributes.first_missing(&self.supported).or_else(|| {
            (attributes.contains(Attribute::QuadraticCost) && attributes.intersects(&self.linear_cost_only))
                .then_some(Attribute::QuadraticCost)
        })
    }

    /// Whether the backend takes a problem with these attributes.
    pub fn accepts(&self, attributes: &Attributes) -> bool {
        self.first_missing(attributes).is_none()
    }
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

/// For backends that branch on binaries (or hand them to a MIP solver):
/// every binary's bounds lie within `[0, 1]`, else a setup error of `backend`.
pub fn check_binary_bounds(problem: &Problem, backend: &'static str) -> Result<(), SolveError> {
    match problem
        .vars()
        .iter()
        .find(|v| v.kind == crate::ir::VarKind::Binary && !(v.lower >= 0.0 && v.upper <= 1.0))
    {
        Some(v) => Err(SolveError::Setup {
            backend,
            reason: format!(
                "binary variable with bounds [{}, {}] (must lie within [0, 1])",
                v.lower, v.upper
            ),
        }),
        None => Ok(()),
    }
}

/// Validation every backend runs before solving: settings, problem data,
/// attributes against capabilities ([`Capabilities::first_missing`]),
/// convexity when required, warm start size.
pub fn check_problem(
    solver: &dyn Solver,
    problem: &Problem,
    settings: &Settings,
    warm_start: Option<&WarmStart>,
) -> Result<(), SolveError> {
    settings.validate()?;
    problem.validate()?;
    let caps = solver.capabilities();
    if let Some(attribute) = caps.first_missing(&problem.attributes()) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_serialise_as_their_names() {
        for s in Status::ALL {
            let text = serde_json::to_string(&s).unwrap();
            assert_eq!(text, format!("\"{}\"", s.as_str()));
            assert_eq!(serde_json::from_str::<Status>(&text).unwrap(), s);
        }
        assert!(serde_json::from_str::<Status>("\"Optimal\"").is_err());
    }

    #[test]
    fn details_accessors() {
        let mut s = Solution::empty(Status::Optimal, "test");
        assert_eq!((s.bound(), s.equality_rank()), (None, None));
        s.details = SolutionDetails::Kkt { equality_rank: 3 };
        assert_eq!((s.bound(), s.equality_rank()), (None, Some(3)));
        s.details = SolutionDetails::BranchAndBound {
            bound: Some(1.5),
            nodes: 7,
            gap: Some(0.25),
        };
        assert_eq!((s.bound(), s.equality_rank()), (Some(1.5), None));
    }

    #[test]
    fn values_outside_x_are_nan() {
        let mut p = Problem::new();
        let x = p.add_free_var();
        let y = p.add_free_var();
        let mut s = Solution::empty(Status::PrimalInfeasible, "test");
        assert!(s.value(x).is_nan() && s.eval(&(x + y)).is_nan());
        s.x = vec![2.0, 3.0];
        assert_eq!((s.value(y), s.eval(&(x * y - 1.0)), s.eval(&x)), (3.0, 5.0, 2.0));
    }
}
