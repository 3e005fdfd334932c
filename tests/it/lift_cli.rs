//! Lifting through the problem file: `features` and `lift` make
//! `modeplan plan` plan a two-block world with one-block models, as the
//! built-in stacking evaluation does.
#![cfg(feature = "sim")]

use modeplan::envs::{self, Task};

use crate::cli::{json_file, ok, rejected, scratch};

#[test]
fn plan_lifts_one_block_models_named_by_the_problem() {
    let dir = scratch("lift_cli");
    ok(&dir, &["reproduce", "--trials", "1", "--out", "repro"]);
    let trial = envs::sample_trial(Task::Block2dStack, 0).unwrap();
    assert!(
        trial.problem.lift.is_some(),
        "the built-in stacking problem lifts by its fields"
    );
    std::fs::write(dir.join("stack.json"), trial.problem.to_json()).unwrap();
    let plan_args = [
        "plan",
        "--model",
        "repro/block2d-pick.model.json",
        "--model",
        "repro/block2d-push.model.json",
        "--problem",
        "stack.json",
        "--obstacle-form",
        "faces",
        "--segment-lengths",
        "demonstrated",
        "-o",
        "plan.json",
    ];
    ok(&dir, &plan_args);
    let plan = json_file(&dir.join("plan.json"));
    let states: Vec<Vec<f64>> = serde_json::from_value(plan["states"].clone()).unwrap();
    assert_eq!(states[0].len(), 14, "the plan is in the two-block world");
    let outcome = envs::execute(&trial, &states).unwrap();
    assert!(
        outcome.success,
        "the lifted plan stacks the blocks (score {})",
        outcome.score
    );

    // Without `lift` the one-block models do not fit the problem.
    let mut unlifted = trial.problem.clone();
    unlifted.lift = None;
    std::fs::write(dir.join("stack.json"), unlifted.to_json()).unwrap();
    rejected(&dir, &plan_args, "no `lift` entry names their object");
    // `lift` without `features`, and an object the features do not name.
    let mut bad = trial.problem.clone();
    bad.features = None;
    std::fs::write(dir.join("stack.json"), bad.to_json()).unwrap();
    rejected(&dir, &plan_args, "lift: needs `features`");
    let mut bad = trial.problem.clone();
    bad.lift
        .as_mut()
        .unwrap()
        .insert("block".into(), vec!["orange".into(), "green".into()]);
    std::fs::write(dir.join("stack.json"), bad.to_json()).unwrap();
    rejected(&dir, &plan_args, "no feature is named `green_*`");
}
