//! The two initialisers compared on the three experiments' training tasks:
//! the data-driven start (the default) reconstructs held-out
//! demonstrations at least as well as a random start trained by gradient
//! descent, on every task, and to the per-task figures of docs/RESULTS.md.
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

/// Held-out error per step of each start, as docs/RESULTS.md states them
/// (data-driven 0.17 / 8.0 / 6.9 / 9.9 mm, random 26 / 29 / 8.7 / 3.1 cm).
/// Measured when written: 1.65, 8.00, 6.90 and 17.2 mm; 26.0, 28.6, 8.68
/// and 3.05 cm; Reach's and 2-D push's data-driven figures then fell to
/// 0.17 and 12.5 mm with the fitted acceleration term (the reach world's
/// lag ramps each reach's speed; the 2-D gripper's speed saturates), and
/// 2-D push's to 9.85 mm when the descent began to hold the rows the
/// demonstrations satisfy exactly (on idealised data the data-driven rows
/// hold to rounding, and the descent had bent them).
///
/// The data-driven band is the documented figure to within 25 % either
/// way. Demonstrations and held-out demonstrations are seeded, so on an
/// unchanged library the figures repeat to the digit; 25 % leaves room for
/// numerically harmless changes (solver tolerances, summation order, the
/// figures' two-digit rounding) and none for a start that loses a relation
/// or keeps a spurious one (the random start is 3 to 150 times off, and a
/// wrong constraint count moves Reach from 1.7 mm to centimetres). The
/// random start is trained by gradient descent from seeded rows and is
/// compared more loosely (within a factor of 2): its figure depends on
/// where the epochs stop, and the point is only that it stays in the
/// centimetres.
///
/// Reach's random figure was 26 cm while the learner had its own adjoint
/// solve, which returned a regularised step where the training QP's
/// solution is not unique along a direction the loss sees. Through the
/// diff layer no gradient from Reach's random rows is certified (the
/// adjoint's residual is 6–8 %), so the descent leaves them as they are:
/// 129 cm ([`a_gradient_that_is_not_certified_is_left_out_and_counted`]).
const DOCUMENTED: [(&str, f64, f64); 4] = [
    ("reach", 0.00017, 1.29),
    ("pick", 0.0080, 0.29),
    ("block2d-pick", 0.0069, 0.087),
    ("block2d-push", 0.0099, 0.031),
];

#[test]
fn data_driven_start_beats_random_at_the_documented_held_out_errors() {
    // (task, demos, segments, features compared)
    let tasks: [(&str, usize, Option<usize>, &[usize]); 4] = [
        ("reach", 5, Some(1), &[0, 1, 2]),
        ("pick", 5, Some(5), &[0, 1, 2, 3, 4, 5]),
        ("block2d-pick", 4, None, &[0, 1, 4, 5]),
        ("block2d-push", 4, None, &[0, 1, 4, 5]),
    ];
    let mut report = Vec::new();
    let mut ok = true;
    for ((task, n, segments, feats), (doc_task, doc_dd, doc_rnd)) in tasks.into_iter().zip(DOCUMENTED) {
        assert_eq!(task, doc_task);
        let set = experiments::demos(task, n, 0, segments, &modeplan::envs::ExpertStyle::ideal()).unwrap();
        let held =
            experiments::demos(task, 10, 1000, segments, &modeplan::envs::ExpertStyle::ideal()).unwrap();
        // The spectrum's rule, whose data-driven start these figures
        // document (the default before the sparse relations).
        let base = TrainSettings {
            null_rule: modeplan::learn::NullRule::Relative,
            fixed: if task.starts_with("block2d") {
                vec![experiments::continuity(&set.features)]
            } else {
                Vec::new()
            },
            ..TrainSettings::default()
        };
        let dd = held_out_error(&set, &held, &base, Init::DataDriven, feats);
        let rnd = held_out_error(&set, &held, &base, Init::Random, feats);
        let dd_ok = dd.is_finite() && dd <= rnd && (0.8 * doc_dd..=1.25 * doc_dd).contains(&dd);
        let rnd_ok = (0.5 * doc_rnd..=2.0 * doc_rnd).contains(&rnd);
        ok &= dd_ok && rnd_ok;
        report.push(format!(
            "{task}: data-driven {:.2} mm/step (documented {:.1}{}), random {:.2} cm/step (documented {:.1}{})",
            dd * 1e3,
            doc_dd * 1e3,
            if dd_ok { "" } else { ", OUT OF BAND" },
            rnd * 1e2,
            doc_rnd * 1e2,
            if rnd_ok { "" } else { ", OUT OF BAND" },
        ));
    }
    eprintln!("{}", report.join("\n"));
    assert!(ok, "held-out errors left their bands:\n{}", report.join("\n"));
}

#[test]
fn a_gradient_that_is_not_certified_is_left_out_and_counted() {
    // From random rows, Reach's training QPs have solutions that are not
    // unique along a direction the loss sees: the diff layer refuses every
    // backward pass, the learner leaves those demonstrations out of the
    // step, counts them, and the rows (and the loss) stay where they
    // started. From the data-driven start every gradient is certified.
    let from_random = |set: &DemoSet| {
        let settings = TrainSettings {
            init: Init::Random,
            ..TrainSettings::default()
        };
        experiments::train(set, &settings).unwrap()
    };
    let set = experiments::demos("reach", 5, 0, Some(1), &modeplan::envs::ExpertStyle::default()).unwrap();
    let random = from_random(&set);
    assert!(random.uncertified_gradients > 0);
    let c = &random.loss_curve;
    assert!(c.len() > 1 && c.iter().all(|&l| l == c[0]), "{c:?}");
    let default = experiments::train(&set, &TrainSettings::default()).unwrap();
    assert_eq!(default.uncertified_gradients, 0);
    // Pick from random rows: certified gradients, and the descent lowers
    // the loss.
    let pick = experiments::demos("pick", 5, 0, None, &modeplan::envs::ExpertStyle::default()).unwrap();
    let p = from_random(&pick);
    assert_eq!(p.uncertified_gradients, 0);
    assert!(p.model.training.as_ref().unwrap().final_loss < 0.9 * p.loss_curve[0]);
}
