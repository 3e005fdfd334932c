//! Learning the 2-D pick and push modes (continuity given as fixed) and
//! reconstructing held-out demonstrations.
#![cfg(feature = "sim")]
use modeplan::experiments;
use modeplan::learn::{reconstruct, TrainSettings};

/// Gripper and block positions (m): the velocities are per-step
/// displacements and the grasp flag has no unit.
const POSITIONS: [usize; 4] = [0, 1, 4, 5];

/// Mean per-step distance of the positions over 10 held-out demonstrations.
fn held_out_error(task: &str) -> f64 {
    let set = experiments::demos(task, 4, 0, None).unwrap();
    let settings = TrainSettings {
        fixed: vec![experiments::continuity(&set.features)],
        ..TrainSettings::default()
    };
    let m = experiments::train(&set, &settings).unwrap().model;
    assert_eq!(m.modes.len(), 2, "{task}");
    // The first mode's last pair has its own rows (the switch row already
    // carries the next mode's velocities and grasp flag).
    assert!(m.modes[0].boundary.is_some() && m.modes[1].boundary.is_none());
    let held = experiments::demos(task, 10, 1000, None).unwrap();
    let mut err = 0.0;
    for d in &held.demos {
        let r = reconstruct(&m, d, &held.cost, settings.regularization).unwrap();
        err += r
            .iter()
            .zip(&d.states)
            .map(|(a, b)| {
                POSITIONS
                    .iter()
                    .map(|&i| (a[i] - b[i]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .sum::<f64>()
            / r.len() as f64;
    }
    err / held.demos.len() as f64
}

#[test]
fn block2d_pick_and_push_reconstruct_held_out_demos() {
    for task in ["block2d-pick", "block2d-push"] {
        let e = held_out_error(task);
        eprintln!("{task}: held-out error {e:.4} m per step (positions)");
        assert!(e < 0.02, "{task}: {e}");
    }
}
