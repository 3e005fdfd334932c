//! Tests of the sparse relations.
use super::*;

fn sparse_relations(
    pairs: &[Vec<f64>],
    excluded: &[Vec<f64>],
    sigma: &[f64],
    actuated: &[bool],
) -> Vec<Vec<f64>> {
    let data = ModeData { pairs, paths: &[] };
    let rules = Rules::moved(actuated);
    select(&candidates(pairs, sigma, &rules), &data, excluded, sigma, &rules)
}

#[test]
fn supports_are_every_subset_once() {
    assert_eq!(supports(4, 2).len(), 6);
    assert_eq!(supports(14, 4).len(), 1001);
    assert_eq!(supports(3, 3), vec![vec![0, 1, 2]]);
    assert!(supports(2, 3).is_empty());
}

/// Pairs of (gripper, block) positions: the gripper moves freely, the
/// block rests (with observation noise of deviation 0.01).
/// Deterministic draws, uniform on `[-width / 2, width / 2)` (xorshift
/// from `state`).
fn uniform(mut state: u64, width: f64) -> impl FnMut() -> f64 {
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * width
    }
}

fn resting_block() -> Vec<Vec<f64>> {
    let mut u = uniform(0x2545_f491_4f6c_dd1du64, 1.0);
    // A deterministic bell-shaped draw of deviation ~0.01.
    let mut noise = move || (0..4).map(|_| u()).sum::<f64>() * 0.01 / (4.0f64 / 12.0).sqrt();
    let mut pairs = Vec::new();
    for d in 0..4 {
        let b = 0.3 * d as f64 - 0.4;
        for t in 0..12 {
            let g = |t: f64| (0.7 * t + d as f64).sin();
            pairs.push(vec![
                g(t as f64) + noise(),
                b + noise(),
                g(t as f64 + 1.0) + noise(),
                b + noise(),
            ]);
        }
    }
    pairs
}

#[test]
fn a_resting_block_gives_one_relation_and_the_gripper_none() {
    let pairs = resting_block();
    let w = sparse_relations(&pairs, &[], &[0.01, 0.01], &[true, false]);
    assert_eq!(w.len(), 1, "{w:?}");
    // block' - block = 0 (either sign).
    let r = &w[0];
    assert!(r[0].abs() < 1e-9 && r[2].abs() < 1e-9, "{r:?}");
    assert!((r[1] + r[3]).abs() < 1e-2, "{r:?}");
    // With noise four times smaller than the data's, no relation.
    assert!(sparse_relations(&pairs, &[], &[0.0025, 0.0025], &[true, false]).is_empty());
    // A relation already given is not found again.
    let given = vec![0.0, -1.0, 0.0, 1.0];
    assert!(sparse_relations(&pairs, &[given], &[0.01, 0.01], &[true, false]).is_empty());
}

#[test]
fn relations_of_the_moved_object_alone_are_left_to_the_cost() {
    // The gripper rests too in every second pair: "gripper still"
    // holds there, but it is the cost's to decide.
    let pairs: Vec<Vec<f64>> = resting_block()
        .into_iter()
        .map(|mut p| {
            p[2] = p[0] + 1e-4 * p[3];
            p
        })
        .collect();
    let moved = sparse_relations(&pairs, &[], &[0.01, 0.01], &[true, false]);
    assert_eq!(moved.len(), 1, "{moved:?}");
    let free = sparse_relations(&pairs, &[], &[0.01, 0.01], &[false, false]);
    assert_eq!(free.len(), 2, "{free:?}");
}

#[test]
fn the_cost_names_the_moved_objects() {
    let f: Vec<String> = ["grip_x", "grip_vx", "block_x", "grasp"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let cost = crate::task::CostSpec {
        squared: vec![1],
        differences: vec![],
    };
    assert_eq!(actuated(&f, &cost), vec![true, true, false, false]);
}

fn demo(states: Vec<Vec<f64>>) -> crate::task::Demo {
    crate::task::Demo {
        states,
        goals: Vec::new(),
        switch_times: None,
        expert_switch_times: None,
    }
}

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

#[test]
fn a_one_step_relation_has_a_twin_on_the_other_step() {
    assert_eq!(twin(&[1.0, -1.0, 0.0, 0.0], 2), Some(vec![0.0, 0.0, 1.0, -1.0]));
    assert_eq!(twin(&[0.0, 0.0, 0.5, 2.0], 2), Some(vec![0.5, 2.0, 0.0, 0.0]));
    assert_eq!(twin(&[1.0, 0.0, -1.0, 0.0], 2), None);
}

#[test]
fn continuity_is_kinematics_and_a_speed_law_is_not() {
    // A gripper [x, vx] with x' = x + 0.1 vx, speeding up and slowing
    // down, observed with noise; the cost moves it.
    let mut noise = uniform(0x9e37_79b9_7f4a_7c15, 1e-4);
    let mut pairs = Vec::new();
    for d in 0..3 {
        let (mut x, mut v) = (d as f64, 0.1);
        for t in 0..20 {
            let (x1, v1) = (x + 0.1 * v, v + 0.05 * (0.7 * t as f64 + d as f64).sin());
            pairs.push(vec![x + noise(), v + noise(), x1 + noise(), v1 + noise()]);
            (x, v) = (x1, v1);
        }
    }
    let sigma = [3e-5, 3e-5];
    let actuated = [true, true];
    let rules = Rules {
        kinematics: &[(0, 1)],
        ..Rules::moved(&actuated)
    };
    let rows = select(
        &candidates(&pairs, &sigma, &rules),
        &ModeData {
            pairs: &pairs,
            paths: &[],
        },
        &[],
        &sigma,
        &rules,
    );
    assert_eq!(rows.len(), 1, "{rows:?}");
    // x' - x - 0.1 vx = 0 (either sign), nothing on vx'.
    let r = &rows[0];
    assert!(
        r[3].abs() < 1e-9 && (r[0] + r[2]).abs() < 1e-3 * r[0].abs(),
        "{r:?}"
    );
    assert!((r[1] / r[0] - 0.1).abs() < 1e-2, "{r:?}");
    // Without the pair, continuity is the cost's too.
    assert!(select(
        &candidates(&pairs, &sigma, &Rules::moved(&actuated)),
        &ModeData {
            pairs: &pairs,
            paths: &[]
        },
        &[],
        &sigma,
        &Rules::moved(&actuated)
    )
    .is_empty());
}

#[test]
fn scene_axes_are_those_the_scenes_differ_along() {
    let f = names(&["grip_x", "grip_z", "block_x", "block_z"]);
    // Blocks at different x, all at the table's height.
    let demos: Vec<_> = [0.1, 0.3, 0.5]
        .iter()
        .map(|&bx| demo(vec![vec![0.0, 0.3, bx, 0.02], vec![0.1, 0.2, bx, 0.02]]))
        .collect();
    let actuated = [true, true, false, false];
    let sigma = [1e-3; 4];
    let scales = [1.0; 4];
    assert_eq!(
        scene_axes(&demos, &f, &actuated, &sigma, &scales),
        vec![vec![0, 2]]
    );
    // The block at the table's height in every state is a world constant.
    assert_eq!(
        kinds(&demos, &f, &sigma, &scales),
        vec![Some(0), Some(1), Some(0), None]
    );
}

#[test]
fn the_noise_of_a_feature_that_never_rests_is_read_off_its_higher_differences() {
    use rand::{Rng, SeedableRng};
    // Feature 0 moves smoothly in every mode (a minimum-jerk ramp of 0.5
    // over 20 steps, then back), feature 1 rests; both carry noise of
    // deviation 1e-3.
    let sigma = 1e-3;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    // Box-Muller draws of deviation `sigma`.
    let mut normal = move || {
        let (u, v): (f64, f64) = (rng.random(), rng.random());
        sigma * (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    };
    let ramp = |s: f64| 0.5 * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
    let demos: Vec<crate::task::Demo> = (0..4)
        .map(|_| {
            demo(
                (0..=40)
                    .map(|t| {
                        let s = t as f64 / 20.0;
                        let x = if s <= 1.0 { ramp(s) } else { 0.5 - ramp(s - 1.0) };
                        vec![x + normal(), 0.2 + normal()]
                    })
                    .collect(),
            )
        })
        .collect();
    let segs: Vec<Vec<crate::traj::Segment>> = (0..4)
        .map(|_| {
            vec![
                crate::traj::Segment {
                    mode: 0,
                    pairs: 0..20,
                },
                crate::traj::Segment {
                    mode: 1,
                    pairs: 20..40,
                },
            ]
        })
        .collect();
    let est = noise_sigmas(&demos, &segs, &[1.0, 1.0]);
    // Its steps alone say about 0.027 (the ramp's mean speed): 27 times
    // the noise; its third differences say the noise.
    for (j, e) in est.iter().enumerate() {
        assert!(
            (0.6 * sigma..1.5 * sigma).contains(e),
            "feature {j}: {e} for a noise of {sigma}"
        );
    }
    assert_eq!(difference(&[1.0, 4.0, 9.0, 16.0], 2), vec![2.0, 2.0]);
    assert!(difference(&[1.0, 2.0], 2).is_empty());
    assert_eq!(binomial(6, 3), 20);
}

#[test]
fn a_carried_object_s_time_law_is_the_moved_object_s() {
    // Features: grip_x, grip_vx, block_x, block_vx; the cost moves the
    // gripper. In a carry the block moves with the gripper (same
    // velocity), and both follow the expert's time law v' = 0.8 v + 0.1:
    // once the block is known to move with the gripper, the law on the
    // block's velocity is the gripper's, left to the cost.
    let mut noise = uniform(0x9e37_79b9_7f4a_7c15, 2e-4);
    let mut pairs = Vec::new();
    for d in 0..4 {
        let (mut x, mut v) = (0.1 * d as f64, 0.05 * d as f64);
        for _ in 0..12 {
            let (x1, v1) = (x + v, 0.8 * v + 0.1);
            pairs.push(vec![
                x + noise(),
                v + noise(),
                x - 0.3 + noise(),
                v + noise(),
                x1 + noise(),
                v1 + noise(),
                x1 - 0.3 + noise(),
                v1 + noise(),
            ]);
            (x, v) = (x1, v1);
        }
    }
    let sigma = [1e-4; 4];
    let actuated = [true, true, false, false];
    let rules = Rules {
        kinematics: &[(0, 1), (2, 3)],
        ..Rules::moved(&actuated)
    };
    let data = ModeData {
        pairs: &pairs,
        paths: &[],
    };
    let cands = candidates(&pairs, &sigma, &rules);
    let law = |r: &Vec<f64>| r[3].abs() > 1e-3 && r[7].abs() > 1e-3 && r[1].abs() < 1e-9 && r[5].abs() < 1e-9;
    // The block's time law alone is a candidate (on the block only) ...
    assert!(cands.iter().any(|c| law(&c.w) && c.w[0] == 0.0 && c.w[2] == 0.0));
    let rows = select(&cands, &data, &[], &sigma, &rules);
    // ... but with "block_vx = grip_vx" kept it is not.
    let with = |a: usize, b: usize| {
        rows.iter().any(|r| {
            let n = r.iter().filter(|v| **v != 0.0).count();
            n == 2 && r[a] != 0.0 && r[b] != 0.0
        })
    };
    assert!(with(1, 3), "{rows:?}");
    assert!(!rows.iter().any(law), "{rows:?}");
    // The tie names the block's velocity as carried; a rest relation of
    // the block names nothing.
    let tie = rows
        .iter()
        .find(|r| r.iter().filter(|v| **v != 0.0).count() == 2 && r[1] != 0.0 && r[3] != 0.0)
        .unwrap();
    assert_eq!(carried(tie, &actuated, &rules), Some(3));
    let mut rest = vec![0.0; 8];
    (rest[2], rest[6]) = (1.0, -1.0);
    assert_eq!(carried(&rest, &actuated, &rules), None);
}
