//! What a problem contains, recorded as it is built.
use std::fmt;

/// One kind of content a problem may have; backends declare which they support.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[non_exhaustive]
pub enum Attribute {
    /// A quadratic term in the objective (`P != 0`).
    QuadraticCost,
    /// Linear equality constraints (`l = u`).
    LinearEqualities,
    /// Linear inequality / range constraints.
    LinearInequalities,
    /// Finite bounds on continuous variables.
    VariableBounds,
    /// Convex quadratic constraints `x'Qx + a'x <= b` with `Q` PSD.
    ConvexQuadraticConstraints,
    /// Non-convex quadratic constraints.
    NonconvexQuadraticConstraints,
    /// Binary variables.
    BinaryVariables,
    /// Complementarity constraints `0 <= f(x) ⊥ g(x) >= 0`.
    Complementarity,
    /// Indicator constraints (`z = 1` implies a linear constraint).
    Indicators,
}

impl Attribute {
    /// Every attribute, in declaration order.
    pub const ALL: [Attribute; 9] = [
        Attribute::QuadraticCost,
        Attribute::LinearEqualities,
        Attribute::LinearInequalities,
        Attribute::VariableBounds,
        Attribute::ConvexQuadraticConstraints,
        Attribute::NonconvexQuadraticConstraints,
        Attribute::BinaryVariables,
        Attribute::Complementarity,
        Attribute::Indicators,
    ];

    const fn bit(self) -> u16 {
        1 << (self as u16)
    }

    /// A short human name.
    pub fn name(self) -> &'static str {
        match self {
            Attribute::QuadraticCost => "quadratic cost",
            Attribute::LinearEqualities => "linear equalities",
            Attribute::LinearInequalities => "linear inequalities",
            Attribute::VariableBounds => "variable bounds",
            Attribute::ConvexQuadraticConstraints => "convex quadratic constraints",
            Attribute::NonconvexQuadraticConstraints => "non-convex quadratic constraints",
            Attribute::BinaryVariables => "binary variables",
            Attribute::Complementarity => "complementarity constraints",
            Attribute::Indicators => "indicator constraints",
        }
    }
}

impl fmt::Display for Attribute {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A set of [`Attribute`]s.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Attributes(u16);

impl Attributes {
    /// The empty set.
    pub const fn empty() -> Self {
        Attributes(0)
    }

    /// The set of the given attributes (usable in constants).
    pub const fn of(list: &[Attribute]) -> Self {
        let mut s = Attributes::empty();
        let mut i = 0;
        while i < list.len() {
            s.insert(list[i]);
            i += 1;
        }
        s
    }

    /// Adds an attribute.
    pub const fn insert(&mut self, a: Attribute) {
        self.0 |= a.bit();
    }

    /// Whether the set holds `a`.
    pub const fn contains(&self, a: Attribute) -> bool {
        self.0 & a.bit() != 0
    }

    /// Whether the set shares an attribute with `other`.
    pub const fn intersects(&self, other: &Attributes) -> bool {
        self.0 & other.0 != 0
    }

    /// The attributes in the set.
    pub fn iter(&self) -> impl Iterator<Item = Attribute> + '_ {
        Attribute::ALL.into_iter().filter(|a| self.contains(*a))
    }

    /// The first attribute of `self` that `supported` lacks.
    pub fn first_missing(&self, supported: &Attributes) -> Option<Attribute> {
        self.iter().find(|a| !supported.contains(*a))
    }

    /// True when every attribute of `self` is in `other`.
    pub const fn is_subset(&self, other: &Attributes) -> bool {
        self.0 & !other.0 == 0
    }
}

impl fmt::Display for Attributes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<&str> = self.iter().map(Attribute::name).collect();
        if names.is_empty() {
            f.write_str("(none)")
        } else {
            f.write_str(&names.join(", "))
        }
    }
}
