//! Direct backend for equality-constrained convex QPs: one sparse `LDL'` of
//! the regularised KKT matrix with iterative refinement
//! ([`crate::linalg::KktSystem`], whose docs give the ordering,
//! regularisation and rank rule).
//!
//! Statuses follow [`crate::linalg::eqp`]: optimal, almost optimal,
//! primal infeasible (inconsistent rows), dual infeasible (a direction free
//! of cost and constraints along which `q` pulls); a free direction without
//! load gives the minimum-norm optimum. `Solution::equality_rank()`
//! ([`SolutionDetails::Kkt`]) holds the rank found. Options:
//! [`KktSettings`] (`BackendOptions::kkt`).
//!
//! Limits: `Settings::max_iter` caps the solves with the factor (one plus
//! the refinement steps); a solve that has not converged when the cap
//! stops its refinement is `IterationLimit` (with its last point), never a
//! verdict of infeasibility. `Settings::time_limit` is checked before the
//! factorisation: when validation alone used it up, the status is `TimeLimit`.
use std::time::Instant;

use super::{BackendId, BackendOptions};
use crate::ir::Problem;
use crate::linalg::eqp::solve_eqp;
use crate::linalg::{KktSettings, LinalgError};
use crate::solver::{
    check_problem, Capabilities, Duals, Settings, Solution, SolutionDetails, SolveError, Solver, Status,
    WarmStart,
};

const NAME: &str = "kkt";

/// The direct KKT backend.
#[derive(Debug, Clone, Default)]
pub struct KktSolver {
    /// Regularisation and refinement parameters.
    pub kkt: KktSettings,
}

/// The registry's constructor.
pub(super) fn build(options: &BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
    Ok(Box::new(KktSolver {
        kkt: options.kkt.clone(),
    }))
}

impl Solver for KktSolver {
    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        BackendId::Kkt.capabilities()
    }

    fn solve(
        &self,
        problem: &Problem,
        settings: &Settings,
        warm: Option<&WarmStart>,
    ) -> Result<Solution, SolveError> {
        let start = Instant::now();
        check_problem(self, problem, settings, warm)?;
        self.kkt.validate()?;
        // A direct method: the time limit is checked once, before the
        // factorisation (the only long step); `max_iter` counts the solves
        // with the factor (1 + refinement steps).
        if settings.time_limit.is_some_and(|t| start.elapsed() >= t) {
            let mut out = Solution::empty(Status::TimeLimit, NAME);
            out.solve_time = start.elapsed();
            return Ok(out);
        }
        let mut kkt = self.kkt.clone();
        if let Some(n) = settings.max_iter {
            kkt.max_refine = kkt.max_refine.min(n.saturating_sub(1));
        }
        let capped = kkt.max_refine < self.kkt.max_refine;
        let p = problem.p_upper_csc();
        let a = problem.linear_csc();
        let setup = |e: LinalgError| SolveError::Setup {
            backend: NAME,
            reason: e.to_string(),
        };
        let q = &problem.objective().q;
        let b: Vec<f64> = problem.linear().iter().map(|r| r.upper).collect();
        let e = match solve_eqp(&p, q, &a, &b, &kkt, settings) {
            Ok(e) => e,
            Err(LinalgError::BadPivot { .. }) => {
                let mut out = Solution::empty(Status::NumericalError, NAME);
                out.solve_time = start.elapsed();
                return Ok(out);
            }
            Err(e) => return Err(setup(e)),
        };
        // Unconverged after the capped refinement: not a verdict on the problem.
        let status = if capped && !e.status.is_solved() && e.steps >= kkt.max_refine {
            Status::IterationLimit
        } else {
            e.status
        };
        let mut out = Solution::empty(status, NAME);
        out.iterations = 1 + e.steps;
        out.details = SolutionDetails::Kkt {
            equality_rank: e.system.rank(),
        };
        if status.is_solved() || status == Status::IterationLimit {
            out.objective = problem.objective_value(&e.x);
            out.x = e.x;
            out.duals = Duals {
                linear: e.y,
                quadratic: Vec::new(),
                bounds: vec![0.0; problem.num_vars()],
            };
        }
        out.solve_time = start.elapsed();
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{Attribute, LinExpr};
    use crate::linalg::KktSystem;

    fn solve(p: &Problem) -> Solution {
        KktSolver::default().solve(p, &Settings::default(), None).unwrap()
    }

    #[test]
    fn hand_solved_equality_qp() {
        // min (x-1)^2 + (y-2)^2 s.t. x + y = 1 -> x = 0, y = 1, objective 2, dual 2.
        let mut p = Problem::new();
        let x = p.add_free_var();
        let y = p.add_free_var();
        p.add_squared_cost(&(x - 1.0), 1.0);
        p.add_squared_cost(&(y - 2.0), 1.0);
        p.add_constraint((x + y).eq(1.0));
        let s = solve(&p);
        assert_eq!(s.status, Status::Optimal);
        assert!((s.x[0]).abs() < 1e-12 && (s.x[1] - 1.0).abs() < 1e-12);
        assert!((s.objective - 2.0).abs() < 1e-12);
        assert!((s.duals.linear[0] - 2.0).abs() < 1e-12);
        assert_eq!(s.equality_rank(), Some(1));
    }

    #[test]
    fn redundant_rows_report_rank() {
        let mut p = Problem::new();
        let v = p.add_free_vars(3);
        for &vi in &v {
            p.add_squared_cost(&(vi - 1.0), 1.0);
        }
        p.add_constraint((v[0] + v[1]).eq(1.0));
        p.add_constraint((v[1] + v[2]).eq(2.0));
        // sum of the two rows, and a scaled copy of the first
        p.add_constraint((v[0] + 2.0 * v[1] + v[2]).eq(3.0));
        p.add_constraint((3.0 * v[0] + 3.0 * v[1]).eq(3.0));
        let s = solve(&p);
        assert_eq!(s.status, Status::Optimal);
        assert_eq!(s.equality_rank(), Some(2));
        assert!(p.max_violation(&s.x) < 1e-10);
        // stationarity holds with the returned duals
        let a = p.linear_csc();
        let aty = a.tmul_vec(&s.duals.linear);
        let px = p.p_upper_csc().sym_upper_mul_vec(&s.x);
        for i in 0..3 {
            assert!((px[i] + p.objective().q[i] + aty[i]).abs() < 1e-9);
        }
        // reference: x = argmin ||x - 1||^2 s.t. x0 + x1 = 1, x1 + x2 = 2
        // -> x = (1, 1, 1) + N'(..): solved by hand x = (1/3, 2/3, 4/3).
        let want = [1.0 / 3.0, 2.0 / 3.0, 4.0 / 3.0];
        for (xi, wi) in s.x.iter().zip(want) {
            assert!((xi - wi).abs() < 1e-9, "{:?}", s.x);
        }
    }

    #[test]
    fn inconsistent_rows_are_infeasible() {
        let mut p = Problem::new();
        let v = p.add_free_vars(2);
        p.add_squared_cost(LinExpr::from(v[0]), 1.0);
        p.add_squared_cost(LinExpr::from(v[1]), 1.0);
        p.add_constraint((v[0] + v[1]).eq(1.0));
        p.add_constraint((v[0] + v[1]).eq(1.5));
        assert_eq!(solve(&p).status, Status::PrimalInfeasible);
    }

    #[test]
    fn free_direction_with_load_is_unbounded() {
        let mut p = Problem::new();
        let v = p.add_free_vars(2);
        p.add_squared_cost(&(v[0] - 1.0), 1.0);
        p.add_objective_q(1, 1.0);
        assert_eq!(solve(&p).status, Status::DualInfeasible);
        // without load on the free direction: optimal, free component zero.
        let mut p = Problem::new();
        let v = p.add_free_vars(2);
        p.add_squared_cost(&(v[0] - 1.0), 1.0);
        let s = solve(&p);
        assert_eq!(s.status, Status::Optimal);
        assert!((s.x[0] - 1.0).abs() < 1e-12 && s.x[1].abs() < 1e-12);
    }

    #[test]
    fn linear_cost_fixed_by_constraints() {
        // min x0 + 2 x1 s.t. x0 - x1 = 1, x0 + x1 = 3 -> x = (2, 1).
        let mut p = Problem::new();
        let v = p.add_free_vars(2);
        p.add_objective_q(0, 1.0);
        p.add_objective_q(1, 2.0);
        p.add_constraint((v[0] - v[1]).eq(1.0));
        p.add_constraint((v[0] + v[1]).eq(3.0));
        let s = solve(&p);
        assert_eq!(s.status, Status::Optimal);
        assert!(
            (s.x[0] - 2.0).abs() < 1e-9 && (s.x[1] - 1.0).abs() < 1e-9,
            "{:?}",
            s.x
        );
        assert_eq!(s.equality_rank(), Some(2));
    }

    #[test]
    fn inequalities_are_unsupported() {
        let mut p = Problem::new();
        let v = p.add_free_vars(2);
        p.add_squared_cost(LinExpr::from(v[0]), 1.0);
        p.add_constraint((v[0] + v[1]).le(1.0));
        let e = KktSolver::default()
            .solve(&p, &Settings::default(), None)
            .unwrap_err();
        assert!(matches!(
            e,
            SolveError::Unsupported {
                attribute: Attribute::LinearInequalities,
                ..
            }
        ));
    }

    #[test]
    fn trajectory_cost_grows_linearly() {
        // x[t*k + i], continuity rows between consecutive steps: nnz(L) ~ T.
        let nnz = |t_len: usize| {
            let k = 4;
            let mut p = Problem::new();
            let v = p.add_free_vars(t_len * k);
            for t in 0..t_len {
                for i in 0..k {
                    p.add_squared_cost(LinExpr::from(v[t * k + i]), if i >= 2 { 1.0 } else { 1e-3 });
                }
            }
            for t in 0..t_len - 1 {
                for i in 0..2 {
                    p.add_constraint((v[t * k + i] + v[t * k + 2 + i] - v[(t + 1) * k + i]).eq(0.0));
                }
            }
            for &vi in &v[..k] {
                p.add_constraint(LinExpr::from(vi).eq(1.0));
            }
            let sys = KktSystem::new(&p.p_upper_csc(), &p.linear_csc(), &KktSettings::default()).unwrap();
            sys.nnz_l()
        };
        let (a, b) = (nnz(100), nnz(1000));
        assert!(b <= 11 * a, "nnz(L) {a} at T=100, {b} at T=1000");
    }

    #[cfg(feature = "clarabel")]
    mod against_clarabel {
        use super::*;
        use crate::backends::{BackendId, SolveRequest};
        use proptest::prelude::*;

        /// Strictly convex `P = M'M + I`, `m` random rows through a known
        /// point, plus `dup` duplicated (scaled) rows.
        fn random_eq_qp(vals: &[f64], n: usize, m: usize, dup: usize) -> Problem {
            let mut it = vals.iter().cycle().copied();
            let mut next = move || it.next().unwrap_or(0.0);
            let mut p = Problem::new();
            let v = p.add_free_vars(n);
            for _ in 0..n {
                let e = LinExpr::from_terms(v.iter().map(|&vi| (vi, next())));
                p.add_squared_cost(&e, 0.5);
            }
            for &vi in &v {
                p.add_squared_cost(LinExpr::from(vi), 0.5);
                p.add_objective_q(vi.index(), next());
            }
            let x0: Vec<f64> = (0..n).map(|_| next()).collect();
            let mut rows = Vec::new();
            for _ in 0..m {
                let a: Vec<f64> = (0..n).map(|_| next()).collect();
                let rhs: f64 = a.iter().zip(&x0).map(|(a, x)| a * x).sum();
                rows.push((a, rhs));
            }
            for d in 0..dup.min(m) {
                let (a, rhs) = rows[d].clone();
                rows.push((a.iter().map(|x| -2.0 * x).collect(), -2.0 * rhs));
            }
            for (a, rhs) in rows {
                p.add_constraint(LinExpr::from_terms(v.iter().copied().zip(a)).eq(rhs));
            }
            p
        }

        proptest! {
            #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(19), ..ProptestConfig::default() })]
            #[test]
            fn kkt_agrees_with_clarabel(
                vals in proptest::collection::vec(-1.0f64..1.0, 97),
                n in 2usize..12,
                mfrac in 0.0f64..1.0,
                dup in 0usize..3,
            ) {
                let m = ((n as f64 - 1.0) * mfrac) as usize;
                let p = random_eq_qp(&vals, n, m, dup);
                let k = SolveRequest::new(&p).backend(BackendId::Kkt).solve().unwrap();
                let c = SolveRequest::new(&p).backend(BackendId::Clarabel).solve().unwrap();
                prop_assert_eq!(k.status, Status::Optimal);
                prop_assert!(c.is_solved());
                prop_assert_eq!(k.equality_rank(), Some(m));
                for i in 0..n {
                    prop_assert!((k.x[i] - c.x[i]).abs() <= 1e-6 * (1.0 + c.x[i].abs()), "x {:?} vs {:?}", k.x, c.x);
                }
                prop_assert!((k.objective - c.objective).abs() <= 1e-6 * (1.0 + c.objective.abs()));
                if dup == 0 {
                    for (a, b) in k.duals.linear.iter().zip(&c.duals.linear) {
                        prop_assert!((a - b).abs() <= 1e-5 * (1.0 + b.abs()), "y {:?} vs {:?}", k.duals.linear, c.duals.linear);
                    }
                }
            }
        }
    }
}
