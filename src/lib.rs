//! modeplan: learn constraint-based task-and-motion planning models from a
//! handful of demonstrations, and plan with them.
//!
//! The layers, bottom up: [`ir`] (the `Problem` IR), [`solver`] (the solver
//! trait), [`backends`] (the registry and the backends), then the learning
//! and planning layers built on them.
//!
//! ```
//! use modeplan::backends;
//! use modeplan::ir::Problem;
//!
//! // minimise (x - 1)^2 + (y - 2)^2 subject to x + y = 1
//! let mut p = Problem::new();
//! let x = p.add_free_var();
//! let y = p.add_free_var();
//! p.add_squared_cost(&(x - 1.0), 1.0);
//! p.add_squared_cost(&(y - 2.0), 1.0);
//! p.add_constraint((x + y).eq(1.0));
//! let sol = backends::solve(&p).unwrap();
//! assert!(sol.is_solved());
//! assert!((sol.x[0] - 0.0).abs() < 1e-6 && (sol.x[1] - 1.0).abs() < 1e-6);
//! ```
// Library code answers bad input with typed errors: no `unwrap`, `expect`
// or `panic!` outside tests (the README's Robustness section).
#![cfg_attr(not(test), warn(clippy::unwrap_used, clippy::expect_used, clippy::panic))]
#[path = "../backends/mod.rs"]
pub mod backends;
pub mod diff;
#[cfg(feature = "sim")]
pub mod envs;
#[cfg(feature = "sim")]
pub mod experiments;
pub mod io;
pub mod ir;
pub mod learn;
pub mod linalg;
pub mod plan;
pub mod plot;
pub mod segment;
pub mod solver;
pub mod task;
pub mod traj;
