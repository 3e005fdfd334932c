//! Replanning from an observed state (`plan::replan`) and the closed loop
//! against the open loop under disturbances (`experiments::evaluate_loop`).
#![cfg(feature = "sim")]

use std::sync::OnceLock;

use modeplan::envs::{self, Disturbance, LoopSettings, Task};
use modeplan::experiments::{self, TrainedModels};
use modeplan::learn::ModeModel;
use modeplan::plan::{self, PlanError, PlanSettings, Progress};
use modeplan::task::{Goal, Plan, PlanningProblem};

fn trained() -> &'static TrainedModels {
    static M: OnceLock<TrainedModels> = OnceLock::new();
    M.get_or_init(|| experiments::train_all(0))
}

fn models(task: Task) -> Vec<ModeModel> {
    let (_, m) = experiments::conditions(trained())
        .into_iter()
        .find(|(t, _)| *t == task)
        .unwrap();
    experiments::prepare_models(task, &m.unwrap()).unwrap()
}

fn first_plan(task: Task, seed: u64) -> (Vec<ModeModel>, PlanningProblem, Plan, PlanSettings) {
    let models = models(task);
    let trial = envs::sample_trial(task, seed).unwrap();
    let settings = PlanSettings::default();
    let p = plan::plan(&models, &trial.problem, &settings).unwrap();
    (models, trial.problem, p, settings)
}

fn replan(
    models: &[ModeModel],
    problem: &PlanningProblem,
    prev: &Plan,
    t: usize,
    observed: &[f64],
    (settings, warm): (&PlanSettings, bool),
) -> Result<Plan, plan::PlanFailure> {
    let progress = Progress {
        plan: prev,
        t,
        observed,
        warm_start: warm,
    };
    plan::replan(models, problem, progress, settings)
}

#[test]
fn a_replan_on_the_plan_keeps_the_work_done_and_the_switch_times() {
    for task in [Task::Multireach { goals: 4 }, Task::PickObstacle] {
        let (models, problem, p, settings) = first_plan(task, 2);
        let t = p.switch_times.first().copied().unwrap_or(problem.horizon / 3);
        for warm in [true, false] {
            let new = replan(&models, &problem, &p, t, &p.states[t], (&settings, warm)).unwrap();
            new.validate().unwrap();
            assert!(new.status.is_certified(), "{}: {:?}", task.name(), new.status);
            assert_eq!(new.states.len(), problem.horizon);
            assert_eq!(
                new.states[..t],
                p.states[..t],
                "{}: the rows before t are kept",
                task.name()
            );
            for (a, b) in new.states[t].iter().zip(&p.states[t]) {
                // The forward velocities of row t are the next control, free.
                assert!((a - b).abs() < 1e-6 || task != Task::PickObstacle, "{a} {b}");
            }
            assert_eq!(new.mode_sequence, p.mode_sequence, "{}", task.name());
            assert_eq!(new.switch_times, p.switch_times, "{}", task.name());
            // The goals still ahead hold on the new trajectory.
            for g in &problem.goals {
                if let Goal::Point {
                    t: gt,
                    features,
                    value,
                } = g
                {
                    let at = if *gt < 0 { problem.horizon as i64 + gt } else { *gt } as usize;
                    if at > t {
                        for (f, v) in features.iter().zip(value) {
                            assert!(
                                (new.states[at][*f] - v).abs() < 1e-4,
                                "{}: goal at {at}",
                                task.name()
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn a_replan_follows_a_goal_that_moved() {
    let (models, mut problem, p, settings) = first_plan(Task::PickObstacle, 1);
    let t = p.switch_times[2] + 2; // during the carry
    for g in &mut problem.goals {
        if let Goal::Point { features, value, .. } = g {
            if features == &vec![3, 4] {
                value[0] += 0.04;
            }
        }
    }
    let new = replan(&models, &problem, &p, t, &p.states[t], (&settings, true)).unwrap();
    let last = new.states.last().unwrap();
    let mat = problem
        .goals
        .iter()
        .find_map(|g| match g {
            Goal::Point { features, value, .. } if features == &vec![3, 4] => Some(value.clone()),
            _ => None,
        })
        .unwrap();
    assert!(
        (last[3] - mat[0]).abs() < 1e-4 && (last[4] - mat[1]).abs() < 1e-4,
        "{last:?} {mat:?}"
    );
}

#[test]
fn bad_progress_is_an_error_naming_what_is_wrong() {
    let (models, problem, p, settings) = first_plan(Task::Multireach { goals: 1 }, 0);
    let h = problem.horizon;
    let err = |t: usize, observed: &[f64], prev: &Plan| {
        let e = replan(&models, &problem, prev, t, observed, (&settings, true)).unwrap_err();
        assert!(matches!(e.error, PlanError::Invalid(_)), "{e}");
        e.to_string()
    };
    assert!(err(h - 1, &p.states[0], &p).contains("leaves no step"));
    assert!(err(3, &p.states[3][..2], &p).contains("observed state has 2 numbers"));
    let short = Plan {
        states: p.states[..5].to_vec(),
        ..p.clone()
    };
    assert!(err(3, &p.states[3], &short).contains("previous plan has 5 rows"));
    let mut nan = p.states[3].clone();
    nan[0] = f64::NAN;
    assert!(err(3, &nan, &p).contains("finite"));
}

#[test]
fn the_closed_loop_recovers_from_pushes_the_open_loop_does_not() {
    let task = Task::Multireach { goals: 8 };
    let c = experiments::evaluate_loop(
        task,
        &models(task),
        (20, 0),
        &PlanSettings::default(),
        Some(Disturbance::Push),
        &LoopSettings::for_task(task),
        None,
    )
    .unwrap();
    assert_eq!(c.closed.r#loop.as_deref(), Some("closed"));
    assert_eq!(c.open.disturbance.as_deref(), Some("push"));
    assert!(c.closed.success >= 0.95, "closed {}", c.closed.success);
    assert!(
        c.open.success < c.closed.success - 0.1,
        "open {} closed {}",
        c.open.success,
        c.closed.success
    );
    assert!(c.median_replans >= 150.0, "every step: {}", c.median_replans);
}

#[test]
fn the_closed_loop_follows_the_moved_mat() {
    let task = Task::PickObstacle;
    let c = experiments::evaluate_loop(
        task,
        &models(task),
        (6, 0),
        &PlanSettings::default(),
        Some(Disturbance::MatShift),
        &LoopSettings::for_task(task),
        None,
    )
    .unwrap();
    assert_eq!(
        c.open.success, 0.0,
        "the mat moved 3-5 cm, the open loop misses its 2 cm square"
    );
    assert_eq!(c.closed.success, 1.0);
}
