//! Experiment VI-A: train on 5 realistic Reach demonstrations (one mode,
//! the default settings, as `reproduce` does), test on
//! Multireach with 1, 2, 4 and 8 goals, 100 seeded trials each, executed in
//! the simulator.
//!
//! `cargo run --release --example multireach [-- TRIALS]`
use modeplan::envs::Task;
use modeplan::experiments::{self, Results, RESULTS_FORMAT};
use modeplan::learn::TrainSettings;

#[path = "common/mod.rs"]
mod common;

fn main() -> std::process::ExitCode {
    let trials: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let run = || -> Result<Results, experiments::ExperimentError> {
        let set = experiments::training_demos("reach", 0)?;
        let model = experiments::train(&set, &TrainSettings::default())?.model;
        let mut conditions = Vec::new();
        for goals in [1, 2, 4, 8] {
            let task = Task::Multireach { goals };
            conditions.push(experiments::evaluate(
                task,
                std::slice::from_ref(&model),
                trials,
                0,
                &modeplan::plan::PlanSettings::default(),
                None,
            )?);
        }
        Ok(Results {
            format: RESULTS_FORMAT.into(),
            conditions,
        })
    };
    common::report(run(), "multireach_results.json")
}
