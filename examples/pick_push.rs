//! Experiment VI-C: train separately on 5 pick and 5 push realistic
//! demonstrations of the 2-D world (the defaults, continuity given as a
//! fixed constraint: `experiments::block2d_train_settings`), lift both
//! models to two blocks,
//! and test on stacking under an overhang: the mode sequence found by a
//! best-first search over sequences of up to 5 modes (no sequence given),
//! obstacles in the face form (convex QPs), 100 seeded trials executed in
//! the simulator.
//!
//! `cargo run --release --example pick_push [-- TRIALS]`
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
        let pick = experiments::training_demos("block2d-pick", 0)?;
        let push = experiments::training_demos("block2d-push", 0)?;
        let settings = experiments::block2d_train_settings(&pick.features);
        let models = vec![
            experiments::train(&pick, &settings)?.model,
            experiments::train(&push, &settings)?.model,
        ];
        let task = Task::Block2dStack;
        let lifted = experiments::prepare_models(task, &models)?;
        let c = experiments::evaluate(
            task,
            &lifted,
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
    common::report(run(), "pick_push_results.json")
}
