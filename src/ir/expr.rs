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

/// Lets builders that take `impl Into<LinExpr>` accept a borrowed expression (cloned).
impl From<&LinExpr> for LinExpr {
    fn from(e: &LinExpr) -> Self {
        e.clone()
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

impl Mul<f64> for VarId {
    type Output = LinExpr;
    fn mul(self, k: f64) -> LinExpr {
        k * self
    }
}

/// `x * y` is the quadratic term `1.0 * x * y` (`x * x` is `x^2`).
impl Mul<VarId> for VarId {
    type Output = QuadExpr;
    fn mul(self, rhs: VarId) -> QuadExpr {
        QuadExpr {
            quad: vec![(self, rhs, 1.0)],
            linear: LinExpr::new(),
        }
    }
}

/// The product of two affine expressions, expanded:
/// `(a'x + a0)(b'x + b0) = sum a_i b_j x_i x_j + b0 a'x + a0 b'x + a0 b0`.
impl Mul<LinExpr> for LinExpr {
    type Output = QuadExpr;
    fn mul(self, rhs: LinExpr) -> QuadExpr {
        let mut quad = Vec::with_capacity(self.terms.len() * rhs.terms.len());
        for &(vi, ci) in &self.terms {
            for &(vj, cj) in &rhs.terms {
                quad.push((vi, vj, ci * cj));
            }
        }
        let (a0, b0) = (self.constant, rhs.constant);
        let mut terms: Vec<(VarId, f64)> = self.terms.iter().map(|&(v, c)| (v, b0 * c)).collect();
        terms.extend(rhs.terms.iter().map(|&(v, c)| (v, a0 * c)));
        QuadExpr {
            quad,
            linear: LinExpr {
                terms,
                constant: a0 * b0,
            },
        }
    }
}

impl Mul<VarId> for LinExpr {
    type Output = QuadExpr;
    fn mul(self, rhs: VarId) -> QuadExpr {
        self * LinExpr::from(rhs)
    }
}

impl Mul<LinExpr> for VarId {
    type Output = QuadExpr;
    fn mul(self, rhs: LinExpr) -> QuadExpr {
        LinExpr::from(self) * rhs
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

impl Add<VarId> for f64 {
    type Output = LinExpr;
    fn add(self, v: VarId) -> LinExpr {
        LinExpr::from(v) + self
    }
}

impl Sub<VarId> for f64 {
    type Output = LinExpr;
    fn sub(self, v: VarId) -> LinExpr {
        LinExpr::constant(self) - v
    }
}

impl Add<LinExpr> for f64 {
    type Output = LinExpr;
    fn add(self, e: LinExpr) -> LinExpr {
        e + self
    }
}

impl Sub<LinExpr> for f64 {
    type Output = LinExpr;
    fn sub(self, e: LinExpr) -> LinExpr {
        LinExpr::constant(self) - e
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
    pub fn add_square(&mut self, e: impl Into<LinExpr>, weight: f64) -> &mut Self {
        let e = e.into();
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

impl From<&LinExpr> for QuadExpr {
    fn from(linear: &LinExpr) -> Self {
        QuadExpr::from(linear.clone())
    }
}

/// Lets builders that take `impl Into<QuadExpr>` accept a borrowed expression (cloned).
impl From<&QuadExpr> for QuadExpr {
    fn from(e: &QuadExpr) -> Self {
        e.clone()
    }
}

impl From<VarId> for QuadExpr {
    fn from(v: VarId) -> Self {
        QuadExpr::from(LinExpr::from(v))
    }
}

impl From<f64> for QuadExpr {
    fn from(c: f64) -> Self {
        QuadExpr::from(LinExpr::constant(c))
    }
}

impl<R: Into<QuadExpr>> AddAssign<R> for QuadExpr {
    fn add_assign(&mut self, rhs: R) {
        let r = rhs.into();
        self.quad.extend(r.quad);
        self.linear += r.linear;
    }
}

impl<R: Into<QuadExpr>> Add<R> for QuadExpr {
    type Output = QuadExpr;
    fn add(mut self, rhs: R) -> QuadExpr {
        self += rhs;
        self
    }
}

impl<R: Into<QuadExpr>> SubAssign<R> for QuadExpr {
    fn sub_assign(&mut self, rhs: R) {
        let r: QuadExpr = rhs.into();
        *self += r * -1.0;
    }
}

impl<R: Into<QuadExpr>> Sub<R> for QuadExpr {
    type Output = QuadExpr;
    fn sub(mut self, rhs: R) -> QuadExpr {
        self -= rhs;
        self
    }
}

impl Mul<f64> for QuadExpr {
    type Output = QuadExpr;
    fn mul(mut self, k: f64) -> QuadExpr {
        for t in &mut self.quad {
            t.2 *= k;
        }
        self.linear = self.linear * k;
        self
    }
}

impl Mul<QuadExpr> for f64 {
    type Output = QuadExpr;
    fn mul(self, e: QuadExpr) -> QuadExpr {
        e * self
    }
}

impl Neg for QuadExpr {
    type Output = QuadExpr;
    fn neg(self) -> QuadExpr {
        self * -1.0
    }
}

/// Something with a value at a point `x`: a variable, a linear or a
/// quadratic expression (see [`crate::solver::Solution::eval`]).
pub trait Expression {
    /// The value at `x` (`NaN` when `x` lacks one of its variables).
    fn eval_at(&self, x: &[f64]) -> f64;
}

impl Expression for VarId {
    fn eval_at(&self, x: &[f64]) -> f64 {
        x.get(self.0).copied().unwrap_or(f64::NAN)
    }
}

impl Expression for LinExpr {
    fn eval_at(&self, x: &[f64]) -> f64 {
        self.eval(x)
    }
}

impl Expression for QuadExpr {
    fn eval_at(&self, x: &[f64]) -> f64 {
        self.eval(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn vars() -> (VarId, VarId) {
        (VarId(0), VarId(1))
    }

    #[test]
    fn borrowed_and_owned_expressions_convert_alike() {
        let (x, y) = vars();
        let e = 2.0 * x + y - 1.0;
        assert_eq!(LinExpr::from(&e), e);
        assert_eq!(QuadExpr::from(&e), QuadExpr::from(e.clone()));
        assert_eq!(x * 3.0, 3.0 * x);
        assert_eq!((1.0 - x).eval(&[3.0]), -2.0);
        assert_eq!((1.0 + (x - 2.0)).eval(&[3.0]), 2.0);
        assert_eq!((1.0 - (2.0 * x)).eval(&[3.0]), -5.0);
    }

    #[test]
    fn products_of_variables_and_affine_expressions() {
        let (x, y) = vars();
        let at = [2.0, -3.0];
        assert_eq!((x * y).eval(&at), -6.0);
        assert_eq!((x * x).eval(&at), 4.0);
        // (x - 1)(y + 2) at (2, -3) = 1 * -1
        let q = (x - 1.0) * (y + 2.0);
        assert_eq!(q.eval(&at), -1.0);
        assert_eq!(((x - 1.0) * y).eval(&at), -3.0);
        assert_eq!((x * (y + 2.0)).eval(&at), -2.0);
        // sums, differences and scaling of quadratics
        let s = 2.0 * (x * y) + x - 1.0;
        assert_eq!(s.eval(&at), -12.0 + 2.0 - 1.0);
        assert_eq!((-(x * y) - (y * y)).eval(&at), 6.0 - 9.0);
        let mut sq = QuadExpr::new();
        sq.add_square(x - 1.0, 2.0);
        assert_eq!(sq.eval(&at), 2.0);
    }

    #[test]
    fn expressions_evaluate_to_nan_outside_x() {
        let (x, y) = vars();
        assert!(y.eval_at(&[1.0]).is_nan());
        assert!((x + y).eval_at(&[1.0]).is_nan());
        assert_eq!((x * x).eval_at(&[3.0]), 9.0);
    }
}
