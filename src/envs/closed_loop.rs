//! Closed-loop execution: observe the world every step, replan from the
//! observed state, and the seeded disturbances that make it matter.
//!
//! [`execute_loop`] drives a trial's world step by step with a plan's
//! controls (as [`execute`](super::execute) does), applies a
//! [`Disturbance`], and, given a [`Replanner`], replans from the observed
//! state ([`LoopSettings`] says when). Without a replanner it is the open
//! loop under the same disturbance; without either it gives exactly what
//! [`execute`](super::execute) gives. The simulators know nothing of
//! planning: the replanner is whatever the caller passes (the experiments
//! pass `plan::replan`).
//!
//! | disturbance | task | what happens (seeded) |
//! |---|---|---|
//! | `push` | multireach | the gripper is pushed 3–6 cm in a random direction at a random step at least 3 steps before the next goal |
//! | `gain` | multireach | the velocity controller's gain is 20 % off (above or below, at random) the one the demonstrations were made with |
//! | `block-shift` | pick-obstacle | the block is displaced 2–4 cm on the table, in a random direction, at a random step before the plan's first mode switch |
//! | `mat-shift` | pick-obstacle | the goal mat moves 3–5 cm, in a random direction, when the block has first been carried 2 cm from where it started (during the carry) |
//! | `nudge-orange` | block2d-stack | the orange block is nudged 2–4 cm along the floor (random side) when it comes to rest after first moving 2 cm (after the push) |
//! | `pink-shift` | block2d-stack | the pink block is displaced 3 cm along the floor (random side) when the gripper first grasps (before the carry) |
use std::time::Instant;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::block2d::{Block2dScene, Block2dWorld};
use super::common::{check_rows, forward_rows, rng, World};
use super::pick::{PickScene, PickWorld};
use super::reach::{ReachScene, ReachWorld};
use super::{EnvError, Outcome, Scene, Task, Trial};
use crate::task::{Plan, PlanningProblem};

/// A seeded disturbance of a test task (see the module table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Disturbance {
    /// Multireach: the gripper pushed 3–6 cm.
    Push,
    /// Multireach: the controller gain 20 % off.
    Gain,
    /// Pick: the block displaced 2–4 cm before the grasp.
    BlockShift,
    /// Pick: the goal mat moved 3–5 cm during the carry.
    MatShift,
    /// Stacking: the orange block nudged 2–4 cm after the push.
    NudgeOrange,
    /// Stacking: the pink block displaced 3 cm before the carry.
    PinkShift,
}

impl Disturbance {
    /// Every disturbance, in the order of the module table.
    pub const ALL: [Disturbance; 6] = [
        Disturbance::Push,
        Disturbance::Gain,
        Disturbance::BlockShift,
        Disturbance::MatShift,
        Disturbance::NudgeOrange,
        Disturbance::PinkShift,
    ];

    /// The name used on the command line and in results.
    pub fn name(self) -> &'static str {
        match self {
            Disturbance::Push => "push",
            Disturbance::Gain => "gain",
            Disturbance::BlockShift => "block-shift",
            Disturbance::MatShift => "mat-shift",
            Disturbance::NudgeOrange => "nudge-orange",
            Disturbance::PinkShift => "pink-shift",
        }
    }

    /// Parse a name (the list of names is in the error).
    pub fn parse(name: &str) -> Result<Disturbance, EnvError> {
        Disturbance::ALL
            .into_iter()
            .find(|d| d.name() == name)
            .ok_or_else(|| {
                let names: Vec<&str> = Disturbance::ALL.iter().map(|d| d.name()).collect();
                EnvError::InvalidArgument(format!(
                    "unknown disturbance `{name}` (one of: {})",
                    names.join(", ")
                ))
            })
    }

    /// Whether the disturbance applies to `task`.
    pub fn applies_to(self, task: Task) -> bool {
        match self {
            Disturbance::Push | Disturbance::Gain => matches!(task, Task::Reach | Task::Multireach { .. }),
            Disturbance::BlockShift | Disturbance::MatShift => {
                matches!(task, Task::Pick | Task::PickObstacle)
            }
            Disturbance::NudgeOrange | Disturbance::PinkShift => task == Task::Block2dStack,
        }
    }

    /// The disturbances of a task, in the module table's order.
    pub fn of_task(task: Task) -> Vec<Disturbance> {
        Disturbance::ALL
            .into_iter()
            .filter(|d| d.applies_to(task))
            .collect()
    }
}

/// When the closed loop replans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSettings {
    /// Replan every this many steps (`None`: only on the events below).
    pub replan_every: Option<usize>,
    /// Replan when an observed feature (other than the free initial ones,
    /// the forward velocities) departs from the plan's row by more than
    /// this (features' units; default 1 cm).
    pub deviation: f64,
}

/// Default [`LoopSettings::deviation`].
pub const DEVIATION: f64 = 0.01;

impl LoopSettings {
    /// The default for a task: every step for reach and multireach; for
    /// pick and stacking at every planned mode switch, when the goals move
    /// and when the observation departs from the plan (always on).
    pub fn for_task(task: Task) -> LoopSettings {
        LoopSettings {
            replan_every: matches!(task, Task::Reach | Task::Multireach { .. }).then_some(1),
            deviation: DEVIATION,
        }
    }

    /// Checks the settings: `replan_every` at least 1, `deviation` finite and > 0.
    pub fn validate(&self) -> Result<(), EnvError> {
        if self.replan_every == Some(0) {
            return Err(EnvError::InvalidArgument(
                "replan_every must be at least 1".into(),
            ));
        }
        if !(self.deviation.is_finite() && self.deviation > 0.0) {
            return Err(EnvError::InvalidArgument(
                "deviation must be finite and > 0".into(),
            ));
        }
        Ok(())
    }
}

/// What the closed loop asks the planner: replan `problem` (the whole
/// horizon, its goals as they stand now) from the observed state at step
/// `t`, given the plan being executed. `None`: keep the previous plan.
pub trait Replanner {
    /// A new whole-horizon plan, or `None` when the replan failed.
    fn replan(
        &mut self,
        problem: &PlanningProblem,
        previous: &Plan,
        t: usize,
        observed: &[f64],
    ) -> Option<Plan>;
}

impl<F> Replanner for F
where
    F: FnMut(&PlanningProblem, &Plan, usize, &[f64]) -> Option<Plan>,
{
    fn replan(
        &mut self,
        problem: &PlanningProblem,
        previous: &Plan,
        t: usize,
        observed: &[f64],
    ) -> Option<Plan> {
        self(problem, previous, t, observed)
    }
}

/// The result of one execution.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopOutcome {
    /// Score, success and the executed trajectory, as [`execute`](super::execute) reports them.
    pub outcome: Outcome,
    /// Replans asked for.
    pub replans: usize,
    /// Replans that failed (the previous plan was kept).
    pub failed_replans: usize,
    /// Wall time of each replan, in milliseconds.
    pub replan_ms: Vec<f64>,
    /// The plan in force at the end.
    pub last_plan: Plan,
    /// The step whose observation the disturbance first changed (`None`:
    /// none fired; the `gain` disturbance acts from step 0).
    pub disturbed_at: Option<usize>,
}

/// Execute `plan` on `trial` under `disturbance` (seeded by `seed`),
/// replanning with `replanner` as `settings` say (open loop without one).
/// With neither a disturbance nor a replanner the outcome is exactly
/// [`execute`](super::execute)'s.
pub fn execute_loop(
    trial: &Trial,
    plan: &Plan,
    disturbance: Option<Disturbance>,
    seed: u64,
    settings: &LoopSettings,
    mut replanner: Option<&mut dyn Replanner>,
) -> Result<LoopOutcome, EnvError> {
    settings.validate()?;
    if let Some(d) = disturbance.filter(|d| !d.applies_to(trial.task)) {
        return Err(EnvError::Unsupported {
            task: trial.task.name().to_string(),
            reason: format!("has no disturbance `{}`", d.name()),
        });
    }
    let horizon = trial.problem.horizon;
    check_rows(&plan.states, horizon, trial.problem.initial.len())?;
    let mut session = Session::new(trial)?;
    let mut rng = rng(seed, 0xd157);
    let mut trigger = Trigger::draw(disturbance, trial, plan, &mut rng, &mut session);
    let mut problem = trial.problem.clone();
    problem.free_initial = velocity_features(&super::feature_names(trial.task));
    let mut current = plan.clone();
    let (mut replans, mut failed, mut replan_ms) = (0, 0, Vec::new());
    let mut goals_moved = false;
    let mut disturbed_at = (disturbance == Some(Disturbance::Gain)).then_some(0);
    for t in 0..horizon - 1 {
        if t > 0 {
            if let Some(r) = replanner.as_deref_mut() {
                let observed = session.observe();
                let due = settings.replan_every.is_some_and(|n| t % n == 0)
                    || current.switch_times.contains(&t)
                    || goals_moved
                    || departs(
                        &observed,
                        &current.states[t],
                        &problem.free_initial,
                        settings.deviation,
                    );
                if due {
                    goals_moved = false;
                    let start = Instant::now();
                    let new = r.replan(&problem, &current, t, &observed);
                    replan_ms.push(start.elapsed().as_secs_f64() * 1e3);
                    replans += 1;
                    match new {
                        Some(p) if p.states.len() == horizon => current = p,
                        _ => failed += 1,
                    }
                }
            }
        }
        session.step(&current.states, t)?;
        if trigger.fire(t + 1, &mut session, &mut rng) {
            disturbed_at.get_or_insert(t + 1);
            if let Some(goals) = session.goals() {
                problem.goals = goals;
                goals_moved = true;
            }
        }
    }
    Ok(LoopOutcome {
        outcome: session.finish(),
        replans,
        failed_replans: failed,
        replan_ms,
        last_plan: current,
        disturbed_at,
    })
}

/// The features whose value in a row is the next control, not an
/// observation: the forward velocities (names `<object>_v<axis>`).
pub fn velocity_features(names: &[String]) -> Vec<usize> {
    names
        .iter()
        .enumerate()
        .filter(|(_, n)| {
            n.rsplit('_')
                .next()
                .is_some_and(|s| s.len() == 2 && s.starts_with('v'))
        })
        .map(|(i, _)| i)
        .collect()
}

/// Whether an observed feature (not one of `free`) is further than `tol` from the plan's row.
fn departs(observed: &[f64], planned: &[f64], free: &[usize], tol: f64) -> bool {
    observed
        .iter()
        .zip(planned)
        .enumerate()
        .any(|(i, (o, p))| !free.contains(&i) && (o - p).abs() > tol)
}

/// A world being executed step by step, with the scene it scores against.
enum Session {
    Reach {
        scene: ReachScene,
        world: ReachWorld,
        obs: Vec<Vec<f64>>,
    },
    Pick {
        scene: PickScene,
        world: Box<PickWorld>,
        states: Vec<Vec<f64>>,
    },
    Block2d {
        scene: Block2dScene,
        world: Box<Block2dWorld>,
        obs: Vec<Vec<f64>>,
    },
}

const REACH_PAIRS: [(usize, usize); 3] = [(0, 3), (1, 4), (2, 5)];

impl Session {
    fn new(trial: &Trial) -> Result<Session, EnvError> {
        Ok(match &trial.scene {
            Scene::Reach(s) => {
                let world = ReachWorld::at(s.start);
                Session::Reach {
                    obs: vec![world.observe()],
                    scene: s.clone(),
                    world,
                }
            }
            Scene::Pick(s) => {
                s.check()?;
                let world = PickWorld::new(s);
                Session::Pick {
                    states: vec![world.observe()],
                    scene: s.clone(),
                    world: Box::new(world),
                }
            }
            Scene::Block2d(s) => {
                s.check()?;
                let world = Block2dWorld::new(s);
                Session::Block2d {
                    obs: vec![world.observe()],
                    scene: s.clone(),
                    world: Box::new(world),
                }
            }
        })
    }

    /// The current state as a plan row (velocities: the last displacement).
    fn observe(&self) -> Vec<f64> {
        match self {
            Session::Reach { world, .. } => world.observe(),
            Session::Pick { world, .. } => world.observe(),
            Session::Block2d { world, .. } => world.observe(),
        }
    }

    /// Step `t` with the controls of `plan`, as [`super::execute`] takes them.
    fn step(&mut self, plan: &[Vec<f64>], t: usize) -> Result<(), EnvError> {
        match self {
            Session::Reach { world, obs, .. } => {
                world.step(&ReachScene::control(plan, t))?;
                obs.push(world.observe());
            }
            Session::Pick { world, states, .. } => {
                world.step(&PickScene::control(plan, t))?;
                states.push(world.observe());
            }
            Session::Block2d { scene, world, obs } => {
                world.step(&scene.control(plan, t))?;
                obs.push(world.observe());
            }
        }
        Ok(())
    }

    /// The goals as they stand (pick: the mat may have moved).
    fn goals(&self) -> Option<Vec<crate::task::Goal>> {
        match self {
            Session::Pick { scene, .. } => Some(scene.goals()),
            _ => None,
        }
    }

    fn finish(self) -> Outcome {
        match self {
            Session::Reach { scene, obs, .. } => scene.score_rows(forward_rows(&obs, &REACH_PAIRS)),
            Session::Pick { scene, world, states } => {
                let ok = states.last().is_some_and(|s| scene.on_mat(&s[3..6]));
                Outcome::new(if ok { 1.0 } else { 0.0 }, states, world.collided)
            }
            Session::Block2d { scene, world, obs } => {
                let states = world.rows(&obs);
                let score = states.last().map_or(0.0, |s| scene.score(s));
                Outcome::new(score, states, world.collided)
            }
        }
    }
}

/// A disturbance's drawn parameters and when it fires.
struct Trigger {
    kind: Option<Disturbance>,
    /// Step it fires at (time-triggered ones).
    at: usize,
    /// Horizontal direction (unit) and size.
    dir: [f64; 3],
    size: f64,
    fired: bool,
    /// Where the block (pick) or the orange block (stacking) started.
    start: [f64; 2],
}

impl Trigger {
    fn draw(
        kind: Option<Disturbance>,
        trial: &Trial,
        plan: &Plan,
        rng: &mut ChaCha8Rng,
        session: &mut Session,
    ) -> Trigger {
        let mut t = Trigger {
            kind,
            at: usize::MAX,
            dir: [0.0; 3],
            size: 0.0,
            fired: false,
            start: match &trial.scene {
                Scene::Pick(s) => [s.block[0], s.block[1]],
                Scene::Block2d(s) => s.blocks.first().copied().unwrap_or([0.0; 2]),
                Scene::Reach(_) => [0.0; 2],
            },
        };
        let angle = |rng: &mut ChaCha8Rng| {
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            [a.cos(), a.sin(), 0.0]
        };
        let side = |rng: &mut ChaCha8Rng| if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        match kind {
            None => {}
            Some(Disturbance::Push) => {
                // A random direction on the sphere, at a step at least 3
                // before the next goal (no controller recovers at the goal's own step).
                let z: f64 = rng.random_range(-1.0..1.0);
                let [c, s, _] = angle(rng);
                let r = (1.0 - z * z).sqrt();
                t.dir = [r * c, r * s, z];
                t.size = rng.random_range(0.03..0.06);
                let goal_times: Vec<usize> = match &trial.scene {
                    Scene::Reach(s) => s.goal_times.clone(),
                    _ => vec![],
                };
                // Goal times increase: the next goal is the first not before s.
                let ok: Vec<usize> = (1..trial.problem.horizon - 1)
                    .filter(|&s| goal_times.iter().find(|&&g| g >= s).is_some_and(|&g| g >= s + 3))
                    .collect();
                t.at = ok.get(rng.random_range(0..ok.len().max(1))).copied().unwrap_or(1);
            }
            Some(Disturbance::Gain) => {
                if let Session::Reach { world, .. } = session {
                    world.gain_scale = 1.0 + 0.2 * side(rng);
                }
                t.fired = true;
            }
            Some(Disturbance::BlockShift) => {
                t.dir = angle(rng);
                t.size = rng.random_range(0.02..0.04);
                let first_switch = plan.switch_times.first().copied().unwrap_or(2).max(2);
                t.at = rng.random_range(1..first_switch);
            }
            Some(Disturbance::MatShift) => {
                t.dir = angle(rng);
                t.size = rng.random_range(0.03..0.05);
            }
            Some(Disturbance::NudgeOrange) => {
                t.dir = [side(rng), 0.0, 0.0];
                t.size = rng.random_range(0.02..0.04);
            }
            Some(Disturbance::PinkShift) => {
                t.dir = [side(rng), 0.0, 0.0];
                t.size = 0.03;
            }
        }
        t
    }

    /// Fires after the step that led to step `t` when its time or event
    /// has come; `true` when it fired now.
    fn fire(&mut self, t: usize, session: &mut Session, _rng: &mut ChaCha8Rng) -> bool {
        if self.fired {
            return false;
        }
        let (d, s) = (self.dir, self.size);
        let now = match (self.kind, &mut *session) {
            (Some(Disturbance::Push), Session::Reach { world, obs, .. }) if t == self.at => {
                for (i, p) in world.pos.iter_mut().enumerate() {
                    *p += s * d[i];
                }
                // The observation of step t is the pushed one.
                if let Some(last) = obs.last_mut() {
                    last[..3].copy_from_slice(&world.pos);
                }
                true
            }
            (Some(Disturbance::BlockShift), Session::Pick { world, states, .. }) if t == self.at => {
                world.displace_block(s * d[0], s * d[1]);
                if let Some(last) = states.last_mut() {
                    *last = world.observe();
                }
                true
            }
            (Some(Disturbance::MatShift), Session::Pick { world, scene, .. })
                if super::common::dist(&world.block()[..2], &self.start) >= 0.02 =>
            {
                scene.mat[0] += s * d[0];
                scene.mat[1] += s * d[1];
                true
            }
            (Some(Disturbance::NudgeOrange), Session::Block2d { world, obs, .. }) => {
                let b = world.block(0);
                let moved = (b[0] - self.start[0]).abs() >= 0.02;
                let resting = obs.len() >= 2 && {
                    let (a, z) = (&obs[obs.len() - 2], &obs[obs.len() - 1]);
                    (z[4] - a[4]).abs() < 2e-3 && (z[5] - a[5]).abs() < 2e-3
                };
                let now = moved && resting && !world.grasping();
                if now {
                    world.displace_block(0, s * d[0]);
                    if let Some(last) = obs.last_mut() {
                        *last = world.observe();
                    }
                }
                now
            }
            (Some(Disturbance::PinkShift), Session::Block2d { world, obs, .. }) if world.grasping() => {
                world.displace_block(1, s * d[0]);
                if let Some(last) = obs.last_mut() {
                    *last = world.observe();
                }
                true
            }
            _ => false,
        };
        self.fired |= now;
        now
    }
}

#[cfg(test)]
mod tests;
