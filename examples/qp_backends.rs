//! Builds a small trajectory QP by hand and solves it with every compiled
//! backend, printing status, objective and time.
//!
//! `cargo run --release --example qp_backends`
use modeplan::backends::{BackendId, SolveRequest};
use modeplan::ir::{LinExpr, Problem, VarId};
use modeplan::solver::Settings;

/// A 1-D point mass over 20 steps: position p_t and velocity v_t, continuity
/// p_{t+1} = p_t + v_t, start at rest at 0, reach 1 at the last step,
/// minimise the sum of squared velocities; optionally |v_t| <= 0.06.
fn build(bounded: bool) -> Problem {
    let steps = 20;
    let mut p = Problem::new();
    let pos: Vec<VarId> = (0..steps)
        .map(|t| p.add_var(&format!("p{t}"), f64::NEG_INFINITY, f64::INFINITY))
        .collect();
    let vel: Vec<VarId> = (0..steps)
        .map(|t| {
            let b = if bounded { 0.06 } else { f64::INFINITY };
            p.add_var(&format!("v{t}"), -b, b)
        })
        .collect();
    for t in 0..steps - 1 {
        p.add_constraint((pos[t + 1] - pos[t] - vel[t]).eq(0.0));
    }
    p.add_constraint(LinExpr::from(pos[0]).eq(0.0));
    p.add_constraint(LinExpr::from(vel[0]).eq(0.0));
    p.add_constraint(LinExpr::from(pos[steps - 1]).eq(1.0));
    for &v in &vel {
        p.add_squared_cost(LinExpr::from(v), 1.0);
    }
    p
}

fn main() {
    let settings = Settings::default();
    println!(
        "{:<10} {:<10} {:<18} {:>14} {:>10}",
        "problem", "backend", "status", "objective", "time"
    );
    for (name, bounded) in [("equality", false), ("bounded", true)] {
        let p = build(bounded);
        for id in BackendId::ALL {
            match SolveRequest::new(&p).backend(id).settings(&settings).solve() {
                Ok(s) => println!(
                    "{:<10} {:<10} {:<18} {:>14.8} {:>8.1}us",
                    name,
                    id.name(),
                    s.status.as_str(),
                    s.objective,
                    s.solve_time.as_secs_f64() * 1e6
                ),
                Err(e) => println!("{:<10} {:<10} {}", name, id.name(), e),
            }
        }
    }
}
