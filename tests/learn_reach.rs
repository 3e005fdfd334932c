//! Learning on Reach demonstrations from the built-in expert.
#![cfg(feature = "sim")]
use modeplan::dense::principal_angles;
use modeplan::experiments;
use modeplan::learn::{reconstruct, Init, TrainSettings};

fn per_step_error(a: &[Vec<f64>], b: &[Vec<f64>], feats: &[usize]) -> f64 {
    let e: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| feats.iter().map(|&i| (x[i] - y[i]).powi(2)).sum::<f64>().sqrt())
        .sum();
    e / a.len() as f64
}

#[test]
fn reach_learns_continuity_and_reconstructs_held_out_demos() {
    let set = experiments::demos("reach", 5, 0, Some(1)).unwrap();
    for init in [Init::DataDriven, Init::Random] {
        let out = experiments::train(
            &set,
            &TrainSettings {
                init,
                ..TrainSettings::default()
            },
        )
        .unwrap();
        let m = &out.model;
        let w = &m.modes[0].w;
        // Continuity p_{t+1} - p_t - v_t = 0 on each axis.
        let truth: Vec<Vec<f64>> = (0..3)
            .map(|a| {
                let mut r = vec![0.0; 12];
                r[a] = 1.0;
                r[3 + a] = 1.0;
                r[6 + a] = -1.0;
                r
            })
            .collect();
        let ang: Vec<f64> = principal_angles(&truth, w)
            .iter()
            .map(|a| a.to_degrees())
            .collect();
        let held = experiments::demos("reach", 20, 1000, Some(1)).unwrap();
        let mut err = 0.0;
        for d in &held.demos {
            let r = reconstruct(m, d, &held.cost, TrainSettings::default().regularization).unwrap();
            err += per_step_error(&r, &d.states, &[0, 1, 2]);
        }
        err /= held.demos.len() as f64;
        eprintln!("{init:?}: C = {}, angles {ang:?} deg, held-out error {:.4} m/step, loss {:?} -> {:?}, spectrum {:?}",
            w.len(), err, out.loss_curve.first(), m.training.as_ref().map(|t| t.final_loss), m.modes[0].spectrum);
        if init == Init::DataDriven {
            assert!(ang.len() == 3 && ang.iter().all(|&a| a < 5.0), "{ang:?}");
            assert!(err < 0.01, "{err}");
        }
    }
}
