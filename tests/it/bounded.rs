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
            // A direct method: one solve with the factor, no refinement.
            BackendId::Kkt => {
                assert_eq!(sol.iterations, 1, "{id}");
                assert!(
                    matches!(sol.status, Status::Optimal | Status::IterationLimit),
                    "{id}: {}",
                    sol.status
                );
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
    let limited = run_with(BackendId::Bnb, &p, &Settings::default(), &node_limit(10));
    assert_eq!(limited.status, Status::NodeLimit);
    assert!(limited.iterations <= 10, "{} nodes", limited.iterations);
    let bound = limited.bound().expect("a best bound is reported");
    assert!(
        bound <= full.objective + 1e-9,
        "bound {bound} above the optimum {}",
        full.objective
    );
    if !limited.x.is_empty() {
        // The incumbent: integral, feasible, no better than the optimum.
        assert!(p.max_violation(&limited.x) <= 1e-6);
        assert!(limited.x.iter().all(|v| v.abs() < 1e-6 || (v - 1.0).abs() < 1e-6));
        assert!(limited.objective >= full.objective - 1e-9 && bound <= limited.objective + 1e-9);
    }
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
    }
}

#[test]
fn planner_honours_its_depth_and_says_so() {
    let e = plan(&[model(3)], &infeasible(2), &PlanSettings::default()).unwrap_err();
    // 3 sequences of depth 1, 6 of depth 2.
    assert!(
        matches!(&e, PlanError::NoFeasiblePlan { depth: 2, nodes: 9, last } if !last.is_empty()),
        "{e}"
    );
    // The settings' depth overrides the problem's.
    let s = PlanSettings {
        max_depth: Some(1),
        ..PlanSettings::default()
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
            ..PlanSettings::default()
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
            ..PlanSettings::default()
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
