//! The training loop's progress bar (`TrainSettings::progress`, drawn on
//! standard error when it is a terminal) only reports: the loss curve and
//! the model are the same with it on or off, and with a terminal (the
//! command-line tool under a pseudo-terminal, `script` from util-linux)
//! or without.
use std::path::{Path, PathBuf};
use std::process::Command;

use modeplan::learn::{self, TrainSettings};
use modeplan::task::DemoSet;
use serde_json::json;

/// Three demonstrations of a 1-D point mass (`p' = p + v`) with a speed
/// ramp, one mode, 12 steps each.
fn demos_json() -> String {
    let demo = |s: f64| {
        let mut states = Vec::new();
        let (mut p, t_len) = (0.0, 12);
        for t in 0..t_len {
            let v = s * (std::f64::consts::PI * t as f64 / (t_len - 1) as f64).sin();
            states.push(vec![p, v]);
            p += v;
        }
        json!({"states": states, "goals": [{"t": -1, "features": [0], "value": [p]}], "switch_times": []})
    };
    json!({
        "format": "modeplan.demos/1",
        "task": "ramp",
        "features": ["p", "v"],
        "dt": 0.1,
        "cost": {"squared": [1]},
        "demos": [demo(0.1), demo(0.15), demo(0.2)]
    })
    .to_string()
}

fn settings(progress: bool) -> TrainSettings {
    TrainSettings {
        epochs: 40,
        progress,
        ..TrainSettings::default()
    }
}

#[test]
fn the_loss_curve_is_the_same_with_progress_on_and_off() {
    let set = DemoSet::from_json(&demos_json()).expect("valid demonstrations");
    let on = learn::train(&set, &settings(true)).expect("training runs");
    let off = learn::train(&set, &settings(false)).expect("training runs");
    assert!(on.loss_curve.len() > 1, "{:?}", on.loss_curve);
    assert_eq!(on.loss_curve, off.loss_curve);
    assert_eq!(on.model, off.model);
}

fn scratch() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("train_progress");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    std::fs::write(dir.join("ramp.json"), demos_json()).expect("the demonstrations are written");
    dir
}

/// `modeplan train` (which always asks for progress) writes the same model
/// whether its standard error is a terminal, where the bar is drawn, or a
/// pipe, where it is not.
#[test]
fn the_command_line_bar_is_drawn_on_a_terminal_and_changes_nothing() {
    let dir = scratch();
    let bin = env!("CARGO_BIN_EXE_modeplan");
    let args = "train ramp.json --segments 1 --epochs 40 -o";
    let piped = crate::common::modeplan(
        Some(&dir),
        &[],
        &[
            "train",
            "ramp.json",
            "--segments",
            "1",
            "--epochs",
            "40",
            "-o",
            "piped.json",
        ],
    );
    assert!(
        piped.status.success(),
        "{}",
        String::from_utf8_lossy(&piped.stderr)
    );
    let stderr = String::from_utf8_lossy(&piped.stderr);
    assert!(!stderr.contains("training "), "no bar on a pipe: {stderr}");
    // `script -q -e -c CMD /dev/null` runs CMD on a new pseudo-terminal and
    // copies what it draws to its own standard output.
    let tty = Command::new("script")
        .current_dir(&dir)
        .args(["-q", "-e", "-c", &format!("'{bin}' {args} tty.json"), "/dev/null"])
        .output()
        .expect("`script` (util-linux) runs");
    let drawn = String::from_utf8_lossy(&tty.stdout);
    assert!(tty.status.success(), "{drawn}");
    assert!(
        drawn.contains("training "),
        "the bar is drawn on a terminal: {drawn:?}"
    );
    let read = |f: &str| std::fs::read_to_string(dir.join(f)).expect("a model file");
    assert_eq!(read("tty.json"), read("piped.json"));
}
