//! Linear algebra shared by the direct backends and the differentiation
//! layer: a sparse `LDL'`, the regularised, refined KKT system of an
//! equality-constrained QP, and a dense block-elimination KKT system with
//! cheap row updates for small dense QPs ([`DenseKkt`]), and small dense
//! vector algebra ([`small`]: SVD right vectors, norms, principal angles).
//!
//! Layering: above [`crate::ir`] and [`crate::solver`], below the backends
//! and [`crate::diff`].
mod dense;
pub mod eqp;
mod kkt;
mod ldl;
pub mod small;

pub use dense::{Base, DenseKkt, DEPENDENT_TOL, REFINE_TOL};
pub use kkt::{KktSettings, KktSolve, KktSystem};
pub use ldl::{Ldl, Symbolic};
pub use small::inf_norm;

use thiserror::Error;

/// A failure of the sparse linear algebra.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LinalgError {
    /// The matrix is not square.
    #[error("matrix is {nrows}x{ncols}, not square")]
    NotSquare {
        /// Rows.
        nrows: usize,
        /// Columns.
        ncols: usize,
    },
    /// An entry below the diagonal was given where only the upper triangle is expected.
    #[error("entry ({row}, {col}) lies below the diagonal")]
    NotUpper {
        /// Row.
        row: usize,
        /// Column.
        col: usize,
    },
    /// A zero, non-finite or wrongly signed pivot.
    #[error("bad pivot {value:e} at position {index}")]
    BadPivot {
        /// Position in the factorisation order.
        index: usize,
        /// The pivot.
        value: f64,
    },
    /// Dimensions of a right-hand side or a row do not match.
    #[error("dimension mismatch: {0}")]
    Dimension(String),
}
