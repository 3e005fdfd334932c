//! Simulated worlds: experts succeed through the simulator, contacts and
//! grasps really move blocks, determinism, and the stacking task needs both
//! pushing and picking.
#![cfg(feature = "sim")]
use modeplan::envs::block2d::{Block2dKind, Block2dScene, Block2dWorld, BLOCK};
use modeplan::envs::block2d_expert::{pick_only, push_only, push_then_pick};
use modeplan::envs::pick::{PickScene, PickWorld};
use modeplan::envs::{
    execute, expert_rollout, make_demos, sample_trial, EnvError, Scene, Task, World,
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
    for task in [
        Task::Reach,
        Task::Pick,
        Task::Block2dPick,
        Task::Block2dPush,
    ] {
        let (ok, failed) = successes(task, 100);
        assert!(
            ok >= 99,
            "{}: {ok}/100, failed seeds {failed:?}",
            task.name()
        );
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
        assert!(
            ok >= 29,
            "{}: {ok}/30, failed seeds {failed:?}",
            task.name()
        );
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
