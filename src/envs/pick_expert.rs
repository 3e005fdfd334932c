//! The scripted pick expert, in the paper's five phases (its Table I):
//! move to the grasping position, close the fingers, move to the goal, open
//! the fingers, move back to the start. In `pick-obstacle` the transfer and
//! return go over the obstacle.
use super::common::{waypoint_path, World};
use super::pick::{PickScene, PickWorld, BLOCK_HALF, MAX_OPENING, OBSTACLE_HALF};
use super::{EnvError, Rollout};

/// Steps of the five phases (sum `HORIZON - 1`).
const PHASES: [usize; 5] = [14, 5, 15, 3, 12];
/// Opening the expert closes to (the block width).
const CLOSED: f64 = 2.0 * BLOCK_HALF;

/// Run the expert on a scene; the switch times are the first steps of
/// phases 2..5.
pub fn expert(scene: &PickScene) -> Result<Rollout, EnvError> {
    scene.check()?;
    let (s, b, m) = (scene.start, scene.block, scene.mat);
    let travel = match scene.obstacle {
        Some(c) => c[2] + OBSTACLE_HALF[2] + BLOCK_HALF + 0.06,
        None => b[2] + 0.08,
    };
    let release = m[2] + 0.005;
    let v = |p: [f64; 3], w: f64| vec![p[0], p[1], p[2], w];
    let legs: [Vec<Vec<f64>>; 5] = [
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
            v([m[0], m[1], release], CLOSED),
        ],
        vec![
            v([m[0], m[1], release], CLOSED),
            v([m[0], m[1], release], MAX_OPENING),
        ],
        vec![
            v([m[0], m[1], release], MAX_OPENING),
            v([m[0], m[1], travel.max(s[2])], MAX_OPENING),
            v(s, MAX_OPENING),
        ],
    ];
    let mut world = PickWorld::new(scene);
    let mut states = vec![world.observe()];
    let mut switch_times = Vec::new();
    let mut t = 0;
    for (phase, (leg, &n)) in legs.iter().zip(&PHASES).enumerate() {
        if phase > 0 {
            switch_times.push(t);
        }
        for c in waypoint_path(leg, n, false).iter().skip(1) {
            world.step(c)?;
            states.push(world.observe());
            t += 1;
        }
    }
    Ok(Rollout {
        states,
        switch_times,
    })
}
