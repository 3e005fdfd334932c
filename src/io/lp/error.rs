//! Errors of the CPLEX LP reader.
use thiserror::Error;

/// What is wrong with an LP file. `line` is 1-based.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LpError {
    /// A section keyword modeplan does not know.
    #[error("line {line}: unknown section `{name}`")]
    UnknownSection {
        /// Line.
        line: usize,
        /// The word found.
        name: String,
    },
    /// Valid LP content that modeplan cannot represent.
    #[error("line {line}: {what} not supported")]
    Unsupported {
        /// Line.
        line: usize,
        /// What.
        what: String,
    },
    /// Two rows with one name.
    #[error("line {line}: duplicate row name `{name}`")]
    DuplicateRow {
        /// Line.
        line: usize,
        /// The name.
        name: String,
    },
    /// A binary variable with bounds other than within `{0, 1}`.
    #[error("line {line}: binary variable `{name}` has bounds [{lower}, {upper}] (must be 0 or 1)")]
    BinaryBounds {
        /// Line of the bound (or of the declaration).
        line: usize,
        /// Variable.
        name: String,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A variable whose bounds cross.
    #[error("line {line}: variable `{name}` has bounds [{lower}, {upper}] (lower > upper; the LP default lower bound is 0)")]
    CrossedBounds {
        /// Line of the bound.
        line: usize,
        /// Variable.
        name: String,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A number that cannot be read (or is NaN).
    #[error("line {line}: malformed number `{text}`")]
    BadNumber {
        /// Line.
        line: usize,
        /// The text.
        text: String,
    },
    /// Anything else that does not parse.
    #[error("line {line}: {message}")]
    Syntax {
        /// Line.
        line: usize,
        /// What was expected.
        message: String,
    },
    /// No `Minimize` / `Maximize` section.
    #[error("no objective section (Minimize or Maximize)")]
    NoObjective,
    /// The problem has no variables.
    #[error("the problem has no variables")]
    NoVariables,
    /// The text is too large.
    #[error("LP text too large: {bytes} bytes (limit {limit})")]
    TooLarge {
        /// Size.
        bytes: usize,
        /// The limit.
        limit: usize,
    },
}
