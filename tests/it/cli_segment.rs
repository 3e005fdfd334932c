//! `modeplan segment` end to end: a good file, and bad files rejected with
//! a one-line reason and exit code 2.
use std::path::PathBuf;
use std::process::Output;

use modeplan::segment::synth::{piecewise_linear, SynthSpec};
use modeplan::task::{CostSpec, Demo, DemoSet, DEMOS_FORMAT};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cli_segment");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn modeplan(args: &[&str]) -> Output {
    crate::common::modeplan(None, &[], args)
}

/// Three demos of 4 features with 3 segments each, 1% noise.
fn good_set() -> (DemoSet, Vec<Vec<usize>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut truth = Vec::new();
    let demos = [60, 75, 90]
        .iter()
        .map(|&len| {
            let spec = SynthSpec {
                len,
                features: 4,
                segments: 3,
                min_len: 8,
                noise: 0.01,
            };
            let s = piecewise_linear(&mut rng, &spec).unwrap();
            truth.push(s.switch_times.clone());
            Demo {
                states: s.signal,
                goals: Vec::new(),
                switch_times: None,
                expert_switch_times: Some(s.switch_times),
            }
        })
        .collect();
    let set = DemoSet {
        format: DEMOS_FORMAT.to_string(),
        task: "synthetic".to_string(),
        features: ["vx", "x", "vy", "y"].map(String::from).to_vec(),
        dt: 0.04,
        cost: CostSpec {
            squared: vec![0, 2],
            differences: Vec::new(),
        },
        demos,
    };
    (set, truth)
}

/// Writes the good set to its own file (tests run in parallel).
fn write_good(name: &str) -> (PathBuf, Vec<Vec<usize>>) {
    let (set, truth) = good_set();
    let path = tmp(name);
    std::fs::write(&path, set.to_json().unwrap()).unwrap();
    (path, truth)
}

fn assert_close(found: &DemoSet, truth: &[Vec<usize>]) {
    for (demo, t) in found.demos.iter().zip(truth) {
        let s = demo.switch_times.as_ref().unwrap();
        assert_eq!(s.len(), t.len(), "{s:?} vs {t:?}");
        assert!(
            s.iter().zip(t).all(|(a, b)| a.abs_diff(*b) <= 1),
            "{s:?} vs {t:?}"
        );
        assert_eq!(demo.expert_switch_times.as_ref(), Some(t));
    }
}

#[test]
fn fills_switch_times_of_a_good_file() {
    let (input, truth) = write_good("good.json");
    let output = tmp("good.out.json");
    // Lines in time (with speed jumps): the paper's abscissa.
    let out = modeplan(&[
        "segment",
        input.to_str().unwrap(),
        "--abscissa",
        "time",
        "-o",
        output.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("into 3 segments"), "{stderr}");
    let set = DemoSet::from_path(&output).unwrap();
    assert_close(&set, &truth);

    for extra in [
        ["--segments", "3"],
        ["--method", "top-down"],
        ["--threshold", "0.02"],
    ] {
        let mut args = vec![
            "segment",
            input.to_str().unwrap(),
            "--abscissa",
            "time",
            "-o",
            "-",
        ];
        args.extend(extra);
        let out = modeplan(&args);
        assert!(
            out.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let set = DemoSet::from_json(&String::from_utf8(out.stdout).unwrap()).unwrap();
        assert_close(&set, &truth);
    }
}

/// Runs `segment` on `text` and returns the stderr line, checking exit code 2.
fn rejected(name: &str, text: &str, extra: &[&str]) -> String {
    let path = tmp(name);
    std::fs::write(&path, text).unwrap();
    let mut args = vec!["segment", path.to_str().unwrap(), "-o", "-"];
    args.extend(extra);
    let out = modeplan(&args);
    assert_eq!(out.status.code(), Some(2), "{name}");
    assert!(out.stdout.is_empty(), "{name}: wrote output");
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{name}: {stderr}");
    stderr.trim_end().to_string()
}

#[test]
fn rejects_bad_files_with_a_one_line_reason() {
    let (set, _) = good_set();
    let good = set.to_json().unwrap();
    let mut value: serde_json::Value = serde_json::from_str(&good).unwrap();

    let mut no_cost = value.clone();
    no_cost.as_object_mut().unwrap().remove("cost");
    let e = rejected("no_cost.json", &no_cost.to_string(), &[]);
    assert!(e.starts_with("error: cost: required field is missing"), "{e}");

    let mut ragged = value.clone();
    ragged["demos"][1]["states"][7].as_array_mut().unwrap().pop();
    let e = rejected("ragged.json", &ragged.to_string(), &[]);
    assert_eq!(e, "error: demos[1].states[7]: expected 4 numbers, got 3");

    value["demos"][0]["states"][3][2] = serde_json::json!(12345.5);
    let huge = value.to_string().replace("12345.5", "1e999");
    let e = rejected("huge.json", &huge, &[]);
    assert!(
        e.starts_with("error: not valid JSON: number out of range at line 1"),
        "{e}"
    );

    let e = rejected("not_json.json", "<demos>not JSON</demos>", &[]);
    assert!(
        e.starts_with("error: not valid JSON: expected value at line 1 column 1"),
        "{e}"
    );

    let e = rejected("too_many.json", &good, &["--segments", "40"]);
    assert_eq!(
        e,
        "error: cannot split demo 0 (60 steps) into 40 segments of at least 2 steps: at most 30 possible"
    );
    let e = rejected("zero.json", &good, &["--segments", "0"]);
    assert!(
        e.starts_with("error: invalid segmentation setting `count`"),
        "{e}"
    );
}

#[test]
fn rejects_a_missing_file_and_bad_arguments() {
    let missing = tmp("does_not_exist.json");
    let out = modeplan(&["segment", missing.to_str().unwrap(), "-o", "-"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("error: ") && stderr.contains("does_not_exist.json"),
        "{stderr}"
    );

    let (input, _) = write_good("good_for_args.json");
    let out = modeplan(&[
        "segment",
        input.to_str().unwrap(),
        "--segments",
        "3",
        "--threshold",
        "0.1",
        "-o",
        "-",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).starts_with("error: "));
}
