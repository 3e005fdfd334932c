//! Learning on Pick demonstrations from the built-in expert: five modes,
//! held-out reconstructions, and the grasp constraint of the carry mode.
#![cfg(feature = "sim")]
use modeplan::experiments;
use modeplan::learn::TrainSettings;
use modeplan::linalg::small::principal_angles;

/// The recipe `reproduce` once trained Pick with, on the idealised
/// demonstrations: demonstrated segment lengths, the hand-given
/// invariances to shifting the gripper and the block together along `x`
/// and along `y`, the constraint counts read at the spectra's gaps. Kept as
/// a comparison; `reproduce` now trains Pick on realistic demonstrations
/// with the defaults.
fn idealised_recipe() -> TrainSettings {
    TrainSettings {
        segment_lengths: modeplan::plan::SegmentLengths::Demonstrated,
        invariances: vec![vec![0, 3], vec![1, 4]],
        null_rule: modeplan::learn::NullRule::Gap,
        ..TrainSettings::default()
    }
}

/// Mean per-step distance over all 7 features of 10 held-out
/// demonstrations reconstructed with their own switch times.
fn held_out_error(m: &modeplan::learn::ModeModel) -> f64 {
    let held = experiments::demos("pick", 10, 1000, Some(5), &modeplan::envs::ExpertStyle::ideal()).unwrap();
    crate::common::mean_step_error(m, &held)
}

#[test]
fn pick_learns_five_modes_and_the_grasp() {
    let set = experiments::demos("pick", 5, 0, Some(5), &modeplan::envs::ExpertStyle::ideal()).unwrap();
    let out = experiments::train(&set, &TrainSettings::default()).unwrap();
    let m = &out.model;
    assert_eq!(m.modes.len(), 5);
    assert_eq!(m.mode_sequence, vec![0, 1, 2, 3, 4]);
    let err = held_out_error(m);
    eprintln!(
        "constraints {:?}, held-out error {err:.4} m/step",
        m.modes.iter().map(|c| c.w.len()).collect::<Vec<_>>()
    );
    assert!(err < 0.01, "held-out error {err} m/step");
    // The idealised recipe reconstructs held-out idealised demonstrations
    // almost exactly: 0.1 mm per step (docs/RESULTS.md); the bound, 1 mm,
    // fails on any regression a plan would feel.
    let shipped = experiments::train(&set, &idealised_recipe()).unwrap().model;
    let err = held_out_error(&shipped);
    eprintln!("idealised recipe: held-out error {err:.5} m/step");
    assert!(err < 1e-3, "idealised recipe: held-out error {err} m/step");

    // Carry (mode 2): the block's displacement equals the gripper's,
    // (b_{t+1} - b_t) - (g_{t+1} - g_t) = 0 on each axis, lies in the
    // learned rows' span.
    let truth = crate::common::pick_carry_relation();
    let w = &m.modes[2].w;
    // Angles between the truth and its projection on the learned span.
    let ang: Vec<f64> = principal_angles(&truth, w)
        .iter()
        .map(|a| a.to_degrees())
        .collect();
    assert!(ang.len() == 3 && ang.iter().all(|&a| a < 5.0), "{ang:?}");
}

/// The idealised recipe's model: invariant to shifting the gripper and the
/// block together along x and along y.
#[test]
fn invariant_pick_model_keeps_the_physics_and_drops_the_start_goal_relations() {
    let set = experiments::demos("pick", 5, 0, Some(5), &modeplan::envs::ExpertStyle::ideal()).unwrap();
    let plain = TrainSettings {
        invariances: Vec::new(),
        null_rule: modeplan::learn::NullRule::Relative,
        ..idealised_recipe()
    };
    let p = experiments::train(&set, &plain).unwrap().model;
    let inv = experiments::train(&set, &idealised_recipe()).unwrap().model;
    // Every learned row is unchanged by the shifts (in raw units: the
    // weights of a group's features at t and t+1 sum to zero).
    for (j, m) in inv.modes.iter().enumerate() {
        for (r, w) in m.w.iter().enumerate() {
            for g in [[0, 3], [1, 4]] {
                let s: f64 = g.iter().map(|&i| w[i] + w[7 + i]).sum();
                let n = w.iter().map(|v| v * v).sum::<f64>().sqrt();
                assert!(
                    s.abs() < 1e-9 * n,
                    "mode {j} row {r} moves with the shift {g:?}: {s}"
                );
            }
        }
    }
    // The approach and return modes (straight legs from and to the start,
    // 5 demonstrations) lose relations that tie the start to the goal; the
    // released block's settling relations (1e-4 of the scale) are kept.
    let counts = |m: &modeplan::learn::ModeModel| m.modes.iter().map(|c| c.w.len()).collect::<Vec<_>>();
    eprintln!(
        "rows per mode: plain {:?}, invariant {:?}",
        counts(&p),
        counts(&inv)
    );
    assert!(inv.modes[0].w.len() < p.modes[0].w.len());
    assert!(inv.modes[4].w.len() < p.modes[4].w.len());
    assert!(inv.modes[3].w.len() > p.modes[3].w.len());
    // The grasp: the carried block moves with the gripper.
    let truth = crate::common::pick_carry_relation();
    let ang = principal_angles(&truth, &inv.modes[2].w);
    assert!(ang.iter().all(|a| a.to_degrees() < 5.0), "{ang:?}");
    // A bad group is refused.
    let bad = TrainSettings {
        invariances: vec![vec![0, 9]],
        ..idealised_recipe()
    };
    let e = experiments::train(&set, &bad).unwrap_err().to_string();
    assert!(e.contains("invariances[0]"), "{e}");
}
