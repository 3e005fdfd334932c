//! Learning the 2-D pick and push modes (continuity given as fixed) and
//! reconstructing held-out demonstrations.
#![cfg(feature = "sim")]
use modeplan::experiments;
use modeplan::learn::{reconstruct, NullRule, TrainSettings};

/// Gripper and block positions (m): the velocities are per-step
/// displacements and the grasp flag has no unit.
const POSITIONS: [usize; 4] = [0, 1, 4, 5];

/// Mean per-step distance of the positions over 10 held-out
/// demonstrations, for a model trained with `settings`.
fn held_out_error(task: &str, settings: &TrainSettings) -> f64 {
    let set = experiments::demos(task, 4, 0, None, &modeplan::envs::ExpertStyle::ideal()).unwrap();
    let m = experiments::train(&set, settings).unwrap().model;
    assert_eq!(m.modes.len(), 2, "{task}");
    if settings.boundary_rows {
        // The first mode's last pair has its own rows (the switch row
        // already carries the next mode's velocities and grasp flag).
        assert!(m.modes[0].boundary.is_some() && m.modes[1].boundary.is_none());
    }
    let held = experiments::demos(task, 10, 1000, None, &modeplan::envs::ExpertStyle::ideal()).unwrap();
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
        let features = modeplan::envs::feature_names(modeplan::envs::Task::parse(task).unwrap());
        // The spectrum's rule (the default before the sparse relations,
        // which on the 2-D pair reconstruct worse: docs/RESULTS.md).
        let default = TrainSettings {
            fixed: vec![experiments::continuity(&features)],
            null_rule: NullRule::Relative,
            ..TrainSettings::default()
        };
        let e = held_out_error(task, &default);
        eprintln!("{task}: held-out error {e:.4} m per step (positions)");
        assert!(e < 0.02, "{task}: {e}");
        // The models `reproduce` plans with (no gradient epochs, one W per
        // mode, the gap rule) reconstruct 2-D pick worse than the default
        // does: 2.1 cm per step against 0.7 (push: 1.8 cm for both;
        // docs/RESULTS.md). Each bound is the shipped model's number plus a
        // fifth: it fails on a regression of the shipped model.
        let bound = if task == "block2d-pick" { 0.025 } else { 0.021 };
        let e = held_out_error(task, &experiments::block2d_train_settings(&features));
        eprintln!("{task}, reproduce's settings: held-out error {e:.4} m per step (positions)");
        assert!(e < bound, "{task}, reproduce's settings: {e}");
    }
}

/// How far the row `terms` (feature name, `'` for `x_{t+1}`, coefficient)
/// lies from the span of a mode's rows and the fixed rows, relative to its
/// norm (0: the mode implies it).
fn distance_from_span(features: &[String], rows: &[Vec<f64>], terms: &[(&str, f64)]) -> f64 {
    let k = features.len();
    let mut v = vec![0.0; 2 * k];
    for (name, c) in terms {
        let (base, next) = name.strip_suffix('\'').map_or((*name, 0), |b| (b, k));
        let i = features.iter().position(|f| f == base).unwrap();
        v[i + next] += c;
    }
    let norm = modeplan::linalg::small::norm(&v);
    for q in modeplan::linalg::small::orthonormal_basis(rows) {
        let d: f64 = v.iter().zip(&q).map(|(a, b)| a * b).sum();
        v.iter_mut().zip(&q).for_each(|(a, b)| *a -= d * b);
    }
    modeplan::linalg::small::norm(&v) / norm
}

/// The models the stacking experiment plans with hold the contacts: the
/// pushing gripper 8 cm behind the block's centre and 1 cm above the floor,
/// the block moving with it on the floor; the carried block 10 cm under the
/// gripper, moving with it, the grasp flag on; the block at rest while the
/// gripper approaches. A contact offset needs the constant feature.
#[test]
fn stacking_models_hold_the_contacts() {
    let offset = GRIP_HALF_WIDTH + 0.5 * BLOCK;
    let cases: [Case; 4] = [
        (
            "block2d-push",
            1,
            vec![
                vec![("grip_x", 1.0), ("block_x", -1.0), ("one", offset)],
                vec![("grip_y", 1.0), ("one", -0.01)],
                vec![("block_y", 1.0)],
                vec![("grip_vx", 1.0), ("block_vx", -1.0)],
                vec![("block_vy", 1.0)],
                vec![("grasp", 1.0)],
            ],
        ),
        (
            "block2d-pick",
            1,
            vec![
                vec![("grip_x", 1.0), ("block_x", -1.0)],
                vec![("grip_y", 1.0), ("block_y", -1.0), ("one", -BLOCK)],
                vec![("grip_vx", 1.0), ("block_vx", -1.0)],
                vec![("grip_vy", 1.0), ("block_vy", -1.0)],
                vec![("grasp", 1.0), ("one", -1.0)],
            ],
        ),
        (
            "block2d-pick",
            0,
            vec![
                vec![("block_vx", 1.0)],
                vec![("block_vy", 1.0)],
                vec![("block_y", 1.0)],
            ],
        ),
        (
            "block2d-push",
            0,
            vec![
                vec![("block_vx", 1.0)],
                vec![("block_vy", 1.0)],
                vec![("block_y", 1.0)],
            ],
        ),
    ];
    for (task, mode, relations) in cases {
        let set = experiments::demos(task, 4, 0, None, &modeplan::envs::ExpertStyle::ideal()).unwrap();
        let settings = experiments::block2d_train_settings(&set.features);
        let m = experiments::train(&set, &settings).unwrap().model;
        let mut rows: Vec<Vec<f64>> = settings.fixed.iter().flat_map(|c| c.w.clone()).collect();
        rows.extend(m.modes[mode].w.iter().cloned());
        for r in relations {
            let d = distance_from_span(&set.features, &rows, &r);
            assert!(d < 1e-3, "{task} mode {mode}: {r:?} is {d:.1e} off the rows");
        }
        // Nor does the mode imply what the demonstrations do not obey: a
        // block that stays put while pushed or carried, or a grasp in the
        // approach of a push.
        let wrong: Vec<(&str, f64)> = if mode == 1 {
            vec![("block_vx", 1.0)]
        } else {
            vec![("grip_vx", 1.0)]
        };
        assert!(
            distance_from_span(&set.features, &rows, &wrong) > 0.1,
            "{task} mode {mode}"
        );
    }
}

/// A task, a mode, and the relations the mode must imply.
type Case = (&'static str, usize, Vec<Vec<(&'static str, f64)>>);

const BLOCK: f64 = modeplan::envs::block2d::BLOCK;
const GRIP_HALF_WIDTH: f64 = modeplan::envs::block2d::GRIPPER[0];
