//! One conformance suite, run on every compiled backend by a macro.
//!
//! `inequalities: true` backends also get inequality, bound and random
//! inequality-QP tests; equality-only backends get the equality subset.
use modeplan::backends::{self, BackendId};
use modeplan::ir::{Attribute, IrError, LinExpr, Problem, QuadExpr};
use modeplan::solver::{Settings, SolveError, Status};
use proptest::prelude::*;

/// min (x-1)^2 + (y-2)^2  s.t.  x + y = 1   ->  x = 0, y = 1, objective 2, dual 2.
pub fn hand_equality() -> Problem {
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(&(x - 1.0), 1.0);
    p.add_squared_cost(&(y - 2.0), 1.0);
    p.add_constraint((x + y).eq(1.0));
    p
}

/// Random strictly convex QP: P = M'M + I, m_eq random equalities, and
/// (optionally) inequalities made active or inactive at a known feasible point.
pub fn random_qp(seed: &[f64], n: usize, m_eq: usize, m_in: usize) -> Problem {
    let mut it = seed
        .iter()
        .cycle()
        .copied()
        .enumerate()
        .map(|(i, s)| (s * 1.7 + i as f64 * 0.37).sin());
    let mut next = move || it.next().unwrap_or(0.0);
    let mut p = Problem::new();
    let v = p.add_free_vars(n);
    for _ in 0..n {
        let row: Vec<f64> = (0..n).map(|_| next()).collect();
        let e = LinExpr::from_terms(v.iter().copied().zip(row));
        p.add_squared_cost(&e, 0.5);
    }
    for &vi in &v {
        p.add_squared_cost(&LinExpr::from(vi), 0.5);
        p.add_objective_q(vi.index(), next());
    }
    let x0: Vec<f64> = (0..n).map(|_| next()).collect();
    for _ in 0..m_eq {
        let a: Vec<f64> = (0..n).map(|_| next()).collect();
        let rhs: f64 = a.iter().zip(&x0).map(|(a, x)| a * x).sum();
        p.add_constraint(LinExpr::from_terms(v.iter().copied().zip(a)).eq(rhs));
    }
    for k in 0..m_in {
        let a: Vec<f64> = (0..n).map(|_| next()).collect();
        let ax: f64 = a.iter().zip(&x0).map(|(a, x)| a * x).sum();
        let slack = if k % 2 == 0 { 0.0 } else { 0.5 };
        p.add_constraint(LinExpr::from_terms(v.iter().copied().zip(a)).le(ax + slack));
    }
    p
}

macro_rules! conformance_suite {
    ($modname:ident, $id:expr, inequalities: $ineq:expr, certifies_infeasibility: $cert:expr) => {
        mod $modname {
            use super::*;

            fn id() -> BackendId {
                $id
            }

            fn solve(p: &Problem) -> modeplan::solver::Solution {
                backends::solve_with(id(), p, &Settings::default(), None).expect("solve")
            }

            #[test]
            fn hand_solved_equality_qp() {
                let s = solve(&hand_equality());
                assert_eq!(s.status, Status::Optimal);
                assert!(
                    (s.x[0] - 0.0).abs() < 1e-6 && (s.x[1] - 1.0).abs() < 1e-6,
                    "{:?}",
                    s.x
                );
                assert!((s.objective - 2.0).abs() < 1e-6);
                assert!(
                    (s.duals.linear[0] - 2.0).abs() < 1e-5,
                    "dual {:?}",
                    s.duals.linear
                );
            }

            #[test]
            fn duplicated_equality_rows() {
                let mut p = hand_equality();
                let (x, y) = (p.var(0).unwrap(), p.var(1).unwrap());
                p.add_constraint((x + y).eq(1.0));
                p.add_constraint((2.0 * x + 2.0 * y).eq(2.0));
                let s = solve(&p);
                assert!(s.status.is_solved(), "{:?}", s.status);
                assert!(
                    (s.x[0]).abs() < 1e-6 && (s.x[1] - 1.0).abs() < 1e-6,
                    "{:?}",
                    s.x
                );
                // The duals of duplicated rows are not unique, their combined effect is.
                let d = &s.duals.linear;
                assert!((d[0] + d[1] + 2.0 * d[2] - 2.0).abs() < 1e-5, "{d:?}");
            }

            #[test]
            fn inconsistent_equalities_are_infeasible() {
                let mut p = hand_equality();
                let (x, y) = (p.var(0).unwrap(), p.var(1).unwrap());
                p.add_constraint((x + y).eq(2.0));
                let s = solve(&p);
                assert_eq!(s.status, Status::PrimalInfeasible);
            }

            #[test]
            fn unbounded_linear_direction() {
                let mut p = Problem::new();
                let x = p.add_free_var();
                let y = p.add_free_var();
                p.add_squared_cost(&LinExpr::from(y), 1.0);
                p.add_objective_q(x.index(), 1.0);
                p.add_constraint(LinExpr::from(y).eq(1.0));
                let s = solve(&p);
                assert_eq!(s.status, Status::DualInfeasible);
            }

            #[test]
            fn bad_inputs_are_typed_errors() {
                let mut p = hand_equality();
                let x = p.var(0).unwrap();
                p.add_constraint(LinExpr::from_terms([(x, f64::NAN)]).eq(0.0));
                let e = backends::solve_with(id(), &p, &Settings::default(), None).unwrap_err();
                assert!(
                    matches!(e, SolveError::Invalid(IrError::NonFinite { index: 1, .. })),
                    "{e}"
                );

                let mut p = hand_equality();
                let x = p.var(0).unwrap();
                p.add_constraint(LinExpr::from(x).between(2.0, 1.0));
                let e = backends::solve_with(id(), &p, &Settings::default(), None).unwrap_err();
                assert!(
                    matches!(
                        e,
                        SolveError::Invalid(IrError::InvalidBounds { index: 1, .. })
                    ),
                    "{e}"
                );

                let mut p = hand_equality();
                let (x, y) = (p.var(0).unwrap(), p.var(1).unwrap());
                let mut q = QuadExpr::new();
                q.add_quad(x, y, 5.0); // makes P indefinite
                p.add_objective(&q);
                let e = backends::solve_with(id(), &p, &Settings::default(), None).unwrap_err();
                assert!(
                    matches!(e, SolveError::Invalid(IrError::NonConvexCost { .. })),
                    "{e}"
                );

                let e = backends::solve_with(id(), &Problem::new(), &Settings::default(), None).unwrap_err();
                assert!(matches!(e, SolveError::Invalid(IrError::Empty)), "{e}");

                let s = Settings {
                    eps_abs: -1.0,
                    ..Settings::default()
                };
                let e = backends::solve_with(id(), &hand_equality(), &s, None).unwrap_err();
                assert!(matches!(e, SolveError::InvalidSettings(_)), "{e}");
            }

            #[test]
            fn unsupported_attribute_is_named() {
                let mut p = hand_equality();
                p.add_binary("z");
                let e = backends::solve_with(id(), &p, &Settings::default(), None).unwrap_err();
                assert!(
                    matches!(
                        e,
                        SolveError::Unsupported {
                            attribute: Attribute::BinaryVariables,
                            ..
                        }
                    ),
                    "{e}"
                );
                assert!(e.to_string().contains("binary variables"), "{e}");
            }

            #[test]
            fn inequality_sides_and_bounds() {
                if !$ineq {
                    return;
                }
                // x + y <= 1 active at the upper side: dual +2.
                let mut p = Problem::new();
                let x = p.add_free_var();
                let y = p.add_free_var();
                p.add_squared_cost(&(x - 1.0), 1.0);
                p.add_squared_cost(&(y - 2.0), 1.0);
                let c = p.add_constraint((x + y).le(1.0));
                let s = solve(&p);
                assert!(s.status.is_solved());
                assert!(
                    (s.x[0]).abs() < 1e-5 && (s.x[1] - 1.0).abs() < 1e-5,
                    "{:?}",
                    s.x
                );
                assert!(
                    (s.duals.linear[c.index()] - 2.0).abs() < 1e-4,
                    "{:?}",
                    s.duals
                );
                // x + y >= 4 active at the lower side: (1.5, 2.5), dual -1.
                let mut p = Problem::new();
                let x = p.add_free_var();
                let y = p.add_free_var();
                p.add_squared_cost(&(x - 1.0), 1.0);
                p.add_squared_cost(&(y - 2.0), 1.0);
                p.add_constraint((x + y).between(4.0, 10.0));
                let s = solve(&p);
                assert!(
                    (s.x[0] - 1.5).abs() < 1e-5 && (s.x[1] - 2.5).abs() < 1e-5,
                    "{:?}",
                    s.x
                );
                assert!((s.duals.linear[0] + 1.0).abs() < 1e-4, "{:?}", s.duals);
                assert!((s.objective - 0.5).abs() < 1e-5);
                // Bound x in [2, 3] active at the lower side: bound dual -2.
                let mut p = Problem::new();
                let x = p.add_var("x", 2.0, 3.0);
                p.add_squared_cost(&(x - 1.0), 1.0);
                let s = solve(&p);
                assert!((s.x[0] - 2.0).abs() < 1e-5);
                assert!((s.duals.bounds[0] + 2.0).abs() < 1e-4, "{:?}", s.duals);
            }

            #[test]
            fn infeasible_and_unbounded_inequality_problems() {
                if !$ineq {
                    return;
                }
                let mut p = Problem::new();
                let x = p.add_var("x", 0.0, 1.0);
                p.add_squared_cost(&LinExpr::from(x), 1.0);
                p.add_constraint(LinExpr::from(x).ge(2.0));
                let st = solve(&p).status;
                if $cert {
                    assert_eq!(st, Status::PrimalInfeasible);
                } else {
                    // Known limitation (README): never reported as solved.
                    assert!(
                        matches!(st, Status::PrimalInfeasible | Status::IterationLimit),
                        "{st:?}"
                    );
                }
                let mut p = Problem::new();
                let x = p.add_var("x", 0.0, f64::INFINITY);
                p.add_objective_q(x.index(), -1.0);
                assert_eq!(solve(&p).status, Status::DualInfeasible);
            }

            proptest! {
                #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]
                #[test]
                fn agrees_with_reference(seed in proptest::collection::vec(-1.0f64..1.0, 8),
                                         n in 2usize..9, meq in 0usize..3, min in 0usize..4) {
                    let m_in = if $ineq { min } else { 0 };
                    let p = random_qp(&seed, n, meq.min(n - 1), m_in);
                    let s = solve(&p);
                    prop_assert!(s.status.is_solved(), "{:?}", s.status);
                    prop_assert!(p.max_violation(&s.x) < 1e-6);
                    if let Some(r) = reference() {
                        let t = backends::solve_with(r, &p, &Settings::default(), None).unwrap();
                        for (a, b) in s.x.iter().zip(&t.x) {
                            prop_assert!((a - b).abs() < 1e-5, "{:?} vs {:?}", s.x, t.x);
                        }
                        prop_assert!((s.objective - t.objective).abs() < 1e-5 * (1.0 + t.objective.abs()));
                    }
                }
            }
        }
    };
}

/// The reference backend random problems are compared against.
fn reference() -> Option<BackendId> {
    BackendId::Clarabel.is_compiled().then_some(BackendId::Clarabel)
}

// The direct equality-QP backend: always compiled, equality-only.
conformance_suite!(kkt, BackendId::Kkt, inequalities: false, certifies_infeasibility: true);
#[cfg(feature = "clarabel")]
conformance_suite!(clarabel, BackendId::Clarabel, inequalities: true, certifies_infeasibility: true);
// OSQP's ADMM does not certify the infeasibility of two contradictory rows
// on one variable within its iteration limit (it stops at the limit).
#[cfg(feature = "osqp")]
conformance_suite!(osqp, BackendId::Osqp, inequalities: true, certifies_infeasibility: false);

#[test]
fn missing_backends_say_not_compiled() {
    for id in BackendId::ALL {
        match backends::backend(id) {
            Ok(b) => assert_eq!(b.name(), id.name()),
            Err(e) => {
                assert!(!id.is_compiled());
                assert!(matches!(e, SolveError::NotCompiled { .. }), "{e}");
                assert!(e.to_string().contains("not compiled in"));
            }
        }
    }
    assert!("nope".parse::<BackendId>().is_err());
}
