//! Linear and quadratic expressions over problem variables.
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A variable of a [`Problem`](super::Problem), referred to by index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct VarId(pub(crate) usize);

impl VarId {
    /// The variable's index in the problem's vector `x`.
    pub fn index(self) -> usize {
        self.0
    }
}

/// A sparse affine expression `sum coef_i x_i + constant`.
///
/// Build it with operators: `2.0 * x + y - 1.0`, or from terms with
/// [`LinExpr::from_terms`]. Repeated variables are summed when the
/// expression is added to a problem.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinExpr {
    /// `(variable, coefficient)` pairs, possibly repeated.
    pub terms: Vec<(VarId, f64)>,
    /// The constant part.
    pub constant: f64,
}

impl LinExpr {
    /// The zero expression.
    pub fn new() -> Self {
        Self::default()
    }

    /// An expression from `(variable, coefficient)` pairs.
    pub fn from_terms<I: IntoIterator<Item = (VarId, f64)>>(terms: I) -> Self {
        LinExpr {
            terms: terms.into_iter().collect(),
            constant: 0.0,
        }
    }

    /// A constant expression.
    pub fn constant(c: f64) -> Self {
        LinExpr {
            terms: Vec::new(),
            constant: c,
        }
    }

    /// Adds `coef * var` in place.
    pub fn add_term(&mut self, var: VarId, coef: f64) -> &mut Self {
        self.terms.push((var, coef));
        self
    }

    /// The terms with repeated variables summed, sorted by variable, zeros dropped.
    pub fn canonical_terms(&self) -> Vec<(usize, f64)> {
        canonical(self.terms.iter().map(|&(v, c)| (v.0, c)).collect())
    }

    /// The value of the expression at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant
            + self
                .terms
                .iter()
                .map(|&(v, c)| c * x.get(v.0).copied().unwrap_or(f64::NAN))
                .sum::<f64>()
    }

    /// `self == rhs` as a constraint.
    pub fn eq(self, rhs: f64) -> LinearConstraint {
        LinearConstraint::new(self, rhs, rhs)
    }

    /// `self <= rhs` as a constraint.
    pub fn le(self, rhs: f64) -> LinearConstraint {
        LinearConstraint::new(self, f64::NEG_INFINITY, rhs)
    }

    /// `self >= rhs` as a constraint.
    pub fn ge(self, rhs: f64) -> LinearConstraint {
        LinearConstraint::new(self, rhs, f64::INFINITY)
    }

    /// `lower <= self <= upper` as a constraint.
    pub fn between(self, lower: f64, upper: f64) -> LinearConstraint {
        LinearConstraint::new(self, lower, upper)
    }
}

/// `(index, coefficient)` pairs sorted by index, repeated indices summed,
/// zeros dropped.
pub(crate) fn canonical(mut t: Vec<(usize, f64)>) -> Vec<(usize, f64)> {
    t.sort_by_key(|a| a.0);
    let mut out: Vec<(usize, f64)> = Vec::with_capacity(t.len());
    for (i, c) in t {
        match out.last_mut() {
            Some(last) if last.0 == i => last.1 += c,
            _ => out.push((i, c)),
        }
    }
    out.retain(|&(_, c)| c != 0.0);
    out
}

/// A linear range constraint `lower <= expr <= upper` before it is added
/// to a problem (the expression's constant is moved into the bounds).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearConstraint {
    /// The expression.
    pub expr: LinExpr,
    /// Lower bound (may be `-inf`).
    pub lower: f64,
    /// Upper bound (may be `+inf`).
    pub upper: f64,
}

impl LinearConstraint {
    /// `lower <= expr <= upper`.
    pub fn new(expr: LinExpr, lower: f64, upper: f64) -> Self {
        LinearConstraint { expr, lower, upper }
    }
}

impl From<VarId> for LinExpr {
    fn from(v: VarId) -> Self {
        LinExpr {
            terms: vec![(v, 1.0)],
            constant: 0.0,
        }
    }
}

impl From<f64> for LinExpr {
    fn from(c: f64) -> Self {
        LinExpr::constant(c)
    }
}

impl<R: Into<LinExpr>> Add<R> for LinExpr {
    type Output = LinExpr;
    fn add(mut self, rhs: R) -> LinExpr {
        self += rhs;
        self
    }
}

impl<R: Into<LinExpr>> AddAssign<R> for LinExpr {
    fn add_assign(&mut self, rhs: R) {
        let r = rhs.into();
        self.terms.extend(r.terms);
        self.constant += r.constant;
    }
}

impl<R: Into<LinExpr>> Sub<R> for LinExpr {
    type Output = LinExpr;
    fn sub(mut self, rhs: R) -> LinExpr {
        self -= rhs;
        self
    }
}

impl<R: Into<LinExpr>> SubAssign<R> for LinExpr {
    fn sub_assign(&mut self, rhs: R) {
        let r = rhs.into();
        self.terms.extend(r.terms.into_iter().map(|(v, c)| (v, -c)));
        self.constant -= r.constant;
    }
}

impl Neg for LinExpr {
    type Output = LinExpr;
    fn neg(self) -> LinExpr {
        self * -1.0
    }
}

impl Mul<f64> for LinExpr {
    type Output = LinExpr;
    fn mul(mut self, k: f64) -> LinExpr {
        for t in &mut self.terms {
            t.1 *= k;
        }
        self.constant *= k;
        self
    }
}

impl Mul<LinExpr> for f64 {
    type Output = LinExpr;
    fn mul(self, e: LinExpr) -> LinExpr {
        e * self
    }
}

impl Mul<VarId> for f64 {
    type Output = LinExpr;
    fn mul(self, v: VarId) -> LinExpr {
        LinExpr {
            terms: vec![(v, self)],
            constant: 0.0,
        }
    }
}

impl<R: Into<LinExpr>> Add<R> for VarId {
    type Output = LinExpr;
    fn add(self, rhs: R) -> LinExpr {
        LinExpr::from(self) + rhs
    }
}

impl<R: Into<LinExpr>> Sub<R> for VarId {
    type Output = LinExpr;
    fn sub(self, rhs: R) -> LinExpr {
        LinExpr::from(self) - rhs
    }
}

impl Neg for VarId {
    type Output = LinExpr;
    fn neg(self) -> LinExpr {
        -1.0 * self
    }
}

/// A quadratic expression `sum c_ij x_i x_j + linear`.
///
/// Each quadratic term `(i, j, c)` contributes `c * x_i * x_j` (so a term
/// `(i, i, 1.0)` is `x_i^2`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct QuadExpr {
    /// Quadratic terms `(x_i, x_j, c)`.
    pub quad: Vec<(VarId, VarId, f64)>,
    /// The affine part.
    pub linear: LinExpr,
}

impl QuadExpr {
    /// The zero expression.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `c * x_i * x_j`.
    pub fn add_quad(&mut self, i: VarId, j: VarId, c: f64) -> &mut Self {
        self.quad.push((i, j, c));
        self
    }

    /// Adds `weight * (e)^2` for an affine `e`.
    pub fn add_square(&mut self, e: &LinExpr, weight: f64) -> &mut Self {
        // Expand (sum c_i x_i + c0)^2 = sum_i sum_j c_i c_j x_i x_j + 2 c0 sum c_i x_i + c0^2.
        for &(vi, ci) in &e.terms {
            for &(vj, cj) in &e.terms {
                self.quad.push((vi, vj, weight * ci * cj));
            }
            self.linear.terms.push((vi, 2.0 * weight * e.constant * ci));
        }
        self.linear.constant += weight * e.constant * e.constant;
        self
    }

    /// The value of the expression at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        let g = |v: VarId| x.get(v.0).copied().unwrap_or(f64::NAN);
        self.linear.eval(x) + self.quad.iter().map(|&(i, j, c)| c * g(i) * g(j)).sum::<f64>()
    }
}

impl From<LinExpr> for QuadExpr {
    fn from(linear: LinExpr) -> Self {
        QuadExpr {
            quad: Vec::new(),
            linear,
        }
    }
}
