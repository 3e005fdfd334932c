//! Determinism of the command line: the same commands with the same seeds
//! write byte-identical files (demonstrations, models, plans, results,
//! figures), whatever the number of rayon threads. Wall-clock fields
//! (`solve_ms`, `node_ms`, `median_plan_ms`, `max_plan_ms`) are measurements, not outputs
//! of the seed: they are blanked before plans and results are compared,
//! and everything else must match byte for byte.
#![cfg(feature = "sim")]

use std::path::{Path, PathBuf};

use serde_json::Value;

const TIMING_FIELDS: [&str; 4] = ["solve_ms", "node_ms", "median_plan_ms", "max_plan_ms"];

const PROBLEM: &str = r#"{"format": "modeplan.problem/1", "horizon": 20,
 "initial": [1.3, 0.75, 0.53, 0.0, 0.0, 0.0],
 "goals": [{"t": 9, "features": [0, 1, 2], "value": [1.35, 0.8, 0.55]},
           {"t": -1, "features": [0, 1, 2], "value": [1.4, 0.7, 0.6]}],
 "search": {"max_depth": 2}}"#;

fn modeplan(threads: usize, dir: &Path, args: &[&str]) {
    let out = crate::common::modeplan(Some(dir), &[("RAYON_NUM_THREADS", threads.to_string())], args);
    assert!(
        out.status.success(),
        "modeplan {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Runs the pipeline of the README in a fresh directory; `reproduce` too when asked.
fn pipeline(name: &str, threads: usize, reproduce: bool) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("determinism-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    std::fs::write(dir.join("problem.json"), PROBLEM).expect("the problem is written");
    let run = |args: &[&str]| modeplan(threads, &dir, args);
    run(&[
        "demos",
        "--task",
        "reach",
        "--n",
        "5",
        "--seed",
        "7",
        "-o",
        "demos.json",
    ]);
    run(&["segment", "demos.json", "-o", "segmented.json"]);
    run(&["train", "segmented.json", "--seed", "7", "-o", "model.json"]);
    run(&[
        "plan",
        "--model",
        "model.json",
        "--problem",
        "problem.json",
        "-o",
        "plan.json",
    ]);
    run(&[
        "eval",
        "--task",
        "multireach",
        "--goals",
        "2",
        "--model",
        "model.json",
        "--trials",
        "3",
        "--seed",
        "1",
        "-o",
        "results.json",
    ]);
    if reproduce {
        run(&["reproduce", "--trials", "1", "--out", "repro"]);
    }
    dir
}

fn blank_timings(v: &mut Value) {
    match v {
        Value::Object(map) => {
            for (key, x) in map.iter_mut() {
                if TIMING_FIELDS.contains(&key.as_str()) {
                    *x = Value::Null;
                } else {
                    blank_timings(x);
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(blank_timings),
        _ => {}
    }
}

/// The file's bytes; JSON files with timing fields with those blanked.
fn comparable(path: &Path) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if name.starts_with("plan") || name.starts_with("results") {
        let mut v: Value = serde_json::from_slice(&bytes).expect("valid JSON");
        blank_timings(&mut v);
        return v.to_string().into_bytes();
    }
    bytes
}

fn assert_same(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        assert!(
            comparable(&a.join(f)) == comparable(&b.join(f)),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn same_seed_same_files_with_one_or_two_threads() {
    let files = [
        "demos.json",
        "segmented.json",
        "model.json",
        "plan.json",
        "results.json",
        "repro/results.json",
        "repro/fig4_reach_constraints.png",
        "repro/fig5_success.png",
    ];
    let one = pipeline("1-thread", 1, true);
    let two = pipeline("2-threads", 2, true);
    assert_same(&one, &two, &files);
    // The same command again, with the same thread count.
    let again = pipeline("2-threads-again", 2, false);
    assert_same(&two, &again, &files[..5]);
}

/// The negative control of the test above: every seeded command, given a
/// different seed and otherwise the same input, writes a different file.
/// A command that ignored `--seed` would write the same bytes and fail
/// here (the test above alone would pass it).
#[test]
fn a_different_seed_changes_every_seeded_output() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("determinism-seeds");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    let run = |args: &[&str]| modeplan(2, &dir, args);
    let differ = |a: &str, b: &str| {
        assert!(
            comparable(&dir.join(a)) != comparable(&dir.join(b)),
            "{a} and {b} are the same: the seed was ignored"
        );
    };
    for seed in ["7", "8"] {
        let demos = format!("demos-{seed}.json");
        run(&[
            "demos", "--task", "reach", "--n", "5", "--seed", seed, "-o", &demos,
        ]);
    }
    differ("demos-7.json", "demos-8.json");
    run(&["segment", "demos-7.json", "-o", "segmented.json"]);
    // The random start is where training uses its seed (the data-driven
    // start has none to use): the same demonstrations, two seeds.
    for seed in ["7", "8"] {
        let model = format!("model-{seed}.json");
        run(&[
            "train",
            "segmented.json",
            "--random-init",
            "--epochs",
            "0",
            "--seed",
            seed,
            "-o",
            &model,
        ]);
    }
    differ("model-7.json", "model-8.json");
    let w = |f: &str| -> Value {
        let v: Value = serde_json::from_slice(&std::fs::read(dir.join(f)).expect("the model")).expect("JSON");
        v["modes"][0]["W"].clone()
    };
    assert_ne!(
        w("model-7.json"),
        w("model-8.json"),
        "the random rows ignored the seed"
    );
    // Trials seeded 1.. and 2..: this model's plans fail on some trials,
    // and the results name the seeds of the failed ones, so the files
    // differ (with every trial a success, the results would not depend on
    // which trials ran).
    for seed in ["1", "2"] {
        let results = format!("results-{seed}.json");
        run(&[
            "eval",
            "--task",
            "multireach",
            "--goals",
            "2",
            "--model",
            "model-7.json",
            "--trials",
            "3",
            "--seed",
            seed,
            "-o",
            &results,
        ]);
    }
    differ("results-1.json", "results-2.json");
    // `reproduce`: the Reach model of figure 4 and the stacking trial of
    // figure 6 follow the seed.
    for seed in ["0", "1"] {
        let out = format!("repro-{seed}");
        run(&["reproduce", "--trials", "1", "--seed", seed, "--out", &out]);
    }
    differ(
        "repro-0/fig4_reach_constraints.png",
        "repro-1/fig4_reach_constraints.png",
    );
    differ("repro-0/fig6_pick_push.png", "repro-1/fig6_pick_push.png");
}
