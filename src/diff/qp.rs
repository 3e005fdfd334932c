//! [`DiffQp`]: a solved convex QP that keeps the factorisation of its
//! reduced KKT system for derivatives.
use crate::backends::{self, BackendId};
use crate::ir::{Attribute, Attributes, CscMatrix, Problem};
use crate::linalg::eqp::{inf_norm, solve_eqp, Eqp};
use crate::linalg::{DenseKkt, KktSettings, KktSolve, KktSystem, LinalgError};
use crate::solver::{Duals, Settings, Solution, SolutionDetails, Status};

use super::DiffError;

/// Which side of a constraint is active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    /// An equality row (`l = u`).
    Equality,
    /// The upper side `a'x = u` (or `x_v = u_v`).
    Upper,
    /// The lower side `a'x = l` (or `x_v = l_v`).
    Lower,
}

/// Settings of the differentiation layer.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffSettings {
    /// Settings of the forward solve.
    pub solver: Settings,
    /// Regularisation of the KKT factorisation.
    pub kkt: KktSettings,
    /// Backend for problems with inequalities (`None`: the registry's convex backend).
    pub backend: Option<BackendId>,
    /// Relative multiplier threshold of the active set rule (module docs).
    pub active_tol: f64,
    /// Relative tolerance of the polishing checks (module docs).
    pub polish_tol: f64,
    /// Largest number of active-set changes tried over the KKT
    /// factorisation before handing a problem with inequalities to the
    /// backend (0: go to the backend directly).
    pub active_set_iter: usize,
    /// When the dense active-set path is tried first (module docs).
    pub dense: DenseMode,
}

/// When [`DiffQp::solve`] tries the dense path (module docs of [`crate::diff`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DenseMode {
    /// For problems that are dense enough ([`crate::diff::DENSE_FILL`]) and
    /// of moderate size ([`crate::diff::DENSE_MIN_N`] to
    /// [`crate::diff::DENSE_MAX_N`] variables).
    #[default]
    Auto,
    /// For every problem with at most [`crate::diff::DENSE_MAX_N`] variables.
    Always,
    /// Never: the sparse paths only.
    Never,
}

impl Default for DiffSettings {
    fn default() -> Self {
        DiffSettings {
            solver: Settings::default(),
            kkt: KktSettings::default(),
            backend: None,
            active_tol: 1e-9,
            polish_tol: 1e-7,
            active_set_iter: 30,
            dense: DenseMode::Auto,
        }
    }
}

/// One row of the reduced (active-set) system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Active {
    /// Linear row `index`, on `side`.
    Row(usize, Side),
    /// Bound of variable `var`, on `side`.
    Bound(usize, Side),
}

/// The factorised reduced KKT system kept for the derivatives.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Factor {
    /// Sparse regularised `LDL'` ([`KktSystem`]).
    Sparse(KktSystem),
    /// Dense block elimination ([`DenseKkt`]).
    Dense(DenseKkt),
}

impl Factor {
    pub(crate) fn solve(&self, rx: &[f64], ry: &[f64]) -> Result<KktSolve, LinalgError> {
        match self {
            Factor::Sparse(k) => k.solve(rx, ry),
            Factor::Dense(k) => k.solve(rx, ry),
        }
    }

    pub(crate) fn rank(&self) -> usize {
        match self {
            Factor::Sparse(k) => k.rank(),
            Factor::Dense(k) => k.rank(),
        }
    }
}

/// A solved QP ready for derivatives: the (polished) solution, the active
/// set and the factorised reduced KKT system.
#[derive(Debug, Clone, PartialEq)]
pub struct DiffQp {
    pub(crate) solution: Solution,
    pub(crate) system: Factor,
    pub(crate) active: Vec<Active>,
    /// Multiplier of each reduced row.
    pub(crate) y: Vec<f64>,
    pub(crate) num_linear: usize,
    pub(crate) p_pattern: Vec<(usize, usize)>,
    /// Relative residual above which a backward or forward-mode solve is
    /// refused ([`super::BACKWARD_TOL`] unless set otherwise).
    pub(crate) backward_tol: f64,
}

/// How many violated sides [`DiffQp::from_solution`] adds to an active set
/// read off a backend's duals before it refuses the point.
const POLISH_REPAIRS: usize = 8;

const DIFFERENTIABLE: [Attribute; 4] = [
    Attribute::QuadraticCost,
    Attribute::LinearEqualities,
    Attribute::LinearInequalities,
    Attribute::VariableBounds,
];

/// The pattern of `Problem::p_upper_csc` (column by column, rows sorted,
/// repeated entries once, explicit zeros kept), without building the matrix.
fn p_pattern(problem: &Problem) -> Vec<(usize, usize)> {
    let n = problem.num_vars();
    let t = &problem.objective().p_upper;
    if n.saturating_mul(n) <= 16 * t.len() + 4096 {
        let mut seen = vec![false; n * n];
        for &(i, j, _) in t {
            seen[j * n + i] = true;
        }
        (0..n)
            .flat_map(|c| (0..=c).map(move |r| (r, c)))
            .filter(|&(r, c)| seen[c * n + r])
            .collect()
    } else {
        let mut cr: Vec<(usize, usize)> = t.iter().map(|&(i, j, _)| (j, i)).collect();
        cr.sort_unstable();
        cr.dedup();
        cr.into_iter().map(|(c, r)| (r, c)).collect()
    }
}

impl DiffQp {
    /// Solves `problem` and keeps what the derivatives need (module docs:
    /// equality-only problems are factorised once, others are solved by a
    /// convex backend and polished on their active set).
    pub fn solve(problem: &Problem, settings: &DiffSettings) -> Result<DiffQp, DiffError> {
        check_structure(problem)?;
        if super::dense::applies(problem, settings.dense) {
            settings.solver.validate()?;
            // A dense Cholesky of P that succeeds also proves the cost convex.
            if let Some(qp) = super::dense::solve(problem, settings)? {
                return Ok(qp);
            }
        }
        check_convex(problem)?;
        let eq_only = Attributes::of(&[Attribute::QuadraticCost, Attribute::LinearEqualities]);
        if problem.attributes().is_subset(&eq_only) {
            settings.solver.validate()?;
            let active = (0..problem.linear().len())
                .map(|i| Active::Row(i, Side::Equality))
                .collect();
            return Self::on_active_set(problem, active, settings, "kkt", 0);
        }
        if let Some(qp) = super::active_set::solve(problem, settings)? {
            return Ok(qp);
        }
        let id = match settings.backend {
            Some(id) => id,
            None => {
                backends::convex_backend_id().ok_or(DiffError::Unsupported(Attribute::LinearInequalities))?
            }
        };
        let sol = backends::SolveRequest::new(problem)
            .backend(id)
            .settings(&settings.solver)
            .solve()?;
        Self::from_checked_solution(problem, &sol, settings)
    }

    /// Rebuilds the active set of `solution` from its duals, polishes it and
    /// factorises the reduced KKT system.
    pub fn from_solution(
        problem: &Problem,
        solution: &Solution,
        settings: &DiffSettings,
    ) -> Result<DiffQp, DiffError> {
        check(problem)?;
        Self::from_checked_solution(problem, solution, settings)
    }

    /// [`DiffQp::from_solution`] for a problem already checked.
    fn from_checked_solution(
        problem: &Problem,
        solution: &Solution,
        settings: &DiffSettings,
    ) -> Result<DiffQp, DiffError> {
        if !solution.is_solved() {
            return Err(DiffError::NotOptimal(solution.status));
        }
        let n = problem.num_vars();
        let x = &solution.x;
        let yl = &solution.duals.linear;
        let yb = &solution.duals.bounds;
        if x.len() != n || yl.len() != problem.linear().len() || !(yb.is_empty() || yb.len() == n) {
            return Err(DiffError::Dimension("solution does not match the problem".into()));
        }
        let bound_dual = |v: usize| yb.get(v).copied().unwrap_or(0.0);
        let lam_max = yl.iter().chain(yb.iter()).fold(0.0f64, |m, v| m.max(v.abs()));
        let tol = settings.active_tol * (1.0 + lam_max);
        let side = |y: f64, lower: f64, upper: f64, value: f64| -> Option<Side> {
            if y > 0.0 && upper.is_finite() && y > tol && y > upper - value {
                Some(Side::Upper)
            } else if y < 0.0 && lower.is_finite() && -y > tol && -y > value - lower {
                Some(Side::Lower)
            } else {
                None
            }
        };
        let mut active = Vec::new();
        for (i, row) in problem.linear().iter().enumerate() {
            if row.is_equality() {
                active.push(Active::Row(i, Side::Equality));
            } else if let Some(s) = side(yl[i], row.lower, row.upper, row.eval(x)) {
                active.push(Active::Row(i, s));
            }
        }
        for (v, var) in problem.vars().iter().enumerate() {
            if let Some(s) = side(bound_dual(v), var.lower, var.upper, x[v]) {
                active.push(Active::Bound(v, s));
            }
        }
        Self::on_active_set(problem, active, settings, "polished", POLISH_REPAIRS)
    }

    /// Solves the equality QP on `active`, checks it against the full
    /// problem and keeps the factorisation. A side left out of `active`
    /// that the point violates (a backend's multiplier at rounding level on
    /// a degenerate vertex) joins it and the QP is solved again, at most
    /// `repairs` times; a multiplier of the wrong sign, or a point still
    /// violating a side, is refused.
    pub(crate) fn on_active_set(
        problem: &Problem,
        mut active: Vec<Active>,
        settings: &DiffSettings,
        backend: &'static str,
        repairs: usize,
    ) -> Result<DiffQp, DiffError> {
        let p_upper = problem.p_upper_csc();
        let mut repair = 0;
        loop {
            let e = eqp_on(problem, &p_upper, &active, settings)?;
            if !e.status.is_solved() {
                return Err(
                    if active.iter().all(|a| matches!(a, Active::Row(_, Side::Equality))) {
                        DiffError::NotOptimal(e.status)
                    } else {
                        DiffError::ActiveSet(format!("the equality QP on the active set is {}", e.status))
                    },
                );
            }
            let w = worst(problem, &active, &e.x, &e.y, settings);
            if let Some((r, _)) = w.wrong_sign {
                return Err(DiffError::ActiveSet(format!(
                    "multiplier of active row {r} has the wrong sign"
                )));
            }
            match w.violated {
                None => return Ok(Self::finish(problem, active, e, backend)),
                Some((act, _)) if repair < repairs && !active.contains(&act) => {
                    active.push(act);
                    repair += 1;
                }
                Some((act, _)) => {
                    return Err(DiffError::ActiveSet(format!("polished point violates {act:?}")));
                }
            }
        }
    }

    /// Wraps a verified equality QP on `active` as a [`DiffQp`] whose
    /// solution names `backend`.
    pub(crate) fn finish(problem: &Problem, active: Vec<Active>, e: Eqp, backend: &'static str) -> DiffQp {
        let parts = Parts {
            status: e.status,
            x: e.x,
            y: e.y,
            steps: e.steps,
        };
        Self::finish_with(problem, active, Factor::Sparse(e.system), parts, backend)
    }

    /// [`DiffQp::finish`] for any factorisation.
    pub(crate) fn finish_with(
        problem: &Problem,
        active: Vec<Active>,
        system: Factor,
        e: Parts,
        backend: &'static str,
    ) -> DiffQp {
        let n = problem.num_vars();
        let mut duals = Duals {
            linear: vec![0.0; problem.linear().len()],
            quadratic: Vec::new(),
            bounds: vec![0.0; n],
        };
        for (r, act) in active.iter().enumerate() {
            match *act {
                Active::Row(i, _) => duals.linear[i] = e.y[r],
                Active::Bound(v, _) => duals.bounds[v] = e.y[r],
            }
        }
        let mut solution = Solution::empty(e.status, backend);
        solution.objective = problem.objective_value(&e.x);
        solution.iterations = 1 + e.steps;
        solution.details = SolutionDetails::Kkt {
            equality_rank: system.rank(),
        };
        solution.x = e.x;
        solution.duals = duals;
        DiffQp {
            solution,
            system,
            active,
            y: e.y,
            num_linear: problem.linear().len(),
            p_pattern: p_pattern(problem),
            backward_tol: super::BACKWARD_TOL,
        }
    }

    /// The same solution with the residual of its backward and
    /// forward-mode solves held to `tol` (relative to `1 + ‖rhs‖∞`) instead
    /// of [`super::BACKWARD_TOL`]: a caller whose forward solve is accepted
    /// at a looser residual (an ill-conditioned KKT matrix, such as one with
    /// stiff penalty terms) holds its derivatives to the same standard. A
    /// `tol` that is not finite and positive leaves the default.
    pub fn with_backward_tol(mut self, tol: f64) -> DiffQp {
        if tol.is_finite() && tol > 0.0 {
            self.backward_tol = tol;
        }
        self
    }

    /// The (polished) solution.
    pub fn solution(&self) -> &Solution {
        &self.solution
    }

    /// The primal point `z`.
    pub fn x(&self) -> &[f64] {
        &self.solution.x
    }

    /// The rank found for the active rows (equalities, active sides, active bounds).
    pub fn rank(&self) -> usize {
        self.system.rank()
    }

    /// Number of active rows (equalities included).
    pub fn num_active(&self) -> usize {
        self.active.len()
    }

    /// The active side of each linear constraint (`None`: inactive).
    pub fn linear_sides(&self) -> Vec<Option<Side>> {
        let mut s = vec![None; self.num_linear];
        for a in &self.active {
            if let Active::Row(i, side) = *a {
                s[i] = Some(side);
            }
        }
        s
    }

    /// The status of the solution.
    pub fn status(&self) -> Status {
        self.solution.status
    }
}

fn check(problem: &Problem) -> Result<(), DiffError> {
    check_structure(problem)?;
    check_convex(problem)
}

fn check_structure(problem: &Problem) -> Result<(), DiffError> {
    if let Some(a) = problem
        .attributes()
        .first_missing(&Attributes::of(&DIFFERENTIABLE))
    {
        return Err(DiffError::Unsupported(a));
    }
    problem.validate().map_err(|e| DiffError::Solve(e.into()))
}

fn check_convex(problem: &Problem) -> Result<(), DiffError> {
    problem
        .validate_convex_cost()
        .map_err(|e| DiffError::Solve(e.into()))
}

/// Factorises and solves the equality QP on `active` (`p`: the problem's
/// `P`, upper triangle).
pub(crate) fn eqp_on(
    problem: &Problem,
    p: &CscMatrix,
    active: &[Active],
    settings: &DiffSettings,
) -> Result<Eqp, DiffError> {
    let n = problem.num_vars();
    let mut t = Vec::new();
    let mut b = Vec::with_capacity(active.len());
    for (r, a) in active.iter().enumerate() {
        match *a {
            Active::Row(i, s) => {
                let row = &problem.linear()[i];
                t.extend(row.coeffs.iter().map(|&(c, v)| (r, c, v)));
                b.push(if s == Side::Lower { row.lower } else { row.upper });
            }
            Active::Bound(v, s) => {
                let var = &problem.vars()[v];
                t.push((r, v, 1.0));
                b.push(if s == Side::Lower { var.lower } else { var.upper });
            }
        }
    }
    let a = CscMatrix::from_triplets(active.len(), n, &t);
    Ok(solve_eqp(
        p,
        &problem.objective().q,
        &a,
        &b,
        &settings.kkt,
        &settings.solver,
    )?)
}

/// A solved equality QP on an active set, without its factorisation.
pub(crate) struct Parts {
    pub status: Status,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Refinement steps taken.
    pub steps: usize,
}

/// The worst optimality defects of an equality QP solved on an active set.
pub(crate) struct Worst {
    /// Reduced row whose multiplier has the wrong sign, by how much
    /// (relative to `1 + max |y|`), when above `polish_tol`.
    pub wrong_sign: Option<(usize, f64)>,
    /// Inactive side violated the most, by how much (relative to
    /// `1 + |bound|`), when above `polish_tol`.
    pub violated: Option<(Active, f64)>,
}

pub(crate) fn worst(
    problem: &Problem,
    active: &[Active],
    x: &[f64],
    y: &[f64],
    settings: &DiffSettings,
) -> Worst {
    let ptol = settings.polish_tol;
    let lam_scale = 1.0 + inf_norm(y);
    let mut wrong_sign: Option<(usize, f64)> = None;
    for (r, act) in active.iter().enumerate() {
        let wrong = match *act {
            Active::Row(_, Side::Upper) | Active::Bound(_, Side::Upper) => -y[r],
            Active::Row(_, Side::Lower) | Active::Bound(_, Side::Lower) => y[r],
            _ => 0.0,
        } / lam_scale;
        if wrong > ptol && wrong_sign.is_none_or(|(_, w)| wrong > w) {
            wrong_sign = Some((r, wrong));
        }
    }
    let mut violated: Option<(Active, f64)> = None;
    let mut consider = |act: Active, amount: f64| {
        if amount > ptol && violated.is_none_or(|(_, w)| amount > w) {
            violated = Some((act, amount));
        }
    };
    for (i, row) in problem.linear().iter().enumerate() {
        if row.is_equality() {
            continue;
        }
        let v = row.eval(x);
        if row.upper.is_finite() {
            consider(
                Active::Row(i, Side::Upper),
                (v - row.upper) / (1.0 + row.upper.abs()),
            );
        }
        if row.lower.is_finite() {
            consider(
                Active::Row(i, Side::Lower),
                (row.lower - v) / (1.0 + row.lower.abs()),
            );
        }
    }
    for (v, var) in problem.vars().iter().enumerate() {
        let xv = x[v];
        if var.upper.is_finite() {
            consider(
                Active::Bound(v, Side::Upper),
                (xv - var.upper) / (1.0 + var.upper.abs()),
            );
        }
        if var.lower.is_finite() {
            consider(
                Active::Bound(v, Side::Lower),
                (var.lower - xv) / (1.0 + var.lower.abs()),
            );
        }
    }
    Worst { wrong_sign, violated }
}
