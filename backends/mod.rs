//! The backend registry: which backends exist, which are compiled in, and
//! the chooser that picks one from a problem's attributes.
//!
//! Upper layers reach backends only through this module ([`solve`],
//! [`solve_with`], [`backend`], [`choose`]), never by naming a backend's
//! module.
use std::fmt;
use std::str::FromStr;

use crate::ir::{Attribute, Problem};
use crate::solver::{Settings, Solution, SolveError, Solver, WarmStart};

mod bnb;
#[cfg(feature = "clarabel")]
mod clarabel;
#[cfg(feature = "osqp")]
mod osqp;
mod sqp;

pub use bnb::{BnbOptions, BranchAndBound};
pub use sqp::{Sqp, SqpOptions};

/// Every backend modeplan knows, compiled in or not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum BackendId {
    /// Interior point for convex QPs and QCQPs (second-order cones), via the clarabel crate.
    Clarabel,
    /// ADMM for convex QPs, via the osqp crate (needs cmake).
    Osqp,
    /// Sequential QP (trust region, l1 merit) for non-convex quadratic
    /// constraints, over the convex backend ([`convex_backend_id`]).
    Sqp,
    /// Branch and bound over binaries, complementarity pairs and
    /// indicators, relaxations by the convex backend ([`convex_backend_id`]).
    Bnb,
}

impl BackendId {
    /// Every backend, in the chooser's order of preference.
    pub const ALL: [BackendId; 4] = [
        BackendId::Clarabel,
        BackendId::Osqp,
        BackendId::Sqp,
        BackendId::Bnb,
    ];

    /// The backend's name as used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BackendId::Clarabel => "clarabel",
            BackendId::Osqp => "osqp",
            BackendId::Sqp => "sqp",
            BackendId::Bnb => "bnb",
        }
    }

    /// The cargo feature that compiles it in (`None`: always compiled).
    pub fn feature(self) -> Option<&'static str> {
        match self {
            BackendId::Clarabel => Some("clarabel"),
            BackendId::Osqp => Some("osqp"),
            BackendId::Sqp | BackendId::Bnb => None,
        }
    }

    /// Whether it is usable in this build (for `sqp` and `bnb`, which are
    /// always compiled: whether a convex backend is compiled in for them to call).
    pub fn is_compiled(self) -> bool {
        match self {
            BackendId::Clarabel => cfg!(feature = "clarabel"),
            BackendId::Osqp => cfg!(feature = "osqp"),
            BackendId::Sqp | BackendId::Bnb => convex_backend_id().is_some(),
        }
    }
}

impl fmt::Display for BackendId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for BackendId {
    type Err = SolveError;
    fn from_str(s: &str) -> Result<Self, SolveError> {
        BackendId::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| SolveError::UnknownBackend(s.to_string()))
    }
}

fn not_compiled(id: BackendId) -> SolveError {
    SolveError::NotCompiled {
        backend: id.name(),
        feature: id.feature().unwrap_or("default"),
    }
}

/// An instance of a backend, or "not compiled in".
pub fn backend(id: BackendId) -> Result<Box<dyn Solver>, SolveError> {
    match id {
        #[cfg(feature = "clarabel")]
        BackendId::Clarabel => Ok(Box::new(clarabel::ClarabelSolver)),
        #[cfg(feature = "osqp")]
        BackendId::Osqp => Ok(Box::new(osqp::OsqpSolver)),
        BackendId::Sqp => Ok(Box::new(Sqp::new(convex_inner(id)?))),
        BackendId::Bnb => Ok(Box::new(BranchAndBound::new(convex_inner(id)?))),
        #[allow(unreachable_patterns)]
        other => Err(not_compiled(other)),
    }
}

/// The convex backend that `sqp` and `bnb` call, or a typed error naming
/// the feature that would provide one.
fn convex_inner(outer: BackendId) -> Result<Box<dyn Solver>, SolveError> {
    match convex_backend_id() {
        Some(id) => backend(id),
        None => Err(no_convex_backend(outer)),
    }
}

fn no_convex_backend(outer: BackendId) -> SolveError {
    SolveError::NotCompiled {
        backend: outer.name(),
        feature: "clarabel",
    }
}

/// The best convex QP backend compiled in (for inequality-constrained
/// convex subproblems), in the order clarabel, osqp.
pub fn convex_backend_id() -> Option<BackendId> {
    [BackendId::Clarabel, BackendId::Osqp]
        .into_iter()
        .find(|b| b.is_compiled())
}

/// Picks a backend from the problem's attributes: binaries,
/// complementarity or indicators go to `bnb`; non-convex quadratic
/// constraints to `sqp`; convex problems to clarabel (else osqp when it
/// has no quadratic constraints).
pub fn choose(problem: &Problem) -> Result<BackendId, SolveError> {
    let attrs = problem.attributes();
    let discrete = [
        Attribute::BinaryVariables,
        Attribute::Complementarity,
        Attribute::Indicators,
    ];
    if discrete.iter().any(|a| attrs.contains(*a)) {
        return match convex_backend_id() {
            Some(_) => Ok(BackendId::Bnb),
            None => Err(no_convex_backend(BackendId::Bnb)),
        };
    }
    if attrs.contains(Attribute::NonconvexQuadraticConstraints) {
        return match convex_backend_id() {
            Some(_) => Ok(BackendId::Sqp),
            None => Err(no_convex_backend(BackendId::Sqp)),
        };
    }
    let candidates: &[BackendId] = if attrs.contains(Attribute::ConvexQuadraticConstraints) {
        &[BackendId::Clarabel]
    } else {
        &[BackendId::Clarabel, BackendId::Osqp]
    };
    candidates
        .iter()
        .copied()
        .find(|b| b.is_compiled())
        .ok_or_else(|| not_compiled(candidates[0]))
}

/// Solves with the chosen backend and default settings.
pub fn solve(problem: &Problem) -> Result<Solution, SolveError> {
    let id = choose(problem)?;
    solve_with(id, problem, &Settings::default(), None)
}

/// Solves with a named backend.
pub fn solve_with(
    id: BackendId,
    problem: &Problem,
    settings: &Settings,
    warm_start: Option<&WarmStart>,
) -> Result<Solution, SolveError> {
    backend(id)?.solve(problem, settings, warm_start)
}

impl Solver for Box<dyn Solver> {
    fn name(&self) -> &'static str {
        self.as_ref().name()
    }
    fn capabilities(&self) -> crate::solver::Capabilities {
        self.as_ref().capabilities()
    }
    fn solve(
        &self,
        problem: &Problem,
        settings: &Settings,
        warm_start: Option<&WarmStart>,
    ) -> Result<Solution, SolveError> {
        self.as_ref().solve(problem, settings, warm_start)
    }
}
