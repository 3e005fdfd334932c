//! Tasks, trials (a test or training scene plus its planning problem) and
//! the outcome of executing a trajectory.
use crate::task::PlanningProblem;

use super::block2d::Block2dScene;
use super::pick::PickScene;
use super::reach::ReachScene;
use super::EnvError;

/// A task of the paper: the training tasks and the three test tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Task {
    /// FetchReach-like single reach (training), `T = 20`.
    Reach,
    /// Reach `goals` goals at evenly spaced times (test), `T = 20 goals`.
    Multireach {
        /// Number of goals (1, 2, 4, 8 in the paper).
        goals: usize,
    },
    /// 3-D pick and place onto a mat (training), `T = 50`.
    Pick,
    /// Pick and place with an obstacle in the straight path (test).
    PickObstacle,
    /// 2-D pick of one block (training), `T = 21`.
    Block2dPick,
    /// 2-D push of one block along the floor (training), `T = 21`.
    Block2dPush,
    /// 2-D: put the orange block on the pink one under an overhang (test).
    Block2dStack,
}

impl Task {
    /// Parse a task name (`multireach` gets 1 goal; use [`Task::Multireach`] for more).
    pub fn parse(name: &str) -> Result<Task, EnvError> {
        Ok(match name {
            "reach" => Task::Reach,
            "multireach" => Task::Multireach { goals: 1 },
            "pick" => Task::Pick,
            "pick-obstacle" => Task::PickObstacle,
            "block2d-pick" => Task::Block2dPick,
            "block2d-push" => Task::Block2dPush,
            "block2d-stack" => Task::Block2dStack,
            other => return Err(EnvError::UnknownTask(other.to_string())),
        })
    }

    /// The task's name as used on the command line and in files.
    pub fn name(&self) -> &'static str {
        match self {
            Task::Reach => "reach",
            Task::Multireach { .. } => "multireach",
            Task::Pick => "pick",
            Task::PickObstacle => "pick-obstacle",
            Task::Block2dPick => "block2d-pick",
            Task::Block2dPush => "block2d-push",
            Task::Block2dStack => "block2d-stack",
        }
    }

    /// Whether demonstrations of this task are used for training.
    pub fn is_training(&self) -> bool {
        matches!(
            self,
            Task::Reach | Task::Pick | Task::Block2dPick | Task::Block2dPush
        )
    }
}

/// What a world needs to rebuild the exact scene of a trial.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Scene {
    /// Reach / Multireach.
    Reach(ReachScene),
    /// Pick / Pick-obstacle.
    Pick(PickScene),
    /// The 2-D block world.
    Block2d(Block2dScene),
}

/// A trial: the task, its planning problem, and its scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The task.
    pub task: Task,
    /// The seed the trial was drawn from.
    pub seed: u64,
    /// Initial state, goals, obstacles and search, in `modeplan.problem/1` form.
    pub problem: PlanningProblem,
    /// The scene, to rebuild the world.
    pub scene: Scene,
}

/// The result of executing a trajectory in the simulator.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The paper's score in `[0, 1]` (fraction of goals reached; 0 or 1
    /// for pick and stack).
    pub score: f64,
    /// `score == 1`.
    pub success: bool,
    /// The executed trajectory (`T` rows, forward velocities).
    pub states: Vec<Vec<f64>>,
    /// Whether the gripper went into an obstacle (scores 0).
    pub collided: bool,
}

impl Outcome {
    /// An outcome from a score.
    pub fn new(score: f64, states: Vec<Vec<f64>>, collided: bool) -> Outcome {
        let score = if collided { 0.0 } else { score };
        Outcome {
            score,
            success: score >= 1.0 - 1e-12,
            states,
            collided,
        }
    }
}
