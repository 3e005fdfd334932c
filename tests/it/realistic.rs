//! The realistic experts (the default of `modeplan demos`) against the
//! idealised ones, and the held-out row selection on their demonstrations.
#![cfg(feature = "sim")]
use modeplan::envs::{make_demos, make_demos_with, ExpertStyle};
use modeplan::learn::{train, Selection, TrainSettings};
use modeplan::task::DemoSet;

/// Gripper displacement per step over the first phase of each demo.
fn approach_speeds(set: &DemoSet) -> Vec<Vec<f64>> {
    set.demos
        .iter()
        .map(|d| {
            let end = d.expert_switch_times.as_ref().unwrap()[0];
            (0..end)
                .map(|t| {
                    (0..3)
                        .map(|i| (d.states[t + 1][i] - d.states[t][i]).powi(2))
                        .sum::<f64>()
                        .sqrt()
                })
                .collect()
        })
        .collect()
}

#[test]
fn realistic_pick_experts_ramp_vary_and_are_noisy_where_ideal_ones_are_not() {
    let real = make_demos("pick", 5, 0).unwrap();
    let ideal = make_demos_with("pick", 5, 0, &ExpertStyle::ideal()).unwrap();
    // Durations: the realistic experts' first switch differs between demos.
    let firsts = |s: &DemoSet| -> Vec<usize> {
        s.demos
            .iter()
            .map(|d| d.expert_switch_times.as_ref().unwrap()[0])
            .collect()
    };
    let f = firsts(&real);
    assert!(f.iter().max().unwrap() - f.iter().min().unwrap() >= 2, "{f:?}");
    assert!(firsts(&ideal).iter().all(|&t| t == 14), "{:?}", firsts(&ideal));
    // Speed profiles: ramps (the fastest step several times the slowest)
    // against one constant speed.
    for (r, i) in approach_speeds(&real).iter().zip(approach_speeds(&ideal)) {
        let (lo, hi) = r
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi > 3.0 * lo, "realistic approach speeds {r:?}");
        let (lo, hi) = i
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(hi - lo < 1e-9, "ideal approach speeds {i:?}");
    }
    // Noise: the resting block jitters by about 1 mm during the approach.
    let d = &real.demos[0];
    let end = d.expert_switch_times.as_ref().unwrap()[0];
    let xs: Vec<f64> = (0..end).map(|t| d.states[t][3]).collect();
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() - 1) as f64).sqrt();
    assert!(sd > 4e-4 && sd < 2.5e-3, "block x jitter {sd}");
}

/// The held-out selection on realistic pick demonstrations, segmented at
/// the expert's own switch times (what segmentation should find).
#[test]
fn held_out_selection_explains_realistic_pick_demos_and_respects_translation() {
    let mut set = make_demos("pick", 5, 0).unwrap();
    for d in &mut set.demos {
        d.switch_times = d.expert_switch_times.clone();
    }
    let settings = TrainSettings {
        selection: Selection::HeldOut,
        translation_invariance: true,
        epochs: 0,
        ..TrainSettings::default()
    };
    let out = train(&set, &settings).unwrap();
    let r = out.selection.clone().expect("the selection ran");
    // The cost alone (no mode rows) leaves the gripper at its start and
    // slides the block: the selected rows must explain unseen demos
    // several times better.
    assert!(r.loss < r.initial_loss / 3.0, "{r:?}");
    assert_eq!(
        r.counts,
        out.model.modes.iter().map(|m| m.w.len()).collect::<Vec<_>>()
    );
    // Every learned row is unchanged by shifting the scene along x, y or z.
    let k = set.features.len();
    for m in &out.model.modes {
        for w in &m.w {
            for axis in [[0, 3], [1, 4], [2, 5]] {
                let s: f64 = axis.iter().map(|&i| w[i] + w[k + i]).sum();
                let n = w.iter().map(|v| v * v).sum::<f64>().sqrt();
                assert!(s.abs() < 1e-9 * n.max(1.0), "{} row {w:?}: shift sum {s}", m.name);
            }
        }
    }
    // Deterministic.
    assert_eq!(train(&set, &settings).unwrap().selection, Some(r));
}

/// The default learner on realistic pick demonstrations under three noise
/// seeds (what `reproduce` trains Pick on: automatic segmentation, the
/// defaults), judged on 10 held-out realistic demonstrations reconstructed
/// with their expert's switch times, and on the carry mode's relation.
///
/// The held-out error is 2.5 to 2.6 cm per step (docs/RESULTS.md,
/// "Held-out reconstruction"), above the 1 cm the method should reach: the
/// controller's lag puts each phase's motion about two thirds of a step
/// after the expert's switch, and the reconstruction leaves one constant
/// velocity where the demonstrations ramp (with the experts' own tracking
/// gain and rests in the acceleration term it is 0.8 to 1.0 cm; neither is
/// learned from the demonstrations, docs/RESULTS.md, "the controller's lag
/// and the rests"). With each held-out demonstration's switch times found
/// by the same segmentation as the training ones (where its motion
/// changes) it is 2.1 cm. The bounds here are the measured levels, so that
/// a regression fails; they are not the target.
#[test]
fn realistic_pick_held_out_reconstruction_and_the_carry_relation_under_three_noise_seeds() {
    let held = {
        let mut h = make_demos("pick", 10, 1000).unwrap();
        for d in &mut h.demos {
            d.switch_times = d.expert_switch_times.clone();
        }
        h
    };
    let segmented = {
        let mut h = make_demos("pick", 10, 1000).unwrap();
        let settings = modeplan::segment::SegmentSettings {
            count: modeplan::segment::SegmentCount::Fixed(5),
            ..modeplan::segment::SegmentSettings::default()
        };
        modeplan::segment::segment_demos(&mut h, &settings).unwrap();
        h
    };
    let mut report = Vec::new();
    for seed in 0..3 {
        let set = modeplan::experiments::training_demos("pick", seed).unwrap();
        let m = train(&set, &TrainSettings::default()).unwrap().model;
        let err = crate::common::mean_step_error(&m, &held);
        let seg_err = crate::common::mean_step_error(&m, &segmented);
        // The carry mode: the third of the five.
        assert_eq!(m.modes.len(), 5, "seed {seed}");
        let ang: Vec<f64> =
            modeplan::linalg::small::principal_angles(&crate::common::pick_carry_relation(), &m.modes[2].w)
                .iter()
                .map(|a| a.to_degrees())
                .collect();
        report.push(format!(
            "seed {seed}: held-out {err:.4} m/step ({seg_err:.4} segmented), carry angles {ang:.2?}"
        ));
        assert!(ang.len() == 3 && ang.iter().all(|&a| a < 5.0), "{report:?}");
        assert!(err < 0.03, "{report:?}");
        assert!(seg_err < 0.025, "{report:?}");
    }
    eprintln!("{}", report.join("\n"));
}
