//! Why a document could not be read or validated, located by field path.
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

/// `path.key`, or `key` at the top level.
pub fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

/// `path[i]`.
pub fn index(path: &str, i: usize) -> String {
    format!("{path}[{i}]")
}
