//! File formats of `../shared/FORMATS.md`: demonstrations, models, problems, plans;
//! and the CPLEX LP format ([`read_lp`], [`crate::ir::Problem::write_lp`], [`solve_lp_text`]).
pub mod demos;
pub mod problem;

pub mod lp;
mod lp_error;
mod lp_parse;
mod lp_solve;
mod lp_stmt;
mod lp_write;

pub use lp::{read_lp, LpError, LpModel};
pub use lp_solve::{solve_lp_text, LpSolveError};
