//! The backend registry: which backends exist, which are compiled in, what
//! each accepts, and the chooser that picks one from a problem's attributes.
//!
//! Upper layers reach backends only through this module ([`solve`],
//! [`SolveRequest`], [`backend`], [`backend_with`], [`choose`]), never by
//! naming a backend's module.
//!
//! # The registry
//!
//! `REGISTRY` is one table with a line per backend, in the chooser's
//! order of preference. A line gives the backend's [`BackendId`], how it
//! is compiled in and built (`always(build)`; `gated!("feature", build)`
//! behind a cargo feature; `over_convex(build)` for a backend that calls
//! the convex backend; `build` is its constructor from
//! [`BackendOptions`]), the [`Capabilities`] it declares, and the
//! attributes it is *chosen for* (empty: any problem it accepts).
//! Everything else (names, parsing, [`BackendId::ALL`], "not compiled in"
//! errors, the chooser, the convex backend of `sqp` and `bnb`) is derived
//! from the table.
//!
//! # The chooser
//!
//! [`choose`] takes the first line, in table order, whose declared
//! capabilities accept the problem's attributes ([`Capabilities::accepts`]:
//! each is supported, and the cost is linear when the problem has one that
//! the line takes only with a linear cost) and, when the line
//! names attributes it is chosen for, that the problem has one of them
//! (`sqp` and `bnb` are specialists: a local method and a tree search are
//! only worth it for the attributes that need them). A usable backend
//! there is the choice; one that is not compiled in is skipped, and if no
//! usable backend fits, the error is the first fitting backend's
//! [`SolveError::NotCompiled`]. When no backend fits at all, the first
//! specialist chosen for one of the problem's attributes is returned (its
//! solve then names the attribute it lacks, [`SolveError::Unsupported`]),
//! else the error is `Unsupported` from the first backend. With the order
//! `kkt, clarabel, osqp, highs, bnb, sqp` this gives: equality-constrained
//! QPs to `kkt`; MILPs (binaries, a linear cost, linear rows and bounds) to
//! `highs` when it is compiled in; other problems with binaries,
//! complementarity or indicators to `bnb`; non-convex quadratic
//! constraints to `sqp`; other convex problems to `clarabel`, else `osqp`
//! when they have no quadratic constraints, else `highs`. Without `highs`
//! every choice is the one of the order `kkt, clarabel, osqp, bnb, sqp`.
//!
//! The declared capabilities of `sqp` and `bnb` are those over `clarabel`
//! (over `osqp` or `highs`, `bnb` loses convex quadratic constraints, which
//! its solve then reports as unsupported).
//!
//! # Adding a backend
//!
//! 1. Write `backends/NAME.rs`: a type implementing [`Solver`] whose
//!    `capabilities()` returns `BackendId::NAME.capabilities()` (or, over
//!    another backend, what it accepts over that one) and whose `solve`
//!    starts with [`crate::solver::check_problem`], and its constructor
//!    `pub(super) fn build(options: &BackendOptions) -> Result<Box<dyn Solver>, SolveError>`.
//!    Declare the file with the others: `mod NAME;` (`#[cfg(feature = "FEATURE")] mod NAME;`
//!    behind a cargo feature).
//! 2. Add its one line to `REGISTRY` at its place in the order of preference:
//!    `line(BackendId("NAME"), gated!("FEATURE", NAME::build), caps(&[QC, LE, ...], true), ANY),`
//!    (`always(NAME::build)` when it is always compiled, a set of
//!    attributes in place of `ANY` for a specialist,
//!    `linear_cost_only(caps(...), &[...])` for attributes it takes only
//!    with a linear cost).
//!
//! Names, parsing, [`BackendId::ALL`], "not compiled in" errors, the
//! chooser and the conformance tests (`tests/conformance.rs`, which run on
//! every compiled line and skip by capability) follow from the line.
//! Optionally add a constant `BackendId::NAME` for callers, and a field to
//! [`BackendOptions`] when the backend has options.
use crate::ir::{Attribute, Attributes, Problem};
use crate::solver::{Capabilities, SolveError, Solver};

mod bnb;
#[cfg(feature = "clarabel")]
mod clarabel;
#[cfg(feature = "highs")]
mod highs;
mod id;
mod kkt;
mod options;
#[cfg(feature = "osqp")]
mod osqp;
mod request;
mod sqp;

pub use bnb::{BnbOptions, BranchAndBound};
pub use id::BackendId;
pub use options::{BackendOptions, ClarabelOptions, HighsOptions, OsqpOptions};
pub use request::{solve, Fallback, SolveRequest};
pub use sqp::{Sqp, SqpOptions};

/// A backend's constructor from its options.
type Build = fn(&BackendOptions) -> Result<Box<dyn Solver>, SolveError>;

/// How a backend is compiled in and built.
#[derive(Clone, Copy)]
struct Compiled {
    /// The cargo feature that compiles it in (`None`: always compiled).
    feature: Option<&'static str>,
    /// Its constructor (`None`: not compiled in).
    build: Option<Build>,
    /// Whether it runs over the convex backend (usable only with one).
    over_convex: bool,
}

/// Always compiled.
const fn always(build: Build) -> Compiled {
    Compiled {
        feature: None,
        build: Some(build),
        over_convex: false,
    }
}

/// Always compiled, runs over the convex backend ([`convex_backend_id`]).
const fn over_convex(build: Build) -> Compiled {
    Compiled {
        feature: None,
        build: Some(build),
        over_convex: true,
    }
}

/// Compiled in by a cargo feature: `gated!("feature", module::build)`.
macro_rules! gated {
    ($feature:literal, $build:path) => {{
        #[cfg(feature = $feature)]
        let build: Option<Build> = Some($build);
        #[cfg(not(feature = $feature))]
        let build: Option<Build> = None;
        Compiled {
            feature: Some($feature),
            build,
            over_convex: false,
        }
    }};
}

/// One line of the registry.
#[derive(Clone, Copy)]
struct Registration {
    id: BackendId,
    compiled: Compiled,
    /// What it accepts (for lines over the convex backend: over clarabel).
    capabilities: Capabilities,
    /// The chooser picks it only for problems with one of these (empty: any).
    chosen_for: Attributes,
}

impl Registration {
    fn usable(&self) -> bool {
        self.compiled.build.is_some() && (!self.compiled.over_convex || convex_backend_id().is_some())
    }

    /// Why it is not usable.
    fn not_compiled(&self) -> SolveError {
        SolveError::NotCompiled {
            backend: self.id.name(),
            feature: match self.compiled.feature {
                Some(f) => f,
                None => CONVEX_FEATURE,
            },
        }
    }

    fn build(&self, options: &BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
        match self.compiled.build {
            Some(build) if self.usable() => build(options),
            _ => Err(self.not_compiled()),
        }
    }
}

const fn line(
    id: BackendId,
    compiled: Compiled,
    capabilities: Capabilities,
    chosen_for: Attributes,
) -> Registration {
    Registration {
        id,
        compiled,
        capabilities,
        chosen_for,
    }
}

const fn caps(supported: &[Attribute], needs_convex_cost: bool) -> Capabilities {
    Capabilities {
        supported: Attributes::of(supported),
        needs_convex_cost,
        linear_cost_only: Attributes::empty(),
    }
}

/// `caps` with attributes taken only with a linear cost
/// ([`Capabilities::linear_cost_only`]).
const fn linear_cost_only(c: Capabilities, only: &[Attribute]) -> Capabilities {
    Capabilities {
        linear_cost_only: Attributes::of(only),
        ..c
    }
}

const ANY: Attributes = Attributes::empty();

use Attribute::{
    BinaryVariables as BIN, Complementarity as COMP, ConvexQuadraticConstraints as CQC, Indicators as IND,
    LinearEqualities as LE, LinearInequalities as LI, NonconvexQuadraticConstraints as NCQC,
    QuadraticCost as QC, VariableBounds as VB,
};

/// Every backend, in the chooser's order of preference (see the module
/// docs): id, how it is compiled in and built, what it accepts (and
/// whether it needs a convex cost), what the chooser picks it for.
#[rustfmt::skip]
const REGISTRY: &[Registration] = &[
    line(BackendId::Kkt,      always(kkt::build),                  caps(&[QC, LE], true),                              ANY),
    line(BackendId::Clarabel, gated!("clarabel", clarabel::build), caps(&[QC, LE, LI, VB, CQC], true),                 ANY),
    line(BackendId::Osqp,     gated!("osqp", osqp::build),         caps(&[QC, LE, LI, VB], true),                      ANY),
    line(BackendId::Highs,    gated!("highs", highs::build),       linear_cost_only(caps(&[QC, LE, LI, VB, BIN], true), &[BIN]), ANY),
    line(BackendId::Bnb,      over_convex(bnb::build),             caps(&[QC, LE, LI, VB, CQC, BIN, COMP, IND], true), Attributes::of(&[BIN, COMP, IND])),
    line(BackendId::Sqp,      over_convex(sqp::build),             caps(&[QC, LE, LI, VB, CQC, NCQC], false),          Attributes::of(&[NCQC])),
];

/// An instance of a backend with default options, or "not compiled in".
pub fn backend(id: BackendId) -> Result<Box<dyn Solver>, SolveError> {
    id.registration().build(&BackendOptions::default())
}

/// An instance of a backend with the given options (all of which are
/// checked, [`BackendOptions::validate`]), or a typed error.
pub fn backend_with(id: BackendId, options: &BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
    options.validate()?;
    id.registration().build(options)
}

/// The convex backend that `sqp` and `bnb` call, or a typed error naming
/// the feature that would provide one.
fn convex_inner(outer: BackendId, options: &BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
    match convex_backend_id() {
        Some(id) => id.registration().build(options),
        None => Err(outer.registration().not_compiled()),
    }
}

/// The feature that provides a convex backend (named in errors).
const CONVEX_FEATURE: &str = "clarabel";

/// What a convex QP backend accepts.
const CONVEX_QP: Attributes = Attributes::of(&[QC, LE, LI, VB]);

/// The best convex QP backend compiled in (for inequality-constrained
/// convex subproblems): the first compiled line of the registry that
/// accepts every convex QP and does not itself run over the convex
/// backend (clarabel, then osqp, then highs).
pub fn convex_backend_id() -> Option<BackendId> {
    REGISTRY
        .iter()
        .find(|r| !r.compiled.over_convex && r.compiled.build.is_some() && r.capabilities.accepts(&CONVEX_QP))
        .map(|r| r.id)
}

/// Picks a backend from the problem's attributes: the first usable line of
/// the registry that fits (see the module docs for the rule and the
/// resulting choices).
pub fn choose(problem: &Problem) -> Result<BackendId, SolveError> {
    let attrs = problem.attributes();
    let wanted = |r: &Registration| r.chosen_for == ANY || attrs.intersects(&r.chosen_for);
    let mut missing: Option<&Registration> = None;
    for r in REGISTRY.iter().filter(|r| wanted(r)) {
        if r.capabilities.accepts(&attrs) {
            if r.usable() {
                return Ok(r.id);
            }
            missing = missing.or(Some(r));
        }
    }
    if let Some(r) = missing {
        return Err(r.not_compiled());
    }
    if let Some(r) = REGISTRY
        .iter()
        .find(|r| r.chosen_for != ANY && attrs.intersects(&r.chosen_for))
    {
        return if r.usable() {
            Ok(r.id)
        } else {
            Err(r.not_compiled())
        };
    }
    let first = &REGISTRY[0];
    Err(SolveError::Unsupported {
        backend: first.id.name(),
        attribute: first
            .capabilities
            .first_missing(&attrs)
            .unwrap_or(Attribute::QuadraticCost),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{LinExpr, QuadExpr};
    use crate::solver::{Settings, Status};

    #[test]
    fn constants_name_registered_lines_in_order() {
        let consts = [
            BackendId::Kkt,
            BackendId::Clarabel,
            BackendId::Osqp,
            BackendId::Highs,
            BackendId::Bnb,
            BackendId::Sqp,
        ];
        assert_eq!(consts, BackendId::ALL);
        for (i, id) in BackendId::ALL.into_iter().enumerate() {
            assert_eq!(id.position(), i);
            assert_eq!(id.name().parse::<BackendId>().unwrap(), id);
        }
        assert!(BackendId::Kkt < BackendId::Sqp && BackendId::Bnb < BackendId::Sqp);
        assert!(matches!(
            "nope".parse::<BackendId>(),
            Err(SolveError::UnknownBackend(_))
        ));
    }

    #[test]
    fn instances_report_the_declared_capabilities() {
        for id in BackendId::ALL {
            let Ok(b) = backend(id) else {
                assert!(!id.is_compiled(), "{id}");
                continue;
            };
            assert!(id.is_compiled(), "{id}");
            assert_eq!(b.name(), id.name());
            // `bnb` over osqp accepts less than declared (no quadratic rows).
            if id == BackendId::Bnb && convex_backend_id() != Some(BackendId::Clarabel) {
                assert!(b.capabilities().supported.is_subset(&id.capabilities().supported));
                continue;
            }
            assert_eq!(b.capabilities(), id.capabilities(), "{id}");
        }
    }

    fn problem(build: impl Fn(&mut Problem)) -> Problem {
        let mut p = Problem::new();
        let x = p.add_free_var();
        p.add_squared_cost(x - 1.0, 1.0);
        build(&mut p);
        p
    }

    /// The choices of the rule the registry replaces: kkt for equality
    /// QPs, highs (when compiled in, else bnb) for MILPs, bnb for other discrete
    /// attributes, sqp for non-convex quadratic rows, clarabel then osqp
    /// (not for quadratic rows) then highs (likewise) otherwise.
    fn expected(p: &Problem) -> Result<BackendId, SolveError> {
        let a = p.attributes();
        let no_convex = |b: BackendId| SolveError::NotCompiled {
            backend: b.name(),
            feature: "clarabel",
        };
        if a.is_subset(&Attributes::of(&[QC, LE])) {
            return Ok(BackendId::Kkt);
        }
        if a.contains(BIN) && a.is_subset(&Attributes::of(&[LE, LI, VB, BIN])) {
            // A MILP: highs, else bnb; with neither usable, the refusal
            // names highs (the first line that takes it).
            if BackendId::Highs.is_compiled() {
                return Ok(BackendId::Highs);
            }
            return convex_backend_id()
                .map(|_| BackendId::Bnb)
                .ok_or(SolveError::NotCompiled {
                    backend: "highs",
                    feature: "highs",
                });
        }
        if [BIN, COMP, IND].iter().any(|x| a.contains(*x)) {
            return convex_backend_id()
                .map(|_| BackendId::Bnb)
                .ok_or(no_convex(BackendId::Bnb));
        }
        if a.contains(NCQC) {
            return convex_backend_id()
                .map(|_| BackendId::Sqp)
                .ok_or(no_convex(BackendId::Sqp));
        }
        let candidates: &[BackendId] = if a.contains(CQC) {
            &[BackendId::Clarabel]
        } else {
            &[BackendId::Clarabel, BackendId::Osqp, BackendId::Highs]
        };
        candidates
            .iter()
            .copied()
            .find(|b| b.is_compiled())
            .ok_or(no_convex(BackendId::Clarabel))
    }

    #[test]
    fn chooser_matches_the_rule_on_every_attribute_combination() {
        let mut seen = 0;
        for mask in 0u32..(1 << Attribute::ALL.len()) {
            let has = |a: Attribute| (mask >> (a as u32)) & 1 == 1;
            let mut p = Problem::new();
            let y = p.add_free_var();
            if has(QC) {
                p.add_squared_cost(y - 1.0, 1.0);
            }
            if has(LE) {
                p.add_constraint(LinExpr::from(y).eq(0.0));
            }
            if has(LI) {
                p.add_constraint(LinExpr::from(y).le(1.0));
            }
            if has(VB) {
                p.add_var("b", 0.0, 1.0);
            }
            if has(CQC) {
                p.add_quadratic_constraint(y * y, 1.0);
            }
            if has(NCQC) {
                p.add_quadratic_constraint(-(y * y), -1.0);
            }
            if has(BIN) {
                p.add_binary("z");
            }
            if has(COMP) {
                p.add_complementarity(y, 1.0 - y);
            }
            if has(IND) {
                let z = p.add_binary("w");
                p.add_indicator(z, true, LinExpr::from(y).le(0.5));
            }
            // An indicator brings its binary along: skip the masks a
            // problem cannot have exactly.
            let a = p.attributes();
            if Attribute::ALL.iter().any(|x| a.contains(*x) != has(*x)) {
                continue;
            }
            seen += 1;
            assert_eq!(choose(&p), expected(&p), "attributes {a}");
        }
        assert_eq!(seen, 3 << 7, "every mask but indicators without binaries");
    }

    #[test]
    fn discrete_and_nonconvex_together_go_to_bnb_which_names_what_it_lacks() {
        if convex_backend_id().is_none() {
            return;
        }
        let mut p = problem(|_| {});
        let x = p.var(0).unwrap();
        p.add_binary("z");
        let mut q = QuadExpr::new();
        q.add_quad(x, x, -1.0);
        p.add_quadratic_constraint(&q, -1.0);
        assert_eq!(choose(&p).unwrap(), BackendId::Bnb);
        let e = solve(&p).unwrap_err();
        assert!(matches!(
            e,
            SolveError::Unsupported {
                backend: "bnb",
                attribute: Attribute::NonconvexQuadraticConstraints
            }
        ));
    }

    #[test]
    fn fallback_only_when_asked_and_nothing_was_named() {
        // A plain equality QP: kkt solves it, no fallback needed.
        let p = problem(|p| {
            let x = p.var(0).unwrap();
            p.add_constraint(LinExpr::from(x).eq(0.5));
        });
        let s = SolveRequest::new(&p)
            .fallback(Fallback::ConvexAfterKkt)
            .solve()
            .unwrap();
        assert_eq!(s.backend, "kkt");
        assert_eq!(s.status, Status::Optimal);
        // A kkt solve capped before its factorisation is not a numerical
        // error: the policy leaves it alone.
        let tiny = Settings {
            time_limit: Some(std::time::Duration::ZERO),
            ..Settings::default()
        };
        let s = SolveRequest::new(&p)
            .settings(&tiny)
            .fallback(Fallback::ConvexAfterKkt)
            .solve()
            .unwrap();
        assert_eq!((s.backend, s.status), ("kkt", Status::TimeLimit));
    }

    #[test]
    fn the_fallback_resolves_a_kkt_numerical_error_with_the_convex_backend() {
        // Full-rank rows with multipliers ~1e11 (a fuzzing find): the
        // refinement stalls and kkt reports a numerical error.
        let mut p = Problem::new();
        let v = p.add_free_vars(3);
        p.add_objective(214.6875 * (v[1] * v[1]));
        p.add_constraint((127.0 * v[0] + 0.25 * v[1]).eq(127.0));
        p.add_constraint((0.25 * v[0]).eq(127.0));
        assert_eq!(choose(&p).unwrap(), BackendId::Kkt);
        let plain = SolveRequest::new(&p).solve().unwrap();
        assert_eq!((plain.backend, plain.status), ("kkt", Status::NumericalError));
        // A named backend is never replaced.
        let named = SolveRequest::new(&p)
            .backend(BackendId::Kkt)
            .fallback(Fallback::ConvexAfterKkt)
            .solve()
            .unwrap();
        assert_eq!((named.backend, named.status), ("kkt", Status::NumericalError));
        let retried = SolveRequest::new(&p)
            .fallback(Fallback::ConvexAfterKkt)
            .solve()
            .unwrap();
        match convex_backend_id() {
            Some(id) => {
                assert_eq!(retried.backend, id.name());
                assert!(retried.is_solved(), "{}", retried.status);
                assert!((retried.value(v[0]) - 508.0).abs() < 1e-6, "{:?}", retried.x);
            }
            None => assert_eq!((retried.backend, retried.status), ("kkt", Status::NumericalError)),
        }
    }

    #[test]
    fn options_reach_the_backends() {
        let p = problem(|p| {
            let x = p.var(0).unwrap();
            p.add_constraint(LinExpr::from(x).eq(0.5));
        });
        let bad = BackendOptions {
            kkt: crate::linalg::KktSettings {
                mu_rel: f64::NAN,
                ..Default::default()
            },
            ..BackendOptions::default()
        };
        let e = SolveRequest::new(&p).options(&bad).solve().unwrap_err();
        assert!(
            matches!(e, SolveError::InvalidSettings(ref m) if m.starts_with("kkt")),
            "{e}"
        );
        if convex_backend_id().is_none() {
            return;
        }
        // min (x - 0.3)^2 + (y - 0.6)^2 over binaries: the tree needs
        // more than one node, so a limit of one stops it.
        let mut p = Problem::new();
        let x = p.add_binary("x");
        let y = p.add_binary("y");
        p.add_squared_cost(x - 0.3, 1.0);
        p.add_squared_cost(y - 0.6, 1.0);
        p.add_constraint((x + y).le(1.5));
        let full = SolveRequest::new(&p).solve().unwrap();
        assert_eq!(full.status, Status::Optimal);
        assert!(full.iterations > 1);
        let one = BackendOptions {
            bnb: BnbOptions {
                node_limit: 1,
                ..BnbOptions::default()
            },
            ..BackendOptions::default()
        };
        let limited = SolveRequest::new(&p).options(&one).solve().unwrap();
        assert_eq!((limited.status, limited.iterations), (Status::NodeLimit, 1));
        assert!(limited.bound().is_some());
    }
}
