//! Learning on Reach demonstrations from the built-in expert.
#![cfg(feature = "sim")]
use modeplan::experiments;
use modeplan::learn::{reconstruct, Init, TrainSettings};
use modeplan::linalg::small::principal_angles;

fn per_step_error(a: &[Vec<f64>], b: &[Vec<f64>], feats: &[usize]) -> f64 {
    let e: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| feats.iter().map(|&i| (x[i] - y[i]).powi(2)).sum::<f64>().sqrt())
        .sum();
    e / a.len() as f64
}

/// Continuity `p_{t+1} - p_t - v_t = 0` on each axis.
fn continuity() -> Vec<Vec<f64>> {
    (0..3)
        .map(|a| {
            let mut r = vec![0.0; 12];
            r[a] = 1.0;
            r[3 + a] = 1.0;
            r[6 + a] = -1.0;
            r
        })
        .collect()
}

#[test]
fn reach_learns_continuity_and_reconstructs_held_out_demos() {
    let set = experiments::demos("reach", 5, 0, Some(1), &modeplan::envs::ExpertStyle::ideal()).unwrap();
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
        let truth = continuity();
        let ang: Vec<f64> = principal_angles(&truth, w)
            .iter()
            .map(|a| a.to_degrees())
            .collect();
        let held =
            experiments::demos("reach", 20, 1000, Some(1), &modeplan::envs::ExpertStyle::ideal()).unwrap();
        let mut err = 0.0;
        for d in &held.demos {
            let r = reconstruct(m, d, &held.cost, TrainSettings::default().regularization).unwrap();
            err += per_step_error(&r, &d.states, &[0, 1, 2]);
        }
        err /= held.demos.len() as f64;
        eprintln!("{init:?}: C = {}, angles {ang:?} deg, held-out error {:.4} m/step, loss {:?} -> {:?}, spectrum {:?}",
            w.len(), err, out.loss_curve.first(), m.training.as_ref().map(|t| t.final_loss), m.modes[0].spectrum);
        // Both starts read C off the same spectrum: three values at 1e-15,
        // the next at 0.43 of a top of 24. `ang` has min(C, 3) entries, so
        // it cannot tell C = 3 from more rows: count the rows.
        assert_eq!(m.modes.len(), 1, "{init:?}");
        assert_eq!(w.len(), 3, "{init:?}: C = {}, not 3", w.len());
        assert_eq!(ang.len(), 3, "{init:?}: {ang:?}");
        match init {
            // docs/RESULTS.md: exactly continuity (0.0 degrees; measured
            // below 1e-6) and 1.5 mm per step on held-out demonstrations.
            Init::DataDriven => {
                assert!(
                    ang.iter().all(|&a| a < 0.01),
                    "not continuity: angles {ang:?} deg"
                );
                assert!(err < 0.003, "held-out error {err} m/step");
            }
            // docs/RESULTS.md: the random start, trained by gradient
            // descent, stays far from continuity and 26 cm per step off
            // held-out demonstrations (measured: angles 63, 81 and 87
            // degrees, 25.5 cm). Any angle under 30 degrees or an error
            // under 5 cm would mean the random start found continuity,
            // or was not random.
            _ => {
                assert!(
                    ang.iter().all(|&a| a > 30.0),
                    "the random start came within 30 degrees of continuity: {ang:?}"
                );
                assert!(
                    err > 0.05,
                    "the random start's held-out error is only {err} m/step"
                );
            }
        }
    }
}

/// The paper's footnote 2: the `T` steps of one demonstration are not
/// independent examples of its mode (they share its start and goal), so one
/// demonstration five times as long, with as many steps as five ordinary
/// ones, generalises worse than the five.
#[test]
fn one_long_demonstration_generalises_worse_than_five_short_ones() {
    use modeplan::envs::reach::{ReachScene, STEPS_PER_GOAL};
    use modeplan::task::{Demo, DemoSet};
    let five = experiments::demos("reach", 5, 0, Some(1), &modeplan::envs::ExpertStyle::ideal()).unwrap();
    let steps: usize = five.demos.iter().map(|d| d.states.len()).sum();
    assert_eq!(steps, 5 * STEPS_PER_GOAL);
    // One reach to one goal, stretched over the same number of steps.
    let mut scene = ReachScene::sample(0, 1, 1).unwrap();
    scene.horizon = steps;
    scene.goal_times = vec![steps - 1];
    let states = scene.expert();
    assert_eq!(states.len(), steps);
    assert_eq!(
        scene.execute(&states).unwrap().score,
        1.0,
        "the long demonstration reaches its goal"
    );
    let one = DemoSet {
        demos: vec![Demo {
            states,
            goals: scene.goals(),
            switch_times: Some(Vec::new()),
            expert_switch_times: None,
        }],
        ..five.clone()
    };
    let held = experiments::demos("reach", 20, 1000, Some(1), &modeplan::envs::ExpertStyle::ideal()).unwrap();
    // The spectrum's rule: with it one long reach leaves relations that
    // only its own path meets. The sparse relations (the default) learn
    // continuity alone from either (held-out 2.4e-6 m per step from the
    // long one, 1.5e-4 from the five).
    let settings = TrainSettings {
        null_rule: modeplan::learn::NullRule::Relative,
        ..TrainSettings::default()
    };
    let evaluate = |set: &modeplan::task::DemoSet| -> (f64, usize) {
        let m = experiments::train(set, &settings).unwrap().model;
        let mut err = 0.0;
        for d in &held.demos {
            err += match reconstruct(&m, d, &held.cost, settings.regularization) {
                Ok(r) => per_step_error(&r, &d.states, &[0, 1, 2]),
                Err(_) => f64::INFINITY, // the model cannot even reproduce the demo's goal
            };
        }
        (err / held.demos.len() as f64, m.modes[0].w.len())
    };
    let (e5, c5) = evaluate(&five);
    let (e1, c1) = evaluate(&one);
    eprintln!("five demos of {STEPS_PER_GOAL} steps: C = {c5}, held-out error {e5:.4} m/step; one of {steps}: C = {c1}, {e1:.4} m/step");
    assert!(e5 < 0.01, "{e5}");
    assert!(e1 > 3.0 * e5 && e1 > 0.01, "one long demo: {e1}, five: {e5}");
}

/// Rows the demonstrations satisfy exactly (continuity: the recorded
/// velocities are differences of the positions) are identities, not
/// relations the descent may bend to the demonstrations' time law. With an
/// acceleration term the loss of realistic reaches falls when the descent
/// rotates continuity towards speed laws (measured before the descent held
/// exact rows: with weight 100 the loss fell from 0.66 to 0.45 and the rows
/// ended 36, 71 and 81 degrees from continuity, and plans through them
/// missed their goals in execution).
#[test]
fn the_descent_holds_the_rows_the_demonstrations_satisfy_exactly() {
    let set = experiments::training_demos("reach", 0).unwrap();
    let out = experiments::train(
        &set,
        &TrainSettings {
            acceleration: Some(100.0),
            ..TrainSettings::default()
        },
    )
    .unwrap();
    // The descent ran (it is not what keeps the rows).
    assert!(out.loss_curve.len() > 2, "{:?}", out.loss_curve);
    let truth = continuity();
    let w = &out.model.modes[0].w;
    assert_eq!(w.len(), 3);
    let ang: Vec<f64> = principal_angles(&truth, w)
        .iter()
        .map(|a| a.to_degrees())
        .collect();
    assert!(ang.iter().all(|&a| a < 0.01), "continuity bent: {ang:?} deg");
}
