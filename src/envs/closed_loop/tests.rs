//! Tests of the closed-loop executor.
use super::*;
use crate::backends::BackendId;
use crate::envs::{expert_rollout, sample_trial};
use crate::task::{PlanStats, PlanStatus, PLAN_FORMAT};

fn as_plan(states: Vec<Vec<f64>>, switch_times: Vec<usize>) -> Plan {
    Plan {
        format: PLAN_FORMAT.to_string(),
        status: PlanStatus::Optimal,
        mode_sequence: (0..=switch_times.len()).collect(),
        switch_times,
        states,
        objective: 0.0,
        stats: PlanStats {
            nodes_expanded: 1,
            solve_ms: 0.0,
            backend: BackendId::Kkt,
            node_ms: vec![],
            mip_gap: None,
            nodes_screened: 0,
        },
        reason: None,
    }
}

fn expert_plan(task: Task, seed: u64) -> (Trial, Plan) {
    let trial = sample_trial(task, seed).unwrap();
    let r = expert_rollout(&trial).unwrap();
    (trial, as_plan(r.states, r.switch_times))
}

#[test]
fn undisturbed_open_loop_is_execute_exactly() {
    for task in [
        Task::Multireach { goals: 2 },
        Task::PickObstacle,
        Task::Block2dStack,
    ] {
        let (trial, plan) = expert_plan(task, 3);
        let want = crate::envs::execute(&trial, &plan.states).unwrap();
        let got = execute_loop(&trial, &plan, None, 3, &LoopSettings::for_task(task), None).unwrap();
        assert_eq!(got.outcome, want, "{}", task.name());
        assert_eq!(got.replans, 0);
    }
}

#[test]
fn every_disturbance_changes_the_execution_and_is_seeded() {
    for d in Disturbance::ALL {
        let task = [
            Task::Multireach { goals: 2 },
            Task::PickObstacle,
            Task::Block2dStack,
        ]
        .into_iter()
        .find(|t| d.applies_to(*t))
        .unwrap();
        let (trial, plan) = expert_plan(task, 1);
        let s = LoopSettings::for_task(task);
        let clean = execute_loop(&trial, &plan, None, 1, &s, None).unwrap();
        let a = execute_loop(&trial, &plan, Some(d), 1, &s, None).unwrap();
        let b = execute_loop(&trial, &plan, Some(d), 1, &s, None).unwrap();
        assert_eq!(a, b, "{}: same seed, same run", d.name());
        // The mat is not a state: its move shows in the score (the
        // expert puts the block where the mat was).
        let changed = a.outcome.states != clean.outcome.states || a.outcome.score != clean.outcome.score;
        assert!(changed, "{} changed nothing", d.name());
    }
}

#[test]
fn the_push_moves_the_gripper_three_to_six_centimetres() {
    let (trial, plan) = expert_plan(Task::Multireach { goals: 4 }, 2);
    let s = LoopSettings::for_task(trial.task);
    let clean = execute_loop(&trial, &plan, None, 5, &s, None)
        .unwrap()
        .outcome
        .states;
    let pushed = execute_loop(&trial, &plan, Some(Disturbance::Push), 5, &s, None)
        .unwrap()
        .outcome
        .states;
    let t = (0..clean.len())
        .find(|&t| clean[t][..3] != pushed[t][..3])
        .unwrap();
    let d = crate::envs::common::dist(&clean[t][..3], &pushed[t][..3]);
    assert!((0.03..0.06).contains(&d), "pushed {d} m at step {t}");
}

#[test]
fn a_replanner_is_asked_at_the_settings_events_and_failures_keep_the_plan() {
    let (trial, plan) = expert_plan(Task::PickObstacle, 4);
    let mut asked = Vec::new();
    let mut never = |_: &PlanningProblem, _: &Plan, t: usize, _: &[f64]| {
        asked.push(t);
        None
    };
    let s = LoopSettings::for_task(trial.task);
    let out = execute_loop(&trial, &plan, None, 4, &s, Some(&mut never)).unwrap();
    // The expert's own trajectory: replans at its mode switches only,
    // all failed, and the plan kept (the execution is the open loop's).
    assert_eq!(asked, plan.switch_times);
    assert_eq!(out.failed_replans, asked.len());
    assert_eq!(out.outcome, crate::envs::execute(&trial, &plan.states).unwrap());
    let every = LoopSettings {
        replan_every: Some(10),
        ..s
    };
    let mut asked = Vec::new();
    let mut count = |_: &PlanningProblem, _: &Plan, t: usize, _: &[f64]| {
        asked.push(t);
        None
    };
    execute_loop(&trial, &plan, None, 4, &every, Some(&mut count)).unwrap();
    for t in [10, 20, 30, 40] {
        assert!(asked.contains(&t), "{asked:?}");
    }
}

#[test]
fn names_parse_and_bad_input_is_refused() {
    for d in Disturbance::ALL {
        assert_eq!(Disturbance::parse(d.name()).unwrap(), d);
    }
    let e = Disturbance::parse("wind").unwrap_err().to_string();
    assert!(e.contains("wind") && e.contains("mat-shift"), "{e}");
    let (trial, plan) = expert_plan(Task::Multireach { goals: 1 }, 0);
    let s = LoopSettings::for_task(trial.task);
    assert!(execute_loop(&trial, &plan, Some(Disturbance::MatShift), 0, &s, None).is_err());
    let bad = LoopSettings {
        replan_every: Some(0),
        ..s
    };
    assert!(execute_loop(&trial, &plan, None, 0, &bad, None).is_err());
    let short = as_plan(plan.states[..5].to_vec(), vec![]);
    assert!(execute_loop(&trial, &short, None, 0, &s, None).is_err());
}

#[test]
fn velocity_features_are_the_forward_velocities() {
    assert_eq!(
        velocity_features(&crate::envs::reach::feature_names()),
        vec![3, 4, 5]
    );
    assert!(velocity_features(&crate::envs::pick::feature_names()).is_empty());
    assert_eq!(
        velocity_features(&crate::envs::block2d::feature_names(2)),
        vec![2, 3, 6, 7, 10, 11]
    );
}
