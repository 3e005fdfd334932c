//! Render one trial of each test task, executed in the simulator with the
//! scripted expert, to `docs/reach.png`, `docs/pick.png`, `docs/block2d.png`.
//!
//! `cargo run --release --example render_worlds [OUT_DIR]`
use std::path::PathBuf;

use modeplan::envs::{execute, expert_rollout, render_png, sample_trial, Task};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "docs".into()));
    std::fs::create_dir_all(&out)?;
    for (task, file) in [
        (Task::Multireach { goals: 4 }, "reach.png"),
        (Task::PickObstacle, "pick.png"),
        (Task::Block2dStack, "block2d.png"),
    ] {
        let trial = sample_trial(task, 1)?;
        let expert = expert_rollout(&trial)?;
        let outcome = execute(&trial, &expert.states)?;
        let path = out.join(file);
        render_png(&trial, &outcome.states, &path)?;
        println!("{}: score {} -> {}", task.name(), outcome.score, path.display());
    }
    Ok(())
}
