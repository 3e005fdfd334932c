//! Experiment VI-B: train on 5 realistic Pick demonstrations (segmented
//! automatically, the default settings, as `reproduce` does), test on Pick with an obstacle (the training mode sequence as the
//! high-level plan, SQP for the low level), 100 seeded trials executed in
//! the simulator.
//!
//! `cargo run --release --example pick [-- TRIALS]`
use modeplan::envs::Task;
use modeplan::experiments::{self, Results, RESULTS_FORMAT};

#[path = "common/mod.rs"]
mod common;

fn main() -> std::process::ExitCode {
    let trials: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let run = || -> Result<Results, experiments::ExperimentError> {
        let set = experiments::training_demos("pick", 0)?;
        let model = experiments::train(&set, &modeplan::learn::TrainSettings::default())?.model;
        let task = Task::PickObstacle;
        let c = experiments::evaluate(
            task,
            &[model],
            trials,
            0,
            &modeplan::plan::PlanSettings::default(),
            None,
        )?;
        Ok(Results {
            format: RESULTS_FORMAT.into(),
            conditions: vec![c],
        })
    };
    common::report(run(), "pick_results.json")
}
