//! The [`Problem`]: variables, objective and typed constraints, with a builder.
use super::attributes::{Attribute, Attributes};
use super::expr::{canonical, LinExpr, LinearConstraint, QuadExpr, VarId};
use super::sparse::CscMatrix;

/// Whether a variable is continuous or binary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarKind {
    /// A real variable with optional bounds.
    Continuous,
    /// A variable in `{0, 1}`.
    Binary,
}

/// A decision variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Optional name (used by the LP writer and in messages).
    pub name: Option<String>,
    /// Continuous or binary.
    pub kind: VarKind,
    /// Lower bound (`-inf` when free).
    pub lower: f64,
    /// Upper bound (`+inf` when free).
    pub upper: f64,
}

macro_rules! handle {
    ($(#[$doc:meta])* $name:ident) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub struct $name(pub(crate) usize);
        impl $name {
            /// The handle's position among constraints of its kind (and in
            /// the matching dual vector of a `Solution`).
            pub fn index(self) -> usize {
                self.0
            }
        }
    };
}

handle!(
    /// Handle of a linear range constraint.
    LinId
);
handle!(
    /// Handle of a quadratic constraint.
    QuadId
);
handle!(
    /// Handle of a complementarity constraint.
    CompId
);
handle!(
    /// Handle of an indicator constraint.
    IndId
);

/// A stored linear range constraint `lower <= sum coeffs <= upper`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearRow {
    /// `(variable index, coefficient)`, sorted, unique.
    pub coeffs: Vec<(usize, f64)>,
    /// Lower bound (`-inf` allowed).
    pub lower: f64,
    /// Upper bound (`+inf` allowed).
    pub upper: f64,
}

impl LinearRow {
    /// True when `lower == upper`.
    pub fn is_equality(&self) -> bool {
        self.lower == self.upper
    }

    /// `a'x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.coeffs.iter().map(|&(i, c)| c * x[i]).sum()
    }

    /// How far `a'x` lies outside `[lower, upper]` (0 inside).
    pub fn violation(&self, x: &[f64]) -> f64 {
        let v = self.eval(x);
        (self.lower - v).max(v - self.upper).max(0.0)
    }
}

/// A stored quadratic constraint `x'Qx + a'x <= rhs`.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadRow {
    /// Upper triangle of the symmetric `Q`: `(i, j, Q_ij)` with `i <= j`, unique.
    pub q_upper: Vec<(usize, usize, f64)>,
    /// `(variable index, a_i)`, sorted, unique.
    pub coeffs: Vec<(usize, f64)>,
    /// Right-hand side.
    pub rhs: f64,
    /// Whether `Q` is positive semidefinite (decided when added).
    pub convex: bool,
}

impl QuadRow {
    /// `x'Qx + a'x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        let quad: f64 = self
            .q_upper
            .iter()
            .map(|&(i, j, q)| {
                if i == j {
                    q * x[i] * x[i]
                } else {
                    2.0 * q * x[i] * x[j]
                }
            })
            .sum();
        quad + self.coeffs.iter().map(|&(i, c)| c * x[i]).sum::<f64>()
    }

    /// Gradient `2Qx + a` as sparse `(index, value)` pairs (indices may repeat).
    pub fn gradient(&self, x: &[f64]) -> Vec<(usize, f64)> {
        let mut g: Vec<(usize, f64)> = self.coeffs.clone();
        for &(i, j, q) in &self.q_upper {
            if i == j {
                g.push((i, 2.0 * q * x[i]));
            } else {
                g.push((i, 2.0 * q * x[j]));
                g.push((j, 2.0 * q * x[i]));
            }
        }
        g
    }
}

/// An affine function `sum coeffs + constant` stored by variable index.
#[derive(Debug, Clone, PartialEq)]
pub struct Affine {
    /// `(variable index, coefficient)`, sorted, unique.
    pub coeffs: Vec<(usize, f64)>,
    /// Constant term.
    pub constant: f64,
}

impl Affine {
    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant + self.coeffs.iter().map(|&(i, c)| c * x[i]).sum::<f64>()
    }
}

/// `0 <= f(x) ⊥ g(x) >= 0`: both non-negative and at least one zero.
#[derive(Debug, Clone, PartialEq)]
pub struct Complementarity {
    /// `f`.
    pub f: Affine,
    /// `g`.
    pub g: Affine,
}

/// `binary == active_value` implies `row`.
#[derive(Debug, Clone, PartialEq)]
pub struct Indicator {
    /// Index of the binary variable.
    pub binary: usize,
    /// The value of the binary that switches the constraint on.
    pub active_value: bool,
    /// The implied linear constraint.
    pub row: LinearRow,
}

/// The objective `1/2 x'Px + q'x + c`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Objective {
    /// Entries `(i, j, P_ij)` of the upper triangle (`i <= j`), possibly repeated (summed).
    pub p_upper: Vec<(usize, usize, f64)>,
    /// Linear part, one entry per variable.
    pub q: Vec<f64>,
    /// Constant.
    pub c: f64,
    /// True while every quadratic term came from a sum of squares with a
    /// non-negative weight, so `P` is PSD without a numerical check.
    pub psd_by_construction: bool,
}

/// An optimisation problem in the modeplan IR.
///
/// ```
/// use modeplan::ir::Problem;
/// let mut p = Problem::new();
/// let x = p.add_var("x", 0.0, 10.0);
/// let y = p.add_var("y", f64::NEG_INFINITY, f64::INFINITY);
/// p.add_squared_cost(&(x - 3.0), 1.0); // (x - 3)^2
/// p.add_squared_cost(&(y + 1.0), 2.0); // 2 (y + 1)^2
/// let c = p.add_constraint((x + y).eq(1.0));
/// assert_eq!(p.num_vars(), 2);
/// assert_eq!(c.index(), 0);
/// assert!(p.validate().is_ok());
/// ```
///
/// Rows, costs and constraints are built from typed expressions; the
/// by-index builders are internal:
///
/// ```compile_fail
/// let mut p = modeplan::ir::Problem::new();
/// p.add_free_var();
/// p.add_linear_raw(vec![(0, 1.0)], 0.0, 1.0);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub(crate) vars: Vec<Variable>,
    pub(crate) objective: Objective,
    pub(crate) linear: Vec<LinearRow>,
    pub(crate) quadratic: Vec<QuadRow>,
    pub(crate) complementarity: Vec<Complementarity>,
    pub(crate) indicators: Vec<Indicator>,
    pub(crate) attributes: Attributes,
}

impl Default for Problem {
    fn default() -> Self {
        Self::new()
    }
}

impl Problem {
    /// An empty problem.
    pub fn new() -> Self {
        Problem {
            vars: Vec::new(),
            objective: Objective {
                psd_by_construction: true,
                ..Objective::default()
            },
            linear: Vec::new(),
            quadratic: Vec::new(),
            complementarity: Vec::new(),
            indicators: Vec::new(),
            attributes: Attributes::empty(),
        }
    }

    // ---------------------------------------------------------------- variables

    /// Adds a continuous variable with bounds (use infinities for none).
    pub fn add_var(&mut self, name: &str, lower: f64, upper: f64) -> VarId {
        let name = (!name.is_empty()).then(|| name.to_string());
        self.push_var(name, VarKind::Continuous, lower, upper)
    }

    /// Adds an unnamed free continuous variable.
    pub fn add_free_var(&mut self) -> VarId {
        self.push_var(None, VarKind::Continuous, f64::NEG_INFINITY, f64::INFINITY)
    }

    /// Adds `n` unnamed free continuous variables.
    pub fn add_free_vars(&mut self, n: usize) -> Vec<VarId> {
        self.vars.reserve(n);
        self.objective.q.reserve(n);
        (0..n).map(|_| self.add_free_var()).collect()
    }

    /// Adds a binary variable.
    pub fn add_binary(&mut self, name: &str) -> VarId {
        let name = (!name.is_empty()).then(|| name.to_string());
        self.attributes.insert(Attribute::BinaryVariables);
        self.push_var(name, VarKind::Binary, 0.0, 1.0)
    }

    fn push_var(&mut self, name: Option<String>, kind: VarKind, lower: f64, upper: f64) -> VarId {
        if kind == VarKind::Continuous && (lower.is_finite() || upper.is_finite()) {
            self.attributes.insert(Attribute::VariableBounds);
        }
        self.vars.push(Variable {
            name,
            kind,
            lower,
            upper,
        });
        self.objective.q.push(0.0);
        VarId(self.vars.len() - 1)
    }

    /// Changes the bounds of a variable.
    pub fn set_bounds(&mut self, v: VarId, lower: f64, upper: f64) {
        if let Some(var) = self.vars.get_mut(v.0) {
            var.lower = lower;
            var.upper = upper;
            if var.kind == VarKind::Continuous && (lower.is_finite() || upper.is_finite()) {
                self.attributes.insert(Attribute::VariableBounds);
            }
        }
    }

    /// The id of variable `index`, if it exists.
    pub fn var(&self, index: usize) -> Option<VarId> {
        (index < self.vars.len()).then_some(VarId(index))
    }

    // ---------------------------------------------------------------- objective

    /// Adds a quadratic expression to the objective (terms `c x_i x_j` and
    /// the affine part). A square `c x_i^2` with `c >= 0` keeps the cost
    /// convex by construction; any other quadratic term leaves convexity to
    /// a numerical check.
    ///
    /// ```
    /// use modeplan::ir::Problem;
    /// let mut p = Problem::new();
    /// let x = p.add_free_var();
    /// let y = p.add_free_var();
    /// p.add_objective(x * x + y * y + 0.5 * (x * y) - 2.0 * x); // by value
    /// let q = 3.0 * (y * y);
    /// p.add_objective(&q); // or borrowed
    /// assert_eq!(p.objective_value(&[1.0, 2.0]), 1.0 + 4.0 + 1.0 - 2.0 + 12.0);
    /// ```
    pub fn add_objective(&mut self, e: impl Into<QuadExpr>) {
        let e = e.into();
        for &(i, j, c) in &e.quad {
            if c == 0.0 {
                continue;
            }
            let (a, b) = (i.0.min(j.0), i.0.max(j.0));
            // c x_a x_b = 1/2 x'Px with P_aa = 2c, or P_ab = P_ba = c.
            let p = if a == b { 2.0 * c } else { c };
            self.objective.p_upper.push((a, b, p));
            if !(a == b && c >= 0.0) {
                self.objective.psd_by_construction = false;
            }
            self.attributes.insert(Attribute::QuadraticCost);
        }
        self.add_linear_objective(e.linear);
    }

    /// Adds an affine expression to the objective.
    ///
    /// ```
    /// use modeplan::ir::Problem;
    /// let mut p = Problem::new();
    /// let x = p.add_free_var();
    /// p.add_linear_objective(2.0 * x + 1.0);
    /// p.add_linear_objective(x); // a variable is an expression too
    /// assert_eq!(p.objective().q, vec![3.0]);
    /// assert_eq!(p.objective_value(&[2.0]), 7.0);
    /// ```
    pub fn add_linear_objective(&mut self, e: impl Into<LinExpr>) {
        let e = e.into();
        for &(v, c) in &e.terms {
            if let Some(q) = self.objective.q.get_mut(v.0) {
                *q += c;
            } else {
                // Out-of-range variable: keep it visible to validation.
                self.objective.p_upper.push((v.0, v.0, f64::NAN));
            }
        }
        self.objective.c += e.constant;
    }

    /// Adds `weight * e^2` to the objective. With `weight >= 0` the cost
    /// stays convex by construction (no numerical convexity check needed).
    ///
    /// ```
    /// use modeplan::ir::{LinExpr, Problem};
    /// let mut p = Problem::new();
    /// let x = p.add_free_var();
    /// p.add_squared_cost(x - 1.0, 1.0); // (x - 1)^2, by value
    /// let e = LinExpr::from(x);
    /// p.add_squared_cost(&e, 2.0); // 2 x^2, borrowed
    /// assert_eq!(p.objective_value(&[3.0]), 4.0 + 18.0);
    /// ```
    pub fn add_squared_cost(&mut self, e: impl Into<LinExpr>, weight: f64) {
        let e = e.into();
        let t = e.canonical_terms();
        for (a, &(i, ci)) in t.iter().enumerate() {
            for &(j, cj) in &t[a..] {
                // 1/2 x'Px = w (sum c x)^2: P_ii = 2 w c_i^2, P_ij = 2 w c_i c_j.
                self.objective.p_upper.push((i, j, 2.0 * weight * ci * cj));
            }
            if let Some(q) = self.objective.q.get_mut(i) {
                *q += 2.0 * weight * e.constant * ci;
            }
        }
        self.objective.c += weight * e.constant * e.constant;
        if !t.is_empty() && weight != 0.0 {
            self.attributes.insert(Attribute::QuadraticCost);
        }
        if weight < 0.0 || weight.is_nan() {
            self.objective.psd_by_construction = false;
        }
    }

    /// Adds `value` to the entry `P_ij` (and `P_ji`) of the objective's
    /// `1/2 x'Px` (so `add_objective_p(i, i, 2.0)` adds `x_i^2`).
    pub(crate) fn add_objective_p(&mut self, i: usize, j: usize, value: f64) {
        if value != 0.0 {
            self.objective.p_upper.push((i.min(j), i.max(j), value));
            self.attributes.insert(Attribute::QuadraticCost);
            let diag_nonneg = i == j && value >= 0.0;
            if !diag_nonneg {
                self.objective.psd_by_construction = false;
            }
        }
    }

    /// Adds `value` to `q_i`.
    pub(crate) fn add_objective_q(&mut self, i: usize, value: f64) {
        match self.objective.q.get_mut(i) {
            Some(q) => *q += value,
            None => self.objective.p_upper.push((i, i, f64::NAN)),
        }
    }

    /// Adds a constant to the objective.
    pub fn add_objective_constant(&mut self, c: f64) {
        self.objective.c += c;
    }

    // ---------------------------------------------------------------- constraints

    /// Adds a linear range constraint built with [`LinExpr::eq`], `le`, `ge` or `between`.
    pub fn add_constraint(&mut self, c: LinearConstraint) -> LinId {
        let k = c.expr.constant;
        let coeffs = c.expr.canonical_terms();
        self.add_linear_raw(coeffs, c.lower - k, c.upper - k)
    }

    /// Adds `lower <= sum coeffs <= upper` by variable index (the fast path
    /// for generated problems). Repeated indices are summed.
    pub(crate) fn add_linear_raw(&mut self, coeffs: Vec<(usize, f64)>, lower: f64, upper: f64) -> LinId {
        let row = LinearRow {
            coeffs: canonical(coeffs),
            lower,
            upper,
        };
        self.record_row(&row);
        self.linear.push(row);
        LinId(self.linear.len() - 1)
    }

    fn record_row(&mut self, row: &LinearRow) {
        // A row free on both sides is still a range row (a vacuous one):
        // it must not reach backends that read every row as an equality.
        if row.is_equality() {
            self.attributes.insert(Attribute::LinearEqualities);
        } else {
            self.attributes.insert(Attribute::LinearInequalities);
        }
    }

    /// Changes the bounds of a linear constraint (for repeated solves).
    pub fn set_linear_bounds(&mut self, id: LinId, lower: f64, upper: f64) {
        if let Some(row) = self.linear.get_mut(id.0) {
            row.lower = lower;
            row.upper = upper;
            let r = row.clone();
            self.record_row(&r);
        }
    }

    /// Adds `e <= rhs` for a quadratic `e`; its convexity is decided here.
    ///
    /// ```
    /// use modeplan::ir::{Attribute, Problem};
    /// let mut p = Problem::new();
    /// let x = p.add_free_var();
    /// let y = p.add_free_var();
    /// p.add_quadratic_constraint(x * x + y * y, 1.0); // inside the unit disc: convex
    /// p.add_quadratic_constraint(-(x * x) - y * y, -0.25); // outside a disc: not convex
    /// assert!(p.attributes().contains(Attribute::ConvexQuadraticConstraints));
    /// assert!(p.attributes().contains(Attribute::NonconvexQuadraticConstraints));
    /// ```
    pub fn add_quadratic_constraint(&mut self, e: impl Into<QuadExpr>, rhs: f64) -> QuadId {
        let e = e.into();
        let mut q: Vec<(usize, usize, f64)> = Vec::new();
        for &(i, j, c) in &e.quad {
            let (a, b) = (i.0.min(j.0), i.0.max(j.0));
            // c x_a x_b = x'Qx with Q_aa = c, or Q_ab = Q_ba = c / 2.
            q.push((a, b, if a == b { c } else { 0.5 * c }));
        }
        q.sort_by_key(|t| (t.0, t.1));
        let mut qs: Vec<(usize, usize, f64)> = Vec::with_capacity(q.len());
        for (a, b, v) in q {
            match qs.last_mut() {
                Some(l) if l.0 == a && l.1 == b => l.2 += v,
                _ => qs.push((a, b, v)),
            }
        }
        qs.retain(|t| t.2 != 0.0);
        let convex = super::convex::small_is_psd(&qs);
        let row = QuadRow {
            q_upper: qs,
            coeffs: e.linear.canonical_terms(),
            rhs: rhs - e.linear.constant,
            convex,
        };
        self.attributes.insert(if row.convex {
            Attribute::ConvexQuadraticConstraints
        } else {
            Attribute::NonconvexQuadraticConstraints
        });
        self.quadratic.push(row);
        QuadId(self.quadratic.len() - 1)
    }

    /// Adds `0 <= f(x) ⊥ g(x) >= 0`.
    ///
    /// ```
    /// use modeplan::ir::{Attribute, Problem};
    /// let mut p = Problem::new();
    /// let x = p.add_var("x", 0.0, 1.0);
    /// let y = p.add_var("y", 0.0, 1.0);
    /// p.add_complementarity(x, 1.0 - y);
    /// assert!(p.attributes().contains(Attribute::Complementarity));
    /// assert_eq!(p.max_violation(&[0.5, 0.5]), 0.5);
    /// assert_eq!(p.max_violation(&[0.0, 0.5]), 0.0);
    /// ```
    pub fn add_complementarity(&mut self, f: impl Into<LinExpr>, g: impl Into<LinExpr>) -> CompId {
        let (f, g) = (f.into(), g.into());
        self.attributes.insert(Attribute::Complementarity);
        self.complementarity.push(Complementarity {
            f: Affine {
                coeffs: f.canonical_terms(),
                constant: f.constant,
            },
            g: Affine {
                coeffs: g.canonical_terms(),
                constant: g.constant,
            },
        });
        CompId(self.complementarity.len() - 1)
    }

    /// Adds "`binary == active_value` implies `c`".
    pub fn add_indicator(&mut self, binary: VarId, active_value: bool, c: LinearConstraint) -> IndId {
        self.attributes.insert(Attribute::Indicators);
        let k = c.expr.constant;
        self.indicators.push(Indicator {
            binary: binary.0,
            active_value,
            row: LinearRow {
                coeffs: c.expr.canonical_terms(),
                lower: c.lower - k,
                upper: c.upper - k,
            },
        });
        IndId(self.indicators.len() - 1)
    }

    // ---------------------------------------------------------------- access

    /// Number of variables.
    pub fn num_vars(&self) -> usize {
        self.vars.len()
    }
    /// The variables.
    pub fn vars(&self) -> &[Variable] {
        &self.vars
    }
    /// The objective.
    pub fn objective(&self) -> &Objective {
        &self.objective
    }
    /// The linear constraints, indexed by [`LinId::index`].
    pub fn linear(&self) -> &[LinearRow] {
        &self.linear
    }
    /// The quadratic constraints, indexed by [`QuadId::index`].
    pub fn quadratic(&self) -> &[QuadRow] {
        &self.quadratic
    }
    /// The complementarity constraints.
    pub fn complementarity(&self) -> &[Complementarity] {
        &self.complementarity
    }
    /// The indicator constraints.
    pub fn indicators(&self) -> &[Indicator] {
        &self.indicators
    }
    /// What the problem contains.
    pub fn attributes(&self) -> Attributes {
        self.attributes
    }
    /// Indices of the binary variables.
    pub fn binaries(&self) -> Vec<usize> {
        (0..self.vars.len())
            .filter(|&i| self.vars[i].kind == VarKind::Binary)
            .collect()
    }

    /// The upper triangle of `P` as a CSC matrix (duplicates summed).
    pub fn p_upper_csc(&self) -> CscMatrix {
        let n = self.vars.len();
        CscMatrix::from_triplets(n, n, &self.objective.p_upper)
    }

    /// The matrix of the linear constraints (one row per [`LinId`]).
    pub fn linear_csc(&self) -> CscMatrix {
        let mut t = Vec::new();
        for (r, row) in self.linear.iter().enumerate() {
            t.extend(row.coeffs.iter().map(|&(c, v)| (r, c, v)));
        }
        CscMatrix::from_triplets(self.linear.len(), self.vars.len(), &t)
    }

    /// `1/2 x'Px + q'x + c`.
    pub fn objective_value(&self, x: &[f64]) -> f64 {
        let o = &self.objective;
        let mut v = o.c;
        for &(i, j, p) in &o.p_upper {
            let (xi, xj) = (
                x.get(i).copied().unwrap_or(f64::NAN),
                x.get(j).copied().unwrap_or(f64::NAN),
            );
            v += if i == j { 0.5 * p * xi * xi } else { p * xi * xj };
        }
        v + o.q.iter().zip(x).map(|(q, x)| q * x).sum::<f64>()
    }

    /// The largest violation at `x` of any bound, constraint, integrality
    /// or complementarity condition (0 when `x` is feasible).
    pub fn max_violation(&self, x: &[f64]) -> f64 {
        if x.len() != self.vars.len() || x.iter().any(|v| !v.is_finite()) {
            return f64::INFINITY;
        }
        let mut m: f64 = 0.0;
        for (v, &xi) in self.vars.iter().zip(x) {
            m = m.max(v.lower - xi).max(xi - v.upper);
            if v.kind == VarKind::Binary {
                m = m.max(xi.min(1.0 - xi).abs().min((xi - xi.round()).abs()));
            }
        }
        for r in &self.linear {
            m = m.max(r.violation(x));
        }
        for q in &self.quadratic {
            m = m.max(q.eval(x) - q.rhs);
        }
        for c in &self.complementarity {
            let (f, g) = (c.f.eval(x), c.g.eval(x));
            m = m.max(-f).max(-g).max(f.min(g));
        }
        for ind in &self.indicators {
            let z = x[ind.binary] > 0.5;
            if z == ind.active_value {
                m = m.max(ind.row.violation(x));
            }
        }
        m
    }
}
