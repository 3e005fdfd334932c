//! A solve through the registry: [`SolveRequest`] and its [`Fallback`] policy.
use super::{backend_with, choose, convex_backend_id, BackendId, BackendOptions};
use crate::ir::Problem;
use crate::solver::{Settings, Solution, SolveError, Solver, Status, WarmStart};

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
