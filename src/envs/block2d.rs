//! `block2d-pick`, `block2d-push`, `block2d-stack`: the paper's 2-D block
//! world, a vertical plane with gravity (`-y`) and a floor at `y = 0`,
//! simulated with rapier2d.
//!
//! Bodies: a kinematic gripper (a 6 cm × 10 cm paddle), 10 cm square blocks
//! (dynamic, rotations locked, friction 0.6), a fixed floor and, in
//! `block2d-stack`, a fixed overhang over the orange block.
//!
//! Positions are the **bottom centres** of the gripper and blocks (a block
//! resting on the floor has `y = 0`; a block on another has `y` larger by
//! [`BLOCK`]). Velocities are displacements per step (forward in
//! trajectories). Features:
//!
//! - one block (`k = 10`): `0 grip_x, 1 grip_y, 2 grip_vx, 3 grip_vy,
//!   4 block_x, 5 block_y, 6 block_vx, 7 block_vy, 8 grasp, 9 one`;
//! - two blocks (`k = 14`): `0..4` gripper, `4..8` orange block
//!   (`orange_x, orange_y, orange_vx, orange_vy`), `8..12` pink block,
//!   `12 grasp`, `13 one`.
//!
//! The paper's nine features plus `one`, which is 1 in every state
//! ([`crate::task::features::CONSTANT_FEATURE`]): learned rows are homogeneous, and
//! without a constant they cannot hold the contact offsets of pushing and
//! carrying.
//!
//! `T = 21` (training), `T = 40` (stack); `dt = 0.1` s, 3 substeps of 2
//! solver iterations each (enough for these slow contacts, and fast).
//!
//! Control: `[vx, vy, g]`: move the gripper by `(vx, vy)` during the step
//! (`|v| ≤ 0.3` m per step), then set the grasp signal `g ∈ [0, 1]`
//! (`g ≥ 0.5` is on). A signal that is on when the step starts with the
//! gripper already on a block closes first, and the block moves with the
//! gripper during that step.
//!
//! # Grasp model
//!
//! A **rigid, self-centring grasp**: when the signal is on and a block's
//! top touches the gripper's bottom (within 1.5 cm vertically, 3 cm
//! horizontally), the nearest such block is centred under the gripper and
//! from then on moves with it exactly (it becomes kinematic: it pushes the
//! other block, nothing pushes it); when the signal goes off it becomes
//! dynamic again and falls. The `grasp` feature is 1 while a block is
//! held. Pushing is plain contact. The kinematic gripper, and a held block,
//! would pass through the overhang and the floor, so any overlap of either
//! with the overhang, or of a held block with the floor, marks the run as
//! collided (score 0); a block that is not held collides physically.
use crate::task::Goal;
use crate::task::{Obstacle, PlanningProblem, Search, PROBLEM_FORMAT};
use rand::Rng;
use rapier2d::prelude::*;

use super::common::{check_control, check_rows, dist, forward_rows, rng, World};
use super::{EnvError, Outcome};

/// Step duration (s).
pub const DT: f64 = 0.1;
/// Physics substeps per step.
pub const SUBSTEPS: usize = 3;
/// Physics substeps run before step 0 to let the blocks come to rest (0.5 s).
pub const SETTLE_SUBSTEPS: usize = 15;
/// Block side (m).
pub const BLOCK: f64 = 0.1;
/// Gripper half width and height (m).
pub const GRIPPER: [f64; 2] = [0.03, 0.1];
/// Largest gripper displacement per step (m).
pub const MAX_SPEED: f64 = 0.3;
/// Horizon of the training tasks.
pub const HORIZON: usize = 21;
/// Horizon of the stacking task.
pub const STACK_HORIZON: usize = 40;
/// Success tolerance (m).
pub const TOLERANCE: f64 = 0.05;
/// Overhang box of the stacking task: centre and half extents (m).
pub const OVERHANG: ([f64; 2], [f64; 2]) = ([0.4, 0.2], [0.2, 0.06]);
/// How far below the floor a held block may go before the run counts as
/// collided (m): contact softness, not a collision.
const HELD_FLOOR_SLACK: f64 = 0.005;
/// Safety margin added to the grown obstacle boxes of the problem (m).
pub const MARGIN: f64 = 0.005;
/// Half width of the column above a block that what is put on it (the
/// gripper, a carried block) comes down through in the last
/// [`PLACE_HEIGHT`] above its top (m).
pub const PLACE_COLUMN: f64 = 0.01;
/// How far above a block's top what is put on it comes down vertically
/// (m): a block carried across another's corner a few millimetres above
/// it still pushes it (contacts are predicted 10 cm ahead).
pub const PLACE_HEIGHT: f64 = 0.02;
/// How far the gripper may come into a block's box in the problem (m):
/// the gripper touches the block it pushes or grasps, and a learned
/// contact offset holds only to the demonstrations' noise (1 mm), so a
/// contact planned a fraction of a millimetre deep is a contact, not a
/// collision.
pub const CONTACT: f64 = 0.002;

/// Which task the scene is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block2dKind {
    /// Pick one block and carry it to a goal.
    Pick,
    /// Push one block along the floor to a goal.
    Push,
    /// Put the orange block on the pink one (overhang over the orange one).
    Stack,
}

/// Feature names with one or two blocks.
pub fn feature_names(blocks: usize) -> Vec<String> {
    let mut f: Vec<String> = ["grip_x", "grip_y", "grip_vx", "grip_vy"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let names: &[&str] = if blocks >= 2 {
        &["orange", "pink"]
    } else {
        &["block"]
    };
    for n in names {
        for s in ["x", "y", "vx", "vy"] {
            f.push(format!("{n}_{s}"));
        }
    }
    f.push("grasp".to_string());
    f.push(crate::task::features::CONSTANT_FEATURE.to_string());
    f
}

/// A 2-D scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Block2dScene {
    /// Task.
    pub kind: Block2dKind,
    /// Gripper start (bottom centre).
    pub gripper: [f64; 2],
    /// Blocks (bottom centres): one, or orange then pink.
    pub blocks: Vec<[f64; 2]>,
    /// Goal of the block (pick / push).
    pub goal: Option<[f64; 2]>,
    /// Overhang centre and half extents (stack).
    pub overhang: Option<([f64; 2], [f64; 2])>,
}

impl Block2dScene {
    /// Draw a scene.
    pub fn sample(seed: u64, stream: u64, kind: Block2dKind) -> Block2dScene {
        let mut r = rng(seed, stream);
        match kind {
            Block2dKind::Pick => {
                let gripper = [r.random_range(0.0..1.2), r.random_range(0.25..0.5)];
                let block = [r.random_range(0.1..1.1), 0.0];
                let goal = [r.random_range(0.0..1.2), r.random_range(0.02..0.4)];
                Block2dScene {
                    kind,
                    gripper,
                    blocks: vec![block],
                    goal: Some(goal),
                    overhang: None,
                }
            }
            Block2dKind::Push => {
                let gripper = [r.random_range(0.0..0.25), r.random_range(0.05..0.4)];
                let bx = r.random_range(0.4..0.7);
                let goal = [bx + r.random_range(0.15..0.45), 0.0];
                Block2dScene {
                    kind,
                    gripper,
                    blocks: vec![[bx, 0.0]],
                    goal: Some(goal),
                    overhang: None,
                }
            }
            Block2dKind::Stack => {
                let gripper = [r.random_range(0.05..0.12), r.random_range(0.01..0.3)];
                let orange = [r.random_range(0.32..0.48), 0.0];
                let pink = [r.random_range(1.0..1.3), 0.0];
                Block2dScene {
                    kind,
                    gripper,
                    blocks: vec![orange, pink],
                    goal: None,
                    overhang: Some(OVERHANG),
                }
            }
        }
    }

    /// Check the scene: finite coordinates, one block (pick, push) or two
    /// (stack).
    pub fn check(&self) -> Result<(), EnvError> {
        let want = if self.kind == Block2dKind::Stack { 2 } else { 1 };
        if self.blocks.len() != want {
            return Err(EnvError::InvalidArgument(format!(
                "{:?} scene needs {want} blocks, has {}",
                self.kind,
                self.blocks.len()
            )));
        }
        let mut all = self.gripper.iter().chain(self.blocks.iter().flatten());
        let extra = self
            .goal
            .iter()
            .flatten()
            .chain(self.overhang.iter().flat_map(|(c, h)| c.iter().chain(h.iter())));
        if all.all(|v| v.is_finite()) && extra.clone().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(EnvError::InvalidArgument(
                "2-D scene has a non-finite coordinate".into(),
            ))
        }
    }

    /// Number of features.
    pub fn k(&self) -> usize {
        4 * (1 + self.blocks.len()) + 2
    }

    /// Index of the grasp feature.
    pub fn grasp_index(&self) -> usize {
        self.k() - 2
    }

    /// Number of steps.
    pub fn horizon(&self) -> usize {
        match self.kind {
            Block2dKind::Stack => STACK_HORIZON,
            _ => HORIZON,
        }
    }

    /// The initial state (at rest, not grasping).
    pub fn initial(&self) -> Vec<f64> {
        let mut x = vec![self.gripper[0], self.gripper[1], 0.0, 0.0];
        for b in &self.blocks {
            x.extend([b[0], b[1], 0.0, 0.0]);
        }
        x.extend([0.0, 1.0]);
        x
    }

    /// Goal constraints at the last step: the block at its goal, or the
    /// orange block directly on the pink one (equal x, y one block higher).
    pub fn goals(&self) -> Vec<Goal> {
        match (self.kind, self.goal) {
            (Block2dKind::Stack, _) | (_, None) => vec![
                Goal::Linear {
                    t: -1,
                    terms: vec![(4, 1.0), (8, -1.0)],
                    equals: Some(0.0),
                    lower: None,
                    upper: None,
                },
                Goal::Linear {
                    t: -1,
                    terms: vec![(5, 1.0), (9, -1.0)],
                    equals: Some(BLOCK),
                    lower: None,
                    upper: None,
                },
            ],
            (_, Some(g)) => vec![Goal::Point {
                t: -1,
                features: vec![4, 5],
                value: g.to_vec(),
            }],
        }
    }

    /// Collision constraints: the overhang grown for the gripper point and
    /// for each block point (positions are bottom centres, so the box grows
    /// by the object's height downwards only); with two blocks also the
    /// gripper kept out of each block and the orange block out of the pink
    /// one (boxes relative to the moving block: the learned modes say how
    /// objects move together, not that they cannot pass through each
    /// other), each as [`contact_boxes`]. The orange-pink box is 1.5 blocks
    /// wide so that the carried block comes down onto the pink one from
    /// above instead of across its corner.
    pub fn obstacles(&self) -> Vec<Obstacle> {
        let Some((c, h)) = self.overhang else {
            return vec![];
        };
        let grown = |features: Vec<usize>, half_w: f64, height: f64| {
            Obstacle::cuboid(
                features,
                vec![c[0], c[1] - 0.5 * height],
                vec![h[0] + half_w + MARGIN, h[1] + 0.5 * height + MARGIN],
            )
        };
        let mut o = vec![grown(vec![0, 1], GRIPPER[0], GRIPPER[1])];
        for i in 0..self.blocks.len() {
            o.push(grown(vec![4 + 4 * i, 5 + 4 * i], 0.5 * BLOCK, BLOCK));
        }
        if self.blocks.len() == 2 {
            for i in 0..2 {
                let b = 4 + 4 * i;
                o.extend(contact_boxes(
                    vec![0, 1],
                    vec![b, b + 1],
                    GRIPPER[0] + 0.5 * BLOCK,
                ));
            }
            o.extend(contact_boxes(vec![4, 5], vec![8, 9], 1.5 * BLOCK));
        }
        o
    }

    /// Features of the initial state a plan chooses: the velocities
    /// (forward: the first step's displacements).
    pub fn velocity_features(&self) -> Vec<usize> {
        (0..=self.blocks.len())
            .flat_map(|i| [4 * i + 2, 4 * i + 3])
            .collect()
    }

    /// The floor: every height (gripper and blocks) at least 0 after step 0.
    pub fn floor(&self) -> Vec<Goal> {
        let heights: Vec<usize> = (0..=self.blocks.len()).map(|i| 4 * i + 1).collect();
        (1..self.horizon() as i64)
            .flat_map(|t| {
                heights.iter().map(move |&f| Goal::Linear {
                    t,
                    terms: vec![(f, 1.0)],
                    equals: None,
                    lower: Some(0.0),
                    upper: None,
                })
            })
            .collect()
    }

    /// The planning problem. Pick and push: their two training modes.
    /// Stack: the goals and the floor, the obstacles, and a search over
    /// sequences of up to 5 modes (no sequence is given).
    pub fn problem(&self) -> PlanningProblem {
        let stack = self.kind == Block2dKind::Stack;
        let mut goals = self.goals();
        if stack {
            goals.extend(self.floor());
        }
        PlanningProblem {
            format: PROBLEM_FORMAT.to_string(),
            horizon: self.horizon(),
            initial: self.initial(),
            free_initial: self.velocity_features(),
            goals,
            obstacles: self.obstacles(),
            search: if stack {
                Search::Bfs { max_depth: 5 }
            } else {
                Search::Sequence { sequence: vec![0, 1] }
            },
            cost: None,
            warm_start: None,
            // Stacking plans with one-block models, lifted to both blocks.
            features: stack.then(|| feature_names(2)),
            lift: stack.then(|| {
                std::collections::BTreeMap::from([(
                    "block".to_string(),
                    vec!["orange".to_string(), "pink".to_string()],
                )])
            }),
        }
    }

    /// The paper's score of a final state: the block within 5 cm of its goal,
    /// or the orange block within 5 cm of directly above the pink one.
    pub fn score(&self, last: &[f64]) -> f64 {
        let ok = match (self.kind, self.goal) {
            (Block2dKind::Stack, _) | (_, None) => {
                last.len() >= 13 && dist(&last[4..6], &[last[8], last[9] + BLOCK]) < TOLERANCE
            }
            (_, Some(g)) => last.len() >= 6 && dist(&last[4..6], &g) < TOLERANCE,
        };
        if ok {
            1.0
        } else {
            0.0
        }
    }

    /// The control of step `t`: the gripper velocity `v_t` (saturated at
    /// [`MAX_SPEED`]) and the grasp signal of row `t + 1`.
    pub fn control(&self, plan: &[Vec<f64>], t: usize) -> [f64; 3] {
        let g = self.grasp_index();
        [
            plan[t][2].clamp(-MAX_SPEED, MAX_SPEED),
            plan[t][3].clamp(-MAX_SPEED, MAX_SPEED),
            if plan[t + 1][g] >= 0.5 { 1.0 } else { 0.0 },
        ]
    }

    /// Execute a plan: step `t` moves the gripper by the plan's velocity
    /// `v_t` (saturated at [`MAX_SPEED`]) and then sets the grasp signal of
    /// row `t + 1` (thresholded at 0.5).
    pub fn execute(&self, plan: &[Vec<f64>]) -> Result<Outcome, EnvError> {
        self.check()?;
        let n = self.horizon();
        check_rows(plan, n, self.k())?;
        let mut w = Block2dWorld::new(self);
        let mut obs = vec![w.observe()];
        for t in 0..n - 1 {
            w.step(&self.control(plan, t))?;
            obs.push(w.observe());
        }
        let states = w.rows(&obs);
        let score = states.last().map_or(0.0, |s| self.score(s));
        Ok(Outcome::new(score, states, w.collided))
    }
}

/// The boxes that keep the point `features` (a bottom centre) out of an
/// object of height [`BLOCK`] whose bottom centre is `under`, within
/// `half_width` of it: the box itself, [`CONTACT`] smaller on every side
/// (the point touches it: pushes, grasps, a block put on another), and
/// beside the column of half width [`PLACE_COLUMN`] above its centre, two
/// boxes up to [`PLACE_HEIGHT`] above its top, so that the point comes down onto
/// the top from above instead of sliding across it (which pushes the
/// object away).
pub fn contact_boxes(features: Vec<usize>, under: Vec<usize>, half_width: f64) -> Vec<Obstacle> {
    let outer = half_width - CONTACT;
    let mut o = vec![
        Obstacle::cuboid(features.clone(), vec![0.0, 0.0], vec![outer, BLOCK - CONTACT])
            .relative(under.clone()),
    ];
    for side in [-1.0, 1.0] {
        o.push(
            Obstacle::cuboid(
                features.clone(),
                vec![side * 0.5 * (PLACE_COLUMN + outer), 0.5 * PLACE_HEIGHT],
                vec![0.5 * (outer - PLACE_COLUMN), BLOCK + 0.5 * PLACE_HEIGHT],
            )
            .relative(under.clone()),
        );
    }
    o
}

/// The 2-D block world.
pub struct Block2dWorld {
    phys: PhysicsWorld,
    gripper: RigidBodyHandle,
    blocks: Vec<RigidBodyHandle>,
    /// The block held, if any.
    held: Option<usize>,
    grip: [f64; 2],
    last: Vec<f64>,
    overhang: Option<([f64; 2], [f64; 2])>,
    kind: Block2dKind,
    /// Whether the gripper has overlapped the overhang.
    pub collided: bool,
}

fn v2(x: f64, y: f64) -> Vector {
    Vector::new(x as f32, y as f32)
}

impl Block2dWorld {
    /// Build the world of a scene.
    pub fn new(scene: &Block2dScene) -> Block2dWorld {
        let mut phys = PhysicsWorld::new();
        let ip = &mut phys.integration_parameters;
        ip.dt = (DT / SUBSTEPS as f64) as f32;
        ip.length_unit = 0.2;
        ip.normalized_prediction_distance = 0.1 / 0.2;
        ip.num_solver_iterations = 2;
        // Critically damped floor contacts: a resting block settles in a few
        // substeps instead of creeping down for seconds.
        ip.static_contact_softness = SpringCoefficients::new(240.0, 1.0);
        phys.insert(
            RigidBodyBuilder::fixed().translation(v2(0.6, -0.5)),
            ColliderBuilder::cuboid(5.0, 0.5).friction(0.6),
        );
        let half = (0.5 * BLOCK) as f32;
        let blocks = scene
            .blocks
            .iter()
            .map(|b| {
                phys.insert(
                    RigidBodyBuilder::dynamic()
                        .translation(v2(b[0], b[1] + 0.5 * BLOCK))
                        .lock_rotations()
                        .can_sleep(false),
                    ColliderBuilder::cuboid(half, half).density(100.0).friction(0.6),
                )
                .0
            })
            .collect();
        let (gripper, _) = phys.insert(
            RigidBodyBuilder::kinematic_position_based().translation(v2(scene.gripper[0], scene.gripper[1])),
            ColliderBuilder::cuboid(GRIPPER[0] as f32, (0.5 * GRIPPER[1]) as f32)
                .translation(v2(0.0, 0.5 * GRIPPER[1]))
                .friction(0.6),
        );
        if let Some((c, h)) = scene.overhang {
            phys.insert(
                RigidBodyBuilder::fixed().translation(v2(c[0], c[1])),
                ColliderBuilder::cuboid(h[0] as f32, h[1] as f32),
            );
        }
        for _ in 0..SETTLE_SUBSTEPS {
            phys.step();
        }
        let mut w = Block2dWorld {
            phys,
            gripper,
            blocks,
            held: None,
            grip: scene.gripper,
            last: vec![],
            overhang: scene.overhang,
            kind: scene.kind,
            collided: false,
        };
        w.last = w.positions();
        w
    }

    /// Bottom centre of block `i`.
    pub fn block(&self, i: usize) -> [f64; 2] {
        self.blocks.get(i).map_or([f64::NAN; 2], |&h| {
            let t = self.phys.bodies[h].translation();
            [t.x as f64, t.y as f64 - 0.5 * BLOCK]
        })
    }

    /// Move block `i` by `dx` along the floor, at rest (a disturbance; a
    /// held block is not moved).
    pub fn displace_block(&mut self, i: usize, dx: f64) {
        if self.held == Some(i) {
            return;
        }
        let b = self.block(i);
        if let Some(body) = self.blocks.get(i).and_then(|h| self.phys.bodies.get_mut(*h)) {
            body.set_translation(v2(b[0] + dx, b[1] + 0.5 * BLOCK), true);
            body.set_linvel(Vector::ZERO, true);
        }
    }

    /// Whether a block is attached.
    pub fn grasping(&self) -> bool {
        self.held.is_some()
    }

    fn positions(&self) -> Vec<f64> {
        let mut p = vec![self.grip[0], self.grip[1]];
        for i in 0..self.blocks.len() {
            p.extend(self.block(i));
        }
        p
    }

    /// Trajectory rows (forward velocities) from observations.
    pub fn rows(&self, obs: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let pairs: Vec<(usize, usize)> = (0..=self.blocks.len())
            .flat_map(|i| [(4 * i, 4 * i + 2), (4 * i + 1, 4 * i + 3)])
            .collect();
        forward_rows(obs, &pairs)
    }

    /// Whether the gripper or the held block overlaps the overhang, or the
    /// held block is below the floor (kinematic bodies pass through fixed
    /// ones, so the simulator would not stop them).
    fn collides(&self) -> bool {
        let held = self.held.map(|i| self.block(i));
        if held.is_some_and(|b| b[1] < -HELD_FLOOR_SLACK) {
            return true;
        }
        let Some((c, h)) = self.overhang else {
            return false;
        };
        let overlaps = |p: [f64; 2], half_w: f64, height: f64| {
            p[0] - half_w < c[0] + h[0]
                && p[0] + half_w > c[0] - h[0]
                && p[1] < c[1] + h[1]
                && p[1] + height > c[1] - h[1]
        };
        overlaps(self.grip, GRIPPER[0], GRIPPER[1]) || held.is_some_and(|b| overlaps(b, 0.5 * BLOCK, BLOCK))
    }

    /// Centre of the held block for the gripper at `g`.
    fn held_centre(g: [f64; 2]) -> Vector {
        v2(g[0], g[1] - 0.5 * BLOCK)
    }

    fn set_grasp(&mut self, on: bool) {
        if !on {
            if let Some(h) = self.held.take().and_then(|i| self.blocks.get(i)) {
                if let Some(b) = self.phys.bodies.get_mut(*h) {
                    b.set_body_type(RigidBodyType::Dynamic, true);
                    b.set_linvel(Vector::ZERO, true);
                }
            }
            return;
        }
        if self.held.is_some() {
            return;
        }
        let g = self.grip;
        let best = (0..self.blocks.len())
            .map(|i| (i, self.block(i)))
            .filter(|(_, b)| (b[0] - g[0]).abs() <= 0.03 && (b[1] + BLOCK - g[1]).abs() <= 0.015)
            .min_by(|a, b| (a.1[0] - g[0]).abs().total_cmp(&(b.1[0] - g[0]).abs()));
        if let Some((i, _)) = best {
            if let Some(b) = self.blocks.get(i).and_then(|h| self.phys.bodies.get_mut(*h)) {
                b.set_body_type(RigidBodyType::KinematicPositionBased, true);
                b.set_translation(Self::held_centre(g), true);
                b.set_next_kinematic_translation(Self::held_centre(g));
                self.held = Some(i);
            }
        }
    }
}

impl World for Block2dWorld {
    fn feature_names(&self) -> Vec<String> {
        feature_names(self.blocks.len())
    }
    fn dt(&self) -> f64 {
        DT
    }
    fn control_bounds(&self) -> Vec<(f64, f64)> {
        vec![(-MAX_SPEED, MAX_SPEED), (-MAX_SPEED, MAX_SPEED), (0.0, 1.0)]
    }
    fn observe(&self) -> Vec<f64> {
        let p = self.positions();
        let mut x = Vec::with_capacity(4 * (1 + self.blocks.len()) + 2);
        for i in 0..=self.blocks.len() {
            let (a, b) = (p[2 * i], p[2 * i + 1]);
            x.extend([a, b, a - self.last[2 * i], b - self.last[2 * i + 1]]);
        }
        x.push(if self.grasping() { 1.0 } else { 0.0 });
        x.push(1.0);
        x
    }
    fn reset(&mut self, seed: u64) {
        *self = Block2dWorld::new(&Block2dScene::sample(seed, 0, self.kind));
    }
    fn step(&mut self, control: &[f64]) -> Result<(), EnvError> {
        check_control(control, &self.control_bounds())?;
        self.last = self.positions();
        // A grasp signal that finds the gripper already on a block closes
        // before the move (the block then moves with it); otherwise it
        // acts after the move, as a release always does.
        if control[2] >= 0.5 {
            self.set_grasp(true);
        }
        let from = self.grip;
        for s in 1..=SUBSTEPS {
            let f = s as f64 / SUBSTEPS as f64;
            self.grip = [from[0] + f * control[0], from[1] + f * control[1]];
            if let Some(b) = self.phys.bodies.get_mut(self.gripper) {
                b.set_next_kinematic_translation(v2(self.grip[0], self.grip[1]));
            }
            if let Some(b) = self
                .held
                .and_then(|i| self.blocks.get(i))
                .and_then(|h| self.phys.bodies.get_mut(*h))
            {
                b.set_next_kinematic_translation(Self::held_centre(self.grip));
            }
            self.phys.step();
            self.collided |= self.collides();
        }
        self.set_grasp(control[2] >= 0.5);
        Ok(())
    }
}
