//! The experiments end to end on a few trials, and the commands' bad-input paths.
#![cfg(feature = "sim")]
use std::process::Command;

use modeplan::envs::Task;
use modeplan::experiments;
use modeplan::learn::TrainSettings;

#[test]
fn multireach_pipeline_succeeds_in_simulation() {
    let set = experiments::demos("reach", 5, 0, Some(1)).unwrap();
    let model = experiments::train(&set, &TrainSettings::default()).unwrap().model;
    for goals in [1, 8] {
        let task = Task::Multireach { goals };
        let r = experiments::evaluate(
            task,
            std::slice::from_ref(&model),
            5,
            3,
            &experiments::plan_settings(task),
            None,
        )
        .unwrap();
        assert_eq!(r.trials, 5);
        assert!(r.success >= 0.99, "{goals} goals: {r:?}");
        assert!(r.failures.is_empty(), "{:?}", r.failures);
        assert_eq!(r.median_nodes, 1.0);
    }
}

#[test]
fn bootstrap_interval_brackets_the_mean() {
    let scores = [1.0, 0.0, 1.0, 1.0, 0.5, 1.0, 0.0, 1.0];
    let ci = experiments::bootstrap_ci(&scores, 0);
    let mean = scores.iter().sum::<f64>() / scores.len() as f64;
    assert!(
        ci[0] <= mean && mean <= ci[1] && ci[0] >= 0.0 && ci[1] <= 1.0,
        "{ci:?}"
    );
    assert_eq!(ci, experiments::bootstrap_ci(&scores, 0));
}

fn modeplan(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_modeplan"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn eval_and_reproduce_reject_bad_arguments_with_one_line() {
    let dir = std::env::temp_dir().join(format!("modeplan_exp_test_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{ not json").unwrap();
    // A valid Pick model from before durations were recorded.
    let old = dir.join("old_pick.json");
    let set = experiments::demos("pick", 5, 0, Some(5)).unwrap();
    let mut m = experiments::train(&set, &experiments::pick_train_settings())
        .unwrap()
        .model;
    m.modes.iter_mut().for_each(|c| c.duration = None);
    std::fs::write(&old, m.to_json()).unwrap();
    let cases: Vec<Vec<String>> = vec![
        vec![
            "eval".into(),
            "--task".into(),
            "nope".into(),
            "--model".into(),
            bad.display().to_string(),
        ],
        vec![
            "eval".into(),
            "--task".into(),
            "reach".into(),
            "--model".into(),
            bad.display().to_string(),
        ],
        vec![
            "eval".into(),
            "--task".into(),
            "multireach".into(),
            "--model".into(),
            bad.display().to_string(),
        ],
        vec![
            "eval".into(),
            "--task".into(),
            "multireach".into(),
            "--model".into(),
            "/nonexistent/m.json".into(),
        ],
        vec!["reproduce".into(), "--trials".into(), "0".into()],
        vec![
            "eval".into(),
            "--task".into(),
            "pick-obstacle".into(),
            "--model".into(),
            old.display().to_string(),
            "--trials".into(),
            "2".into(),
        ],
    ];
    for c in cases {
        let args: Vec<&str> = c.iter().map(String::as_str).collect();
        let (code, out, err) = modeplan(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.starts_with("error: "), "{args:?}: {err}");
    }
}

#[test]
fn demos_train_eval_round_trip_through_files() {
    let dir = std::env::temp_dir().join(format!("modeplan_exp_rt_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("reach.json");
    let model = dir.join("model.json");
    let d = demos.display().to_string();
    let m = model.display().to_string();
    assert_eq!(
        modeplan(&["demos", "--task", "reach", "--n", "5", "--seed", "1", "-o", &d]).0,
        0
    );
    let (code, _, err) = modeplan(&["train", &d, "--segments", "1", "-o", &m]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = modeplan(&[
        "eval",
        "--task",
        "multireach",
        "--goals",
        "2",
        "--model",
        &m,
        "--trials",
        "3",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["format"], "modeplan.results/1");
    assert_eq!(v["conditions"][0]["trials"], 3);
    assert!(v["conditions"][0]["success"].as_f64().unwrap() >= 0.99);
}

#[test]
fn pick_obstacle_pipeline_plans_and_succeeds_in_simulation() {
    let set = experiments::demos("pick", 5, 0, Some(5)).unwrap();
    let model = experiments::train(&set, &experiments::pick_train_settings())
        .unwrap()
        .model;
    // Each mode remembers its share of the demonstrations (14, 4, 16, 4
    // and 11 of the 49 step pairs in every demonstration).
    let shares: Vec<f64> = model.modes.iter().map(|m| m.duration.unwrap()).collect();
    for (s, n) in shares.iter().zip([14.0, 4.0, 16.0, 4.0, 11.0]) {
        assert!((s - n / 49.0).abs() < 1e-12, "{shares:?}");
    }
    let task = Task::PickObstacle;
    let r = experiments::evaluate(task, &[model], 8, 0, &experiments::plan_settings(task), None).unwrap();
    assert_eq!(r.trials, 8);
    // 0.63 over 100 trials (README): a handful of trials must see some succeed.
    assert!(r.success >= 0.25, "{r:?}");
    assert!(
        r.failures.iter().all(|f| f.contains("no feasible plan")),
        "{:?}",
        r.failures
    );
}

#[test]
fn block2d_stack_pipeline_runs_in_simulation() {
    let models = experiments::train_all(0);
    let (pick, push) = models.block2d.unwrap();
    let task = Task::Block2dStack;
    let lifted = experiments::prepare_models(task, &[pick, push]).unwrap();
    assert_eq!(lifted.len(), 2);
    assert!(lifted
        .iter()
        .all(|m| m.features == modeplan::envs::feature_names(task)));
    // Seeds 0-4 of the reproduction, each executed in the simulator: the
    // orange block is pushed out from under the overhang, picked and put on
    // the pink one (97 of the first 100 seeds succeed, see the README).
    let r = experiments::evaluate(task, &lifted, 5, 0, &experiments::plan_settings(task), None).unwrap();
    assert_eq!(r.trials, 5);
    assert_eq!(r.success, 1.0, "{:?}", r.failures);
    assert!(r.failures.is_empty(), "{:?}", r.failures);
}
