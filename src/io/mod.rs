//! File formats of `../shared/FORMATS.md`: demonstrations, models, problems, plans.
//!
//! Readers validate everything they read and report the first problem as a
//! [`FormatError`] whose `Display` is one line naming the field and index,
//! e.g. `demos[2].states[5]: expected 6 numbers, got 5`. Also the CPLEX LP
//! format ([`read_lp`], [`crate::ir::Problem::write_lp`], [`solve_lp_text`]).
#![warn(missing_docs)]
pub mod demos;
pub mod json;
pub mod plan;
pub mod problem;

pub mod lp;
mod lp_error;
mod lp_parse;
mod lp_solve;
mod lp_stmt;
mod lp_write;

pub use lp::{read_lp, LpError, LpModel};
pub use lp_solve::{solve_lp_text, LpSolveError};

use std::path::PathBuf;

/// Why a file could not be read, parsed or validated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The text is not JSON (or a number does not fit in an `f64`).
    #[error("not valid JSON: {0}")]
    Json(String),
    /// The JSON does not match the format: `field` locates the offending
    /// value, e.g. `demos[2].states[5]`.
    #[error("{field}: {reason}")]
    Invalid {
        /// Location of the offending value (`demos[2].states[5]`); empty for the top level.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
}

impl FormatError {
    /// An [`FormatError::Invalid`] error at `field`.
    pub fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        let field = field.into();
        FormatError::Invalid {
            field: if field.is_empty() {
                "(top level)".to_string()
            } else {
                field
            },
            reason: reason.into(),
        }
    }
}
