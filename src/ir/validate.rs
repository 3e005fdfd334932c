//! Validation of a [`Problem`] before any solve.
use thiserror::Error;

use super::convex::{check_psd, PsdCheck};
use super::problem::{Problem, VarKind};

/// Largest number of variables a problem may have.
pub const MAX_VARS: usize = 50_000_000;

/// What is wrong with a problem. Every variant names the offending item.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum IrError {
    /// A number that must be finite is NaN or infinite.
    #[error("{what} {index}: non-finite number {value}")]
    NonFinite {
        /// Which part of the problem (e.g. "linear constraint").
        what: &'static str,
        /// Index of the item in its list.
        index: usize,
        /// The value found.
        value: f64,
    },
    /// Bounds with `lower > upper`, or a NaN bound.
    #[error("{what} {index}: invalid bounds [{lower}, {upper}]")]
    InvalidBounds {
        /// Which part of the problem.
        what: &'static str,
        /// Index of the item.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A reference to a variable that does not exist.
    #[error("{what} {index}: variable {var} out of range (problem has {n} variables)")]
    VarOutOfRange {
        /// Which part of the problem.
        what: &'static str,
        /// Index of the item.
        index: usize,
        /// The variable index referred to.
        var: usize,
        /// Number of variables.
        n: usize,
    },
    /// An indicator whose switch is not a binary variable.
    #[error("indicator {index}: variable {var} is not binary")]
    NotBinary {
        /// Index of the indicator.
        index: usize,
        /// The variable.
        var: usize,
    },
    /// The objective's `P` is not positive semidefinite.
    #[error(
        "objective is not convex: P is not positive semidefinite (pivot {pivot:.3e} at variable {index})"
    )]
    NonConvexCost {
        /// Variable index where the Cholesky pivot failed.
        index: usize,
        /// The pivot value.
        pivot: f64,
    },
    /// The convexity check would need too much memory.
    #[error("objective too large to verify convexity ({entries} band entries)")]
    ConvexityUnverifiable {
        /// Band entries required.
        entries: usize,
    },
    /// The problem has no variables.
    #[error("problem has no variables")]
    Empty,
    /// Too many variables.
    #[error("problem too large: {n} variables (limit {limit})")]
    TooLarge {
        /// Number of variables.
        n: usize,
        /// The limit.
        limit: usize,
    },
}

fn check_coeffs(what: &'static str, index: usize, n: usize, coeffs: &[(usize, f64)]) -> Result<(), IrError> {
    for &(var, value) in coeffs {
        if var >= n {
            return Err(IrError::VarOutOfRange { what, index, var, n });
        }
        if !value.is_finite() {
            return Err(IrError::NonFinite { what, index, value });
        }
    }
    Ok(())
}

fn check_range(what: &'static str, index: usize, lower: f64, upper: f64) -> Result<(), IrError> {
    if lower.is_nan()
        || upper.is_nan()
        || lower > upper
        || lower == f64::INFINITY
        || upper == f64::NEG_INFINITY
    {
        return Err(IrError::InvalidBounds {
            what,
            index,
            lower,
            upper,
        });
    }
    Ok(())
}

impl Problem {
    /// Checks finiteness, dimensions and bounds (not convexity: see
    /// [`Problem::validate_convex_cost`]).
    pub fn validate(&self) -> Result<(), IrError> {
        let n = self.vars.len();
        if n == 0 {
            return Err(IrError::Empty);
        }
        if n > MAX_VARS {
            return Err(IrError::TooLarge { n, limit: MAX_VARS });
        }
        for (i, v) in self.vars.iter().enumerate() {
            check_range("variable", i, v.lower, v.upper)?;
        }
        let o = &self.objective;
        for (idx, &(i, j, value)) in o.p_upper.iter().enumerate() {
            if i >= n || j >= n {
                return Err(IrError::VarOutOfRange {
                    what: "objective P entry",
                    index: idx,
                    var: i.max(j),
                    n,
                });
            }
            if !value.is_finite() {
                return Err(IrError::NonFinite {
                    what: "objective P entry",
                    index: idx,
                    value,
                });
            }
        }
        for (i, &value) in o.q.iter().enumerate() {
            if !value.is_finite() {
                return Err(IrError::NonFinite {
                    what: "objective q",
                    index: i,
                    value,
                });
            }
        }
        if !o.c.is_finite() {
            return Err(IrError::NonFinite {
                what: "objective constant",
                index: 0,
                value: o.c,
            });
        }
        for (i, r) in self.linear.iter().enumerate() {
            check_coeffs("linear constraint", i, n, &r.coeffs)?;
            check_range("linear constraint", i, r.lower, r.upper)?;
        }
        for (i, q) in self.quadratic.iter().enumerate() {
            check_coeffs("quadratic constraint", i, n, &q.coeffs)?;
            for &(a, b, value) in &q.q_upper {
                check_coeffs("quadratic constraint", i, n, &[(a, value), (b, value)])?;
            }
            if !q.rhs.is_finite() {
                return Err(IrError::NonFinite {
                    what: "quadratic constraint",
                    index: i,
                    value: q.rhs,
                });
            }
        }
        for (i, c) in self.complementarity.iter().enumerate() {
            check_coeffs("complementarity", i, n, &c.f.coeffs)?;
            check_coeffs("complementarity", i, n, &c.g.coeffs)?;
            for value in [c.f.constant, c.g.constant] {
                if !value.is_finite() {
                    return Err(IrError::NonFinite {
                        what: "complementarity",
                        index: i,
                        value,
                    });
                }
            }
        }
        for (i, ind) in self.indicators.iter().enumerate() {
            if ind.binary >= n {
                return Err(IrError::VarOutOfRange {
                    what: "indicator",
                    index: i,
                    var: ind.binary,
                    n,
                });
            }
            if self.vars[ind.binary].kind != VarKind::Binary {
                return Err(IrError::NotBinary {
                    index: i,
                    var: ind.binary,
                });
            }
            check_coeffs("indicator", i, n, &ind.row.coeffs)?;
            check_range("indicator", i, ind.row.lower, ind.row.upper)?;
        }
        Ok(())
    }

    /// Checks that `P` is positive semidefinite (see [`super::convex`] for
    /// the tolerance). Costs built only from [`Problem::add_squared_cost`]
    /// with non-negative weights pass without a numerical check.
    pub fn validate_convex_cost(&self) -> Result<(), IrError> {
        if self.objective.psd_by_construction {
            return Ok(());
        }
        match check_psd(self.vars.len(), &self.objective.p_upper) {
            PsdCheck::Psd => Ok(()),
            PsdCheck::NotPsd { index, pivot } => Err(IrError::NonConvexCost { index, pivot }),
            PsdCheck::TooLarge { entries } => Err(IrError::ConvexityUnverifiable { entries }),
        }
    }
}
