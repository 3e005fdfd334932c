//! Regression tests for what fuzzing found (`fuzz/`, see the README's
//! Robustness section): each input reproduces a finding, now answered
//! correctly.
use modeplan::backends::{self, BackendId, SolveRequest};
use modeplan::io::read_lp;
use modeplan::ir::{Attribute, Problem};
use modeplan::learn::{ModeConstraints, ModeModel, MODEL_FORMAT};
use modeplan::plan::{plan, PlanError, PlanSettings};
use modeplan::solver::{SolveError, Status};
use modeplan::task::{CostSpec, Goal};
use modeplan::task::{Obstacle, PlanningProblem, Search, PROBLEM_FORMAT};

/// Fuzz target `planner`: an obstacle naming feature 2 of a 2-feature model
/// was silently ignored (its points read as "outside") and a plan returned.
#[test]
fn planner_rejects_an_obstacle_on_a_missing_feature() {
    let model = ModeModel {
        format: MODEL_FORMAT.into(),
        features: vec!["p".into(), "v".into()],
        modes: vec![ModeConstraints {
            name: "move".into(),
            w: vec![vec![1.0, 1.0, -1.0, 0.0]],
            spectrum: None,
            boundary: None,
            duration: None,
        }],
        fixed: vec![],
        mode_sequence: vec![0],
        cost: Some(CostSpec {
            squared: vec![1],
            differences: vec![],
        }),
        scales: None,
        acceleration: None,
        training: None,
    };
    let problem = PlanningProblem {
        free_initial: Vec::new(),
        format: PROBLEM_FORMAT.into(),
        horizon: 5,
        initial: vec![0.0, 0.0],
        goals: vec![Goal::Point {
            t: -1,
            features: vec![0],
            value: vec![1.0],
        }],
        obstacles: vec![Obstacle::cuboid(vec![0, 2], vec![0.5, 0.0], vec![1.0, 1.0])],
        search: Search::Bfs { max_depth: 1 },
        cost: None,
        warm_start: None,
        features: None,
        lift: None,
    };
    let e = plan(&[model], &problem, &PlanSettings::default()).unwrap_err();
    assert_eq!(
        e,
        PlanError::Invalid("problem: obstacles[0].features: feature index 2 out of range (k = 2)".into())
    );
}

/// Fuzz target `ir_solve`: a linear row free on both sides (`-inf <= 3.75 x <= inf`)
/// left the problem "equality-only", the chooser picked `kkt`, which read the
/// row as `3.75 x = inf` and returned `optimal` with `x = inf`.
#[test]
fn a_free_row_is_not_an_equality() {
    let mut p = Problem::new();
    let x = p.add_free_var();
    p.add_objective(-1.25 * (x * x));
    p.add_objective(7.921875 * (x * x));
    p.add_constraint((3.75 * x).between(f64::NEG_INFINITY, f64::INFINITY));
    assert!(p.attributes().contains(Attribute::LinearInequalities));
    assert!(matches!(
        SolveRequest::new(&p).backend(BackendId::Kkt).solve(),
        Err(SolveError::Unsupported { backend: "kkt", .. })
    ));
    if BackendId::Clarabel.is_compiled() {
        let sol = backends::solve(&p).unwrap();
        assert_eq!((sol.backend, sol.status), ("clarabel", Status::Optimal));
        assert!(sol.x[0].abs() < 1e-6, "{:?}", sol.x);
    }
}

/// Fuzz target `lp`: a quadratic row whose quadratic part has coefficient 0
/// (`x + 0 [ x^2 + y^2 ] <= 4`) is written back as a linear row; the written
/// file is the same problem (the fuzz check compared row kinds, not rows).
#[test]
fn a_quadratic_row_without_quadratic_terms_round_trips_as_linear() {
    let text = "Minimize\n obj: - x - y\nSubject To\n q1: x + 0 [ x^2 + y^2 ] <= 4\n c: y <= 1\nEnd\n";
    let m = read_lp(text).unwrap();
    assert_eq!((m.problem.linear().len(), m.problem.quadratic().len()), (1, 1));
    let back = read_lp(&m.problem.write_lp()).unwrap();
    assert_eq!(
        (back.problem.linear().len(), back.problem.quadratic().len()),
        (2, 0)
    );
    for point in [[4.0, 1.0], [4.5, 0.0], [0.0, 1.5]] {
        assert_eq!(
            m.problem.max_violation(&point) == 0.0,
            back.problem.max_violation(&point) == 0.0,
            "{point:?}"
        );
    }
}

/// Fuzz target `ir_solve` (kkt against clarabel): two consistent rows of full
/// rank whose multipliers are huge (~1e11); the rounding of the dual
/// residual stalled the refinement before the primal residual was removed,
/// and `kkt` reported `primal_infeasible` for a feasible problem. Full-rank
/// rows are always consistent: the failure is now `numerical_error`.
#[test]
fn kkt_verdicts_need_significant_residuals() {
    let mut p = Problem::new();
    let v = p.add_free_vars(3);
    p.add_objective(214.6875 * (v[1] * v[1]));
    p.add_constraint((127.0 * v[0] + 0.25 * v[1]).eq(127.0));
    p.add_constraint((0.25 * v[0]).eq(127.0));
    let sol = SolveRequest::new(&p).backend(BackendId::Kkt).solve().unwrap();
    assert_eq!(sol.equality_rank(), Some(2));
    assert!(
        matches!(
            sol.status,
            Status::Optimal | Status::AlmostOptimal | Status::NumericalError
        ),
        "{}",
        sol.status
    );
    if sol.is_solved() {
        assert!((sol.x[0] - 508.0).abs() < 1e-6 && (sol.x[1] + 257_556.0).abs() < 1e-3);
    }
    if BackendId::Clarabel.is_compiled() {
        let c = SolveRequest::new(&p)
            .backend(BackendId::Clarabel)
            .solve()
            .unwrap();
        assert_eq!(c.status, Status::Optimal);
        assert!((c.x[0] - 508.0).abs() < 1e-6, "{:?}", c.x);
    }
    // The same with -88 in place of 127: the dual residual stayed at its
    // rounding level (~1e-2 next to terms of ~1e8) and `kkt` said
    // `dual_infeasible`, impossible with q = 0.
    let mut d = Problem::new();
    let v = d.add_free_vars(3);
    d.add_objective(214.6875 * (v[1] * v[1]));
    d.add_constraint((-88.0 * v[0] + 0.25 * v[1]).eq(127.0));
    d.add_constraint((0.25 * v[0]).eq(127.0));
    let sol = SolveRequest::new(&d).backend(BackendId::Kkt).solve().unwrap();
    assert!(
        matches!(
            sol.status,
            Status::Optimal | Status::AlmostOptimal | Status::NumericalError
        ),
        "{}",
        sol.status
    );
    if sol.is_solved() {
        assert!(
            d.max_violation(&sol.x) < 1e-6 * (1.0 + sol.x[1].abs()),
            "{:?}",
            sol.x
        );
    }
    // Inconsistent rows (rank 1 of 2) are still primal infeasible, and a
    // cost pulling along a free direction is still unbounded.
    let mut q = Problem::new();
    let v = q.add_free_vars(2);
    q.add_objective(0.5 * (v[0] * v[0]));
    q.add_objective(0.5 * (v[1] * v[1]));
    q.add_constraint((v[0] + v[1]).eq(1.0));
    q.add_constraint((v[0] + v[1]).eq(2.0));
    let sol = SolveRequest::new(&q).backend(BackendId::Kkt).solve().unwrap();
    assert_eq!(sol.status, Status::PrimalInfeasible);
    let mut u = Problem::new();
    let v = u.add_free_vars(2);
    u.add_objective(0.5 * (v[0] * v[0]));
    u.add_linear_objective(-v[1]);
    let sol = SolveRequest::new(&u).backend(BackendId::Kkt).solve().unwrap();
    assert_eq!(sol.status, Status::DualInfeasible);
}
