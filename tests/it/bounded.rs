//! Bounded work: every backend honours a tiny iteration limit and a tiny
//! time limit and says so in its status; branch and bound honours its node
//! limit and reports its bound and incumbent; the planner honours its depth
//! and its total time budget and says which one stopped it.
use std::time::{Duration, Instant};

use modeplan::backends::{BackendId, BackendOptions, BnbOptions, SolveRequest};
use modeplan::ir::{LinExpr, Problem, QuadExpr};
use modeplan::learn::ModeModel;
use modeplan::plan::{plan, PlanError, PlanSettings};
use modeplan::solver::{Settings, Solution, Status};
use modeplan::task::{CostSpec, Goal};
use modeplan::task::{PlanningProblem, Search, PROBLEM_FORMAT};

/// A chain of `n` variables pulled towards a ramp, with equality links
/// `x_{i+1} - x_i = 0.1` on every other pair (equalities only: `kkt`).
fn equality_qp(n: usize) -> Problem {
    let mut p = Problem::new();
    let x = p.add_free_vars(n);
    for (i, &v) in x.iter().enumerate() {
        p.add_squared_cost(&(v - i as f64), 1.0);
    }
    for i in (0..n - 1).step_by(2) {
        p.add_constraint((x[i + 1] - x[i]).eq(0.1));
    }
    p
}

/// The chain with box bounds and a linear inequality (convex: clarabel, osqp).
fn boxed_qp(n: usize) -> Problem {
    let mut p = equality_qp(n);
    for i in 0..n {
        let v = p.var(i).unwrap();
        p.set_bounds(v, -1.0, 1.0);
    }
    let sum = LinExpr::from_terms((0..n).map(|i| (p.var(i).unwrap(), 1.0)));
    p.add_constraint(sum.le(0.5));
    p
}

/// Two points that must stay 1 apart (non-convex: sqp).
fn nonconvex_qp() -> Problem {
    let mut p = Problem::new();
    let x = p.add_var("x", -5.0, 5.0);
    let y = p.add_var("y", -5.0, 5.0);
    p.add_squared_cost(&(x - 0.1), 1.0);
    p.add_squared_cost(&(y + 0.1), 1.0);
    let mut q = QuadExpr::new();
    q.add_square(&(x - y), -1.0);
    p.add_quadratic_constraint(&q, -1.0);
    p
}

/// A knapsack-like MIQP with 8 binaries (dozens of nodes: bnb).
fn miqp() -> Problem {
    let mut p = Problem::new();
    let z: Vec<_> = (0..8).map(|i| p.add_binary(&format!("z{i}"))).collect();
    let w: Vec<f64> = (0..8).map(|i| 1.0 + f64::from(i % 5) * 0.37).collect();
    for (i, &zi) in z.iter().enumerate() {
        p.add_squared_cost(&(zi - 0.5), 1.0 + 0.01 * i as f64);
    }
    let weight = LinExpr::from_terms(z.iter().copied().zip(w.iter().copied()));
    p.add_constraint(weight.between(3.3, 3.9));
    p
}

fn run(id: BackendId, p: &Problem, s: &Settings) -> Solution {
    run_with(id, p, s, &BackendOptions::default())
}

fn run_with(id: BackendId, p: &Problem, s: &Settings, o: &BackendOptions) -> Solution {
    SolveRequest::new(p)
        .backend(id)
        .settings(s)
        .options(o)
        .solve()
        .unwrap_or_else(|e| panic!("{id}: {e}"))
}

fn node_limit(n: usize) -> BackendOptions {
    BackendOptions {
        bnb: BnbOptions {
            node_limit: n,
            ..BnbOptions::default()
        },
        ..BackendOptions::default()
    }
}

fn cases() -> Vec<(BackendId, Problem)> {
    let mut v = vec![(BackendId::Kkt, equality_qp(40))];
    for id in [
        BackendId::Clarabel,
        BackendId::Osqp,
        BackendId::Sqp,
        BackendId::Bnb,
    ] {
        if id.is_compiled() {
            let p = match id {
                BackendId::Sqp => nonconvex_qp(),
                BackendId::Bnb => miqp(),
                _ => boxed_qp(40),
            };
            v.push((id, p));
        }
    }
    v
}

#[test]
fn every_backend_honours_a_tiny_iteration_limit() {
    for (id, p) in cases() {
        let full = run(id, &p, &Settings::default());
        assert!(full.is_solved(), "{id}: {}", full.status);
        let s = Settings {
            max_iter: Some(1),
            ..Settings::default()
        };
        let sol = run_with(id, &p, &s, &node_limit(1));
        match id {
            // A direct method: `max_iter` counts the solves with the factor,
            // so one is the solve without refinement. On this well-conditioned
            // chain that solve already meets the tolerances: `Optimal`, and
            // the point is checked here, not taken on trust. When one solve is
            // not enough the status is `IterationLimit`
            // (`kkt_reports_the_iteration_limit_when_refinement_is_cut`).
            BackendId::Kkt => {
                assert_eq!(sol.iterations, 1, "{id}");
                assert_eq!(sol.status, Status::Optimal, "{id}");
                assert_kkt_point(&p, &sol, 1e-8);
            }
            // The node limit is the limit of branch and bound.
            BackendId::Bnb => assert_eq!(sol.status, Status::NodeLimit, "{id}"),
            _ => {
                assert_eq!(sol.status, Status::IterationLimit, "{id}");
                assert!(sol.iterations <= 1, "{id}: {} iterations", sol.iterations);
            }
        }
    }
}

/// `x` meets the rows and, with the returned duals, stationarity
/// `Px + q + A'y = 0` of an equality-constrained QP, to `tol`.
fn assert_kkt_point(p: &Problem, sol: &Solution, tol: f64) {
    assert_eq!(sol.x.len(), p.num_vars(), "{}: x", sol.backend);
    let violation = p.max_violation(&sol.x);
    assert!(violation <= tol, "{}: violation {violation}", sol.backend);
    let px = p.p_upper_csc().sym_upper_mul_vec(&sol.x);
    let aty = p.linear_csc().tmul_vec(&sol.duals.linear);
    let q = &p.objective().q;
    let worst = (0..p.num_vars())
        .map(|i| (px[i] + q[i] + aty[i]).abs())
        .fold(0.0, f64::max);
    assert!(
        worst <= tol * (1.0 + q.iter().fold(0.0, |m, v| v.abs().max(m))),
        "{}: stationarity {worst}",
        sol.backend
    );
}

/// `kkt` with a primal regularisation far above the rounding level: one
/// solve with the factor is off by about `rho / P_ii`, refinement removes
/// it. Cut to one solve (`max_iter = 1`), the result is `IterationLimit`
/// with that last point, never a verdict on the problem.
#[test]
fn kkt_reports_the_iteration_limit_when_refinement_is_cut() {
    let p = equality_qp(40);
    let mut o = BackendOptions::default();
    o.kkt.rho_rel = 1e-2;
    let full = run_with(BackendId::Kkt, &p, &Settings::default(), &o);
    assert_eq!(full.status, Status::Optimal);
    assert!(full.iterations > 2, "{} solves", full.iterations);
    assert_kkt_point(&p, &full, 1e-8);
    for cap in [1, 2] {
        let s = Settings {
            max_iter: Some(cap),
            ..Settings::default()
        };
        let cut = run_with(BackendId::Kkt, &p, &s, &o);
        assert_eq!(cut.status, Status::IterationLimit, "max_iter {cap}");
        assert_eq!(cut.iterations, cap);
        assert_eq!(cut.x.len(), p.num_vars(), "the last point is returned");
        let off = cut
            .x
            .iter()
            .zip(&full.x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(off > 1e-8 && off < 1.0, "max_iter {cap}: {off} from the optimum");
    }
    // Enough solves to converge: the limit is not reached.
    let s = Settings {
        max_iter: Some(full.iterations),
        ..Settings::default()
    };
    let enough = run_with(BackendId::Kkt, &p, &s, &o);
    assert_eq!(
        (enough.status, enough.iterations),
        (Status::Optimal, full.iterations)
    );
    assert_eq!(enough.x, full.x);
}

#[test]
fn every_backend_honours_a_tiny_time_limit() {
    for (id, p) in cases() {
        let s = Settings {
            time_limit: Some(Duration::from_nanos(1)),
            ..Settings::default()
        };
        let start = Instant::now();
        let sol = run(id, &p, &s);
        assert_eq!(sol.status, Status::TimeLimit, "{id}");
        assert!(
            start.elapsed() < Duration::from_secs(1),
            "{id}: {:?}",
            start.elapsed()
        );
    }
}

#[test]
fn branch_and_bound_honours_its_node_limit_with_bound_and_incumbent() {
    if !BackendId::Bnb.is_compiled() {
        return;
    }
    let p = miqp();
    let full = run(BackendId::Bnb, &p, &Settings::default());
    assert_eq!(full.status, Status::Optimal);
    assert!(full.iterations > 10, "{} nodes", full.iterations);
    // Every limit below the full count: no incumbent (an empty `x`, no objective) until
    // the first one is found, and from then on an incumbent, integral,
    // feasible, no better than the optimum and never worse than the one of
    // a smaller limit; the bound only rises. One node is the root
    // relaxation, which is fractional: no incumbent there.
    let mut first = None;
    let mut last: Option<(f64, f64)> = None;
    for n in 1..full.iterations {
        let sol = run_with(BackendId::Bnb, &p, &Settings::default(), &node_limit(n));
        assert_eq!((sol.status, sol.iterations), (Status::NodeLimit, n));
        let bound = sol.bound().expect("a best bound is reported");
        if sol.x.is_empty() {
            assert!(
                first.is_none(),
                "{n} nodes: the incumbent of {first:?} nodes is lost"
            );
            assert!(sol.objective.is_nan(), "{n} nodes: objective {}", sol.objective);
        } else {
            first = first.or(Some(n));
            assert_eq!(sol.x.len(), p.num_vars());
            assert!(p.max_violation(&sol.x) <= 1e-6);
            assert!(sol.x.iter().all(|v| v.abs() < 1e-6 || (v - 1.0).abs() < 1e-6));
            assert!((sol.objective - p.objective_value(&sol.x)).abs() <= 1e-9);
            assert!(sol.objective >= full.objective - 1e-9 && bound <= sol.objective + 1e-9);
        }
        if let Some((b, v)) = last {
            assert!(bound >= b - 1e-9, "{n} nodes: bound {bound} below {b}");
            assert!(
                sol.x.is_empty() || sol.objective <= v + 1e-9,
                "{n} nodes: incumbent worse"
            );
        }
        last = Some((
            bound,
            if sol.x.is_empty() {
                f64::INFINITY
            } else {
                sol.objective
            },
        ));
        assert!(bound <= full.objective + 1e-9);
    }
    let first = first.expect("an incumbent before the tree is exhausted");
    assert!(first > 1, "the root relaxation is fractional");
}

/// `m` modes for a 1-D point mass (p, v): mode 0 "move" (p' = p + v), the
/// others "stay" variants (p' = c p).
fn model(m: usize) -> ModeModel {
    let mut modes = vec![("move".to_string(), vec![vec![1.0, 1.0, -1.0, 0.0]])];
    for i in 1..m {
        modes.push((
            format!("stay{i}"),
            vec![vec![1.0 + 0.1 * i as f64, 0.0, -1.0, 0.0]],
        ));
    }
    let mut model = ModeModel::from_rows(
        vec!["p".into(), "v".into()],
        modes,
        Some(CostSpec {
            squared: vec![1],
            differences: vec![],
        }),
    );
    model.mode_sequence = vec![0];
    model
}

/// The paper's search (any mode after any other): the node counts below are its.
fn papers() -> PlanSettings {
    PlanSettings {
        ..PlanSettings::paper()
    }
}

/// Contradictory final goals: no node is feasible, so only a limit ends the search.
fn infeasible(max_depth: usize) -> PlanningProblem {
    let goal = |v: f64| Goal::Point {
        t: -1,
        features: vec![0],
        value: vec![v],
    };
    PlanningProblem {
        free_initial: Vec::new(),
        format: PROBLEM_FORMAT.into(),
        horizon: 41,
        initial: vec![0.0, 0.0],
        goals: vec![goal(1.0), goal(2.0)],
        obstacles: vec![],
        search: Search::Bfs { max_depth },
        cost: None,
        warm_start: None,
        features: None,
        lift: None,
    }
}

#[test]
fn planner_honours_its_depth_and_says_so() {
    let e = plan(&[model(3)], &infeasible(2), &papers()).unwrap_err();
    // 3 sequences of depth 1, 6 of depth 2.
    assert!(
        matches!(&e, PlanError::NoFeasiblePlan { depth: 2, nodes: 9, last } if !last.is_empty()),
        "{e}"
    );
    // The settings' depth overrides the problem's.
    let s = PlanSettings {
        max_depth: Some(1),
        ..papers()
    };
    let e = plan(&[model(3)], &infeasible(2), &s).unwrap_err();
    assert!(
        matches!(
            &e,
            PlanError::NoFeasiblePlan {
                depth: 1,
                nodes: 3,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn planner_honours_its_time_budget_and_says_so() {
    for parallel in [false, true] {
        // A spent budget: no node starts.
        let s = PlanSettings {
            time_budget: Some(Duration::ZERO),
            parallel,
            ..papers()
        };
        let e = plan(&[model(6)], &infeasible(4), &s).unwrap_err();
        assert_eq!(
            e,
            PlanError::TimeBudget {
                budget_ms: 0,
                nodes: 0,
                depth: 1
            }
        );
        // 6 + 30 + 150 + 750 nodes would take far longer than 5 ms.
        let s = PlanSettings {
            time_budget: Some(Duration::from_millis(5)),
            parallel,
            ..papers()
        };
        let start = Instant::now();
        let e = plan(&[model(6)], &infeasible(4), &s).unwrap_err();
        let took = start.elapsed();
        match e {
            PlanError::TimeBudget {
                budget_ms: 5,
                nodes,
                depth,
            } => {
                assert!(nodes < 936 && depth <= 4, "{nodes} nodes, depth {depth}");
            }
            other => panic!("expected the time budget, got {other}"),
        }
        assert!(took < Duration::from_millis(500), "budget 5 ms, took {took:?}");
    }
}
