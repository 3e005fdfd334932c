//! Clarabel (interior point) backend: convex QPs, and convex quadratic
//! constraints as second-order cones.
//!
//! Rows handed to Clarabel: equalities (zero cone), then one non-negative
//! row per finite side of every range and bound, then one second-order
//! cone per quadratic constraint `x'Qx + a'x <= b`, written with `Q = F'F`
//! as `||(F x, (1 + a'x - b)/2)|| <= (1 - a'x + b)/2`. Cone duals are mapped
//! back to the crate's sign convention ([`crate::solver`]).
use std::time::Instant;

use ::clarabel::algebra::CscMatrix as ClCsc;
use ::clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SecondOrderConeT, SolverStatus,
    SupportedConeT, ZeroConeT,
};

use super::{BackendId, BackendOptions, ClarabelOptions};
use crate::ir::{Problem, QuadRow};
use crate::solver::{
    check_problem, Capabilities, Duals, Settings, Solution, SolveError, Solver, Status, WarmStart,
};

/// The Clarabel backend.
#[derive(Debug, Clone, Default)]
pub struct ClarabelSolver {
    options: ClarabelOptions,
}

/// The registry's constructor.
pub(super) fn build(options: &BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
    Ok(Box::new(ClarabelSolver {
        options: options.clarabel.clone(),
    }))
}

const NAME: &str = "clarabel";

/// Where a Clarabel row's dual goes.
#[derive(Clone, Copy)]
enum RowTarget {
    Linear(usize, f64),
    Bound(usize, f64),
}

struct Rows {
    triplets: Vec<(usize, usize, f64)>,
    b: Vec<f64>,
    targets: Vec<RowTarget>,
}

impl Rows {
    fn push(
        &mut self,
        coeffs: impl Iterator<Item = (usize, f64)>,
        scale: f64,
        rhs: f64,
        target: Option<RowTarget>,
    ) {
        let r = self.b.len();
        self.triplets.extend(coeffs.map(|(c, v)| (r, c, scale * v)));
        self.b.push(rhs);
        if let Some(t) = target {
            self.targets.push(t);
        }
    }
}

/// `Q = F'F` for a small PSD `Q` (upper-triangle entries), by faer's
/// self-adjoint eigendecomposition; eigenvalues below `1e-14` of the
/// largest are dropped. Returns the rows of `F` over the original indices,
/// or `None` when the decomposition does not converge.
fn psd_factor(q_upper: &[(usize, usize, f64)]) -> Option<Vec<Vec<(usize, f64)>>> {
    let mut idx: Vec<usize> = q_upper.iter().flat_map(|&(i, j, _)| [i, j]).collect();
    idx.sort_unstable();
    idx.dedup();
    let n = idx.len();
    if n == 0 {
        return Some(Vec::new());
    }
    let pos = |v: usize| idx.binary_search(&v).unwrap_or(0);
    let mut a = faer::Mat::<f64>::zeros(n, n);
    for &(i, j, v) in q_upper {
        let (p, r) = (pos(i), pos(j));
        a[(p, r)] += v;
        if p != r {
            a[(r, p)] += v;
        }
    }
    let eig = a.self_adjoint_eigen(faer::Side::Lower).ok()?;
    let (s, u) = (eig.S().column_vector(), eig.U());
    let scale = (0..n).map(|e| s[e].abs()).fold(0.0, f64::max);
    Some(
        (0..n)
            .filter(|&e| s[e] > 1e-14 * scale.max(1e-300))
            .map(|e| {
                let root = s[e].sqrt();
                (0..n)
                    .map(|k| (idx[k], root * u[(k, e)]))
                    .filter(|t| t.1 != 0.0)
                    .collect()
            })
            .collect(),
    )
}

fn map_status(s: SolverStatus) -> Status {
    match s {
        SolverStatus::Solved => Status::Optimal,
        SolverStatus::AlmostSolved => Status::AlmostOptimal,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Status::PrimalInfeasible,
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => Status::DualInfeasible,
        SolverStatus::MaxIterations => Status::IterationLimit,
        SolverStatus::MaxTime => Status::TimeLimit,
        _ => Status::NumericalError,
    }
}

impl Solver for ClarabelSolver {
    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        BackendId::Clarabel.capabilities()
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
        let n = problem.num_vars();
        let mut rows = Rows {
            triplets: Vec::new(),
            b: Vec::new(),
            targets: Vec::new(),
        };
        let mut cones: Vec<SupportedConeT<f64>> = Vec::new();
        // Equalities.
        let eq: Vec<usize> = (0..problem.linear().len())
            .filter(|&i| problem.linear()[i].is_equality())
            .collect();
        for &i in &eq {
            let r = &problem.linear()[i];
            rows.push(
                r.coeffs.iter().copied(),
                1.0,
                r.upper,
                Some(RowTarget::Linear(i, 1.0)),
            );
        }
        if !eq.is_empty() {
            cones.push(ZeroConeT(eq.len()));
        }
        // Inequality sides and bounds.
        let before = rows.b.len();
        for (i, r) in problem.linear().iter().enumerate() {
            if r.is_equality() {
                continue;
            }
            if r.upper.is_finite() {
                rows.push(
                    r.coeffs.iter().copied(),
                    1.0,
                    r.upper,
                    Some(RowTarget::Linear(i, 1.0)),
                );
            }
            if r.lower.is_finite() {
                rows.push(
                    r.coeffs.iter().copied(),
                    -1.0,
                    -r.lower,
                    Some(RowTarget::Linear(i, -1.0)),
                );
            }
        }
        for (v, var) in problem.vars().iter().enumerate() {
            if var.upper.is_finite() {
                rows.push(
                    std::iter::once((v, 1.0)),
                    1.0,
                    var.upper,
                    Some(RowTarget::Bound(v, 1.0)),
                );
            }
            if var.lower.is_finite() {
                rows.push(
                    std::iter::once((v, 1.0)),
                    -1.0,
                    -var.lower,
                    Some(RowTarget::Bound(v, -1.0)),
                );
            }
        }
        if rows.b.len() > before {
            cones.push(NonnegativeConeT(rows.b.len() - before));
        }
        // Quadratic constraints as second-order cones.
        let mut soc_start = Vec::new();
        for q in problem.quadratic() {
            soc_start.push(rows.b.len());
            let f = psd_factor(&q.q_upper).ok_or_else(|| SolveError::Setup {
                backend: BackendId::Clarabel.name(),
                reason: "the eigendecomposition of a quadratic constraint did not converge".into(),
            })?;
            push_soc(&mut rows, q, &f);
            cones.push(SecondOrderConeT(2 + f.len()));
        }
        let m = rows.b.len();
        let p = problem.p_upper_csc();
        let pc = ClCsc::new(n, n, p.colptr, p.rowind, p.values);
        let a = crate::ir::CscMatrix::from_triplets(m, n, &rows.triplets);
        let ac = ClCsc::new(m, n, a.colptr, a.rowind, a.values);
        let defaults = DefaultSettings::default();
        let o = &self.options;
        let cl_settings = DefaultSettings {
            max_iter: settings.max_iter_or(200).min(u32::MAX as usize) as u32,
            time_limit: settings.time_limit.map_or(f64::INFINITY, |d| d.as_secs_f64()),
            verbose: settings.verbose,
            tol_gap_abs: settings.eps_abs.max(1e-14),
            tol_gap_rel: settings.eps_rel.max(1e-14),
            tol_feas: settings.eps_abs.max(1e-14),
            equilibrate_enable: o.equilibrate,
            presolve_enable: o.presolve,
            max_step_fraction: o.max_step_fraction.unwrap_or(defaults.max_step_fraction),
            static_regularization_constant: o
                .static_regularization
                .unwrap_or(defaults.static_regularization_constant),
            ..defaults
        };
        let mut solver = DefaultSolver::new(&pc, &problem.objective().q, &ac, &rows.b, &cones, cl_settings)
            .map_err(|e| SolveError::Setup {
            backend: NAME,
            reason: format!("{e:?}"),
        })?;
        solver.solve();
        let sol = &solver.solution;
        let status = map_status(sol.status);
        let mut out = Solution::empty(status, NAME);
        out.iterations = sol.iterations as usize;
        if matches!(status, Status::PrimalInfeasible | Status::DualInfeasible) {
            out.solve_time = start.elapsed();
            return Ok(out);
        }
        out.x = sol.x.clone();
        let mut duals = Duals {
            linear: vec![0.0; problem.linear().len()],
            quadratic: vec![0.0; problem.quadratic().len()],
            bounds: vec![0.0; n],
        };
        for (r, t) in rows.targets.iter().enumerate() {
            match *t {
                RowTarget::Linear(i, s) => duals.linear[i] += s * sol.z[r],
                RowTarget::Bound(v, s) => duals.bounds[v] += s * sol.z[r],
            }
        }
        for (j, &s0) in soc_start.iter().enumerate() {
            duals.quadratic[j] = 0.5 * (sol.z[s0] - sol.z[s0 + 1]);
        }
        out.duals = duals;
        out.objective = problem.objective_value(&out.x);
        out.solve_time = start.elapsed();
        Ok(out)
    }
}

/// Appends the cone rows of `x'Qx + a'x <= b` (with `Q = F'F`).
fn push_soc(rows: &mut Rows, q: &QuadRow, f: &[Vec<(usize, f64)>]) {
    // s_t = (1 + b)/2 - a'x/2 ; s_u0 = (1 - b)/2 + a'x/2 ; s_ui = F_i x.
    rows.push(q.coeffs.iter().copied(), 0.5, 0.5 * (1.0 + q.rhs), None);
    rows.push(q.coeffs.iter().copied(), -0.5, 0.5 * (1.0 - q.rhs), None);
    for fr in f {
        rows.push(fr.iter().copied(), -1.0, 0.0, None);
    }
}
