//! The scripted pick expert, in the paper's five phases (its Table I):
//! move to the grasping position, close the fingers, move to the goal, open
//! the fingers, move back to the start.
//!
//! The idealised expert ([`expert`]) moves every phase of `pick` in **one
//! straight line at constant velocity** (the same displacement of the
//! gripper and the same change of the opening at every step of the phase)
//! with the nominal durations below. The realistic one ([`expert_with`] and
//! the default [`ExpertStyle`]) follows the same waypoints with smooth
//! time laws, durations varied per demonstration and a lagging controller.
//!
//! | phase | nominal steps | gripper | opening |
//! |---|---|---|---|
//! | approach | 14 | start → block centre | open ([`MAX_OPENING`]) |
//! | close | 4 | still | → block width |
//! | carry | 16 | block centre → mat centre, at table height | closed |
//! | release | 4 | still | → open |
//! | return | 11 | mat centre → start | open |
//!
//! The approach comes down on a slanted line; the wide opening keeps the
//! fingers beside the block (they pass it in `y` with at least 4 cm to
//! spare at any height where they could reach it) and the palm stays above
//! its top. The block is carried at table height: the fixed joint slides
//! it along the table (the grasp holds; it follows the gripper to well
//! under a millimetre), so releasing leaves it at rest on the mat.
//!
//! On `pick-obstacle` (a test task; this expert only shows that it is
//! solvable) the carry and the return go over the obstacle through extra
//! waypoints, and the block is released just above the mat.
use rand_chacha::ChaCha8Rng;

use super::common::{waypoint_path, World};
use super::pick::{PickScene, PickWorld, BLOCK_HALF, MAX_OPENING, OBSTACLE_HALF};
use super::{EnvError, ExpertStyle, Rollout};

/// Steps of the five phases (sum `HORIZON - 1`).
pub const PHASES: [usize; 5] = [14, 4, 16, 4, 11];
/// Opening the expert closes to (the block width).
const CLOSED: f64 = 2.0 * BLOCK_HALF;

/// Shortest phase of a realistic demonstration (steps).
const MIN_PHASE: usize = 3;

/// Run the idealised expert on a scene; the switch times are the first
/// steps of phases 2..5 (step `t` moves the world from row `t` to row `t + 1`).
pub fn expert(scene: &PickScene) -> Result<Rollout, EnvError> {
    expert_with(scene, &ExpertStyle::ideal(), &mut super::common::rng(0, 0))
}

/// Run the expert in a style ([`ExpertStyle`]): realistic phases have
/// smooth time laws and durations drawn from `rng`, and the gripper and
/// fingers follow the reference through the lagging controller. The switch
/// times are where the reference's phases start.
pub fn expert_with(
    scene: &PickScene,
    style: &ExpertStyle,
    rng: &mut ChaCha8Rng,
) -> Result<Rollout, EnvError> {
    scene.check()?;
    let v = |p: [f64; 3], w: f64| vec![p[0], p[1], p[2], w];
    let (s, b, m) = (scene.start, scene.block, scene.mat);
    let legs: [Vec<Vec<f64>>; 5] = match scene.obstacle {
        None => [
            vec![v(s, MAX_OPENING), v(b, MAX_OPENING)],
            vec![v(b, MAX_OPENING), v(b, CLOSED)],
            vec![v(b, CLOSED), v(m, CLOSED)],
            vec![v(m, CLOSED), v(m, MAX_OPENING)],
            vec![v(m, MAX_OPENING), v(s, MAX_OPENING)],
        ],
        Some(c) => {
            let travel = c[2] + OBSTACLE_HALF[2] + BLOCK_HALF + 0.06;
            let release = [m[0], m[1], m[2] + 0.005];
            [
                vec![
                    v(s, MAX_OPENING),
                    v([b[0], b[1], b[2] + 0.06], MAX_OPENING),
                    v(b, MAX_OPENING),
                ],
                vec![v(b, MAX_OPENING), v(b, CLOSED)],
                vec![
                    v(b, CLOSED),
                    v([b[0], b[1], travel], CLOSED),
                    v([m[0], m[1], travel], CLOSED),
                    v(release, CLOSED),
                ],
                vec![v(release, CLOSED), v(release, MAX_OPENING)],
                vec![
                    v(release, MAX_OPENING),
                    v([m[0], m[1], travel.max(s[2])], MAX_OPENING),
                    v(s, MAX_OPENING),
                ],
            ]
        }
    };
    let durations = style.durations(&PHASES, MIN_PHASE, rng);
    let mut reference = vec![legs[0][0].clone()];
    let mut switch_times = Vec::new();
    for (phase, (leg, &n)) in legs.iter().zip(&durations).enumerate() {
        if phase > 0 {
            switch_times.push(reference.len() - 1);
        }
        reference.extend(waypoint_path(leg, n, style.eased()).into_iter().skip(1));
    }
    let mut world = PickWorld::new(scene);
    let mut states = vec![world.observe()];
    for c in style.track(&reference).iter().skip(1) {
        world.step(c)?;
        states.push(world.observe());
    }
    Ok(Rollout { states, switch_times })
}
