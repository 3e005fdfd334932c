//! The two initialisers compared on the three experiments' training tasks:
//! the data-driven start (the default) reconstructs held-out
//! demonstrations at least as well as a random start trained by gradient
//! descent, on every task.
#![cfg(feature = "sim")]
use modeplan::experiments;
use modeplan::learn::{reconstruct, Init, TrainSettings};
use modeplan::task::DemoSet;

/// Mean per-step distance over the given features; a demonstration the
/// model cannot reproduce (infeasible) counts as infinitely far.
fn held_out_error(set: &DemoSet, held: &DemoSet, base: &TrainSettings, init: Init, feats: &[usize]) -> f64 {
    let settings = TrainSettings { init, ..base.clone() };
    let m = experiments::train(set, &settings).unwrap().model;
    let mut err = 0.0;
    for d in &held.demos {
        err += match reconstruct(&m, d, &held.cost, settings.regularization) {
            Ok(r) => {
                r.iter()
                    .zip(&d.states)
                    .map(|(a, b)| feats.iter().map(|&i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt())
                    .sum::<f64>()
                    / r.len() as f64
            }
            Err(_) => f64::INFINITY,
        };
    }
    err / held.demos.len() as f64
}

#[test]
fn data_driven_start_is_at_least_as_good_as_random_on_every_task() {
    // (task, demos, segments, held-out demos, features compared)
    let tasks: [(&str, usize, Option<usize>, &[usize]); 4] = [
        ("reach", 5, Some(1), &[0, 1, 2]),
        ("pick", 5, Some(5), &[0, 1, 2, 3, 4, 5]),
        ("block2d-pick", 4, None, &[0, 1, 4, 5]),
        ("block2d-push", 4, None, &[0, 1, 4, 5]),
    ];
    for (task, n, segments, feats) in tasks {
        let set = experiments::demos(task, n, 0, segments).unwrap();
        let held = experiments::demos(task, 10, 1000, segments).unwrap();
        let base = TrainSettings {
            fixed: if task.starts_with("block2d") {
                vec![experiments::continuity(&set.features)]
            } else {
                Vec::new()
            },
            ..TrainSettings::default()
        };
        let dd = held_out_error(&set, &held, &base, Init::DataDriven, feats);
        let rnd = held_out_error(&set, &held, &base, Init::Random, feats);
        eprintln!("{task}: held-out error data-driven {dd:.4} m/step, random {rnd:.4} m/step");
        assert!(
            dd.is_finite() && dd <= rnd,
            "{task}: data-driven {dd}, random {rnd}"
        );
    }
}
