//! `pick` / `pick-obstacle`: 3-D pick and place with rapier3d.
//!
//! A table (top at `z = 0`), a 4 cm block (dynamic, gravity `-z`), a
//! free-floating parallel-jaw gripper (a kinematic body: a palm and two
//! finger plates that slide along `y`), a goal mat (a 2 cm-wide square on
//! the right side, `x > 0`) and, in `pick-obstacle`, an obstacle box (a
//! fixed collider) midway between the block and the mat.
//!
//! Features (`k = 7`): `0..3` gripper grasp centre xyz (between the finger
//! tips), `3..6` block centre xyz, `6` finger opening (m, `0..=0.12`).
//! `T = 50`, `dt = 0.1` s (4 physics substeps).
//!
//! Control (position controller): `[x, y, z, opening]`, the gripper's target
//! for the end of the step, reached by linear interpolation over the
//! substeps.
//!
//! # Grasp model
//!
//! A **fixed joint**. The fingers are real colliders (they push the block
//! when they hit it) and stop on the block's faces (the opening never goes
//! below the block width while the block is between them). When the
//! commanded opening is at most [`GRASP_WIDTH`] and the block's centre is
//! within 1.5 cm of the grasp centre, a fixed joint between gripper and
//! block is created (contacts between them disabled), keeping the block's
//! offset. When the commanded opening exceeds [`GRASP_WIDTH`] the joint is
//! removed after the step's first substep (the fingers let go as they
//! start to open: until then the block moves, or stops, with the gripper,
//! so a block carried at speed is not flung) and the block falls under
//! gravity.
//!
//! The block is let settle on the table for [`SETTLE_SUBSTEPS`] substeps
//! before step 0 (it sinks about 0.07 mm into its contact), so every
//! trajectory starts with everything at rest.
//!
//! The kinematic gripper would pass through the obstacle, so the gripper's
//! boxes are checked against it after every substep: any overlap marks the
//! run as collided (score 0). The carried block collides with it physically.
use crate::task::Goal;
use crate::task::{Obstacle, PlanningProblem, Search, PROBLEM_FORMAT};
use rand::Rng;
use rapier3d::prelude::*;

use super::common::{check_control, check_rows, rng, World};
use super::{EnvError, Outcome};

/// Step duration (s).
pub const DT: f64 = 0.1;
/// Physics substeps per step.
pub const SUBSTEPS: usize = 4;
/// Friction coefficient of the table (the smaller of the two coefficients
/// is used): a smooth table, so that the block slides along it in the grasp
/// and lies still where it is let go.
pub const TABLE_FRICTION: f64 = 0.05;
/// Physics substeps run before step 0 to let the block come to rest (1 s).
pub const SETTLE_SUBSTEPS: usize = 40;
/// Number of steps of a trial.
pub const HORIZON: usize = 50;
/// Half side of the block (m).
pub const BLOCK_HALF: f64 = 0.02;
/// Maximal finger opening (m). Wide enough (4 cm of clearance on each side
/// of the 4 cm block) that fingers coming down on a straight slanted line
/// from the start pass beside the block, never onto it.
pub const MAX_OPENING: f64 = 0.12;
/// A commanded opening at or below this closes the grasp (m).
pub const GRASP_WIDTH: f64 = 0.045;
/// Half side of the goal mat (a 2 cm-wide square).
pub const MAT_HALF: f64 = 0.01;
/// Half extents of the obstacle box (m).
pub const OBSTACLE_HALF: [f64; 3] = [0.03, 0.05, 0.07];
/// Gripper boxes relative to the grasp centre: finger `x`, `z` half
/// extents and thickness; palm centre height and half height.
const FINGER: [f64; 3] = [0.012, 0.005, 0.018];
const PALM_Z: f64 = 0.03;
const PALM_HALF_Z: f64 = 0.006;
/// Half width (`y`) of the palm: it spans the fingers at full opening.
const PALM_HALF_Y: f64 = 0.5 * MAX_OPENING + 2.0 * FINGER[1];
/// How much the obstacle is grown for the gripper point and the block
/// point in the planning problem's collision constraints (m).
pub const GRIPPER_INFLATION: [f64; 3] = [0.02, 0.08, 0.045];
/// See [`GRIPPER_INFLATION`].
pub const BLOCK_INFLATION: [f64; 3] = [0.03, 0.03, 0.03];
const BOUNDS: [(f64, f64); 4] = [(-0.6, 0.6), (-0.6, 0.6), (-0.05, 0.6), (0.0, MAX_OPENING)];

/// Feature names of the pick world.
pub fn feature_names() -> Vec<String> {
    [
        "grip_x", "grip_y", "grip_z", "block_x", "block_y", "block_z", "opening",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// A pick scene.
#[derive(Debug, Clone, PartialEq)]
pub struct PickScene {
    /// Gripper start (grasp centre, m); fingers open.
    pub start: [f64; 3],
    /// Block centre at rest on the table.
    pub block: [f64; 3],
    /// Mat centre (on the table; the block's goal).
    pub mat: [f64; 3],
    /// Obstacle box centre (pick-obstacle only).
    pub obstacle: Option<[f64; 3]>,
}

impl PickScene {
    /// Draw a scene. Block `x ∈ [-0.3, -0.15]`, mat `x ∈ [0.15, 0.3]`, both
    /// `y ∈ [-0.15, 0.15]`; the obstacle sits at their midpoint.
    pub fn sample(seed: u64, stream: u64, obstacle: bool) -> PickScene {
        let mut r = rng(seed, stream);
        let start = [
            r.random_range(-0.05..0.05),
            r.random_range(-0.05..0.05),
            r.random_range(0.25..0.3),
        ];
        let block = [
            r.random_range(-0.3..-0.15),
            r.random_range(-0.15..0.15),
            BLOCK_HALF,
        ];
        let mat = [r.random_range(0.15..0.3), r.random_range(-0.15..0.15), BLOCK_HALF];
        let obstacle = obstacle.then(|| {
            [
                0.5 * (block[0] + mat[0]),
                0.5 * (block[1] + mat[1]),
                OBSTACLE_HALF[2],
            ]
        });
        PickScene {
            start,
            block,
            mat,
            obstacle,
        }
    }

    /// The initial state.
    pub fn initial(&self) -> Vec<f64> {
        let (s, b) = (self.start, self.block);
        vec![s[0], s[1], s[2], b[0], b[1], b[2], MAX_OPENING]
    }

    /// Goal constraints: block on the mat (its `x, y` at the mat centre; its
    /// height is the table's, where physics rests it) and gripper back at the
    /// start, both at the last step.
    pub fn goals(&self) -> Vec<Goal> {
        vec![
            Goal::Point {
                t: -1,
                features: vec![3, 4],
                value: self.mat[..2].to_vec(),
            },
            Goal::Point {
                t: -1,
                features: vec![0, 1, 2],
                value: self.start.to_vec(),
            },
        ]
    }

    /// Obstacles as collision constraints on the gripper point and the block
    /// point, the box grown by each one's size.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        let Some(c) = self.obstacle else {
            return vec![];
        };
        let grown = |inf: [f64; 3]| (0..3).map(|i| OBSTACLE_HALF[i] + inf[i]).collect();
        vec![
            Obstacle::cuboid(vec![0, 1, 2], c.to_vec(), grown(GRIPPER_INFLATION)),
            Obstacle::cuboid(vec![3, 4, 5], c.to_vec(), grown(BLOCK_INFLATION)),
        ]
    }

    /// The planning problem: breadth-first search over the model's modes
    /// up to depth 5 (the five training modes; the search finds their order).
    pub fn problem(&self) -> PlanningProblem {
        PlanningProblem {
            free_initial: Vec::new(),
            format: PROBLEM_FORMAT.to_string(),
            horizon: HORIZON,
            initial: self.initial(),
            goals: self.goals(),
            obstacles: self.obstacles(),
            search: Search::Bfs { max_depth: 5 },
            cost: None,
            warm_start: None,
            features: None,
            lift: None,
        }
    }

    /// Check that every coordinate of the scene is finite.
    pub fn check(&self) -> Result<(), EnvError> {
        let all = self.start.iter().chain(&self.block).chain(&self.mat);
        if all.chain(self.obstacle.iter().flatten()).all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(EnvError::InvalidArgument(
                "pick scene has a non-finite coordinate".into(),
            ))
        }
    }

    /// Whether the block centre is inside the mat square and resting on the table.
    pub fn on_mat(&self, block: &[f64]) -> bool {
        block.len() >= 3
            && (block[0] - self.mat[0]).abs() <= MAT_HALF
            && (block[1] - self.mat[1]).abs() <= MAT_HALF
            && block[2] < BLOCK_HALF + 0.01
    }

    /// The control of step `t` (the position controller's target): row
    /// `t + 1`'s gripper position and opening, clamped to the workspace and
    /// the finger range.
    pub fn control(plan: &[Vec<f64>], t: usize) -> [f64; 4] {
        let row = &plan[t + 1];
        let c = [row[0], row[1], row[2], row[6]];
        std::array::from_fn(|i| c[i].clamp(BOUNDS[i].0, BOUNDS[i].1))
    }

    /// Execute a plan as a position controller: step `t` targets the plan's
    /// gripper position and opening of row `t + 1` (clamped to the workspace
    /// and the finger range). Score 1 when the block
    /// ends inside the mat (and the gripper never hit the obstacle).
    pub fn execute(&self, plan: &[Vec<f64>]) -> Result<Outcome, EnvError> {
        self.check()?;
        check_rows(plan, HORIZON, 7)?;
        let mut w = PickWorld::new(self);
        let mut states = vec![w.observe()];
        for t in 0..HORIZON - 1 {
            w.step(&Self::control(plan, t))?;
            states.push(w.observe());
        }
        let ok = states.last().is_some_and(|s| self.on_mat(&s[3..6]));
        Ok(Outcome::new(if ok { 1.0 } else { 0.0 }, states, w.collided))
    }
}

/// The pick world.
pub struct PickWorld {
    phys: PhysicsWorld,
    gripper: RigidBodyHandle,
    fingers: [ColliderHandle; 2],
    block: RigidBodyHandle,
    joint: Option<ImpulseJointHandle>,
    grip: [f64; 3],
    opening: f64,
    obstacle: Option<[f64; 3]>,
    has_obstacle: bool,
    /// Whether the gripper has overlapped the obstacle.
    pub collided: bool,
}

fn v3(p: [f64; 3]) -> Vector {
    Vector::new(p[0] as f32, p[1] as f32, p[2] as f32)
}

impl PickWorld {
    /// Build the world of a scene.
    pub fn new(scene: &PickScene) -> PickWorld {
        let mut phys = PhysicsWorld::new();
        phys.gravity = Vector::new(0.0, 0.0, -9.81);
        phys.integration_parameters.dt = (DT / SUBSTEPS as f64) as f32;
        phys.integration_parameters.length_unit = 0.1;
        phys.integration_parameters.normalized_prediction_distance = 0.1;
        phys.insert(
            RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.05)),
            ColliderBuilder::cuboid(0.6, 0.6, 0.05)
                .friction(TABLE_FRICTION as f32)
                .friction_combine_rule(CoefficientCombineRule::Min),
        );
        let (block, _) = phys.insert(
            RigidBodyBuilder::dynamic()
                .translation(v3(scene.block))
                .can_sleep(false),
            ColliderBuilder::cuboid(BLOCK_HALF as f32, BLOCK_HALF as f32, BLOCK_HALF as f32)
                .density(500.0)
                .friction(0.8),
        );
        let (gripper, _) = phys.insert(
            RigidBodyBuilder::kinematic_position_based().translation(v3(scene.start)),
            ColliderBuilder::cuboid(FINGER[0] as f32, PALM_HALF_Y as f32, PALM_HALF_Z as f32)
                .translation(Vector::new(0.0, 0.0, PALM_Z as f32)),
        );
        let mut finger = |side: f64| {
            phys.insert_collider(
                ColliderBuilder::cuboid(FINGER[0] as f32, FINGER[1] as f32, FINGER[2] as f32)
                    .translation(Vector::new(0.0, finger_y(MAX_OPENING, side), 0.0))
                    .friction(0.8),
                Some(gripper),
            )
        };
        let fingers = [finger(-1.0), finger(1.0)];
        if let Some(c) = scene.obstacle {
            phys.insert(
                RigidBodyBuilder::fixed().translation(v3(c)),
                ColliderBuilder::cuboid(
                    OBSTACLE_HALF[0] as f32,
                    OBSTACLE_HALF[1] as f32,
                    OBSTACLE_HALF[2] as f32,
                ),
            );
        }
        for _ in 0..SETTLE_SUBSTEPS {
            phys.step();
        }
        PickWorld {
            phys,
            gripper,
            fingers,
            block,
            joint: None,
            grip: scene.start,
            opening: MAX_OPENING,
            obstacle: scene.obstacle,
            has_obstacle: scene.obstacle.is_some(),
            collided: false,
        }
    }

    /// Block centre.
    pub fn block(&self) -> [f64; 3] {
        let t = self.phys.bodies[self.block].translation();
        [t.x as f64, t.y as f64, t.z as f64]
    }

    /// Move the block by `(dx, dy)` on the table, at rest (a disturbance).
    pub fn displace_block(&mut self, dx: f64, dy: f64) {
        let b = self.block();
        if let Some(body) = self.phys.bodies.get_mut(self.block) {
            body.set_translation(v3([b[0] + dx, b[1] + dy, b[2]]), true);
            body.set_linvel(Vector::ZERO, true);
        }
    }

    /// Whether the block is held by the fixed joint.
    pub fn grasping(&self) -> bool {
        self.joint.is_some()
    }

    fn offset(&self) -> [f64; 3] {
        let b = self.block();
        [b[0] - self.grip[0], b[1] - self.grip[1], b[2] - self.grip[2]]
    }

    fn block_between_fingers(&self) -> bool {
        let d = self.offset();
        d[0].abs() <= FINGER[0] + BLOCK_HALF
            && d[2].abs() <= FINGER[2] + BLOCK_HALF
            && d[1].abs() < 0.5 * self.opening
    }

    fn hits_obstacle(&self) -> bool {
        let Some(c) = self.obstacle else {
            return false;
        };
        let g = self.grip;
        let half_y = PALM_HALF_Y.max(0.5 * self.opening + 2.0 * FINGER[1]);
        let lo = [g[0] - FINGER[0], g[1] - half_y, g[2] - FINGER[2]];
        let hi = [g[0] + FINGER[0], g[1] + half_y, g[2] + PALM_Z + PALM_HALF_Z];
        (0..3).all(|i| lo[i] < c[i] + OBSTACLE_HALF[i] && hi[i] > c[i] - OBSTACLE_HALF[i])
    }
}

fn finger_y(opening: f64, side: f64) -> f32 {
    (side * (0.5 * opening + FINGER[1])) as f32
}

impl World for PickWorld {
    fn feature_names(&self) -> Vec<String> {
        feature_names()
    }
    fn dt(&self) -> f64 {
        DT
    }
    fn control_bounds(&self) -> Vec<(f64, f64)> {
        BOUNDS.to_vec()
    }
    fn observe(&self) -> Vec<f64> {
        let (g, b) = (self.grip, self.block());
        vec![g[0], g[1], g[2], b[0], b[1], b[2], self.opening]
    }
    fn reset(&mut self, seed: u64) {
        *self = PickWorld::new(&PickScene::sample(seed, 0, self.has_obstacle));
    }
    fn step(&mut self, control: &[f64]) -> Result<(), EnvError> {
        check_control(control, &BOUNDS)?;
        let target = [control[0], control[1], control[2]];
        let cmd = control[3];
        let release = cmd > GRASP_WIDTH;
        let (from, open_from) = (self.grip, self.opening);
        for s in 1..=SUBSTEPS {
            let f = s as f64 / SUBSTEPS as f64;
            self.grip = [0, 1, 2].map(|i| from[i] + f * (target[i] - from[i]));
            let mut open = open_from + f * (cmd - open_from);
            if self.joint.is_some() || self.block_between_fingers() {
                open = open.max(2.0 * BLOCK_HALF);
            }
            let moved = open != self.opening;
            self.opening = open;
            for (k, side) in [(0, -1.0), (1, 1.0)].into_iter().filter(|_| moved) {
                if let Some(c) = self.phys.colliders.get_mut(self.fingers[k]) {
                    c.set_translation_wrt_parent(Vector::new(0.0, finger_y(open, side), 0.0));
                }
            }
            if let Some(b) = self.phys.bodies.get_mut(self.gripper) {
                b.set_next_kinematic_translation(v3(self.grip));
            }
            self.phys.step();
            if release && s == 1 {
                if let Some(j) = self.joint.take() {
                    self.phys.impulse_joints.remove(j, true);
                }
            }
            self.collided |= self.hits_obstacle();
        }
        if self.joint.is_none() && cmd <= GRASP_WIDTH {
            let d = self.offset();
            if d.iter().all(|x| x.abs() <= 0.015) {
                let joint = FixedJointBuilder::new()
                    .local_anchor1(v3(d))
                    .local_anchor2(Vector::ZERO)
                    .contacts_enabled(false);
                self.joint = Some(
                    self.phys
                        .impulse_joints
                        .insert(self.gripper, self.block, joint, true),
                );
            }
        }
        Ok(())
    }
}
