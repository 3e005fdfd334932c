//! The headline table of docs/RESULTS.md as a regression test: the
//! conditions of `modeplan reproduce`, trained and evaluated with the same
//! library calls (`experiments::train_all`, `conditions`,
//! `prepare_models`, `evaluate` with `PlanSettings::demonstrated`), each success held to
//! a band around its recorded 100-trial value.
//!
//! # The trials
//!
//! Demonstrations and trials are seeded as `reproduce` seeds them (seed 0):
//! every condition runs trials 0..99, the very trials of the recorded
//! table. On an unchanged library they reproduce the table exactly; the
//! bands leave room for changes that only reshuffle which trials succeed.
//!
//! # The bands
//!
//! Treat each trial as an independent draw at the condition's true rate
//! (what a harmless change to the solvers or the simulator amounts to), and
//! count failed trials (a multireach trial's score is its fraction of goals
//! met; a failure is a missed trial's worth of score).
//!
//! Every condition (multireach x1 / x2 / x4 / x8, pick-obstacle and
//! block2d-stack) is recorded at 1.00 on 100: floor 0.96 (at most 4
//! trials' worth of failures in 100). At a true rate of 1.00 nothing falls
//! below it; even at 0.99 the chance of 5 or more failures is 3.4e-3. A
//! drop to 0.90 (10 failures expected) stays above the floor with
//! probability 0.024 only: it is caught with probability 0.976.
//!
//! Every band's ceiling is 1 (a score is at most 1 per trial).
//!
//! # Time
//!
//! Measured on the 2-core development machine: training 0.2 s,
//! multireach 0.2 s for all four, pick-obstacle 3 s, block2d-stack about
//! 140 s (100 plans searched to depth 5, 2.8 s each on one core): about
//! 2.5 minutes in all (the test prints its time).
#![cfg(feature = "sim")]
use std::time::Instant;

use modeplan::envs::Task;
use modeplan::experiments::{self, ConditionResult};

/// Trials and the floor of each condition (see the module docs).
fn plan_of(task: Task) -> (usize, f64) {
    match task {
        Task::Multireach { .. } | Task::PickObstacle | Task::Block2dStack => (100, 0.96),
        t => panic!("{} is not a condition of the table", t.name()),
    }
}

#[test]
fn headline_table_holds_within_its_bands() {
    let start = Instant::now();
    let seed = 0;
    let models = experiments::train_all(seed);
    let mut rows: Vec<(String, f64, ConditionResult)> = Vec::new();
    for (task, task_models) in experiments::conditions(&models) {
        let (trials, floor) = plan_of(task);
        let label = match task {
            Task::Multireach { goals } => format!("multireach x{goals}"),
            t => t.name().to_string(),
        };
        let r = task_models
            .map_err(|e| format!("training failed: {e}"))
            .and_then(|m| experiments::prepare_models(task, &m).map_err(|e| e.to_string()))
            .and_then(|m| {
                experiments::evaluate(
                    task,
                    &m,
                    trials,
                    seed,
                    &modeplan::plan::PlanSettings::default(),
                    None,
                )
                .map_err(|e| e.to_string())
            })
            .unwrap_or_else(|reason| experiments::failed_condition(task, trials, &reason));
        rows.push((label, floor, r));
    }
    let labels: Vec<&str> = rows.iter().map(|(l, _, _)| l.as_str()).collect();
    assert_eq!(
        labels,
        [
            "multireach x1",
            "multireach x2",
            "multireach x4",
            "multireach x8",
            "pick-obstacle",
            "block2d-stack"
        ],
        "the conditions of the table"
    );
    let report: Vec<String> = rows
        .iter()
        .map(|(label, floor, r)| {
            format!(
                "{label:<14} {:.3} on {} trials (floor {floor:.3}){}{}",
                r.success,
                r.trials,
                if r.success >= *floor && r.success <= 1.0 {
                    ""
                } else {
                    "  <-- out of band"
                },
                if r.failures.is_empty() {
                    String::new()
                } else {
                    format!("; failures: {:?}", r.failures)
                }
            )
        })
        .collect();
    eprintln!("{}\n({:.1} s)", report.join("\n"), start.elapsed().as_secs_f64());
    assert!(
        rows.iter()
            .all(|(_, floor, r)| r.success >= *floor && r.success <= 1.0),
        "the headline table left its bands:\n{}",
        report.join("\n")
    );
}
