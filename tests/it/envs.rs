//! Simulated worlds: experts succeed through the simulator, contacts and
//! grasps really move blocks, determinism, and the stacking task needs both
//! pushing and picking.
#![cfg(feature = "sim")]
use modeplan::envs::block2d::{Block2dKind, Block2dScene, Block2dWorld, BLOCK};
use modeplan::envs::block2d_expert::{pick_only, push_only, push_then_pick};
use modeplan::envs::pick::{PickScene, PickWorld, BLOCK_HALF};
use modeplan::envs::reach::ReachWorld;
use modeplan::envs::{
    execute, expert_rollout, make_demos, render_png, sample_trial, EnvError, Scene, Task, World,
};

fn successes(task: Task, trials: u64) -> (usize, Vec<u64>) {
    let mut ok = 0;
    let mut failed = vec![];
    for seed in 0..trials {
        let trial = sample_trial(task, seed).unwrap();
        let roll = expert_rollout(&trial).unwrap();
        let out = execute(&trial, &roll.states).unwrap();
        if out.success {
            ok += 1;
        } else {
            failed.push(seed);
        }
    }
    (ok, failed)
}

#[test]
fn experts_succeed_on_their_training_tasks() {
    for task in [Task::Reach, Task::Pick, Task::Block2dPick, Task::Block2dPush] {
        let (ok, failed) = successes(task, 100);
        assert!(ok >= 99, "{}: {ok}/100, failed seeds {failed:?}", task.name());
    }
}

#[test]
fn experts_solve_the_test_tasks() {
    for task in [
        Task::Multireach { goals: 8 },
        Task::PickObstacle,
        Task::Block2dStack,
    ] {
        let (ok, failed) = successes(task, 30);
        assert!(ok >= 29, "{}: {ok}/30, failed seeds {failed:?}", task.name());
    }
}

#[test]
fn stacking_needs_push_and_pick() {
    for seed in 0..20 {
        let Scene::Block2d(scene) = sample_trial(Task::Block2dStack, seed).unwrap().scene else {
            panic!("not a 2-D scene")
        };
        let trial = sample_trial(Task::Block2dStack, seed).unwrap();
        for (name, roll) in [
            ("pick-only", pick_only(&scene).unwrap()),
            ("push-only", push_only(&scene).unwrap()),
        ] {
            let out = execute(&trial, &roll.states).unwrap();
            assert!(!out.success, "{name} solved stacking seed {seed}");
        }
        let out = execute(&trial, &push_then_pick(&scene).unwrap().states).unwrap();
        assert!(out.success, "push-then-pick failed seed {seed}");
    }
}

fn one_block(gripper: [f64; 2], block: [f64; 2]) -> Block2dScene {
    Block2dScene {
        kind: Block2dKind::Pick,
        gripper,
        blocks: vec![block],
        goal: Some([0.0, 0.0]),
        overhang: None,
    }
}

#[test]
fn block2d_push_moves_the_block_only_through_contact() {
    // Sliding right along the floor into the block pushes it.
    let mut w = Block2dWorld::new(&one_block([0.3, 0.01], [0.5, 0.0]));
    for _ in 0..10 {
        w.step(&[0.03, 0.0, 0.0]).unwrap();
    }
    let b = w.block(0);
    assert!(b[0] > 0.6, "pushed block at {b:?}");
    assert!(b[1].abs() < 0.005, "block stays on the floor: {b:?}");
    // The same motion 5 cm above the block's top leaves it in place.
    let mut w = Block2dWorld::new(&one_block([0.3, BLOCK + 0.05], [0.5, 0.0]));
    for _ in 0..10 {
        w.step(&[0.03, 0.0, 0.0]).unwrap();
    }
    assert!((w.block(0)[0] - 0.5).abs() < 1e-4);
}

#[test]
fn block2d_grasp_carries_and_release_drops() {
    // Grasp on top of the block, lift 30 cm, release: the block falls back.
    let mut w = Block2dWorld::new(&one_block([0.5, BLOCK], [0.5, 0.0]));
    w.step(&[0.0, 0.0, 1.0]).unwrap();
    assert!(w.grasping());
    for _ in 0..3 {
        w.step(&[0.0, 0.1, 1.0]).unwrap();
    }
    assert!((w.block(0)[1] - 0.3).abs() < 0.01, "carried: {:?}", w.block(0));
    w.step(&[0.0, 0.0, 0.0]).unwrap();
    // ... held rigidly: the block is centred under the gripper and moves
    // with it exactly (its bottom 10 cm under the gripper's).
    let mut h = Block2dWorld::new(&one_block([0.52, BLOCK + 0.01], [0.5, 0.0]));
    h.step(&[0.0, 0.0, 1.0]).unwrap();
    assert!(h.grasping());
    for c in [[0.1, 0.1], [0.05, -0.02], [-0.2, 0.0]] {
        h.step(&[c[0], c[1], 1.0]).unwrap();
        let (g, b) = (h.observe(), h.block(0));
        assert!(
            (b[0] - g[0]).abs() < 1e-6 && (b[1] - (g[1] - BLOCK)).abs() < 1e-6,
            "{g:?} {b:?}"
        );
    }
    assert!(!w.grasping());
    for _ in 0..10 {
        w.step(&[0.0, 0.0, 0.0]).unwrap();
    }
    assert!(w.block(0)[1].abs() < 0.005, "fell: {:?}", w.block(0));
    // Grasping 10 cm beside the block catches nothing.
    let mut w = Block2dWorld::new(&one_block([0.6, BLOCK], [0.5, 0.0]));
    w.step(&[0.0, 0.0, 1.0]).unwrap();
    assert!(!w.grasping());
    w.step(&[0.0, 0.1, 1.0]).unwrap();
    assert!(w.block(0)[1].abs() < 1e-3);
}

fn pick_scene() -> PickScene {
    PickScene {
        start: [0.0, 0.0, 0.25],
        block: [-0.2, 0.0, BLOCK_HALF],
        mat: [0.2, 0.0, BLOCK_HALF],
        obstacle: None,
    }
}

#[test]
fn pick_grasp_is_a_joint_and_release_lets_the_block_fall() {
    let s = pick_scene();
    let mut w = PickWorld::new(&s);
    let b = s.block;
    // Move onto the block with open fingers, close, lift 15 cm.
    for c in [
        [b[0], b[1], 0.1, 0.08],
        [b[0], b[1], b[2], 0.08],
        [b[0], b[1], b[2], 0.04],
    ] {
        w.step(&c).unwrap();
    }
    assert!(w.grasping());
    assert!((w.observe()[6] - 0.04).abs() < 1e-9, "fingers stop on the block");
    for _ in 0..3 {
        w.step(&[b[0], b[1], b[2] + 0.15, 0.04]).unwrap();
    }
    assert!((w.block()[2] - (b[2] + 0.15)).abs() < 0.005, "{:?}", w.block());
    w.step(&[b[0], b[1], b[2] + 0.15, 0.08]).unwrap();
    assert!(!w.grasping());
    for _ in 0..10 {
        w.step(&[b[0], b[1], b[2] + 0.15, 0.08]).unwrap();
    }
    assert!((w.block()[2] - BLOCK_HALF).abs() < 0.003, "fell: {:?}", w.block());
}

#[test]
fn pick_missing_the_block_leaves_it_in_place() {
    let s = pick_scene();
    let mut w = PickWorld::new(&s);
    let b = s.block;
    let off = b[0] + 0.1;
    for c in [
        [off, b[1], 0.1, 0.08],
        [off, b[1], b[2], 0.08],
        [off, b[1], b[2], 0.0],
    ] {
        w.step(&c).unwrap();
    }
    assert!(!w.grasping());
    assert_eq!(w.observe()[6], 0.0, "fingers close fully on nothing");
    for _ in 0..3 {
        w.step(&[off, b[1], 0.2, 0.0]).unwrap();
    }
    let now = w.block();
    assert!((0..3).all(|i| (now[i] - b[i]).abs() < 1e-3), "{now:?}");
}

#[test]
fn pick_obstacle_is_real_and_blocks_the_straight_path() {
    let trial = sample_trial(Task::PickObstacle, 3).unwrap();
    assert_eq!(trial.problem.obstacles.len(), 2);
    let roll = expert_rollout(&trial).unwrap();
    // The training-style expert (low straight transfer) runs into it.
    let Scene::Pick(scene) = &trial.scene else {
        panic!("not a pick scene")
    };
    let flat = PickScene {
        obstacle: None,
        ..scene.clone()
    };
    let low = modeplan::envs::pick_expert::expert(&flat).unwrap();
    let out = execute(&trial, &low.states).unwrap();
    assert!(out.collided && !out.success);
    assert!(execute(&trial, &roll.states).unwrap().success);
}

#[test]
fn bad_controls_and_plans_are_rejected() {
    let mut r = ReachWorld::at([1.3, 0.7, 0.5]);
    assert!(matches!(
        r.step(&[f64::NAN, 0.0, 0.0]),
        Err(EnvError::ControlOutOfRange { .. })
    ));
    let mut p = PickWorld::new(&pick_scene());
    let before = p.observe();
    assert!(p.step(&[0.0, 0.0, 0.2, 0.2]).is_err());
    assert!(p.step(&[0.0, f64::INFINITY, 0.2, 0.05]).is_err());
    assert!(p.step(&[0.0, 0.0, 0.2]).is_err());
    assert_eq!(p.observe(), before, "nothing simulated");
    let mut b = Block2dWorld::new(&one_block([0.3, 0.2], [0.5, 0.0]));
    assert!(b.step(&[0.5, 0.0, 0.0]).is_err());
    assert!(b.step(&[0.0, 0.0, 2.0]).is_err());
    for task in [Task::Reach, Task::Pick, Task::Block2dStack] {
        let trial = sample_trial(task, 1).unwrap();
        let mut plan = expert_rollout(&trial).unwrap().states;
        plan[3][0] = f64::NAN;
        assert!(matches!(
            execute(&trial, &plan),
            Err(EnvError::InvalidState { row: 3, .. })
        ));
        plan.pop();
        assert!(matches!(execute(&trial, &plan), Err(EnvError::PlanLength { .. })));
    }
}

#[test]
fn demos_are_deterministic_and_complete() {
    for (task, k, t, modes) in [
        ("reach", 6, 20, 1),
        ("pick", 7, 50, 5),
        ("block2d-pick", 10, 21, 2),
        ("block2d-push", 10, 21, 2),
    ] {
        let a = make_demos(task, 4, 11).unwrap();
        let b = make_demos(task, 4, 11).unwrap();
        assert_eq!(a, b, "{task}");
        assert_ne!(a, make_demos(task, 4, 12).unwrap(), "{task}");
        assert_eq!(a.features.len(), k);
        assert!(a.cost.squared.len() + a.cost.differences.len() > 0);
        for d in &a.demos {
            assert_eq!(d.states.len(), t);
            assert!(d.states.iter().all(|r| r.len() == k));
            assert!(!d.goals.is_empty());
            assert_eq!(d.expert_switch_times.as_ref().unwrap().len(), modes - 1);
        }
        // Forward velocities: continuity holds exactly on the demos, for
        // every pair the feature names form (`<obj>_<axis>` and
        // `<obj>_v<axis>`, read here from the names, not from the library's
        // own `position_velocity_pairs`); the constant feature is 1.
        let pairs: Vec<(usize, usize)> = a
            .features
            .iter()
            .enumerate()
            .filter_map(|(vi, name)| {
                let (obj, axis) = name.rsplit_once('_')?;
                let pos = format!("{obj}_{}", axis.strip_prefix('v')?);
                Some((a.features.iter().position(|f| *f == pos)?, vi))
            })
            .collect();
        let expected_pairs = match task {
            "reach" => 3,                         // grip x, y, z
            "pick" => 0,                          // positions and the opening only
            "block2d-pick" | "block2d-push" => 4, // grip and block, x and y
            _ => unreachable!(),
        };
        assert_eq!(
            pairs.len(),
            expected_pairs,
            "{task}: {:?} -> {pairs:?}",
            a.features
        );
        assert_eq!(
            pairs,
            modeplan::task::features::position_velocity_pairs(&a.features),
            "{task}"
        );
        let one = a.features.iter().position(|f| f == "one");
        assert_eq!(
            one.is_some(),
            task.starts_with("block2d"),
            "{task}: {:?}",
            a.features
        );
        for d in &a.demos {
            for (t, w) in d.states.windows(2).enumerate() {
                for &(p, v) in &pairs {
                    let gap = w[0][p] + w[0][v] - w[1][p];
                    assert!(
                        gap.abs() < 1e-12,
                        "{task}: {} + {} at step {t} misses {} at step {} by {gap:e}",
                        a.features[p],
                        a.features[v],
                        a.features[p],
                        t + 1
                    );
                }
            }
            if let Some(i) = one {
                assert!(d.states.iter().all(|r| r[i] == 1.0), "{task}: `one` is not 1");
            }
        }
    }
    assert!(matches!(
        make_demos("block2d-stack", 1, 0),
        Err(EnvError::Unsupported { .. })
    ));
    assert!(matches!(make_demos("fly", 1, 0), Err(EnvError::UnknownTask(_))));
}

#[test]
fn renders_png() {
    let dir = std::env::temp_dir().join(format!("modeplan-envs-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for task in [
        Task::Multireach { goals: 2 },
        Task::PickObstacle,
        Task::Block2dStack,
    ] {
        let trial = sample_trial(task, 0).unwrap();
        let roll = expert_rollout(&trial).unwrap();
        let path = dir.join(format!("{}.png", task.name()));
        render_png(&trial, &roll.states, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn expert_trajectories_satisfy_the_hand_coded_collision_constraints() {
    use modeplan::task::Obstacle;
    for task in [Task::PickObstacle, Task::Block2dStack] {
        for seed in 0..20 {
            let trial = sample_trial(task, seed).unwrap();
            assert!(!trial.problem.obstacles.is_empty());
            let roll = expert_rollout(&trial).unwrap();
            for (t, row) in roll.states.iter().enumerate() {
                for o in &trial.problem.obstacles {
                    let Obstacle::Box {
                        center, half_extents, ..
                    } = o
                    else {
                        panic!("boxes only")
                    };
                    // Boxes relative to a block are contacts when touched (the
                    // expert pushes and carries on their faces): a contact
                    // may sink 1 mm into the simulated block.
                    let slack = if o.relative_to().is_empty() { 0.0 } else { 1e-3 };
                    let outside = (0..center.len()).any(|j| {
                        let q = o.coordinate(j, |f| row.get(f).copied()).unwrap();
                        (q - center[j]).abs() >= half_extents[j] - slack
                    });
                    assert!(outside, "{} seed {seed} row {t} in {o:?}", task.name());
                }
            }
        }
    }
}

#[test]
fn demos_serialise_in_the_file_format() {
    let set = make_demos("block2d-push", 2, 5).unwrap();
    let json = serde_json::to_value(&set).unwrap();
    assert_eq!(json["format"], "modeplan.demos/1");
    assert_eq!(json["cost"]["squared"], serde_json::json!([2, 3]));
    assert_eq!(json["demos"][0]["goals"][0]["t"], -1);
    assert!(json["demos"][0]["expert_switch_times"].is_array());
    let pick = serde_json::to_value(make_demos("pick", 1, 5).unwrap()).unwrap();
    assert_eq!(pick["cost"]["differences"], serde_json::json!([0, 1, 2]));
    assert_eq!(pick["demos"][0]["goals"].as_array().unwrap().len(), 2);
}

#[test]
fn training_experts_move_in_one_straight_line_per_mode() {
    // (task, features, tolerance per step in m): the commanded ones exactly,
    // the blocks up to contact and joint compliance.
    let cases: [(Task, &[usize], f64); 5] = [
        (Task::Pick, &[0, 1, 2, 6], 1e-12),
        (Task::Pick, &[3, 4, 5], 1e-4),
        (Task::Block2dPick, &[0, 1], 1e-12),
        (Task::Block2dPush, &[0, 1], 1e-12),
        (Task::Block2dPush, &[4, 5], 1e-4),
    ];
    for (task, features, tol) in cases {
        for seed in 0..20 {
            let trial = sample_trial(task, seed).unwrap();
            let roll = expert_rollout(&trial).unwrap();
            let x = &roll.states;
            let modes = if task == Task::Pick { 5 } else { 2 };
            assert_eq!(roll.switch_times.len(), modes - 1);
            let mut bounds = vec![0];
            bounds.extend(&roll.switch_times);
            bounds.push(x.len() - 1);
            for w in bounds.windows(2) {
                for &j in features {
                    let first = x[w[0] + 1][j] - x[w[0]][j];
                    for t in w[0]..w[1] {
                        let d = x[t + 1][j] - x[t][j];
                        assert!(
                            (d - first).abs() <= tol,
                            "{} seed {seed} feature {j} step {t}: {d} vs {first}",
                            task.name()
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn contact_boxes_allow_touching_and_coming_down_from_above_only() {
    use modeplan::envs::block2d::{contact_boxes, CONTACT, PLACE_HEIGHT};
    // The gripper's bottom centre (0, 1) against a block's (2, 3) at the
    // origin; 8 cm is the gripper's and the block's half widths together.
    let boxes = contact_boxes(vec![0, 1], vec![2, 3], 0.08);
    let inside = |g: [f64; 2]| boxes.iter().any(|o| o.contains_state(&[g[0], g[1], 0.0, 0.0]));
    // Grasped: on top, a learned offset a fraction of a millimetre low.
    assert!(!inside([0.0, 0.0997]));
    // Pushing at the left face, a fraction of a millimetre in.
    assert!(!inside([-0.0799, 0.011]));
    // Through the block, or deeper into its side than the contact allowance.
    assert!(inside([0.0, 0.05]));
    assert!(inside([-0.08 + 2.0 * CONTACT, 0.011]));
    // Across its top a few millimetres up, beside the column: a collision.
    assert!(inside([-0.04, 0.105]));
    assert!(inside([0.04, 0.1 + 0.9 * PLACE_HEIGHT]));
    // Coming down in the column, or higher than the column's boxes.
    assert!(!inside([0.0, 0.105]));
    assert!(!inside([-0.04, 0.1 + 1.1 * PLACE_HEIGHT]));
}
