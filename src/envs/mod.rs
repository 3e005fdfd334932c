//! Simulated worlds, scripted experts, trial samplers and scores for the
//! paper's three experiments (section VI).
//!
//! | world | tasks | k | T | physics |
//! |---|---|---|---|---|
//! | [`reach`] | `reach`, `multireach` | 6 | 20 N | lag model (no contacts) |
//! | [`pick`] | `pick`, `pick-obstacle` | 7 | 50 | rapier3d |
//! | [`block2d`] | `block2d-pick`, `block2d-push`, `block2d-stack` | 9 / 13 | 21 / 40 | rapier2d |
//!
//! Every world implements [`World`] (reset from a seed, step with a checked
//! control, observe the feature vector). A [`Trial`] bundles a task's
//! [`PlanningProblem`](crate::task::PlanningProblem) with the
//! [`Scene`] that rebuilds the world; [`execute`] drives the world with a
//! planned trajectory's controls and returns the paper's score;
//! [`expert_rollout`] runs the scripted expert on a trial;
//! [`make_demos`] writes training demonstrations. Trajectory rows use
//! forward velocities (see [`common`]). Same seed, same numbers.
//!
//! ```
//! use modeplan::envs::{execute, expert_rollout, sample_trial, Task};
//! let trial = sample_trial(Task::Multireach { goals: 2 }, 7).unwrap();
//! let expert = expert_rollout(&trial).unwrap();
//! let outcome = execute(&trial, &expert.states).unwrap();
//! assert!(outcome.success);
//! ```
pub mod block2d;
pub mod block2d_expert;
pub mod closed_loop;
pub mod common;
mod error;
pub mod pick;
pub mod pick_expert;
pub mod reach;
mod render;
pub mod style;
mod trial;

pub use closed_loop::{execute_loop, Disturbance, LoopOutcome, LoopSettings, Replanner};
pub use common::World;
pub use error::EnvError;
pub use render::render_png;
pub use style::ExpertStyle;
pub use trial::{Outcome, Scene, Task, Trial};

use crate::task::{CostSpec, Demo, DemoSet, DEMOS_FORMAT};
use block2d::{Block2dKind, Block2dScene};
use pick::PickScene;
use reach::ReachScene;

/// A scripted expert's trajectory and its true mode changes.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    /// `T` rows of `k` features (forward velocities).
    pub states: Vec<Vec<f64>>,
    /// First step of each mode after the first.
    pub switch_times: Vec<usize>,
}

/// Feature names of a task's world.
pub fn feature_names(task: Task) -> Vec<String> {
    match task {
        Task::Reach | Task::Multireach { .. } => reach::feature_names(),
        Task::Pick | Task::PickObstacle => pick::feature_names(),
        Task::Block2dStack => block2d::feature_names(2),
        Task::Block2dPick | Task::Block2dPush => block2d::feature_names(1),
    }
}

/// Step duration (s) of a task's world.
pub fn dt(task: Task) -> f64 {
    match task {
        Task::Reach | Task::Multireach { .. } => reach::DT,
        Task::Pick | Task::PickObstacle => pick::DT,
        _ => block2d::DT,
    }
}

/// The trajectory cost of the paper (sum of squared gripper velocities):
/// `squared` on the velocity features where the world has them,
/// `differences` on the gripper position for `pick`.
pub fn cost(task: Task) -> CostSpec {
    match task {
        Task::Reach | Task::Multireach { .. } => CostSpec {
            squared: vec![3, 4, 5],
            differences: vec![],
        },
        Task::Pick | Task::PickObstacle => CostSpec {
            squared: vec![],
            differences: vec![0, 1, 2],
        },
        _ => CostSpec {
            squared: vec![2, 3],
            differences: vec![],
        },
    }
}

/// Offset of the random streams of the experts' style from the scenes' streams.
const STYLE_STREAM: u64 = 1 << 40;

fn scene(task: Task, seed: u64, stream: u64) -> Result<Scene, EnvError> {
    Ok(match task {
        Task::Reach => Scene::Reach(ReachScene::sample(seed, stream, 1)?),
        Task::Multireach { goals } => Scene::Reach(ReachScene::sample(seed, stream, goals)?),
        Task::Pick => Scene::Pick(PickScene::sample(seed, stream, false)),
        Task::PickObstacle => Scene::Pick(PickScene::sample(seed, stream, true)),
        Task::Block2dPick => Scene::Block2d(Block2dScene::sample(seed, stream, Block2dKind::Pick)),
        Task::Block2dPush => Scene::Block2d(Block2dScene::sample(seed, stream, Block2dKind::Push)),
        Task::Block2dStack => Scene::Block2d(Block2dScene::sample(seed, stream, Block2dKind::Stack)),
    })
}

fn trial_from(task: Task, seed: u64, stream: u64) -> Result<Trial, EnvError> {
    let scene = scene(task, seed, stream)?;
    let mut problem = match &scene {
        Scene::Reach(s) => s.problem(),
        Scene::Pick(s) => s.problem(),
        Scene::Block2d(s) => s.problem(),
    };
    problem.cost = Some(cost(task));
    Ok(Trial {
        task,
        seed,
        problem,
        scene,
    })
}

/// Draw a trial of `task` from `seed`: its planning problem and scene.
pub fn sample_trial(task: Task, seed: u64) -> Result<Trial, EnvError> {
    trial_from(task, seed, 0)
}

/// Run the task's idealised scripted expert on a trial in the simulator
/// (for `block2d-stack`, the combined push-then-pick expert).
pub fn expert_rollout(trial: &Trial) -> Result<Rollout, EnvError> {
    expert_rollout_with(trial, &ExpertStyle::ideal(), &mut common::rng(0, 0))
}

/// Run the task's scripted expert in a style ([`ExpertStyle`]; its random
/// phase durations are drawn from `rng`). The observation noise is not
/// added here (see [`ExpertStyle::observe`]).
pub fn expert_rollout_with(
    trial: &Trial,
    style: &ExpertStyle,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<Rollout, EnvError> {
    match &trial.scene {
        Scene::Reach(s) => Ok(Rollout {
            states: s.expert_with(style, rng),
            switch_times: vec![],
        }),
        Scene::Pick(s) => pick_expert::expert_with(s, style, rng),
        Scene::Block2d(s) => block2d_expert::expert_with(s, s.kind, style, rng),
    }
}

/// Execute a planned trajectory (`T` rows of `k` features) in the trial's
/// world and score it. The controls are taken from the plan as the paper
/// does: reach, the velocities (velocity controller); pick, the gripper
/// positions and finger openings (position controller); block2d, the gripper
/// velocities and the grasp signal.
pub fn execute(trial: &Trial, plan: &[Vec<f64>]) -> Result<Outcome, EnvError> {
    match &trial.scene {
        Scene::Reach(s) => s.execute(plan),
        Scene::Pick(s) => s.execute(plan),
        Scene::Block2d(s) => s.execute(plan),
    }
}

/// Expert demonstrations of a training task (`reach`, `pick`,
/// `block2d-pick`, `block2d-push`) in `modeplan.demos/1` form, with goal
/// constraints, cost, dt and the expert's true switch times
/// (`expert_switch_times`; `switch_times` is left to segmentation). A scene
/// where the expert fails is redrawn (deterministically). Same seed,
/// identical output. The experts are realistic ([`ExpertStyle::default`]).
pub fn make_demos(task: &str, n: usize, seed: u64) -> Result<DemoSet, EnvError> {
    make_demos_with(task, n, seed, &ExpertStyle::default())
}

/// [`make_demos`] in a given style (e.g. [`ExpertStyle::ideal`]). The
/// expert's success is judged on the noiseless rollout; the noise is added
/// to what is recorded.
pub fn make_demos_with(task: &str, n: usize, seed: u64, style: &ExpertStyle) -> Result<DemoSet, EnvError> {
    style.validate()?;
    let task = Task::parse(task)?;
    if !task.is_training() {
        return Err(EnvError::Unsupported {
            task: task.name().to_string(),
            reason: "is a test task, not a training task".to_string(),
        });
    }
    const ATTEMPTS: u64 = 32;
    let mut demos = Vec::with_capacity(n);
    for i in 0..n as u64 {
        let mut found = None;
        for attempt in 0..ATTEMPTS {
            let stream = 1 + i * ATTEMPTS + attempt;
            let trial = trial_from(task, seed, stream)?;
            let mut rng = common::rng(seed, stream + STYLE_STREAM);
            let mut roll = expert_rollout_with(&trial, style, &mut rng)?;
            if execute(&trial, &roll.states)?.success {
                style.observe(&mut roll.states, &feature_names(task), &mut rng);
                found = Some((trial, roll));
                break;
            }
        }
        let Some((trial, roll)) = found else {
            return Err(EnvError::ExpertFailed {
                task: task.name().to_string(),
                attempts: ATTEMPTS as usize,
            });
        };
        demos.push(Demo {
            states: roll.states,
            goals: trial.problem.goals,
            switch_times: None,
            expert_switch_times: Some(roll.switch_times),
        });
    }
    Ok(DemoSet {
        format: DEMOS_FORMAT.to_string(),
        task: task.name().to_string(),
        features: feature_names(task),
        dt: dt(task),
        cost: cost(task),
        demos,
    })
}
