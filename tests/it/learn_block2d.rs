//! Learning the 2-D pick and push modes (continuity given as fixed) and
//! reconstructing held-out demonstrations.
#![cfg(feature = "sim")]
use modeplan::envs::ExpertStyle;
use modeplan::experiments;
use modeplan::learn::{reconstruct, NullRule, TrainSettings};
use modeplan::task::DemoSet;

/// Held-out error bounds of `reproduce`'s 2-D models (m per step): the
/// measured number plus a fifth.
const BOUND_PICK: f64 = 0.0563;
const BOUND_PUSH: f64 = 0.0246;
/// How far (relative to its norm) a contact relation may lie from the
/// span of a mode's rows: 5e-3, an angle of 0.3 degrees. The realistic
/// demonstrations hold the contacts to their 1 mm noise; the farthest
/// relation measured is 1.2e-3 off (the carried block's vertical speed).
const SPAN_TOL: f64 = 5e-3;

/// Gripper and block positions (m): the velocities are per-step
/// displacements and the grasp flag has no unit.
const POSITIONS: [usize; 4] = [0, 1, 4, 5];

/// Mean per-step distance of the positions over 10 held-out
/// demonstrations of the experts' `style`, each reconstructed with its own
/// switch times, for a model trained with `settings` on `set`.
fn held_out_error(set: &DemoSet, settings: &TrainSettings, style: &ExpertStyle) -> f64 {
    let task = set.task.as_str();
    let m = experiments::train(set, settings).unwrap().model;
    assert_eq!(m.modes.len(), 2, "{task}");
    if settings.boundary_rows && settings.null_rule != NullRule::Noise {
        // The first mode's last pair has its own rows (the switch row
        // already carries the next mode's velocities and grasp flag).
        assert!(m.modes[0].boundary.is_some() && m.modes[1].boundary.is_none());
    }
    let mut held = experiments::demos(task, 10, 1000, None, style).unwrap();
    for d in &mut held.demos {
        d.switch_times = d.expert_switch_times.clone();
    }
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
    let ideal = ExpertStyle::ideal();
    for task in ["block2d-pick", "block2d-push"] {
        let features = modeplan::envs::feature_names(modeplan::envs::Task::parse(task).unwrap());
        // The spectrum's rule on the idealised experts (the default before
        // the sparse relations, which on the idealised 2-D pair reconstruct
        // worse: docs/RESULTS.md).
        let spectrum = TrainSettings {
            fixed: vec![experiments::continuity(&features)],
            null_rule: NullRule::Relative,
            ..TrainSettings::default()
        };
        let set = experiments::demos(task, 4, 0, None, &ideal).unwrap();
        let e = held_out_error(&set, &spectrum, &ideal);
        eprintln!("{task}, idealised, spectrum rule: held-out error {e:.4} m per step (positions)");
        assert!(e < 0.02, "{task}: {e}");
        // The models `reproduce` plans with: the realistic experts, the
        // defaults and continuity, on held-out realistic demonstrations.
        // Each bound is the shipped model's number plus a fifth
        // (docs/RESULTS.md): it fails on a regression of the shipped model.
        let bound = if task == "block2d-pick" {
            BOUND_PICK
        } else {
            BOUND_PUSH
        };
        let set = experiments::training_demos(task, 0).unwrap();
        let e = held_out_error(
            &set,
            &experiments::block2d_train_settings(&features),
            &ExpertStyle::default(),
        );
        eprintln!("{task}, reproduce's models: held-out error {e:.4} m per step (positions)");
        assert!(e < bound, "{task}, reproduce's models: {e}");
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

/// The models the stacking experiment plans with (realistic experts, the
/// defaults and continuity) hold the contacts: the pushing gripper 8 cm
/// behind the block's centre and 1 cm above the floor, the block moving
/// with it on the floor; the carried block 10 cm under the gripper, moving
/// with it, the grasp flag on after every carrying step (the first step
/// starts with it off); the block at rest while the gripper approaches. A
/// contact offset needs the constant feature.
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
                vec![("grasp'", 1.0), ("one'", -1.0)],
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
        let set = experiments::training_demos(task, 0).unwrap();
        let settings = experiments::block2d_train_settings(&set.features);
        let m = experiments::train(&set, &settings).unwrap().model;
        let mut rows: Vec<Vec<f64>> = settings.fixed.iter().flat_map(|c| c.w.clone()).collect();
        rows.extend(m.modes[mode].w.iter().cloned());
        for r in relations {
            let d = distance_from_span(&set.features, &rows, &r);
            eprintln!("{task} mode {mode}: {r:?} is {d:.1e} off the rows");
            assert!(d < SPAN_TOL, "{task} mode {mode}: {r:?} is {d:.1e} off the rows");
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
