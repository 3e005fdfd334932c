//! No silent bad plans: a plan that is not certified feasible is never
//! returned as `Ok` by the library nor written with exit status 0 by
//! `modeplan plan`; with `--best-effort` it is written with
//! `"status": "infeasible"`, and the command still fails.
use std::path::{Path, PathBuf};

use crate::common::{modeplan, point_mass};
use modeplan::learn::ModeModel;
use modeplan::plan::{plan, plan_best_effort, PlanError, PlanSettings};
use modeplan::task::{Goal, Plan, PlanStatus, PlanningProblem, Search};

/// Obstacles make the node non-convex: SQP, which needs a convex backend.
#[cfg(feature = "clarabel")]
mod iteration_limit {
    use super::*;
    use crate::common::free_point;
    use modeplan::solver::Settings;
    use modeplan::task::Obstacle;

    /// From (0, 0) to (2, 0) in 10 steps past a box across the straight line:
    /// the SQP needs more than one iteration to leave it.
    fn around_a_box() -> PlanningProblem {
        PlanningProblem::new(
            10,
            vec![0.0; 4],
            vec![Goal::Point {
                t: -1,
                features: vec![0, 1],
                value: vec![2.0, 0.0],
            }],
            vec![Obstacle::cuboid(vec![0, 1], vec![1.0, 0.1], vec![0.5, 0.8])],
            Search::Sequence { sequence: vec![0] },
        )
    }

    fn with_max_iter(it: Option<usize>) -> PlanSettings {
        PlanSettings {
            solver: Settings {
                max_iter: it,
                ..PlanSettings::default().solver
            },
            ..PlanSettings::default()
        }
    }

    /// The settings the reported case was planned with: the SQP alone
    /// (no branch and bound after it) with the midpoint of each move
    /// checked only.
    fn sqp_only(s: PlanSettings) -> PlanSettings {
        PlanSettings {
            checks_per_move: 1,
            disjunctive_fallback: false,
            ..s
        }
    }

    /// The box of [`around_a_box`] twice as tall, `(1, 0.1)` ± `(0.5, 1.6)`.
    fn around_a_tall_box() -> PlanningProblem {
        let mut p = around_a_box();
        p.obstacles = vec![Obstacle::cuboid(vec![0, 1], vec![1.0, 0.1], vec![0.5, 1.6])];
        p
    }

    /// Checks, independently of the planner, that `states` go from the origin
    /// to (2, 0) by `p' = p + v` with every step and every move's midpoint
    /// outside the box of [`around_a_box`].
    fn really_around_the_box(states: &[Vec<f64>]) {
        really_around(states, 0.8, 1)
    }

    /// The same for the box centred at `(1, 0.1)` with half extents
    /// `(0.5, h)`, at the `per_move` evenly spaced points of every move.
    fn really_around(states: &[Vec<f64>], h: f64, per_move: usize) {
        let outside = |x: f64, y: f64| (x - 1.0).abs() >= 0.5 - 1e-5 || (y - 0.1).abs() >= h - 1e-5;
        assert!(states[0].iter().all(|v| v.abs() < 1e-9), "{:?}", states[0]);
        let last = &states[states.len() - 1];
        assert!((last[0] - 2.0).abs() < 1e-5 && last[1].abs() < 1e-5, "{last:?}");
        for w in states.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            assert!(
                (a[0] + a[2] - b[0]).abs() < 1e-3 && (a[1] + a[3] - b[1]).abs() < 1e-3,
                "{w:?}"
            );
            assert!(outside(b[0], b[1]), "a step inside the box: {states:?}");
            for q in 1..=per_move {
                let f = q as f64 / (per_move + 1) as f64;
                assert!(
                    outside(a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])),
                    "a move through the box: {states:?}"
                );
            }
        }
    }

    /// The disjunctive form, seeded by the face form: branch and bound on
    /// the workspace box starts from a clear incumbent, so the node is a
    /// plan that really goes round the box, with its gap stated; a tree
    /// cut at one relaxation still returns the incumbent, certified.
    #[test]
    fn the_disjunctive_form_starts_from_an_incumbent_and_states_its_gap() {
        use modeplan::plan::ObstacleForm;
        let m = [free_point()];
        let s = PlanSettings {
            obstacle_form: ObstacleForm::Disjunctive,
            ..PlanSettings::default()
        };
        let p = plan(&m, &around_a_box(), &s).unwrap();
        assert_eq!(p.stats.backend.to_string(), "bnb");
        let gap = p.stats.mip_gap.expect("branch and bound states its gap");
        assert!((0.0..=1.0).contains(&gap), "gap {gap}");
        really_around_the_box(&p.states);
        let cut = PlanSettings {
            mip_node_limit: 1,
            ..s
        };
        let q = plan(&m, &around_a_box(), &cut).unwrap();
        assert!(q.status.is_certified(), "{:?}", q.status);
        really_around_the_box(&q.states);
        assert!(q.objective >= p.objective - 1e-6 * p.objective.abs().max(1.0));
    }

    /// The reported case: an SQP node stopped at its iteration limit. Its
    /// point fails the planner's check (one iteration leaves it inside the
    /// box), so it is no plan; with the default limit the point
    /// passes, and the plan may say `iteration_limit` because it is certified.
    #[test]
    fn an_iteration_limited_point_that_fails_the_check_is_not_a_plan() {
        let m = [free_point()];
        // A box twice as tall: round the original one, the warm start
        // moved off its centre already clears it in one iteration.
        let around_a_box = around_a_tall_box;
        let e = plan(&m, &around_a_box(), &sqp_only(with_max_iter(Some(1)))).unwrap_err();
        match &e {
            PlanError::NoFeasiblePlan { last, .. } => {
                assert!(last.contains("inside an obstacle"), "{last}")
            }
            other => panic!("expected no feasible plan, got {other:?}"),
        }
        let f = plan_best_effort(&m, &around_a_box(), &sqp_only(with_max_iter(Some(1)))).unwrap_err();
        assert_eq!(f.error, e);
        let best = f.best_effort.expect("the node returned a trajectory");
        assert_eq!(best.status, PlanStatus::Infeasible);
        let reason = best.reason.as_deref().unwrap_or_default();
        assert!(reason.contains("iteration_limit"), "{reason}");
        best.validate().unwrap();
        // Enough iterations: certified, whatever status the solve ended with,
        // and the trajectory really goes around.
        let ok = plan(&m, &around_a_box(), &sqp_only(PlanSettings::default())).unwrap();
        assert!(ok.status.is_certified() && ok.reason.is_none(), "{:?}", ok.status);
        really_around_the_box(&ok.states);
        let same = plan_best_effort(&m, &around_a_box(), &sqp_only(PlanSettings::default())).unwrap();
        assert_eq!((same.status, same.states), (ok.status, ok.states));
    }

    /// The same through the command line: `modeplan plan` falls back by
    /// default and writes a certified plan; `--disjunctive-fallback off`
    /// writes none and fails with one line.
    #[test]
    fn cli_falls_back_to_branch_and_bound_unless_told_not_to() {
        let dir = files("fallback", &free_point(), &around_a_tall_box());
        let (code, _, err) = plan_cli(&dir, &["--disjunctive-fallback", "off", "-o", "off.json"]);
        assert_eq!(code, Some(2), "{err}");
        one_error_line(&err, "no feasible plan");
        assert!(!dir.join("off.json").exists());
        let (code, _, err) = plan_cli(&dir, &["-o", "on.json"]);
        assert_eq!(code, Some(0), "{err}");
        let p = Plan::from_path(dir.join("on.json")).unwrap();
        assert!(p.status.is_certified(), "{:?}", p.status);
        assert_eq!(p.stats.backend.to_string(), "bnb");
        really_around(&p.states, 1.6, 3);
    }

    /// The SQP is local: with 3 points checked per move it stalls, locally
    /// infeasible, round the tall box (its circumscribed ellipse pushes the
    /// points sideways, and the move across cannot follow). The node is
    /// then solved again by branch and bound over the faces, whose plan
    /// really goes round; without that fallback there is no plan.
    #[test]
    fn a_node_the_sqp_cannot_solve_is_solved_by_branch_and_bound() {
        let m = [free_point()];
        let s = PlanSettings::default();
        assert_eq!((s.checks_per_move, s.disjunctive_fallback), (3, true));
        let alone = PlanSettings {
            disjunctive_fallback: false,
            ..s.clone()
        };
        match plan(&m, &around_a_tall_box(), &alone).unwrap_err() {
            PlanError::NoFeasiblePlan { .. } => {}
            other => panic!("expected no feasible plan, got {other:?}"),
        }
        let p = plan(&m, &around_a_tall_box(), &s).unwrap();
        assert!(p.status.is_certified(), "{:?}", p.status);
        assert_eq!(p.stats.backend.to_string(), "bnb");
        // Every step and every checked quarter point outside the box.
        really_around(&p.states, 1.6, 3);
    }
}

/// The point mass with its stay mode only, asked to reach p = 1: every node
/// breaks its mode rows.
fn stay_only() -> (ModeModel, PlanningProblem) {
    let mut m = point_mass();
    m.modes.truncate(1);
    m.mode_sequence = vec![0];
    let p = PlanningProblem::new(
        11,
        vec![0.0, 0.0],
        vec![Goal::Point {
            t: -1,
            features: vec![0],
            value: vec![1.0],
        }],
        vec![],
        Search::Bfs { max_depth: 2 },
    );
    (m, p)
}

#[test]
fn the_best_effort_plan_is_the_least_bad_node_and_an_error() {
    let (m, p) = stay_only();
    // The paper's search: [0] is its only sequence (the default would
    // also try [0, 0], the demonstrated task twice).
    let papers = PlanSettings {
        ..PlanSettings::paper()
    };
    let f = plan_best_effort(std::slice::from_ref(&m), &p, &papers).unwrap_err();
    assert!(
        matches!(f.error, PlanError::NoFeasiblePlan { depth: 2, .. }),
        "{}",
        f.error
    );
    assert_eq!(f.to_string(), f.error.to_string());
    let best = f.best_effort.expect("a trajectory");
    assert_eq!(best.status, PlanStatus::Infeasible);
    assert_eq!(best.mode_sequence, vec![0]);
    assert_eq!(best.stats.nodes_expanded, 1);
    let reason = best.reason.clone().unwrap_or_default();
    assert!(reason.starts_with("[0]: mode residual"), "{reason}");
    // It reaches the goal (a hard constraint) by breaking the stay rows.
    assert!((best.states[10][0] - 1.0).abs() < 1e-6, "{:?}", best.states);
    // Round trip through the file format.
    let text = serde_json::to_string(&*best).unwrap();
    assert_eq!(Plan::from_json(&text).unwrap(), *best);
    // `plan` says the same, without the trajectory.
    assert_eq!(plan(&[m], &p, &papers).unwrap_err(), f.error);
}

#[test]
fn a_plan_file_names_its_status_field() {
    let with = |status: &str| {
        let v = serde_json::json!({
            "format": "modeplan.plan/1",
            "status": status,
            "mode_sequence": [0],
            "switch_times": [],
            "states": [[0.0], [1.0]],
            "objective": 1.0,
            "stats": {"nodes_expanded": 1, "solve_ms": 0.1, "backend": "kkt"}
        });
        Plan::from_json(&v.to_string())
            .map(|p| p.status)
            .map_err(|e| e.to_string())
    };
    for s in PlanStatus::ALL {
        assert_eq!(with(s.as_str()), Ok(s));
    }
    assert_eq!(with("bogus"), Err("status: unknown status \"bogus\"".to_string()));
    let e = with("primal_infeasible").unwrap_err();
    assert!(
        e.starts_with("status: unknown status \"primal_infeasible\""),
        "{e}"
    );
    assert!(e.contains("\"infeasible\""), "{e}");
}

/// A scratch directory with the model and problem files.
fn files(name: &str, model: &ModeModel, problem: &PlanningProblem) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("plan_status")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    std::fs::write(dir.join("model.json"), model.to_json()).unwrap();
    std::fs::write(dir.join("problem.json"), serde_json::to_string(problem).unwrap()).unwrap();
    dir
}

/// `modeplan plan` in `dir` with `extra` flags: exit code, stdout, stderr.
fn plan_cli(dir: &Path, extra: &[&str]) -> (Option<i32>, String, String) {
    let mut args = vec!["plan", "--model", "model.json", "--problem", "problem.json"];
    args.extend_from_slice(extra);
    let out = modeplan(Some(dir), &[], &args);
    let text = |b: Vec<u8>| String::from_utf8(b).expect("UTF-8");
    (out.status.code(), text(out.stdout), text(out.stderr))
}

/// One line on stderr, `error: ...` naming `what`.
fn one_error_line(err: &str, what: &str) {
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: ") && err.ends_with('\n') && err.contains(what),
        "{err}"
    );
}

#[test]
fn cli_writes_no_uncertified_plan_without_best_effort() {
    let (m, p) = stay_only();
    let dir = files("no_best_effort", &m, &p);
    let (code, out, err) = plan_cli(&dir, &["-o", "plan.json"]);
    assert_ne!(code, Some(0), "{err}");
    assert_eq!(code, Some(2), "{err}");
    one_error_line(&err, "no feasible plan up to depth 2");
    assert!(out.is_empty(), "{out}");
    assert!(!dir.join("plan.json").exists());
    // Contradicting goals: the same, also on standard output.
    let mut p2 = p.clone();
    p2.goals.push(Goal::Point {
        t: -1,
        features: vec![0],
        value: vec![2.0],
    });
    let dir = files("contradicting", &point_mass(), &p2);
    let (code, out, err) = plan_cli(&dir, &["-o", "-"]);
    assert_eq!(code, Some(2), "{err}");
    one_error_line(&err, "no feasible plan");
    assert!(out.is_empty(), "{out}");
}

#[test]
fn cli_best_effort_writes_an_infeasible_plan_and_fails() {
    let (m, p) = stay_only();
    let dir = files("best_effort", &m, &p);
    let (code, out, err) = plan_cli(&dir, &["--best-effort", "-o", "plan.json"]);
    assert_eq!(code, Some(2), "{err}");
    one_error_line(&err, "no feasible plan up to depth 2");
    assert!(
        err.contains("status infeasible") && err.contains("plan.json"),
        "{err}"
    );
    assert!(out.is_empty(), "{out}");
    let written = Plan::from_path(dir.join("plan.json")).expect("a modeplan.plan/1 file");
    assert_eq!(written.format, "modeplan.plan/1");
    assert_eq!(written.status, PlanStatus::Infeasible);
    assert!(written
        .reason
        .as_deref()
        .unwrap_or_default()
        .contains("mode residual"));
    let raw: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("plan.json")).unwrap()).unwrap();
    assert_eq!(raw["status"], "infeasible");
    // On standard output, the same plan.
    let (code, out, err) = plan_cli(&dir, &["--best-effort", "-o", "-"]);
    assert_eq!(code, Some(2), "{err}");
    one_error_line(&err, "standard output");
    assert_eq!(
        Plan::from_json(&out).unwrap().mode_sequence,
        written.mode_sequence
    );
}

#[test]
fn cli_writes_a_certified_plan_as_before() {
    let (_, p) = stay_only();
    let dir = files("certified", &point_mass(), &p);
    for extra in [&[][..], &["--best-effort"][..]] {
        // The paper's search: the move mode alone is the shortest plan.
        let mut args = extra.to_vec();
        args.extend(["--transitions", "any", "-o", "plan.json"]);
        let (code, _, err) = plan_cli(&dir, &args);
        assert_eq!(code, Some(0), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("plan: modes [1]"), "{err}");
        let text = std::fs::read_to_string(dir.join("plan.json")).unwrap();
        assert!(!text.contains("reason"), "{text}");
        let written = Plan::from_json(&text).unwrap();
        assert_eq!(written.status, PlanStatus::Optimal);
    }
}
