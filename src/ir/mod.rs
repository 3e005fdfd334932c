//! The `Problem` IR: variables, expressions, typed constraints with stable
//! handles, the attributes a problem records as it is built, and validation.
//!
//! The objective is `1/2 x'Px + q'x + c` with `P` stored as its upper
//! triangle. Constraints are linear ranges `l <= a'x <= u` (equality when
//! `l = u`), quadratic `x'Qx + a'x <= b` (convexity recorded),
//! complementarity `0 <= f(x) ⊥ g(x) >= 0` with affine `f`, `g`, and
//! indicators (`z = 1` implies a linear constraint).
mod attributes;
pub mod convex;
mod expr;
mod problem;
pub mod sparse;
mod validate;

pub use attributes::{Attribute, Attributes};
pub use expr::{Expression, LinExpr, LinearConstraint, QuadExpr, VarId};
pub use problem::{
    Affine, CompId, Complementarity, IndId, Indicator, LinId, LinearRow, Objective, Problem, QuadId, QuadRow,
    VarKind, Variable,
};
pub use sparse::CscMatrix;
pub use validate::{IrError, MAX_VARS};
