//! Scripted experts of the 2-D block world: pick, push, and for
//! `block2d-stack` the combined push-then-pick expert (the paper's 4 modes:
//! move, push, move, carry) plus the pick-only and push-only experts that
//! show the stacking task needs both.
//!
//! The idealised training experts move in **one straight line at constant
//! velocity per mode** (the same gripper displacement at every step of a
//! mode, first and last included). The realistic ones (the default
//! [`ExpertStyle`]) follow the same lines with smooth time laws, durations
//! varied per demonstration, and the lagging controller (its displacement
//! per step saturated at the world's [`MAX_SPEED`]). Nominal phases:
//!
//! - pick (2 modes): 8 steps from the start straight onto the top of the
//!   block, the grasp switched on with the last of them (the weld is made
//!   at the end of that step, so the first carrying row already has
//!   `grasp = 1`); then 12 steps straight to the goal, carrying the block.
//! - push (2 modes): 9 steps from the start straight to the block's left
//!   side (touching it, 1 cm above the floor); then 11 steps straight
//!   right, pushing the block to its goal (it moves with the gripper from
//!   the first of them).
//!
//! The stacking experts (test task only) go through extra waypoints.
use rand_chacha::ChaCha8Rng;

use super::block2d::{Block2dKind, Block2dScene, Block2dWorld, BLOCK, GRIPPER, MAX_SPEED, OVERHANG};
use super::common::{waypoint_path, World};
use super::style::TRACKING_GAIN;
use super::{EnvError, ExpertStyle, Rollout};

/// Shortest phase of a realistic training demonstration (steps).
const MIN_PHASE: usize = 3;

/// Height of the gripper's bottom when sliding along the floor (m).
const FLOOR_GAP: f64 = 0.01;
/// Gap between the gripper and the block before a push (m): none, so that
/// the block moves with the gripper from the first pushing step.
const PUSH_GAP: f64 = 0.0;

struct Runner {
    world: Block2dWorld,
    obs: Vec<Vec<f64>>,
    switch_times: Vec<usize>,
    grasp: f64,
    /// Where the realistic expert's reference ended (its tracked gripper
    /// trails it).
    reference: [f64; 2],
}

impl Runner {
    fn new(scene: &Block2dScene) -> Runner {
        let world = Block2dWorld::new(scene);
        let obs = vec![world.observe()];
        Runner {
            world,
            obs,
            switch_times: vec![],
            grasp: 0.0,
            reference: scene.gripper,
        }
    }

    /// A realistic phase: a smooth leg from the last reference point to
    /// `to` in `steps` steps, tracked by the lagging controller.
    fn tracked(&mut self, to: [f64; 2], steps: usize, grasp_at_end: f64) -> Result<(), EnvError> {
        let path = waypoint_path(&[self.reference.to_vec(), to.to_vec()], steps, true);
        for (s, r) in path.iter().skip(1).enumerate() {
            let g = self.grip();
            let d = [0, 1].map(|i| (TRACKING_GAIN * (r[i] - g[i])).clamp(-MAX_SPEED, MAX_SPEED));
            let grasp = if s + 1 == steps { grasp_at_end } else { self.grasp };
            self.world.step(&[d[0], d[1], grasp])?;
            self.obs.push(self.world.observe());
        }
        self.reference = to;
        self.grasp = grasp_at_end;
        Ok(())
    }

    /// One training phase in the expert's style.
    fn phase(
        &mut self,
        style: &ExpertStyle,
        to: [f64; 2],
        steps: usize,
        grasp_at_end: f64,
    ) -> Result<(), EnvError> {
        if style.realistic {
            self.tracked(to, steps, grasp_at_end)
        } else {
            self.line(to, steps, grasp_at_end)
        }
    }

    fn grip(&self) -> [f64; 2] {
        let o = &self.obs[self.obs.len() - 1];
        [o[0], o[1]]
    }

    /// Move through `points` in `steps` steps (eased legs); the grasp signal
    /// is kept, and set to `grasp_at_end` with the last step.
    fn go(&mut self, points: &[[f64; 2]], steps: usize, grasp_at_end: f64) -> Result<(), EnvError> {
        let mut pts = vec![self.grip().to_vec()];
        pts.extend(points.iter().map(|p| p.to_vec()));
        let path = waypoint_path(&pts, steps, true);
        for (s, w) in path.windows(2).enumerate() {
            let g = if s + 1 == steps { grasp_at_end } else { self.grasp };
            self.world.step(&[w[1][0] - w[0][0], w[1][1] - w[0][1], g])?;
            self.obs.push(self.world.observe());
        }
        self.grasp = grasp_at_end;
        Ok(())
    }

    /// Move in a straight line to `to` in `steps` equal steps; the grasp
    /// signal is kept, and set to `grasp_at_end` with the last step.
    fn line(&mut self, to: [f64; 2], steps: usize, grasp_at_end: f64) -> Result<(), EnvError> {
        let from = self.grip();
        let n = steps.max(1) as f64;
        let d = [(to[0] - from[0]) / n, (to[1] - from[1]) / n];
        for s in 0..steps {
            let g = if s + 1 == steps { grasp_at_end } else { self.grasp };
            self.world.step(&[d[0], d[1], g])?;
            self.obs.push(self.world.observe());
        }
        self.grasp = grasp_at_end;
        Ok(())
    }

    fn mark(&mut self) {
        self.switch_times.push(self.obs.len() - 1);
    }

    fn finish(self) -> Rollout {
        Rollout {
            states: self.world.rows(&self.obs),
            switch_times: self.switch_times,
        }
    }
}

/// Gripper x that touches block `x` from its left.
fn push_x(block_x: f64) -> f64 {
    block_x - 0.5 * BLOCK - GRIPPER[0] - PUSH_GAP
}

/// The idealised expert of a scene's task (`Stack`: push then pick).
pub fn expert(scene: &Block2dScene, kind: Block2dKind) -> Result<Rollout, EnvError> {
    expert_with(scene, kind, &ExpertStyle::ideal(), &mut super::common::rng(0, 0))
}

/// The expert of a scene's task in a style ([`ExpertStyle`]; the stacking
/// expert, a test-task demonstration, is the same in every style).
pub fn expert_with(
    scene: &Block2dScene,
    kind: Block2dKind,
    style: &ExpertStyle,
    rng: &mut ChaCha8Rng,
) -> Result<Rollout, EnvError> {
    scene.check()?;
    match kind {
        Block2dKind::Pick => pick(scene, style, rng),
        Block2dKind::Push => push(scene, style, rng),
        Block2dKind::Stack => push_then_pick(scene),
    }
}

fn pick(scene: &Block2dScene, style: &ExpertStyle, rng: &mut ChaCha8Rng) -> Result<Rollout, EnvError> {
    let mut r = Runner::new(scene);
    let b = r.world.block(0);
    let g = scene.goal.unwrap_or(b);
    let d = style.durations(&[8, 12], MIN_PHASE, rng);
    r.phase(style, [b[0], BLOCK], d[0], 1.0)?;
    r.mark();
    r.phase(style, [g[0], g[1] + BLOCK], d[1], 1.0)?;
    Ok(r.finish())
}

fn push(scene: &Block2dScene, style: &ExpertStyle, rng: &mut ChaCha8Rng) -> Result<Rollout, EnvError> {
    let mut r = Runner::new(scene);
    let b = r.world.block(0);
    let g = scene.goal.unwrap_or(b);
    let d = style.durations(&[9, 11], MIN_PHASE, rng);
    r.phase(style, [push_x(b[0]), FLOOR_GAP], d[0], 0.0)?;
    r.mark();
    r.phase(
        style,
        [g[0] - (b[0] - push_x(b[0])) + PUSH_GAP, FLOOR_GAP],
        d[1],
        0.0,
    )?;
    Ok(r.finish())
}

/// Combined expert for `block2d-stack`: slide under the overhang, push the
/// orange block out, move on top of it, grasp, and carry it onto the pink one.
pub fn push_then_pick(scene: &Block2dScene) -> Result<Rollout, EnvError> {
    scene.check()?;
    let mut r = Runner::new(scene);
    let o = r.world.block(0);
    let s = r.grip();
    let clear = OVERHANG.0[0] + OVERHANG.1[0] + GRIPPER[0] + 0.03;
    r.go(&[[s[0], FLOOR_GAP], [push_x(o[0]), FLOOR_GAP]], 9, 0.0)?;
    r.mark();
    r.go(&[[clear, FLOOR_GAP]], 10, 0.0)?;
    r.mark();
    let o = r.world.block(0);
    r.go(
        &[[clear, BLOCK + 0.03], [o[0], BLOCK + 0.03], [o[0], BLOCK]],
        8,
        1.0,
    )?;
    r.mark();
    let p = r.world.block(1);
    let lift = p[1] + 2.0 * BLOCK + 0.05;
    r.go(
        &[[o[0], lift], [p[0], lift], [p[0], p[1] + 2.0 * BLOCK + 0.003]],
        12,
        1.0,
    )?;
    Ok(r.finish())
}

/// Pick-only expert on the stacking scene: straight to the top of the
/// orange block (through the overhang), grasp, carry onto the pink block.
pub fn pick_only(scene: &Block2dScene) -> Result<Rollout, EnvError> {
    scene.check()?;
    let mut r = Runner::new(scene);
    let (o, p) = (r.world.block(0), r.world.block(1));
    r.go(&[[o[0], BLOCK + 0.05], [o[0], BLOCK]], 19, 1.0)?;
    r.mark();
    let lift = p[1] + 2.0 * BLOCK + 0.05;
    r.go(
        &[[o[0], lift], [p[0], lift], [p[0], p[1] + 2.0 * BLOCK + 0.003]],
        20,
        1.0,
    )?;
    Ok(r.finish())
}

/// Push-only expert on the stacking scene: push the orange block along the
/// floor until it touches the pink one.
pub fn push_only(scene: &Block2dScene) -> Result<Rollout, EnvError> {
    scene.check()?;
    let mut r = Runner::new(scene);
    let (o, p) = (r.world.block(0), r.world.block(1));
    let s = r.grip();
    r.go(&[[s[0], FLOOR_GAP], [push_x(o[0]), FLOOR_GAP]], 9, 0.0)?;
    r.mark();
    let target = p[0] - BLOCK - PUSH_GAP;
    r.go(&[[push_x(target) + PUSH_GAP, FLOOR_GAP]], 30, 0.0)?;
    Ok(r.finish())
}
