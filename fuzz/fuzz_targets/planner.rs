//! The planner on arbitrary small problems against a small fixed model
//! (1-D point mass, features p and v; modes "stay" and "move"): no panic,
//! bounded work (time budget, small solver limits), and a plan has
//! `horizon` finite rows of k numbers, starts at the initial state, meets
//! the goals, and has one switch time fewer than modes.
#![no_main]
use std::time::{Duration, Instant};

use libfuzzer_sys::fuzz_target;
use modeplan::task::Goal;
use modeplan::task::{Obstacle, PlanningProblem, Search};
use modeplan::plan::{plan, PlanSettings};
use modeplan_fuzz::{assert_finite, small_settings, Bytes};

/// The point mass of the integration tests (`tests/common`).
#[path = "../../tests/common/mod.rs"]
mod common;
use common::point_mass as model;

fn goal(b: &mut Bytes) -> Goal {
    let t = b.below(40) as i64 - 20;
    if b.bool() {
        let features: Vec<usize> = (0..1 + b.below(2)).map(|_| b.below(3)).collect();
        let value = (0..features.len()).map(|_| b.f64()).collect();
        Goal::Point { t, features, value }
    } else {
        let terms = (0..1 + b.below(2)).map(|_| (b.below(3), b.f64())).collect();
        let (equals, lower, upper) = match b.below(3) {
            0 => (Some(b.f64()), None, None),
            1 => (None, Some(b.f64()), None),
            _ => (None, None, Some(b.f64())),
        };
        Goal::Linear {
            t,
            terms,
            equals,
            lower,
            upper,
        }
    }
}

fn obstacle(b: &mut Bytes) -> Obstacle {
    let features: Vec<usize> = (0..2 + b.below(2)).map(|_| b.below(3)).collect();
    let center = features.iter().map(|_| b.f64()).collect();
    if b.bool() {
        let half_extents = features.iter().map(|_| b.f64()).collect();
        Obstacle::cuboid(features, center, half_extents)
    } else {
        Obstacle::sphere(features, center, b.f64())
    }
}

fn met(g: &Goal, states: &[Vec<f64>]) -> bool {
    let Some(t) = g.resolved_step(states.len()) else {
        return false;
    };
    let x = &states[t];
    let close = |a: f64, v: f64| (a - v).abs() <= 1e-4 * (1.0 + v.abs());
    match g {
        Goal::Point { features, value, .. } => features.iter().zip(value).all(|(&f, &v)| close(x[f], v)),
        Goal::Linear {
            terms,
            equals,
            lower,
            upper,
            ..
        } => {
            let s: f64 = terms.iter().map(|&(f, c)| c * x[f]).sum();
            let scale = 1.0 + terms.iter().map(|&(f, c)| (c * x[f]).abs()).sum::<f64>();
            let tol = 1e-4 * scale;
            equals.is_none_or(|e| (s - e).abs() <= tol)
                && lower.is_none_or(|l| s >= l - tol)
                && upper.is_none_or(|u| s <= u + tol)
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let horizon = b.below(16);
    let initial: Vec<f64> = (0..if b.below(16) == 0 { b.below(4) } else { 2 })
        .map(|_| b.f64())
        .collect();
    let goals: Vec<Goal> = (0..b.below(4)).map(|_| goal(&mut b)).collect();
    let obstacles: Vec<Obstacle> = (0..b.below(3)).map(|_| obstacle(&mut b)).collect();
    let search = if b.below(3) == 0 {
        Search::Sequence {
            sequence: (0..b.below(4)).map(|_| b.below(3)).collect(),
        }
    } else {
        Search::Bfs {
            max_depth: b.below(5),
        }
    };
    let problem = PlanningProblem::new(horizon, initial, goals, obstacles, search);
    let settings = PlanSettings {
        time_budget: Some(Duration::from_millis(300)),
        solver: small_settings(),
        parallel: b.bool(),
        ..PlanSettings::default()
    };
    let start = Instant::now();
    let result = plan(&[model()], &problem, &settings);
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "took {:?}",
        start.elapsed()
    );
    let Ok(p) = result else {
        return;
    };
    assert!(
        problem.validate().is_ok(),
        "planned for an invalid problem: {:?}",
        problem.validate()
    );
    assert_eq!(p.states.len(), horizon);
    for row in &p.states {
        assert_eq!(row.len(), 2);
        assert_finite("state", row);
    }
    for (a, v) in p.states[0].iter().zip(&problem.initial) {
        assert!((a - v).abs() <= 1e-4 * (1.0 + v.abs()), "starts at {a}, not {v}");
    }
    for g in &problem.goals {
        assert!(met(g, &p.states), "goal {g:?} not met: {:?}", p.states);
    }
    assert_eq!(p.mode_sequence.len(), p.switch_times.len() + 1);
    assert!(p.mode_sequence.iter().all(|&m| m < 2));
    assert!(p.objective.is_finite());
    if let Err(e) = p.validate() {
        panic!("plan does not pass its own reader: {e}");
    }
});
