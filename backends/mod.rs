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
//! capabilities contain every attribute of the problem and, when the line
//! names attributes it is chosen for, that the problem has one of them
//! (`sqp` and `bnb` are specialists: a local method and a tree search are
//! only worth it for the attributes that need them). A usable backend
//! there is the choice; one that is not compiled in is skipped, and if no
//! usable backend fits, the error is the first fitting backend's
//! [`SolveError::NotCompiled`]. When no backend fits at all, the first
//! specialist chosen for one of the problem's attributes is returned (its
//! solve then names the attribute it lacks, [`SolveError::Unsupported`]),
//! else the error is `Unsupported` from the first backend. With the order
//! `kkt, clarabel, osqp, bnb, sqp` this gives: equality-constrained QPs to
//! `kkt`; binaries, complementarity or indicators to `bnb`; non-convex
//! quadratic constraints to `sqp`; other convex problems to `clarabel`,
//! else `osqp` when they have no quadratic constraints.
//!
//! The declared capabilities of `sqp` and `bnb` are those over `clarabel`
//! (over `osqp`, `bnb` loses convex quadratic constraints, which its solve
//! then reports as unsupported).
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
//!    attributes in place of `ANY` for a specialist).
//!
//! Names, parsing, [`BackendId::ALL`], "not compiled in" errors, the
//! chooser and the conformance tests (`tests/conformance.rs`, which run on
//! every compiled line and skip by capability) follow from the line.
//! Optionally add a constant `BackendId::NAME` for callers, and a field to
//! [`BackendOptions`] when the backend has options.
use std::cmp::Ordering;
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::ir::{Attribute, Attributes, Problem};
use crate::solver::{Capabilities, Settings, Solution, SolveError, Solver, Status, WarmStart};

mod bnb;
#[cfg(feature = "clarabel")]
mod clarabel;
mod kkt;
mod options;
#[cfg(feature = "osqp")]
mod osqp;
mod sqp;

pub use bnb::{BnbOptions, BranchAndBound};
pub use options::{BackendOptions, ClarabelOptions, OsqpOptions};
pub use sqp::{Sqp, SqpOptions};

/// A registered backend, by name (`kkt`, `clarabel`, ...): one line of
/// `REGISTRY`, compiled in or not.
///
/// Serialised as its [`name`](BackendId::name):
///
/// ```
/// use modeplan::backends::BackendId;
/// assert_eq!(serde_json::to_string(&BackendId::Clarabel).unwrap(), "\"clarabel\"");
/// let b: BackendId = serde_json::from_str("\"bnb\"").unwrap();
/// assert_eq!(b, BackendId::Bnb);
/// assert!(serde_json::from_str::<BackendId>("\"nope\"").is_err());
/// ```
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct BackendId(&'static str);

#[allow(non_upper_case_globals)]
impl BackendId {
    /// Direct sparse `LDL'` of the KKT system for equality-constrained QPs (pure Rust, always compiled).
    pub const Kkt: BackendId = BackendId("kkt");
    /// Interior point for convex QPs and QCQPs (second-order cones), via the clarabel crate.
    pub const Clarabel: BackendId = BackendId("clarabel");
    /// ADMM for convex QPs, via the osqp crate (needs cmake).
    pub const Osqp: BackendId = BackendId("osqp");
    /// Sequential QP (trust region, l1 merit) for non-convex quadratic
    /// constraints, over the convex backend ([`convex_backend_id`]).
    pub const Sqp: BackendId = BackendId("sqp");
    /// Branch and bound over binaries, complementarity pairs and
    /// indicators, relaxations by the convex backend ([`convex_backend_id`]).
    pub const Bnb: BackendId = BackendId("bnb");

    /// Every registered backend, in the chooser's order of preference.
    pub const ALL: [BackendId; REGISTRY.len()] = {
        let mut out = [BackendId(""); REGISTRY.len()];
        let mut i = 0;
        while i < REGISTRY.len() {
            out[i] = REGISTRY[i].id;
            i += 1;
        }
        out
    };

    fn registration(self) -> &'static Registration {
        // Every `BackendId` comes from the table (its constructor is private
        // to this module and the constants are checked by a test).
        REGISTRY.iter().find(|r| r.id == self).unwrap_or(&REGISTRY[0])
    }

    fn position(self) -> usize {
        REGISTRY.iter().position(|r| r.id == self).unwrap_or(usize::MAX)
    }

    /// The backend's name as used on the command line.
    pub fn name(self) -> &'static str {
        self.0
    }

    /// The cargo feature that compiles it in (`None`: always compiled).
    pub fn feature(self) -> Option<&'static str> {
        self.registration().compiled.feature
    }

    /// Whether it is usable in this build (for `sqp` and `bnb`, which are
    /// always compiled: whether a convex backend is compiled in for them to call).
    pub fn is_compiled(self) -> bool {
        self.registration().usable()
    }

    /// What it declares it accepts (for `sqp` and `bnb`: over `clarabel`).
    pub fn capabilities(self) -> Capabilities {
        self.registration().capabilities
    }

    /// The attributes the chooser picks it for (empty: any problem it accepts).
    pub fn chosen_for(self) -> Attributes {
        self.registration().chosen_for
    }
}

impl fmt::Display for BackendId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Debug for BackendId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "BackendId({})", self.name())
    }
}

/// In the chooser's order of preference.
impl Ord for BackendId {
    fn cmp(&self, other: &Self) -> Ordering {
        self.position().cmp(&other.position())
    }
}

impl PartialOrd for BackendId {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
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

impl Serialize for BackendId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for BackendId {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}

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
/// backend (clarabel, then osqp).
pub fn convex_backend_id() -> Option<BackendId> {
    REGISTRY
        .iter()
        .find(|r| {
            !r.compiled.over_convex
                && r.compiled.build.is_some()
                && CONVEX_QP.is_subset(&r.capabilities.supported)
        })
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
        if attrs.is_subset(&r.capabilities.supported) {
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
        attribute: attrs
            .first_missing(&first.capabilities.supported)
            .unwrap_or(Attribute::QuadraticCost),
    })
}

/// Solves with the chosen backend, default settings and options.
pub fn solve(problem: &Problem) -> Result<Solution, SolveError> {
    SolveRequest::new(problem).solve()
}

/// What to do when a solve fails numerically.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Fallback {
    /// Return the result as it is.
    #[default]
    Never,
    /// When no backend was named, the chooser picked `kkt` (the direct
    /// solve of equality-only problems) and it returned
    /// [`Status::NumericalError`], re-solve with the convex backend
    /// ([`convex_backend_id`]) when one is compiled in.
    ConvexAfterKkt,
}

/// A solve: the problem, and optionally the backend (else [`choose`]),
/// settings, warm start, backend options and fallback policy.
///
/// ```
/// use modeplan::backends::{BackendId, BackendOptions, SolveRequest};
/// use modeplan::ir::Problem;
/// use modeplan::solver::{Settings, WarmStart};
/// let mut p = Problem::new();
/// let x = p.add_free_var();
/// p.add_squared_cost(x - 1.0, 1.0);
/// p.add_constraint((2.0 * x).eq(1.0));
/// let settings = Settings { eps_abs: 1e-9, ..Settings::default() };
/// let warm = WarmStart { x: vec![0.0], ..WarmStart::default() };
/// let sol = SolveRequest::new(&p)
///     .backend(BackendId::Kkt)
///     .settings(&settings)
///     .warm_start(&warm)
///     .options(&BackendOptions::default())
///     .solve()
///     .unwrap();
/// assert!((sol.value(x) - 0.5).abs() < 1e-12);
/// assert_eq!(sol.equality_rank(), Some(1));
/// ```
#[derive(Debug, Clone, Copy)]
pub struct SolveRequest<'a> {
    problem: &'a Problem,
    backend: Option<BackendId>,
    settings: Option<&'a Settings>,
    warm_start: Option<&'a WarmStart>,
    options: Option<&'a BackendOptions>,
    fallback: Fallback,
}

impl<'a> SolveRequest<'a> {
    /// A solve of `problem` with the chosen backend, default settings and
    /// options, no warm start and no fallback.
    pub fn new(problem: &'a Problem) -> Self {
        SolveRequest {
            problem,
            backend: None,
            settings: None,
            warm_start: None,
            options: None,
            fallback: Fallback::Never,
        }
    }

    /// The backend to use (`None`: the chooser's).
    pub fn backend(mut self, id: impl Into<Option<BackendId>>) -> Self {
        self.backend = id.into();
        self
    }

    /// Shared solver settings.
    pub fn settings(mut self, settings: &'a Settings) -> Self {
        self.settings = Some(settings);
        self
    }

    /// A starting point (`None`: none).
    pub fn warm_start(mut self, warm_start: impl Into<Option<&'a WarmStart>>) -> Self {
        self.warm_start = warm_start.into();
        self
    }

    /// Per-backend options.
    pub fn options(mut self, options: &'a BackendOptions) -> Self {
        self.options = Some(options);
        self
    }

    /// The fallback policy.
    pub fn fallback(mut self, fallback: Fallback) -> Self {
        self.fallback = fallback;
        self
    }

    /// The backend the solve uses: the named one, else the chooser's.
    pub fn backend_id(&self) -> Result<BackendId, SolveError> {
        match self.backend {
            Some(id) => Ok(id),
            None => choose(self.problem),
        }
    }

    /// Runs the solve.
    pub fn solve(&self) -> Result<Solution, SolveError> {
        let id = self.backend_id()?;
        let default_settings;
        let settings = match self.settings {
            Some(s) => s,
            None => {
                default_settings = Settings::default();
                &default_settings
            }
        };
        let default_options;
        let options = match self.options {
            Some(o) => o,
            None => {
                default_options = BackendOptions::default();
                &default_options
            }
        };
        let run = |id: BackendId| backend_with(id, options)?.solve(self.problem, settings, self.warm_start);
        let sol = run(id)?;
        if self.fallback == Fallback::ConvexAfterKkt
            && self.backend.is_none()
            && id == BackendId::Kkt
            && sol.status == Status::NumericalError
        {
            if let Some(convex) = convex_backend_id() {
                return run(convex);
            }
        }
        Ok(sol)
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{LinExpr, QuadExpr};

    #[test]
    fn constants_name_registered_lines_in_order() {
        let consts = [
            BackendId::Kkt,
            BackendId::Clarabel,
            BackendId::Osqp,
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
    /// QPs, bnb for discrete attributes, sqp for non-convex quadratic
    /// rows, clarabel then osqp (not for quadratic rows) otherwise.
    fn expected(p: &Problem) -> Result<BackendId, SolveError> {
        let a = p.attributes();
        let no_convex = |b: BackendId| SolveError::NotCompiled {
            backend: b.name(),
            feature: "clarabel",
        };
        if a.is_subset(&Attributes::of(&[QC, LE])) {
            return Ok(BackendId::Kkt);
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
            &[BackendId::Clarabel, BackendId::Osqp]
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
