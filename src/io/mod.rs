//! File formats of `../shared/FORMATS.md`: demonstrations, models, problems, plans.
//!
//! Readers validate everything they read and report the first problem as a
//! [`FormatError`] whose `Display` is one line naming the field and index,
//! e.g. `demos[2].states[5]: expected 6 numbers, got 5`. Also the CPLEX LP
//! format ([`read_lp`], [`crate::ir::Problem::write_lp`], [`solve_lp_text`]).
#![warn(missing_docs)]
pub mod demos;
pub mod json;
pub mod model;
pub mod plan;
pub mod problem;

pub mod lp;

pub use lp::{read_lp, LpError, LpModel};
pub use lp::{solve_lp_text, LpSolveError};

pub use crate::task::FormatError;

/// The text of the file at `path` (a read error names the file).
pub fn read_text(path: &std::path::Path) -> Result<String, FormatError> {
    std::fs::read_to_string(path).map_err(|source| FormatError::Io {
        path: path.to_path_buf(),
        source,
    })
}
