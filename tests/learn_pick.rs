//! Learning on Pick demonstrations from the built-in expert: five modes,
//! held-out reconstructions, and the grasp constraint of the carry mode.
#![cfg(feature = "sim")]
use modeplan::dense::principal_angles;
use modeplan::experiments;
use modeplan::learn::{reconstruct, TrainSettings};

#[test]
fn pick_learns_five_modes_and_the_grasp() {
    let set = experiments::demos("pick", 5, 0, Some(5)).unwrap();
    let out = experiments::train(&set, &TrainSettings::default()).unwrap();
    let m = &out.model;
    assert_eq!(m.modes.len(), 5);
    assert_eq!(m.mode_sequence, vec![0, 1, 2, 3, 4]);

    // Held-out demonstrations, with their own switch times: mean per-step
    // distance over all 7 features.
    let held = experiments::demos("pick", 10, 1000, Some(5)).unwrap();
    let mut err = 0.0;
    for d in &held.demos {
        let r = reconstruct(m, d, &held.cost, TrainSettings::default().regularization).unwrap();
        let e: f64 = r
            .iter()
            .zip(&d.states)
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt())
            .sum::<f64>()
            / r.len() as f64;
        err += e;
    }
    err /= held.demos.len() as f64;
    eprintln!(
        "constraints {:?}, held-out error {err:.4} m/step",
        m.modes.iter().map(|c| c.w.len()).collect::<Vec<_>>()
    );
    assert!(err < 0.01, "held-out error {err} m/step");

    // Carry (mode 2): the block's displacement equals the gripper's,
    // (b_{t+1} - b_t) - (g_{t+1} - g_t) = 0 on each axis, lies in the
    // learned rows' span.
    let truth: Vec<Vec<f64>> = (0..3)
        .map(|a| {
            let mut r = vec![0.0; 14];
            r[a] = 1.0;
            r[3 + a] = -1.0;
            r[7 + a] = -1.0;
            r[10 + a] = 1.0;
            r
        })
        .collect();
    let w = &m.modes[2].w;
    // Angles between the truth and its projection on the learned span.
    let ang: Vec<f64> = principal_angles(&truth, w)
        .iter()
        .map(|a| a.to_degrees())
        .collect();
    assert!(ang.len() == 3 && ang.iter().all(|&a| a < 5.0), "{ang:?}");
}
