//! Every subcommand of `modeplan` from the outside: a run that succeeds
//! with its documented flags, checked against what the flag is for, and
//! bad input rejected with exit code 2, nothing on standard output and one
//! line on standard error (`error: <reason>`).
//!
//! The inputs are kept small (a few demonstrations, horizons of 6, 3
//! trials); `reproduce` runs once, with `--trials 1`. `modeplan segment`'s
//! options and bad files are covered in depth by `cli_segment.rs`.
//!
//! Usage errors that clap itself reports (an unknown value of an enum
//! option, two conflicting flags) exit with 2 too, but print clap's usage
//! lines after the reason: those are checked for the code and the first
//! line only.
#![cfg(feature = "sim")]
use std::path::{Path, PathBuf};
use std::process::Output;

use modeplan::experiments;
use modeplan::learn::ModeModel;
use modeplan::task::DemoSet;
use serde_json::{json, Value};

/// A fresh scratch directory for one test.
pub(crate) fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    dir
}

pub(crate) fn run(dir: &Path, args: &[&str]) -> Output {
    crate::common::modeplan(Some(dir), &[], args)
}

/// Runs a command that must succeed; its standard output.
pub(crate) fn ok(dir: &Path, args: &[&str]) -> String {
    let out = run(dir, args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "modeplan {args:?} failed: {err}");
    assert!(!err.contains("panicked"), "modeplan {args:?}: {err}");
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

/// Runs a command that must be refused: exit code 2, nothing on standard
/// output, exactly one line on standard error that names `reason`.
pub(crate) fn rejected(dir: &Path, args: &[&str], reason: &str) {
    let out = run(dir, args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "modeplan {args:?}: {err}");
    assert!(out.stdout.is_empty(), "modeplan {args:?} wrote output");
    assert_eq!(err.lines().count(), 1, "modeplan {args:?}: {err}");
    assert!(err.ends_with('\n'), "modeplan {args:?}: {err:?}");
    assert!(
        err.starts_with("error: ") && err.contains(reason),
        "modeplan {args:?}: expected `{reason}`, got {err}"
    );
}

/// A usage error clap reports: exit code 2 and the reason on the first line.
fn usage_error(dir: &Path, args: &[&str], reason: &str) {
    let out = run(dir, args);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "modeplan {args:?}: {err}");
    assert!(out.stdout.is_empty(), "modeplan {args:?} wrote output");
    let first = err.lines().next().unwrap_or("");
    assert!(
        first.starts_with("error: ") && first.contains(reason),
        "modeplan {args:?}: expected `{reason}`, got {err}"
    );
}

pub(crate) fn json_file(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Rows per mode of a model file.
fn row_counts(path: &Path) -> Vec<usize> {
    ModeModel::from_path(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .modes
        .iter()
        .map(|m| m.w.len())
        .collect()
}

/// Five Reach demonstrations (seed 0) and the model `train` makes of them
/// (`model.json` in `dir`).
pub(crate) fn reach_model(dir: &Path) {
    ok(
        dir,
        &[
            "demos",
            "--task",
            "reach",
            "--n",
            "5",
            "--seed",
            "0",
            "-o",
            "reach.json",
        ],
    );
    ok(
        dir,
        &["train", "reach.json", "--segments", "1", "-o", "model.json"],
    );
}

#[test]
fn demos_writes_seeded_demonstrations_and_rejects_unknown_tasks() {
    let dir = scratch("demos");
    ok(
        &dir,
        &[
            "demos",
            "--task",
            "reach",
            "--n",
            "2",
            "--seed",
            "3",
            "-o",
            "reach.json",
        ],
    );
    let set = DemoSet::from_path(dir.join("reach.json")).unwrap();
    assert_eq!((set.task.as_str(), set.demos.len()), ("reach", 2));
    assert!(
        set == modeplan::envs::make_demos("reach", 2, 3).unwrap(),
        "the file is not the expert's demonstrations with seed 3"
    );
    // `--ideal` and `--noise`: the idealised experts, and the realistic
    // ones with another noise level (0: the same motion, noiseless).
    let ideal = DemoSet::from_json(&ok(
        &dir,
        &[
            "demos", "--task", "reach", "--n", "2", "--seed", "3", "--ideal", "-o", "-",
        ],
    ))
    .unwrap();
    let style = modeplan::envs::ExpertStyle::ideal();
    assert!(ideal == modeplan::envs::make_demos_with("reach", 2, 3, &style).unwrap());
    assert!(ideal != set, "--ideal gave the realistic demonstrations");
    let quiet = DemoSet::from_json(&ok(
        &dir,
        &[
            "demos", "--task", "reach", "--n", "2", "--seed", "3", "--noise", "0", "-o", "-",
        ],
    ))
    .unwrap();
    let noise = |a: &DemoSet, b: &DemoSet| -> f64 {
        let (a, b) = (&a.demos[0].states, &b.demos[0].states);
        a.iter()
            .zip(b)
            .map(|(x, y)| (x[0] - y[0]).abs())
            .fold(0.0, f64::max)
    };
    // The default noise is 1 mm: the largest of 20 draws is above 0.5 mm
    // and below 5 mm.
    assert!(
        noise(&quiet, &set) > 5e-4 && noise(&quiet, &set) < 5e-3,
        "{}",
        noise(&quiet, &set)
    );
    assert!(
        noise(&quiet, &ideal) > 1e-3,
        "the noiseless realistic expert is the ideal one"
    );
    usage_error(
        &dir,
        &[
            "demos", "--task", "reach", "--ideal", "--noise", "0.01", "-o", "x.json",
        ],
        "cannot be used with",
    );
    rejected(
        &dir,
        &["demos", "--task", "reach", "--noise", "-1", "-o", "x.json"],
        "noise must be finite and >= 0",
    );
    // `-o -`: the same file on standard output.
    let out = ok(
        &dir,
        &["demos", "--task", "reach", "--n", "2", "--seed", "3", "-o", "-"],
    );
    assert_eq!(DemoSet::from_json(&out).unwrap(), set);
    for task in ["pick", "block2d-pick", "block2d-push"] {
        let out = ok(&dir, &["demos", "--task", task, "--n", "1", "-o", "-"]);
        let set = DemoSet::from_json(&out).unwrap();
        assert_eq!((set.task.as_str(), set.demos.len()), (task, 1));
    }
    rejected(
        &dir,
        &["demos", "--task", "fly", "-o", "x.json"],
        "unknown task `fly`",
    );
    rejected(
        &dir,
        &["demos", "--task", "block2d-stack", "-o", "x.json"],
        "is a test task, not a training task",
    );
    rejected(
        &dir,
        &["demos", "--task", "reach", "--n", "0", "-o", "x.json"],
        "--n must be at least 1",
    );
    rejected(
        &dir,
        &["demos", "--task", "reach", "-o", "no/such/dir/x.json"],
        "no/such/dir/x.json",
    );
    assert!(!dir.join("x.json").exists());
}

#[test]
fn segment_fills_switch_times_and_rejects_bad_settings() {
    let dir = scratch("segment");
    ok(
        &dir,
        &[
            "demos",
            "--task",
            "pick",
            "--n",
            "3",
            "--seed",
            "0",
            "-o",
            "pick.json",
        ],
    );
    // The expert's five modes, found by each method.
    for method in ["optimal", "top-down", "bottom-up"] {
        let out = ok(
            &dir,
            &[
                "segment",
                "pick.json",
                "--method",
                method,
                "--segments",
                "5",
                "--min-len",
                "3",
                "-o",
                "-",
            ],
        );
        let set = DemoSet::from_json(&out).unwrap();
        for d in &set.demos {
            let s = d.switch_times.as_ref().unwrap();
            assert_eq!(s.len(), 4, "{method}: {s:?}");
            assert!(s.windows(2).all(|w| w[1] - w[0] >= 3), "{method}: {s:?}");
        }
    }
    // `--max-segments` caps the automatic choice.
    let out = ok(&dir, &["segment", "pick.json", "--max-segments", "2", "-o", "-"]);
    let set = DemoSet::from_json(&out).unwrap();
    assert!(set
        .demos
        .iter()
        .all(|d| d.switch_times.as_ref().unwrap().len() <= 1));
    rejected(
        &dir,
        &["segment", "pick.json", "--min-len", "1", "-o", "-"],
        "invalid segmentation setting `min_len`",
    );
    rejected(
        &dir,
        &["segment", "pick.json", "--max-segments", "0", "-o", "-"],
        "invalid segmentation setting `max_segments`",
    );
    usage_error(
        &dir,
        &["segment", "pick.json", "--method", "sideways", "-o", "-"],
        "invalid value 'sideways'",
    );
}

/// `train` on demonstrations without switch times checks its options before
/// it segments (and reports the segmentation), so a bad option gives one
/// line; more constraints per mode than `2k` are refused, not clamped.
#[test]
fn train_rejects_bad_options_on_unsegmented_demos_with_one_line() {
    let dir = scratch("train-unsegmented");
    ok(
        &dir,
        &[
            "demos",
            "--task",
            "reach",
            "--n",
            "5",
            "--seed",
            "0",
            "-o",
            "reach.json",
        ],
    );
    rejected(
        &dir,
        &[
            "train",
            "reach.json",
            "--invariant",
            "grip_x,nope",
            "-o",
            "x.json",
        ],
        "--invariant: unknown feature `nope`",
    );
    rejected(
        &dir,
        &[
            "train",
            "reach.json",
            "--constraints-per-mode",
            "0",
            "-o",
            "x.json",
        ],
        "constraints per mode must be >= 1",
    );
    rejected(
        &dir,
        &[
            "train",
            "reach.json",
            "--constraints-per-mode",
            "13",
            "-o",
            "x.json",
        ],
        "13 constraints per mode asked for, a mode over 6 features has at most 2k = 12",
    );
}

#[test]
fn train_options_reach_the_learner() {
    let dir = scratch("train");
    reach_model(&dir);
    // The default: continuity, three rows, the whole demonstration.
    let m = ModeModel::from_path(&dir.join("model.json")).unwrap();
    assert_eq!(row_counts(&dir.join("model.json")), [3]);
    assert_eq!(m.modes[0].duration, Some(1.0));
    assert!(m.fixed.is_empty());
    // `--constraints-per-mode` and `--epochs`.
    ok(
        &dir,
        &[
            "train",
            "reach.json",
            "--segments",
            "1",
            "--constraints-per-mode",
            "2",
            "--epochs",
            "3",
            "-o",
            "c2.json",
        ],
    );
    assert_eq!(row_counts(&dir.join("c2.json")), [2]);
    let info = ModeModel::from_path(&dir.join("c2.json"))
        .unwrap()
        .training
        .unwrap();
    assert!(info.epochs <= 3 && info.loss_curve.len() <= 4, "{info:?}");
    // An invariance that continuity has (shifting a position at both steps)
    // and the gap rule keep the three rows.
    ok(
        &dir,
        &[
            "train",
            "reach.json",
            "--segments",
            "1",
            "--invariant",
            "grip_x",
            "--invariant",
            "grip_y,grip_z",
            "--null-rule",
            "gap",
            "-o",
            "inv.json",
        ],
    );
    assert_eq!(row_counts(&dir.join("inv.json")), [3]);
    // `--fixed-continuity`: the continuity rows are the model's fixed
    // constraint, not learned rows.
    ok(
        &dir,
        &[
            "demos",
            "--task",
            "block2d-pick",
            "--n",
            "4",
            "--seed",
            "0",
            "--ideal",
            "-o",
            "b2.json",
        ],
    );
    // Under the spectrum's rule, where each fixed row takes one row of the
    // count (the sparse relations, the default, learn continuity as
    // kinematics when it is not given).
    ok(
        &dir,
        &[
            "train",
            "b2.json",
            "--fixed-continuity",
            "--null-rule",
            "relative",
            "-o",
            "b2-fixed.json",
        ],
    );
    ok(
        &dir,
        &[
            "train",
            "b2.json",
            "--null-rule",
            "relative",
            "-o",
            "b2-free.json",
        ],
    );
    let fixed = ModeModel::from_path(&dir.join("b2-fixed.json")).unwrap();
    let free = ModeModel::from_path(&dir.join("b2-free.json")).unwrap();
    assert_eq!(fixed.fixed.len(), 1);
    assert_eq!(fixed.fixed[0].w, experiments::continuity(&fixed.features).w);
    assert!(free.fixed.is_empty());
    // The continuity rows (4 pairs and `one`) no longer count among the
    // learned ones.
    let (f, n) = (
        row_counts(&dir.join("b2-fixed.json")),
        row_counts(&dir.join("b2-free.json")),
    );
    assert!(f.iter().zip(&n).all(|(a, b)| a + 5 <= *b), "{f:?} vs {n:?}");
    // The command line with no option gives the Pick model `reproduce`
    // trains (realistic demonstrations, automatic segmentation, the
    // defaults).
    ok(
        &dir,
        &[
            "demos",
            "--task",
            "pick",
            "--n",
            "5",
            "--seed",
            "0",
            "-o",
            "pick.json",
        ],
    );
    ok(&dir, &["train", "pick.json", "-o", "pick-model.json"]);
    let cli = ModeModel::from_path(&dir.join("pick-model.json")).unwrap();
    let set = experiments::training_demos("pick", 0).unwrap();
    let lib = experiments::train(&set, &modeplan::learn::TrainSettings::default())
        .unwrap()
        .model;
    assert!(
        cli.modes == lib.modes,
        "the command line's Pick model differs from the library's: rows {:?} against {:?}",
        cli.modes.iter().map(|m| m.w.len()).collect::<Vec<_>>(),
        lib.modes.iter().map(|m| m.w.len()).collect::<Vec<_>>()
    );
    // Bad input (on segmented demonstrations: see the ignored test above
    // for unsegmented ones).
    ok(
        &dir,
        &["segment", "reach.json", "--segments", "1", "-o", "reach-seg.json"],
    );
    rejected(
        &dir,
        &[
            "train",
            "reach-seg.json",
            "--invariant",
            "grip_x,nope",
            "-o",
            "x.json",
        ],
        "--invariant: unknown feature `nope`",
    );
    rejected(
        &dir,
        &[
            "train",
            "reach-seg.json",
            "--constraints-per-mode",
            "0",
            "-o",
            "x.json",
        ],
        "constraints per mode must be >= 1",
    );
    rejected(&dir, &["train", "missing.json", "-o", "x.json"], "missing.json");
    let mut half: Value = json_file(&dir.join("reach.json"));
    half["demos"][0]["switch_times"] = json!([]);
    std::fs::write(dir.join("half.json"), half.to_string()).unwrap();
    rejected(
        &dir,
        &["train", "half.json", "-o", "x.json"],
        "some demos have switch_times and some do not",
    );
    usage_error(
        &dir,
        &["train", "reach.json", "--null-rule", "median", "-o", "x.json"],
        "invalid value 'median'",
    );
    assert!(!dir.join("x.json").exists());
}

/// A Reach problem of 6 steps whose straight path crosses a 2 cm box in
/// x-y: a plan must go around it.
const BOX: [f64; 2] = [1.35, 0.725];
const HALF: f64 = 0.01;

fn problem(obstacle: bool) -> Value {
    let mut p = json!({
        "format": "modeplan.problem/1",
        "horizon": 6,
        "initial": [1.3, 0.75, 0.53, 0.0, 0.0, 0.0],
        "goals": [{"t": -1, "features": [0, 1, 2], "value": [1.4, 0.7, 0.6]}],
        "search": {"max_depth": 1}
    });
    if obstacle {
        p["obstacles"] = json!([{"shape": "box", "features": [0, 1], "center": BOX,
                                 "half_extents": [HALF, HALF]}]);
    }
    p
}

/// The plan file's states, after checking it reaches the goal.
fn plan_states(plan: &Value) -> Vec<[f64; 3]> {
    assert_eq!(plan["format"], "modeplan.plan/1");
    let states: Vec<[f64; 3]> = plan["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| [0, 1, 2].map(|i| r[i].as_f64().unwrap()))
        .collect();
    assert_eq!(states.len(), 6);
    let last = states[5];
    assert!(
        (last[0] - 1.4).abs() < 1e-6 && (last[1] - 0.7).abs() < 1e-6 && (last[2] - 0.6).abs() < 1e-6,
        "{last:?}"
    );
    states
}

/// How far the deepest step goes into the box (negative: outside).
fn depth_in_box(states: &[[f64; 3]]) -> f64 {
    states
        .iter()
        .map(|s| HALF - (s[0] - BOX[0]).abs().max((s[1] - BOX[1]).abs()))
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn plan_obstacle_forms_segment_lengths_and_errors() {
    let dir = scratch("plan");
    reach_model(&dir);
    std::fs::write(dir.join("free.json"), problem(false).to_string()).unwrap();
    std::fs::write(dir.join("box.json"), problem(true).to_string()).unwrap();
    // Without the box the straight path goes through it.
    ok(
        &dir,
        &[
            "plan",
            "--model",
            "model.json",
            "--problem",
            "free.json",
            "-o",
            "free-plan.json",
        ],
    );
    let straight = plan_states(&json_file(&dir.join("free-plan.json")));
    assert!(depth_in_box(&straight) > 1e-3, "{straight:?}");
    // Each obstacle form keeps every step out, with its own backend.
    for (flags, backend) in [
        (&[][..], "sqp"),
        (&["--face-obstacles"][..], "clarabel"),
        (&["--disjunctive-obstacles"][..], "bnb"),
        (&["--obstacle-form", "faces"][..], "clarabel"),
        (&["--obstacle-form", "disjunctive"][..], "bnb"),
        (&["--obstacle-form", "nonconvex"][..], "sqp"),
        (&["--backend", "sqp", "--time-budget", "30"][..], "sqp"),
        (&["--segment-lengths", "demonstrated"][..], "sqp"),
    ] {
        let mut args = vec![
            "plan",
            "--model",
            "model.json",
            "--problem",
            "box.json",
            "-o",
            "-",
        ];
        args.extend(flags);
        let plan: Value = serde_json::from_str(&ok(&dir, &args)).unwrap();
        assert_eq!(plan["stats"]["backend"], backend, "{flags:?}");
        let states = plan_states(&plan);
        assert!(depth_in_box(&states) < 1e-5, "{flags:?}: {states:?}");
    }
    // A model without durations (from before they were recorded) plans
    // with equal segments only.
    let mut old = json_file(&dir.join("model.json"));
    for m in old["modes"].as_array_mut().unwrap() {
        m.as_object_mut().unwrap().remove("duration");
    }
    std::fs::write(dir.join("old.json"), old.to_string()).unwrap();
    ok(
        &dir,
        &[
            "plan",
            "--model",
            "old.json",
            "--problem",
            "box.json",
            "-o",
            "old-plan.json",
        ],
    );
    plan_states(&json_file(&dir.join("old-plan.json")));
    rejected(
        &dir,
        &[
            "plan",
            "--model",
            "old.json",
            "--problem",
            "box.json",
            "--segment-lengths",
            "demonstrated",
            "-o",
            "x.json",
        ],
        "demonstrated segment lengths need every mode's duration; mode 0 has none",
    );
    // Bad input.
    let mut contradictory = problem(false);
    contradictory["goals"] = json!([{"t": -1, "features": [0], "value": [5.0]},
                                    {"t": -1, "features": [0], "value": [-5.0]}]);
    std::fs::write(dir.join("contradictory.json"), contradictory.to_string()).unwrap();
    let mut short = problem(false);
    short["initial"] = json!([1.3, 0.75, 0.53]);
    std::fs::write(dir.join("short.json"), short.to_string()).unwrap();
    let base = [
        "plan",
        "--model",
        "model.json",
        "--problem",
        "box.json",
        "-o",
        "x.json",
    ];
    let with =
        |extra: &[&'static str]| -> Vec<&str> { base.iter().copied().chain(extra.iter().copied()).collect() };
    rejected(&dir, &with(&["--backend", "nope"]), "unknown backend `nope`");
    rejected(
        &dir,
        &with(&["--backend", "clarabel"]),
        "backend `clarabel` does not support non-convex quadratic constraints",
    );
    rejected(
        &dir,
        &with(&["--time-budget", "0"]),
        "--time-budget must be a positive number",
    );
    rejected(
        &dir,
        &with(&["--time-budget=-1"]),
        "--time-budget must be a positive number",
    );
    rejected(
        &dir,
        &[
            "plan",
            "--model",
            "missing.json",
            "--problem",
            "box.json",
            "-o",
            "x.json",
        ],
        "missing.json",
    );
    rejected(
        &dir,
        &[
            "plan",
            "--model",
            "model.json",
            "--problem",
            "contradictory.json",
            "-o",
            "x.json",
        ],
        "no feasible plan up to depth 1",
    );
    rejected(
        &dir,
        &[
            "plan",
            "--model",
            "model.json",
            "--problem",
            "short.json",
            "-o",
            "x.json",
        ],
        "problem initial state has 3 numbers, the model has 6 features",
    );
    usage_error(
        &dir,
        &with(&["--face-obstacles", "--disjunctive-obstacles"]),
        "cannot be used with",
    );
    // A shorthand goes alone: not with --obstacle-form, even the same form.
    for (shorthand, form) in [
        ("--face-obstacles", "disjunctive"),
        ("--disjunctive-obstacles", "faces"),
        ("--face-obstacles", "faces"),
        ("--disjunctive-obstacles", "nonconvex"),
    ] {
        usage_error(
            &dir,
            &with(&[shorthand, "--obstacle-form", form]),
            "cannot be used with",
        );
    }
    usage_error(
        &dir,
        &with(&["--obstacle-form", "convex"]),
        "invalid value 'convex'",
    );
    assert!(!dir.join("x.json").exists());
}

#[test]
fn eval_multireach_with_two_and_four_goals() {
    let dir = scratch("eval");
    reach_model(&dir);
    for goals in ["2", "4"] {
        let results = format!("results-{goals}.json");
        ok(
            &dir,
            &[
                "eval",
                "--task",
                "multireach",
                "--goals",
                goals,
                "--model",
                "model.json",
                "--trials",
                "3",
                "--seed",
                "5",
                "--segment-lengths",
                "equal",
                "-o",
                &results,
            ],
        );
        let v = json_file(&dir.join(&results));
        assert_eq!(v["format"], "modeplan.results/1");
        let c = &v["conditions"][0];
        assert_eq!(c["task"], "multireach");
        assert_eq!(c["goals"].as_u64().unwrap().to_string(), goals);
        assert_eq!(c["trials"], 3);
        assert_eq!(c["success"], 1.0, "{c}");
        assert_eq!(c["ci95"], json!([1.0, 1.0]));
    }
    // The default output is standard output.
    let out = ok(
        &dir,
        &[
            "eval",
            "--task",
            "multireach",
            "--model",
            "model.json",
            "--trials",
            "1",
        ],
    );
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["conditions"][0]["goals"], 1);
    let eval = |extra: &[&'static str]| -> Vec<&str> {
        ["eval", "--model", "model.json"]
            .iter()
            .copied()
            .chain(extra.iter().copied())
            .collect()
    };
    rejected(
        &dir,
        &eval(&["--task", "multireach", "--goals", "0"]),
        "--goals must be at least 1",
    );
    rejected(&dir, &eval(&["--task", "reach"]), "`reach` is a training task");
    rejected(&dir, &eval(&["--task", "nope"]), "unknown task `nope`");
    rejected(
        &dir,
        &eval(&["--task", "multireach", "--trials", "0"]),
        "--trials must be at least 1",
    );
    rejected(
        &dir,
        &eval(&["--task", "pick-obstacle"]),
        "do not match the pick-obstacle world's",
    );
}

/// `(x - 1)^2 + (y - 2)^2` with `x + y = 1`, without the constant 5:
/// optimum `x = 0`, `y = 1`, objective `-3`.
const QP: &str = "Minimize\n obj: - 2 x - 4 y + [ 2 x ^ 2 + 2 y ^ 2 ] / 2\nSubject To\n c: x + y = 1\nBounds\n x free\n y free\nEnd\n";

/// A small MIQP with a binary: `min x^2 + (y - 1)^2 + 0.25 b` (without
/// the constant 1) with `x + y >= 2 - 3 b`.
const MIQP: &str = "Minimize\n obj: - 2 y + 0.25 b + [ 2 x ^ 2 + 2 y ^ 2 ] / 2\nSubject To\n c: x + y + 3 b >= 2\nBounds\n x free\n y free\nBinaries\n b\nEnd\n";

#[test]
fn solve_with_each_backend_and_output_file() {
    let dir = scratch("solve");
    std::fs::write(dir.join("qp.lp"), QP).unwrap();
    std::fs::write(dir.join("miqp.lp"), MIQP).unwrap();
    let check = |v: &Value, backend: &str| {
        assert_eq!(v["format"], "modeplan.solution/1");
        assert_eq!(v["status"], "optimal", "{v}");
        assert_eq!(v["backend"], backend, "{v}");
        assert!((v["objective"].as_f64().unwrap() + 3.0).abs() < 1e-6, "{v}");
        assert!(v["x"]["x"].as_f64().unwrap().abs() < 1e-6, "{v}");
        assert!((v["x"]["y"].as_f64().unwrap() - 1.0).abs() < 1e-6, "{v}");
    };
    // The chooser takes kkt for an equality-only QP.
    check(
        &serde_json::from_str(&ok(&dir, &["solve", "qp.lp"])).unwrap(),
        "kkt",
    );
    let mut compiled = vec!["kkt", "sqp", "bnb"];
    if cfg!(feature = "clarabel") {
        compiled.push("clarabel");
    }
    if cfg!(feature = "osqp") {
        compiled.push("osqp");
    }
    for backend in compiled {
        let out = ok(&dir, &["solve", "qp.lp", "--backend", backend]);
        let v: Value = serde_json::from_str(&out).unwrap();
        if backend == "osqp" {
            // ADMM: polished to optimal, or close to it.
            assert_eq!(v["backend"], "osqp");
            assert!((v["x"]["y"].as_f64().unwrap() - 1.0).abs() < 1e-3, "{v}");
        } else {
            check(&v, backend);
        }
    }
    // `-o FILE`: the same solution in the file, nothing on standard output.
    assert_eq!(ok(&dir, &["solve", "qp.lp", "-o", "sol.json"]), "");
    check(&json_file(&dir.join("sol.json")), "kkt");
    // A binary: branch and bound, proven. b = 1 pays 0.25 and frees the
    // row (x = 0, y = 1: 0.25 - 1 = -0.75); b = 0 needs x + y >= 2
    // (x = 0.5, y = 1.5: 0.25 + 2.25 - 3 = -0.5), so the optimum is b = 1.
    if cfg!(feature = "clarabel") || cfg!(feature = "osqp") {
        let v: Value = serde_json::from_str(&ok(&dir, &["solve", "miqp.lp"])).unwrap();
        assert_eq!(
            (v["backend"].as_str(), v["status"].as_str()),
            (Some("bnb"), Some("optimal")),
            "{v}"
        );
        assert_eq!(v["proven_optimal"], true);
        assert!((v["objective"].as_f64().unwrap() + 0.75).abs() < 1e-6, "{v}");
        assert!((v["x"]["b"].as_f64().unwrap() - 1.0).abs() < 1e-6, "{v}");
    }
    if !cfg!(feature = "osqp") {
        rejected(
            &dir,
            &["solve", "qp.lp", "--backend", "osqp"],
            "backend `osqp` is not compiled in",
        );
    }
    rejected(
        &dir,
        &["solve", "qp.lp", "--backend", "nope"],
        "unknown backend `nope`",
    );
    rejected(&dir, &["solve", "missing.lp"], "missing.lp");
    std::fs::write(dir.join("generals.lp"), "Minimize\n obj: x\nGenerals\n x\nEnd\n").unwrap();
    rejected(
        &dir,
        &["solve", "generals.lp"],
        "generals.lp: line 3: general integer variables (`Generals`) are not supported",
    );
    rejected(
        &dir,
        &["solve", "qp.lp", "-o", "no/such/dir/sol.json"],
        "no/such/dir/sol.json",
    );
}

#[test]
fn reproduce_writes_the_table_results_and_figures() {
    let dir = scratch("reproduce");
    let out = ok(
        &dir,
        &["reproduce", "--trials", "1", "--seed", "0", "--out", "repro"],
    );
    for row in [
        "multireach (1 goals)",
        "multireach (8 goals)",
        "pick-obstacle",
        "block2d-stack",
    ] {
        assert!(out.contains(row), "{row} missing from\n{out}");
    }
    let v = json_file(&dir.join("repro/results.json"));
    assert_eq!(v["format"], "modeplan.results/1");
    let conditions = v["conditions"].as_array().unwrap();
    // Six undisturbed conditions, then each of the six disturbances open
    // loop and closed loop.
    assert_eq!(conditions.len(), 18);
    for c in &conditions[..6] {
        assert_eq!(c["trials"], 1, "{c}");
        assert!(c.get("loop").is_none() && c.get("disturbance").is_none(), "{c}");
        assert_eq!(c["success"], 1.0, "trial 0 of every condition succeeds: {c}");
        // How each was planned: pick-obstacle and stacking by the
        // best-first search (pick: its four shorter sequences screened
        // out, one node solved; stacking: a plan of five modes after the
        // shorter ones failed); multireach by its given sequence.
        if c["task"] == "pick-obstacle" {
            assert_eq!(c["search"], "best-first", "{c}");
            assert_eq!(c["max_nodes"], 1.0, "{c}");
        } else if c["task"] == "block2d-stack" {
            assert_eq!(c["search"], "best-first", "{c}");
            assert!(c["max_nodes"].as_f64().unwrap() > 10.0, "{c}");
        } else {
            assert_eq!(c["search"], "sequence", "{c}");
            assert_eq!(c["max_nodes"], 1.0, "{c}");
        }
    }
    let forms: Vec<&serde_json::Value> = conditions[..6].iter().map(|c| &c["obstacle_form"]).collect();
    assert!(
        forms[..4].iter().all(|f| f.is_null()),
        "multireach has no obstacles: {forms:?}"
    );
    assert_eq!(forms[4], "nonconvex");
    assert_eq!(forms[5], "faces");
    let mut names = Vec::new();
    for pair in conditions[6..].chunks(2) {
        assert_eq!(pair[0]["loop"], "open", "{}", pair[0]);
        assert_eq!(pair[1]["loop"], "closed", "{}", pair[1]);
        assert_eq!(pair[0]["disturbance"], pair[1]["disturbance"]);
        assert_eq!(pair[0]["task"], pair[1]["task"]);
        names.push(pair[0]["disturbance"].as_str().unwrap().to_string());
    }
    assert_eq!(
        names,
        [
            "push",
            "gain",
            "block-shift",
            "mat-shift",
            "nudge-orange",
            "pink-shift"
        ]
    );
    assert!(out.contains("closed loop [95% CI]"), "{out}");
    for m in ["reach", "pick", "block2d-pick", "block2d-push"] {
        let v = json_file(&dir.join(format!("repro/{m}.model.json")));
        assert_eq!(v["format"], "modeplan.model/1", "{m}");
    }
    for fig in [
        "fig4_reach_constraints.png",
        "fig5_success.png",
        "fig6_pick_push.png",
        "fig7_closed_loop.png",
    ] {
        let bytes = std::fs::read(dir.join("repro").join(fig)).unwrap_or_else(|e| panic!("{fig}: {e}"));
        assert_eq!(&bytes[1..4], b"PNG", "{fig}");
    }
    // `--out` under a file cannot be created; `--trials 0` is
    // experiments.rs's.
    std::fs::write(dir.join("a-file"), "").unwrap();
    rejected(
        &dir,
        &["reproduce", "--trials", "1", "--out", "a-file/out"],
        "cannot create a-file/out",
    );
}

#[test]
fn stacking_from_the_command_line_lifts_models_and_finds_the_sequence() {
    // `modeplan demos` (realistic) and `modeplan train --fixed-continuity`
    // for the 2-D pick and push, then `modeplan plan` on a stacking problem
    // file that names its features and lifts the one-block models to both
    // blocks, with no mode sequence: the search finds one, and the plan
    // stacks when executed (as `modeplan eval` scores it).
    use modeplan::envs::block2d::{Block2dKind, Block2dScene};
    use modeplan::task::{Plan, Search};
    let dir = scratch("stack");
    for task in ["block2d-pick", "block2d-push"] {
        let demos = format!("{task}.json");
        let model = format!("{task}.model.json");
        ok(
            &dir,
            &["demos", "--task", task, "--n", "5", "--seed", "0", "-o", &demos],
        );
        ok(&dir, &["train", &demos, "--fixed-continuity", "-o", &model]);
        // The models `reproduce` trains (its stacking numbers are these).
        let cli = ModeModel::from_path(&dir.join(&model)).unwrap();
        let set = experiments::training_demos(task, 0).unwrap();
        let lib = experiments::train(&set, &experiments::block2d_train_settings(&set.features))
            .unwrap()
            .model;
        assert!(
            cli.modes == lib.modes,
            "{task}: the command line's model differs from reproduce's"
        );
    }
    let scene = Block2dScene::sample(0, 0, Block2dKind::Stack);
    let problem = scene.problem();
    assert!(problem.lift.is_some() && problem.features.is_some());
    assert!(matches!(problem.search, Search::Bfs { .. }));
    std::fs::write(dir.join("stack.problem.json"), problem.to_json()).unwrap();
    // `plan`'s defaults choose the face form (obstacles move with the
    // blocks) and check 3 points per move; only the segment lengths differ
    // from FORMATS.md's default.
    ok(
        &dir,
        &[
            "plan",
            "--model",
            "block2d-pick.model.json",
            "--model",
            "block2d-push.model.json",
            "--problem",
            "stack.problem.json",
            "--segment-lengths",
            "demonstrated",
            "-o",
            "stack.plan.json",
        ],
    );
    let plan = Plan::from_path(dir.join("stack.plan.json")).unwrap();
    // Push first (the lifted push model's modes come after the pick
    // model's four), the carry of the orange block last.
    assert!(plan.mode_sequence.len() >= 4, "{:?}", plan.mode_sequence);
    assert_eq!(plan.mode_sequence[..2], [4, 5], "{:?}", plan.mode_sequence);
    assert_eq!(plan.mode_sequence.last(), Some(&1), "{:?}", plan.mode_sequence);
    let out = scene.execute(&plan.states).unwrap();
    assert_eq!(
        out.score, 1.0,
        "the plan does not stack: {:?}",
        plan.mode_sequence
    );
    assert!(!out.collided);
}
