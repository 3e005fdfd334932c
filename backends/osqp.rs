//! OSQP (ADMM) backend for convex QPs, via the osqp crate (0.6, built with cmake).
//!
//! Rows handed to OSQP: the linear ranges as they are, then one identity
//! row per variable with a finite bound. OSQP's duals already follow the
//! crate's sign convention. Polishing is on: a polished solution is
//! reported `Optimal`; when polishing fails the ADMM solution (accurate to
//! about `eps`) is reported `AlmostOptimal`, and OSQP's own "inaccurate"
//! answers likewise. Options: [`OsqpOptions`] (`BackendOptions::osqp`).
use std::borrow::Cow;
use std::time::Instant;

use ::osqp::{
    CscMatrix as OCsc, PolishStatus, Problem as OProblem, Settings as OSettings, Status as OStatus,
};

use super::{BackendId, BackendOptions, OsqpOptions};
use crate::ir::{CscMatrix, Problem};
use crate::solver::{
    check_problem, Capabilities, Duals, Settings, Solution, SolveError, Solver, Status, WarmStart,
};

/// The OSQP backend.
#[derive(Debug, Clone, Default)]
pub struct OsqpSolver {
    options: OsqpOptions,
}

/// The registry's constructor.
pub(super) fn build(options: &BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
    Ok(Box::new(OsqpSolver {
        options: options.osqp.clone(),
    }))
}

const NAME: &str = "osqp";

/// Default ADMM iteration limit.
pub const DEFAULT_MAX_ITER: usize = 10_000;

fn ocsc(m: CscMatrix) -> OCsc<'static> {
    OCsc {
        nrows: m.nrows,
        ncols: m.ncols,
        indptr: Cow::Owned(m.colptr),
        indices: Cow::Owned(m.rowind),
        data: Cow::Owned(m.values),
    }
}

impl Solver for OsqpSolver {
    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        BackendId::Osqp.capabilities()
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
        let nl = problem.linear().len();
        let bounded: Vec<usize> = (0..n)
            .filter(|&v| problem.vars()[v].lower.is_finite() || problem.vars()[v].upper.is_finite())
            .collect();
        let mut t = Vec::new();
        let (mut l, mut u) = (
            Vec::with_capacity(nl + bounded.len()),
            Vec::with_capacity(nl + bounded.len()),
        );
        for (r, row) in problem.linear().iter().enumerate() {
            t.extend(row.coeffs.iter().map(|&(c, v)| (r, c, v)));
            l.push(row.lower);
            u.push(row.upper);
        }
        for (k, &v) in bounded.iter().enumerate() {
            t.push((nl + k, v, 1.0));
            l.push(problem.vars()[v].lower);
            u.push(problem.vars()[v].upper);
        }
        let m = l.len();
        let a = CscMatrix::from_triplets(m, n, &t);
        let p = problem.p_upper_csc();
        let mut os = OSettings::default()
            .eps_abs(settings.eps_abs)
            .eps_rel(settings.eps_rel)
            .max_iter(settings.max_iter_or(DEFAULT_MAX_ITER).min(u32::MAX as usize) as u32)
            .polish(self.options.polish)
            .verbose(settings.verbose);
        if let Some(d) = settings.time_limit {
            os = os.time_limit(Some(d));
        }
        if let Some(rho) = self.options.rho {
            os = os.rho(rho);
        }
        if let Some(alpha) = self.options.alpha {
            os = os.alpha(alpha);
        }
        let mut prob = OProblem::new(ocsc(p), &problem.objective().q, ocsc(a), &l, &u, &os).map_err(|e| {
            SolveError::Setup {
                backend: NAME,
                reason: format!("{e:?}"),
            }
        })?;
        if let Some(w) = warm {
            if w.x.len() == n {
                prob.warm_start_x(&w.x);
            }
        }
        let status = prob.solve();
        let iterations = status.iter() as usize;
        let (st, sol) = match &status {
            OStatus::Solved(s) => {
                let st = if s.polish_status() == PolishStatus::Successful {
                    Status::Optimal
                } else {
                    Status::AlmostOptimal
                };
                (st, Some(s.clone()))
            }
            OStatus::SolvedInaccurate(s) => (Status::AlmostOptimal, Some(s.clone())),
            OStatus::MaxIterationsReached(s) => (Status::IterationLimit, Some(s.clone())),
            OStatus::TimeLimitReached(s) => (Status::TimeLimit, Some(s.clone())),
            OStatus::PrimalInfeasible(_) | OStatus::PrimalInfeasibleInaccurate(_) => {
                (Status::PrimalInfeasible, None)
            }
            OStatus::DualInfeasible(_) | OStatus::DualInfeasibleInaccurate(_) => {
                (Status::DualInfeasible, None)
            }
            _ => (Status::NumericalError, None),
        };
        let mut out = Solution::empty(st, NAME);
        out.iterations = iterations;
        if let Some(s) = sol {
            out.x = s.x().to_vec();
            let y = s.y();
            let mut bounds = vec![0.0; n];
            for (k, &v) in bounded.iter().enumerate() {
                bounds[v] = y[nl + k];
            }
            out.duals = Duals {
                linear: y[..nl].to_vec(),
                quadratic: Vec::new(),
                bounds,
            };
            out.objective = problem.objective_value(&out.x);
        }
        out.solve_time = start.elapsed();
        Ok(out)
    }
}
