//! modeplan: learn constraint-based task-and-motion planning models from a
//! handful of demonstrations, and plan with them.
//!
//! The layers, bottom up: [`ir`] (the `Problem` IR), [`solver`] (the solver
//! trait), [`backends`] (the registry and the backends), then the learning
//! and planning layers built on them.
//!
//! The smallest problem, a QP solved with a named backend and with the
//! chooser:
//!
//! ```
//! use modeplan::backends::{self, BackendId, SolveRequest};
//! use modeplan::ir::Problem;
//!
//! # fn main() -> Result<(), modeplan::solver::SolveError> {
//! let mut p = Problem::new();
//! let (x, y) = (p.add_free_var(), p.add_free_var());
//! p.add_squared_cost(x - 1.0, 1.0); // (x - 1)^2
//! p.add_squared_cost(y - 2.0, 1.0); // (y - 2)^2
//! p.add_constraint((x + y).eq(1.0));
//! let chosen = backends::solve(&p)?; // kkt: an equality-constrained QP
//! if BackendId::Clarabel.is_compiled() {
//!     let named = SolveRequest::new(&p).backend(BackendId::Clarabel).solve()?;
//!     assert!((named.value(x) - chosen.value(x)).abs() < 1e-6);
//! }
//! assert!((chosen.value(x) - 0.0).abs() < 1e-6 && (chosen.value(y) - 1.0).abs() < 1e-6);
//! # Ok(())
//! # }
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
