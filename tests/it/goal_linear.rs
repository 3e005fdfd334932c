//! `Goal::Linear` in planning: an equality between two features and a
//! range (lower and upper, or one side) on a sum, written in the problem
//! file's form, met by the planned trajectory.
use modeplan::backends;
use modeplan::learn::ModeModel;
use modeplan::plan::{plan, PlanSettings};
use modeplan::task::{CostSpec, Goal, PlanStatus, PlanningProblem, Search, PROBLEM_FORMAT};
use serde_json::{json, Value};

/// A 2-D point mass, features `a, b, va, vb`: mode "stay" (positions kept,
/// velocities zero) and "move" (`a' = a + va`, `b' = b + vb`), cost
/// `sum va^2 + vb^2`.
fn model() -> ModeModel {
    let row = |i: usize, j: usize| {
        let mut r = vec![0.0; 8];
        r[i] = 1.0;
        if j < 8 {
            r[j] = -1.0;
        }
        r
    };
    let mut moving = row(0, 4);
    moving[2] = 1.0;
    let mut moving_b = row(1, 5);
    moving_b[3] = 1.0;
    ModeModel::from_rows(
        ["a", "b", "va", "vb"].map(String::from).to_vec(),
        vec![
            ("stay".into(), vec![row(0, 4), row(1, 5), row(6, 8), row(7, 8)]),
            ("move".into(), vec![moving, moving_b]),
        ],
        Some(CostSpec {
            squared: vec![2, 3],
            differences: vec![],
        }),
    )
}

/// Starts at `a = 0, b = 1` at rest, 11 steps; `goals` in the file's form.
fn problem(goals: Value) -> PlanningProblem {
    let p = PlanningProblem {
        free_initial: Vec::new(),
        format: PROBLEM_FORMAT.into(),
        horizon: 11,
        initial: vec![0.0, 1.0, 0.0, 0.0],
        goals: vec![],
        obstacles: vec![],
        search: Search::Bfs { max_depth: 2 },
        cost: None,
        warm_start: None,
        features: None,
        lift: None,
    };
    let mut v = serde_json::to_value(p).expect("a problem serialises");
    v["goals"] = goals;
    PlanningProblem::from_json(&v.to_string()).expect("a valid problem")
}

fn last_state(goals: Value) -> Vec<f64> {
    let p = problem(goals);
    assert!(
        p.goals.iter().any(|g| matches!(g, Goal::Linear { .. })),
        "{:?}",
        p.goals
    );
    // The paper's search: the move mode alone is the shortest plan.
    let settings = PlanSettings {
        ..PlanSettings::paper()
    };
    let r = plan(&[model()], &p, &settings).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        matches!(r.status, PlanStatus::Optimal | PlanStatus::AlmostOptimal),
        "{}",
        r.status
    );
    assert_eq!(r.mode_sequence, vec![1], "the move mode is needed");
    r.states.last().expect("a trajectory").clone()
}

#[test]
fn an_equality_between_two_features_holds_at_the_end() {
    // a - b = 0 and a = 2 at the last step: b must move from 1 to 2.
    let x = last_state(json!([
        {"t": -1, "terms": [[0, 1.0], [1, -1.0]], "equals": 0.0},
        {"t": -1, "features": [0], "value": [2.0]}
    ]));
    assert!((x[0] - x[1]).abs() <= 1e-6, "a - b = {}", x[0] - x[1]);
    assert!((x[0] - 2.0).abs() <= 1e-6 && (x[1] - 2.0).abs() <= 1e-6, "{x:?}");
}

#[test]
fn a_range_on_a_sum_holds_at_the_end() {
    let goal = json!([{"t": -1, "terms": [[0, 1.0], [1, 1.0]], "lower": 3.0, "upper": 3.5}]);
    if backends::convex_backend_id().is_none() {
        // Inequalities need a convex backend: an error, not a plan without the goal.
        let e = plan(&[model()], &problem(goal), &PlanSettings::default()).unwrap_err();
        println!("without a convex backend: {e}");
        return;
    }
    // From a + b = 1 the cheapest move reaches the lower side, split evenly.
    let x = last_state(goal);
    let sum = x[0] + x[1];
    assert!((3.0 - 1e-6..=3.5 + 1e-6).contains(&sum), "a + b = {sum}");
    assert!((sum - 3.0).abs() <= 1e-5, "the lower side is active: {sum}");
    assert!((x[0] - 1.0).abs() <= 1e-5 && (x[1] - 2.0).abs() <= 1e-5, "{x:?}");
    // Only an upper side: a - b <= -2 (it starts at -1).
    let x = last_state(json!([{"t": -1, "terms": [[0, 1.0], [1, -1.0]], "upper": -2.0}]));
    assert!((x[0] - x[1] + 2.0).abs() <= 1e-5, "a - b = {}", x[0] - x[1]);
    assert!((x[0] + 0.5).abs() <= 1e-5 && (x[1] - 1.5).abs() <= 1e-5, "{x:?}");
}
