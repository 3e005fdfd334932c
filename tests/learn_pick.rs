//! Learning on Pick and 2-D Pick / Push demonstrations from the built-in experts.
#![cfg(feature = "sim")]
use modeplan::experiments;
use modeplan::learn::{reconstruct, TrainSettings};

fn per_step_error(a: &[Vec<f64>], b: &[Vec<f64>], feats: &[usize]) -> f64 {
    let e: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| feats.iter().map(|&i| (x[i] - y[i]).powi(2)).sum::<f64>().sqrt())
        .sum();
    e / a.len() as f64
}

#[test]
fn pick_reconstructs_held_out_demos() {
    let set = experiments::demos("pick", 5, 0, Some(5)).unwrap();
    eprintln!(
        "switch times {:?}",
        set.demos
            .iter()
            .map(|d| d.switch_times.clone())
            .collect::<Vec<_>>()
    );
    let c: Option<usize> = std::env::var("C").ok().and_then(|s| s.parse().ok());
    let out = experiments::train(
        &set,
        &TrainSettings {
            constraints_per_mode: c,
            epochs: std::env::var("E")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(300),
            ..TrainSettings::default()
        },
    )
    .unwrap();
    let m = &out.model;
    let held = experiments::demos("pick", 10, 1000, Some(5)).unwrap();
    let mut err = 0.0;
    let mut worst = vec![0.0f64; 7];
    for d in &held.demos {
        let r = reconstruct(m, d, &held.cost, TrainSettings::default().regularization).unwrap();
        err += per_step_error(&r, &d.states, &[0, 1, 2, 3, 4, 5, 6]);
        for (i, w) in worst.iter_mut().enumerate() {
            *w = w.max(per_step_error(&r, &d.states, &[i]));
        }
    }
    err /= held.demos.len() as f64;
    eprintln!(
        "C = {:?}, held-out {err:.4} m/step, per-feature worst {worst:?}, loss {:?}",
        m.modes.iter().map(|x| x.w.len()).collect::<Vec<_>>(),
        out.loss_curve.first()
    );
    for (j, md) in m.modes.iter().enumerate() {
        eprintln!(
            "mode {j} spectrum {:?}",
            md.spectrum
                .as_ref()
                .map(|s| s.iter().map(|v| format!("{v:.1e}")).collect::<Vec<_>>())
        );
    }
    assert!(err < 0.01, "{err}");
}

#[test]
fn block2d_models_reconstruct_held_out_demos() {
    for task in ["block2d-pick", "block2d-push"] {
        let set = experiments::demos(task, 4, 0, None).unwrap();
        let settings = TrainSettings {
            fixed: vec![experiments::continuity(&set.features)],
            ..TrainSettings::default()
        };
        let out = experiments::train(&set, &settings).unwrap();
        let held = experiments::demos(
            task,
            10,
            1000,
            Some(set.demos[0].switch_times.as_ref().unwrap().len() + 1),
        )
        .unwrap();
        let mut err = 0.0;
        for d in &held.demos {
            let r = reconstruct(&out.model, d, &held.cost, settings.regularization).unwrap();
            err += per_step_error(&r, &d.states, &[0, 1, 4, 5]);
        }
        err /= held.demos.len() as f64;
        eprintln!(
            "{task}: modes {}, C = {:?}, held-out {err:.4} m/step",
            out.model.modes.len(),
            out.model.modes.iter().map(|x| x.w.len()).collect::<Vec<_>>()
        );
        assert!(err < 0.02, "{task}: {err}");
    }
}
