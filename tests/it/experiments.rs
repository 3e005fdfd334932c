//! The experiments end to end on a few trials, and the commands' bad-input paths.
#![cfg(feature = "sim")]

use modeplan::envs::Task;
use modeplan::experiments;
use modeplan::learn::TrainSettings;
use modeplan::plan::{PlanSettings, Transitions};
use modeplan::task::Search;

#[test]
fn multireach_pipeline_succeeds_in_simulation() {
    let set = experiments::demos("reach", 5, 0, Some(1), &modeplan::envs::ExpertStyle::ideal()).unwrap();
    let model = experiments::train(&set, &TrainSettings::default()).unwrap().model;
    for goals in [1, 8] {
        let task = Task::Multireach { goals };
        let r = experiments::evaluate(
            task,
            std::slice::from_ref(&model),
            5,
            3,
            &PlanSettings::default(),
            None,
        )
        .unwrap();
        assert_eq!(r.trials, 5);
        assert!(r.success >= 0.99, "{goals} goals: {r:?}");
        assert!(r.failures.is_empty(), "{:?}", r.failures);
        assert_eq!(r.median_nodes, 1.0);
    }
}

/// The percentile bootstrap against what it must give: nothing to
/// resample in a constant sample, the binomial width on a 0/1 sample, the
/// seed honoured.
#[test]
fn bootstrap_interval_has_the_binomial_width_and_follows_its_seed() {
    // A constant sample: every resample has the same mean, so the interval
    // is that value at both ends.
    for c in [0.0, 0.7, 1.0] {
        let ci = experiments::bootstrap_ci(&[c; 40], 3);
        assert!(
            (ci[0] - c).abs() < 1e-12 && (ci[1] - c).abs() < 1e-12,
            "constant {c}: {ci:?}"
        );
    }
    // 100 trials, 90 successes: the mean's standard error is
    // sqrt(0.9 * 0.1 / 100) = 0.03, so the 95 % interval is about
    // 2 * 1.96 * 0.03 = 0.118 wide around 0.9 (the percentile bootstrap of
    // 2000 resamples gives [0.84, 0.96] give or take 0.01 at either end).
    let scores: Vec<f64> = (0..100).map(|i| if i % 10 == 3 { 0.0 } else { 1.0 }).collect();
    for seed in [0, 1, 2] {
        let ci = experiments::bootstrap_ci(&scores, seed);
        let width = ci[1] - ci[0];
        assert!(
            ci[0] < 0.9 && 0.9 < ci[1],
            "seed {seed}: {ci:?} misses the mean 0.9"
        );
        assert!(ci[0] > 0.75 && ci[1] < 1.0, "seed {seed}: {ci:?} too wide");
        assert!(
            (0.09..=0.15).contains(&width),
            "seed {seed}: {ci:?} is {width} wide, not about 0.12"
        );
    }
    // The seed is the resampling's: the same seed gives the same interval;
    // different seeds, slightly different ones (scores with many distinct
    // values, so the percentiles are not pinned to a grid).
    let spread: Vec<f64> = (0..100).map(|i| ((i * 37) % 101) as f64 / 100.0).collect();
    let a = experiments::bootstrap_ci(&spread, 0);
    assert_eq!(a, experiments::bootstrap_ci(&spread, 0));
    for seed in [1, 2, 3] {
        let b = experiments::bootstrap_ci(&spread, seed);
        assert_ne!(a, b, "seeds 0 and {seed} give the same interval");
        assert!(
            (a[0] - b[0]).abs() < 0.03 && (a[1] - b[1]).abs() < 0.03,
            "seeds 0 and {seed}: {a:?} and {b:?}"
        );
    }
    assert!(experiments::bootstrap_ci(&[], 0).iter().all(|v| v.is_nan()));
}

fn modeplan(args: &[&str]) -> (i32, String, String) {
    let o = crate::common::modeplan(None, &[], args);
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
    let mut m = experiments::train_all(0).pick.unwrap();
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
            "--segment-lengths".into(),
            "demonstrated".into(),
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

/// The pick-obstacle success itself is checked by `headline.rs`.
#[test]
fn pick_model_remembers_the_demonstrated_mode_durations() {
    let set = experiments::demos("pick", 5, 0, Some(5), &modeplan::envs::ExpertStyle::ideal()).unwrap();
    let model = experiments::train(&set, &TrainSettings::default()).unwrap().model;
    // Each mode remembers its share of the demonstrations (14, 4, 16, 4
    // and 11 of the 49 step pairs in every demonstration).
    let shares: Vec<f64> = model.modes.iter().map(|m| m.duration.unwrap()).collect();
    assert_eq!(shares.len(), 5, "{shares:?}");
    for (s, n) in shares.iter().zip([14.0, 4.0, 16.0, 4.0, 11.0]) {
        assert!((s - n / 49.0).abs() < 1e-12, "{shares:?}");
    }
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
    // Seeds 0-4 of the reproduction, each planned by search from the
    // problem (which names no sequence) and executed in the simulator: the
    // orange block is pushed out from under the overhang, picked and put on
    // the pink one.
    let trial = modeplan::envs::sample_trial(task, 0).unwrap();
    assert!(matches!(trial.problem.search, Search::Bfs { max_depth: 5 }));
    let settings = PlanSettings::default();
    let r = experiments::evaluate(task, &lifted, 5, 0, &settings, None).unwrap();
    assert_eq!(r.trials, 5);
    assert_eq!(r.success, 1.0, "{:?}", r.failures);
    assert!(r.failures.is_empty(), "{:?}", r.failures);
    assert_eq!(r.search.as_deref(), Some("best-first"));
    // Every plan is counted under the backend of its last node (the face
    // form's rounds are QPs).
    assert_eq!(r.backends.values().sum::<usize>(), 5, "{:?}", r.backends);
    assert!(!r.backends.contains_key("bnb"), "{:?}", r.backends);
    // No plan of up to 3 modes exists (the block must come out first):
    // every trial's plan has 4 modes or more, found past the first node.
    assert!(r.plans.iter().all(|p| p.sequence.len() >= 4), "{:?}", r.plans);
    assert!(r.median_nodes > 1.0, "{}", r.median_nodes);
    let plan = modeplan::plan::plan(&lifted, &trial.problem, &settings).unwrap();
    assert!(plan.mode_sequence.len() >= 4, "{:?}", plan.mode_sequence);
    assert!(plan.stats.nodes_screened > 0);
}

#[test]
fn parallel_search_returns_the_sequential_plan() {
    // The 2-D push and pick models (push's modes first) searched with any
    // transition to depth 2 on 2-D pick scenes (4 + 12 sequences, several
    // feasible), the nodes of a depth evaluated in parallel or one after
    // another: the same first feasible node in the search's order, the
    // same trajectory. Once in the paper's breadth-first order without the
    // screen, once in the default best-first order with it.
    use modeplan::envs::block2d::{Block2dKind, Block2dScene};
    use modeplan::plan::SearchOrder;
    let models = experiments::train_all(0);
    let (pick, push) = models.block2d.unwrap();
    let both = [push, pick];
    let stack = PlanSettings::default();
    let papers = PlanSettings {
        transitions: Transitions::Any,
        order: SearchOrder::BreadthFirst,
        screen: false,
        merge_same_modes: false,
        ..stack.clone()
    };
    let default = PlanSettings {
        transitions: Transitions::Any,
        ..stack
    };
    assert_eq!((default.order, default.screen), (SearchOrder::BestFirst, true));
    for (name, base) in [("paper's", papers), ("default", default)] {
        let mut found = Vec::new();
        for seed in 0..3 {
            let mut problem = Block2dScene::sample(seed, 0, Block2dKind::Pick).problem();
            problem.search = Search::Bfs { max_depth: 2 };
            let run = |parallel| {
                modeplan::plan::plan(
                    &both,
                    &problem,
                    &PlanSettings {
                        parallel,
                        ..base.clone()
                    },
                )
            };
            let (a, b) = (run(false).unwrap(), run(true).unwrap());
            assert_eq!(a.mode_sequence, b.mode_sequence, "{name}");
            assert_eq!(a.stats.nodes_expanded, b.stats.nodes_expanded, "{name}");
            assert_eq!(a.stats.nodes_screened, b.stats.nodes_screened, "{name}");
            assert_eq!(a.states, b.states, "{name}");
            assert_eq!(a.objective, b.objective, "{name}");
            found.push((a.mode_sequence, a.stats.nodes_expanded, a.stats.nodes_screened));
        }
        if name == "paper's" {
            // The push model's approach (a free move: the block rests) then
            // the pick model's carry, [0, 3]: the 7th node (4 of depth 1,
            // then the 3rd of depth 2).
            assert!(
                found
                    .iter()
                    .all(|(s, n, k)| *s == vec![0, 3] && *n == 7 && *k == 0),
                "{found:?}"
            );
        } else {
            // A two-mode plan ending in the pick model's carry (its own
            // approach first, or the push model's), after fewer full solves
            // (2 of 15 measured): the screen skips nodes, and the order puts
            // cheaper relaxations first.
            assert!(
                found
                    .iter()
                    .all(|(s, n, _)| (*s == vec![0, 3] || *s == vec![2, 3]) && *n < 7),
                "{found:?}"
            );
        }
    }
}

#[test]
fn the_transition_rules_count_what_the_readme_says() {
    use modeplan::plan::Graph;
    let models = experiments::train_all(0);
    // Pick: one sequence at depth 5 in the demonstrated order, the paper's
    // 5 * 4^4 with any order.
    let pick = [models.pick.unwrap()];
    let count = |m: &[modeplan::learn::ModeModel], rule| Graph::new(m, rule, false).count(5);
    assert_eq!(count(&pick, Transitions::Demonstrated), 1);
    assert_eq!(
        Graph::new(&pick, Transitions::Demonstrated, false).sequences(5),
        vec![vec![0, 1, 2, 3, 4]]
    );
    assert_eq!(count(&pick, Transitions::Any), 1280);
    // Stacking over the 8 lifted modes: the plan the search finds is there
    // with `approaches` only.
    let (p, q) = models.block2d.unwrap();
    let lifted = experiments::prepare_models(Task::Block2dStack, &[p, q]).unwrap();
    assert_eq!(count(&lifted, Transitions::Approaches), 384);
    let found = vec![4, 5, 4, 0, 1];
    assert!(Graph::new(&lifted, Transitions::Approaches, false)
        .sequences(5)
        .contains(&found));
    assert!(!Graph::new(&lifted, Transitions::Demonstrated, false)
        .sequences(5)
        .contains(&found));
}

#[test]
fn a_plan_cache_reuses_first_plans_only_for_the_same_settings() {
    // Multireach with 4 goals, trials 0-5: the condition evaluated with a
    // cache, then again from it, gives the same scores, nodes and plan
    // times (the times as measured when the plans were made); other
    // settings plan anew.
    let models = experiments::train_all(0);
    let task = Task::Multireach { goals: 4 };
    let reach = experiments::prepare_models(task, &[models.reach.unwrap()]).unwrap();
    let settings = PlanSettings::default();
    let cache = experiments::PlanCache::new();
    let a = experiments::evaluate_cached(task, &reach, (6, 0), &settings, None, Some(&cache)).unwrap();
    assert_eq!(cache.len(), 6);
    let b = experiments::evaluate_cached(task, &reach, (6, 0), &settings, None, Some(&cache)).unwrap();
    assert_eq!(cache.len(), 6);
    assert_eq!(a, b, "the second run is the first, plan times included");
    let fresh = experiments::evaluate(task, &reach, 6, 0, &settings, None).unwrap();
    assert_eq!((fresh.success, fresh.median_nodes), (a.success, a.median_nodes));
    let other = PlanSettings {
        regularization: settings.regularization * 2.0,
        ..settings.clone()
    };
    experiments::evaluate_cached(task, &reach, (6, 0), &other, None, Some(&cache)).unwrap();
    assert_eq!(cache.len(), 12, "other settings do not reuse the plans");
}

#[test]
fn every_task_plans_with_one_rule() {
    // One setting for every test task: the planner's defaults (equal
    // segments, as FORMATS.md says). Only the obstacle form follows each
    // problem, in the planner: faces where an obstacle moves with an
    // object (stacking's gripper and blocks), non-convex otherwise; the
    // results name the form chosen.
    use modeplan::plan::{ObstacleForm, SegmentLengths};
    let s = PlanSettings::default();
    assert_eq!(s.segment_lengths, SegmentLengths::Equal);
    assert_eq!(s.checks_per_move, 3);
    assert_eq!(s.obstacle_form, ObstacleForm::Auto);
    for (task, form) in [
        (Task::Multireach { goals: 1 }, None),
        (Task::PickObstacle, Some(ObstacleForm::Nonconvex)),
        (Task::Block2dStack, Some(ObstacleForm::Faces)),
    ] {
        let obstacles = modeplan::envs::sample_trial(task, 0).unwrap().problem.obstacles;
        if let Some(f) = form {
            assert_eq!(s.obstacle_form.for_obstacles(&obstacles), f, "{}", task.name());
        }
        assert_eq!(
            experiments::obstacle_form_name(task, &s).unwrap(),
            form.map(|f| f.name().to_string()),
            "{}",
            task.name()
        );
    }
}
