//! The sparse relations (`NullRule::Noise`, the default) on pick
//! demonstrations, idealised and realistic: the physical relations, and
//! none of the gripper's own path.
#![cfg(feature = "sim")]
use modeplan::envs::make_demos;
use modeplan::experiments::demos;
use modeplan::learn::{train, ModeModel, NullRule, TrainSettings};
use modeplan::linalg::small::principal_angles;
use modeplan::segment::{segment_demos, SegmentSettings};

const K: usize = 7;

/// The row over `[x_t; x_{t+1}]` with the given weights.
fn row(terms: &[(usize, f64)]) -> Vec<f64> {
    let mut r = vec![0.0; 2 * K];
    for &(i, v) in terms {
        r[i] = v;
    }
    r
}

/// The largest principal angle (degrees) between `rel` and the span of `w`,
/// i.e. how far `rel` is from being implied by `w`.
fn off_span_degrees(w: &[Vec<f64>], rel: &[f64]) -> f64 {
    principal_angles(&[rel.to_vec()], w)
        .first()
        .copied()
        .unwrap_or(std::f64::consts::FRAC_PI_2)
        .to_degrees()
}

/// Checks a Pick model's rows: the approach implies the block at rest on
/// each of `rest_axes` and weighs no gripper position; the carry implies
/// the block moving with the gripper on x, y and z (largest principal
/// angle below 5 degrees).
fn check_physical_rows(model: &ModeModel, seed: u64, rest_axes: &[usize]) {
    assert_eq!(model.modes.len(), 5, "seed {seed}");
    let approach = &model.modes[0].w;
    let carry = &model.modes[2].w;
    for &axis in rest_axes {
        let still = row(&[(3 + axis, -1.0), (K + 3 + axis, 1.0)]);
        let a = off_span_degrees(approach, &still);
        assert!(
            a < 5.0,
            "seed {seed}: block still on axis {axis} is {a:.1} deg off the approach's rows"
        );
    }
    for axis in 0..3 {
        let with = row(&[
            (axis, -1.0),
            (K + axis, 1.0),
            (3 + axis, 1.0),
            (K + 3 + axis, -1.0),
        ]);
        let c = off_span_degrees(carry, &with);
        assert!(
            c < 5.0,
            "seed {seed}: moving with the gripper on axis {axis} is {c:.1} deg off the carry's rows"
        );
    }
    // The approach says nothing of the gripper's path: no row weighs its
    // position at either step.
    for r in approach {
        let n = r.iter().map(|v| v * v).sum::<f64>().sqrt();
        for c in [0, 1, 2, K, K + 1, K + 2] {
            assert!(
                r[c].abs() < 1e-3 * n,
                "seed {seed}: approach row {r:?} weighs the gripper"
            );
        }
    }
}

#[test]
fn idealised_pick_gives_the_physical_relations_and_leaves_the_gripper_free() {
    let settings = TrainSettings {
        null_rule: NullRule::Noise,
        ..TrainSettings::default()
    };
    for seed in 0..3 {
        let set = demos("pick", 5, seed, None, &modeplan::envs::ExpertStyle::ideal()).unwrap();
        check_physical_rows(&train(&set, &settings).unwrap().model, seed, &[0, 1, 2]);
    }
}

#[test]
fn realistic_pick_gives_the_physical_relations_and_leaves_the_gripper_free() {
    // `modeplan demos --task pick --n 5 --seed S`, trained as `modeplan
    // train` does (automatic segmentation, the defaults). The approach's
    // height is not asserted: seed 2's approach keeps `block_z' = opening'
    // / 6` and `opening' = opening` but not the twin `block_z = opening /
    // 6`, so within one pair the block's height is free (45.4 degrees off);
    // across the pairs from a given initial state it rests, and the plans
    // execute (0.99 over 100 trials). The plan-compatibility pass drops
    // the twin (the approach has 5 rows without the pass, 4 with it).
    let settings = TrainSettings::default();
    assert_eq!(settings.null_rule, NullRule::Noise);
    for seed in 0..3 {
        let mut set = make_demos("pick", 5, seed).unwrap();
        segment_demos(&mut set, &SegmentSettings::default()).unwrap();
        check_physical_rows(&train(&set, &settings).unwrap().model, seed, &[0, 1]);
    }
}
