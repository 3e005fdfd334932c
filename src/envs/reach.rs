//! `reach` / `multireach`: a FetchReach-like 3-D gripper.
//!
//! Features (`k = 6`): `0..3` gripper position (m), `3..6` gripper velocity
//! as displacement per step (m/step, forward in trajectories: `v_t = p_{t+1} - p_t`).
//! `dt = 0.04` s.
//!
//! Control: `a ∈ [-1, 1]^3` asks for a displacement of `0.05 a` m in one step.
//!
//! # Lag model
//!
//! The gripper does not jump to the commanded displacement. Its displacement
//! `δ` follows a first-order lag with steady-state gain `κ = 0.66` and
//! momentum `λ = 0.3`:
//!
//! `δ_{t+1} = λ δ_t + (1 - λ) κ 0.05 a_t`,  `p_{t+1} = p_t + δ_{t+1}`.
//!
//! A sustained full command thus moves the gripper 3.3 cm per step and half a
//! command 1.65 cm (as measured on FetchReach); from rest, a full command
//! moves it 2.3 cm in the first step. The plan executor is a velocity
//! controller that inverts only the steady-state gain
//! (`a = v / (0.05 κ)`, clipped), so transients leave errors of about
//! `λ / (1 - λ)` times each velocity change: executing a plan is not exact.
//! The scripted expert is a closed-loop (deadbeat) controller that knows the
//! lag and moves at constant velocity.
use crate::task::Goal;
use crate::task::{PlanningProblem, Search, PROBLEM_FORMAT};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::common::{check_control, check_rows, dist, forward_rows, rng, waypoint_path, World};
use super::{EnvError, ExpertStyle, Outcome};

/// Nominal start of the gripper (m).
pub const START: [f64; 3] = [1.342, 0.749, 0.535];
/// Step duration (s).
pub const DT: f64 = 0.04;
/// Displacement asked for by a full command (m).
pub const MAX_STEP: f64 = 0.05;
/// Steady-state gain of the lag.
pub const GAIN: f64 = 0.66;
/// Momentum of the lag.
pub const MOMENTUM: f64 = 0.3;
/// Goals are `start + U(-GOAL_RANGE, GOAL_RANGE)^3` (m).
pub const GOAL_RANGE: f64 = 0.15;
/// Success radius (m).
pub const TOLERANCE: f64 = 0.05;
/// Steps per goal (`T = 20` for one goal).
pub const STEPS_PER_GOAL: usize = 20;

/// Feature names of the reach world.
pub fn feature_names() -> Vec<String> {
    ["grip_x", "grip_y", "grip_z", "grip_vx", "grip_vy", "grip_vz"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

const PAIRS: [(usize, usize); 3] = [(0, 3), (1, 4), (2, 5)];

/// A reach scene: start, goals and the step at which each is due.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachScene {
    /// Gripper start (m).
    pub start: [f64; 3],
    /// Goals (m).
    pub goals: Vec<[f64; 3]>,
    /// Step at which each goal is due (`20 (i + 1) - 1`).
    pub goal_times: Vec<usize>,
    /// Number of steps `T = 20 N`.
    pub horizon: usize,
}

impl ReachScene {
    /// Draw a scene with `n_goals` goals from `seed` (and a stream number).
    pub fn sample(seed: u64, stream: u64, n_goals: usize) -> Result<ReachScene, EnvError> {
        if n_goals == 0 {
            return Err(EnvError::InvalidArgument(
                "multireach needs at least one goal".into(),
            ));
        }
        let mut r = rng(seed, stream);
        let mut start = START;
        for s in &mut start {
            *s += r.random_range(-0.01..0.01);
        }
        let goals = (0..n_goals)
            .map(|_| {
                let mut g = start;
                for x in &mut g {
                    *x += r.random_range(-GOAL_RANGE..GOAL_RANGE);
                }
                g
            })
            .collect();
        Ok(ReachScene {
            start,
            goals,
            goal_times: (0..n_goals).map(|i| STEPS_PER_GOAL * (i + 1) - 1).collect(),
            horizon: STEPS_PER_GOAL * n_goals,
        })
    }

    /// The initial state (at rest).
    pub fn initial(&self) -> Vec<f64> {
        vec![self.start[0], self.start[1], self.start[2], 0.0, 0.0, 0.0]
    }

    /// Goal constraints: gripper position at each goal's step.
    pub fn goals(&self) -> Vec<Goal> {
        self.goals
            .iter()
            .zip(&self.goal_times)
            .map(|(g, &t)| Goal::Point {
                t: t as i64,
                features: vec![0, 1, 2],
                value: g.to_vec(),
            })
            .collect()
    }

    /// The planning problem (one mode over the whole horizon).
    pub fn problem(&self) -> PlanningProblem {
        PlanningProblem {
            free_initial: Vec::new(),
            format: PROBLEM_FORMAT.to_string(),
            horizon: self.horizon,
            initial: self.initial(),
            goals: self.goals(),
            obstacles: vec![],
            search: Search::Sequence { sequence: vec![0] },
            cost: None,
            warm_start: None,
            features: None,
            lift: None,
        }
    }

    /// The scripted expert: closed-loop constant velocity to each goal in
    /// turn, run in the world. Returns the trajectory rows.
    pub fn expert(&self) -> Vec<Vec<f64>> {
        let mut w = ReachWorld::at(self.start);
        let mut obs = vec![w.observe()];
        let mut next = 0;
        for t in 0..self.horizon.saturating_sub(1) {
            while next < self.goal_times.len() && self.goal_times[next] <= t {
                next += 1;
            }
            let a = match (self.goals.get(next), self.goal_times.get(next)) {
                (Some(g), Some(&due)) => w.deadbeat(g, due - t),
                _ => w.deadbeat(&w.pos.clone(), 1),
            };
            // Deadbeat commands are clipped to range, so stepping cannot fail.
            let _ = w.step(&a);
            obs.push(w.observe());
        }
        forward_rows(&obs, &PAIRS)
    }

    /// The expert in a style ([`ExpertStyle`]). Realistic: for each goal, a
    /// smooth reference from the previous goal (or the start) to it, its
    /// travel time (nominally 80 % of the interval, then holding at the
    /// goal) drawn from `rng`, tracked by the lagging controller and each
    /// tracked point reached by the command that makes it the next
    /// position. Idealised: [`ReachScene::expert`].
    pub fn expert_with(&self, style: &ExpertStyle, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
        if !style.realistic {
            return self.expert();
        }
        let mut reference = vec![self.start.to_vec()];
        let mut from = self.start.to_vec();
        let mut t0 = 0;
        for (g, &due) in self.goals.iter().zip(&self.goal_times) {
            let interval = due.saturating_sub(t0);
            let travel = (interval * 4).div_ceil(5);
            let d = style.durations(&[travel, interval - travel], 1, rng);
            reference.extend(
                waypoint_path(&[from.clone(), g.to_vec()], d[0], true)
                    .into_iter()
                    .skip(1),
            );
            reference.extend(std::iter::repeat_n(g.to_vec(), d[1]));
            from = g.to_vec();
            t0 = due;
        }
        reference.resize(self.horizon, from);
        let mut w = ReachWorld::at(self.start);
        let mut obs = vec![w.observe()];
        for c in style.track(&reference).iter().skip(1) {
            let a = w.deadbeat(&[c[0], c[1], c[2]], 1);
            // Deadbeat commands are clipped to range, so stepping cannot fail.
            let _ = w.step(&a);
            obs.push(w.observe());
        }
        forward_rows(&obs, &PAIRS)
    }

    /// Execute a planned trajectory: its velocities `v_t` drive a velocity
    /// controller (`a_t = clip(v_t / (0.05 κ))`); score the fraction of goals
    /// within 5 cm at their steps.
    pub fn execute(&self, plan: &[Vec<f64>]) -> Result<Outcome, EnvError> {
        check_rows(plan, self.horizon, 6)?;
        let mut w = ReachWorld::at(self.start);
        let mut obs = vec![w.observe()];
        for t in 0..self.horizon.saturating_sub(1) {
            w.step(&Self::control(plan, t))?;
            obs.push(w.observe());
        }
        Ok(self.score_rows(forward_rows(&obs, &PAIRS)))
    }

    /// The control of step `t`: row `t`'s velocity as the velocity
    /// controller's command (the nominal gain, clipped to `[-1, 1]`).
    pub fn control(plan: &[Vec<f64>], t: usize) -> [f64; 3] {
        std::array::from_fn(|i| (plan[t][3 + i] / (MAX_STEP * GAIN)).clamp(-1.0, 1.0))
    }

    /// The outcome of an executed trajectory (`horizon` rows, forward
    /// velocities): the fraction of goals within [`TOLERANCE`] at their times.
    pub fn score_rows(&self, states: Vec<Vec<f64>>) -> Outcome {
        let reached = self
            .goals
            .iter()
            .zip(&self.goal_times)
            .filter(|(g, &t)| states.get(t).is_some_and(|s| dist(&s[..3], &g[..]) < TOLERANCE))
            .count();
        Outcome::new(reached as f64 / self.goals.len().max(1) as f64, states, false)
    }
}

/// The reach world: a gripper with the documented lag.
#[derive(Debug, Clone, PartialEq)]
pub struct ReachWorld {
    /// Gripper position (m).
    pub pos: [f64; 3],
    /// Displacement of the last step (m).
    pub disp: [f64; 3],
    /// Factor on the controller gain ([`GAIN`]): 1 as the demonstrations
    /// were made; the `gain` disturbance sets it 20 % off.
    pub gain_scale: f64,
}

impl ReachWorld {
    /// A world with the gripper at rest at `pos`.
    pub fn at(pos: [f64; 3]) -> ReachWorld {
        ReachWorld {
            pos,
            disp: [0.0; 3],
            gain_scale: 1.0,
        }
    }

    /// The command that makes the next displacement `(goal - pos) / steps`
    /// given the lag (clipped to `[-1, 1]`).
    pub fn deadbeat(&self, goal: &[f64; 3], steps: usize) -> Vec<f64> {
        let n = steps.max(1) as f64;
        (0..3)
            .map(|i| {
                let want = (goal[i] - self.pos[i]) / n;
                ((want - MOMENTUM * self.disp[i]) / ((1.0 - MOMENTUM) * GAIN * MAX_STEP)).clamp(-1.0, 1.0)
            })
            .collect()
    }
}

impl World for ReachWorld {
    fn feature_names(&self) -> Vec<String> {
        feature_names()
    }
    fn dt(&self) -> f64 {
        DT
    }
    fn control_bounds(&self) -> Vec<(f64, f64)> {
        vec![(-1.0, 1.0); 3]
    }
    fn observe(&self) -> Vec<f64> {
        let (p, d) = (self.pos, self.disp);
        vec![p[0], p[1], p[2], d[0], d[1], d[2]]
    }
    fn reset(&mut self, seed: u64) {
        let mut r = rng(seed, 0);
        let mut p = START;
        for x in &mut p {
            *x += r.random_range(-0.01..0.01);
        }
        *self = ReachWorld::at(p);
    }
    fn step(&mut self, control: &[f64]) -> Result<(), EnvError> {
        check_control(control, &self.control_bounds())?;
        for (i, &a) in control.iter().enumerate() {
            self.disp[i] = MOMENTUM * self.disp[i] + (1.0 - MOMENTUM) * GAIN * self.gain_scale * MAX_STEP * a;
            self.pos[i] += self.disp[i];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_matches_fetchreach_measurements() {
        let mut w = ReachWorld::at(START);
        for _ in 0..30 {
            w.step(&[1.0, 0.5, 0.0]).unwrap();
        }
        assert!((w.disp[0] - 0.033).abs() < 1e-3);
        assert!((w.disp[1] - 0.0165).abs() < 1e-3);
        let mut w = ReachWorld::at(START);
        w.step(&[1.0, 0.0, 0.0]).unwrap();
        assert!(w.disp[0] < 0.03, "first step from rest lags");
    }

    #[test]
    fn expert_reaches_at_constant_velocity() {
        let s = ReachScene::sample(3, 0, 1).unwrap();
        let rows = s.expert();
        assert_eq!(rows.len(), 20);
        assert!(dist(&rows[19][..3], &s.goals[0]) < 1e-9);
        for t in 1..19 {
            assert!(dist(&rows[t][3..], &rows[0][3..]) < 1e-9);
        }
    }

    #[test]
    fn nan_and_out_of_range_controls_are_rejected() {
        let mut w = ReachWorld::at(START);
        assert!(w.step(&[f64::NAN, 0.0, 0.0]).is_err());
        assert!(w.step(&[0.0, 1.5, 0.0]).is_err());
        assert_eq!(w.pos, START);
    }
}
