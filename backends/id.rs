//! Backend names: [`BackendId`], one per line of the registry.
use std::cmp::Ordering;
use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{Registration, REGISTRY};
use crate::ir::Attributes;
use crate::solver::{Capabilities, SolveError};

/// A registered backend, by name (`kkt`, `clarabel`, ...): one line of
/// `REGISTRY`, compiled in or not.
///
/// Serialised as its [`name`](BackendId::name):
///
/// ```
/// use modeplan::backends::BackendId;
/// assert_eq!(serde_json::to_string(&BackendId::Clarabel).unwrap(), "\"clarabel\"");
/// let b: BackendId = serde_json::from_str("\"bnb\"").unwrap();
/// assert_eq!(b, BackendId::Bnb);
/// assert!(serde_json::from_str::<BackendId>("\"nope\"").is_err());
/// ```
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub struct BackendId(pub(super) &'static str);

#[allow(non_upper_case_globals)]
impl BackendId {
    /// Direct sparse `LDL'` of the KKT system for equality-constrained QPs (pure Rust, always compiled).
    pub const Kkt: BackendId = BackendId("kkt");
    /// Interior point for convex QPs and QCQPs (second-order cones), via the clarabel crate.
    pub const Clarabel: BackendId = BackendId("clarabel");
    /// ADMM for convex QPs, via the osqp crate (needs cmake).
    pub const Osqp: BackendId = BackendId("osqp");
    /// Simplex, active-set QP and MIP solver for LPs, convex QPs and MILPs,
    /// via the highs crate (needs cmake and libclang).
    pub const Highs: BackendId = BackendId("highs");
    /// Sequential QP (trust region, l1 merit) for non-convex quadratic
    /// constraints, over the convex backend ([`convex_backend_id`]).
    pub const Sqp: BackendId = BackendId("sqp");
    /// Branch and bound over binaries, complementarity pairs and
    /// indicators, relaxations by the convex backend ([`convex_backend_id`]).
    pub const Bnb: BackendId = BackendId("bnb");

    /// Every registered backend, in the chooser's order of preference.
    pub const ALL: [BackendId; REGISTRY.len()] = {
        let mut out = [BackendId(""); REGISTRY.len()];
        let mut i = 0;
        while i < REGISTRY.len() {
            out[i] = REGISTRY[i].id;
            i += 1;
        }
        out
    };

    pub(super) fn registration(self) -> &'static Registration {
        // Every `BackendId` comes from the table (its constructor is private
        // to this module and the constants are checked by a test).
        REGISTRY.iter().find(|r| r.id == self).unwrap_or(&REGISTRY[0])
    }

    pub(super) fn position(self) -> usize {
        REGISTRY.iter().position(|r| r.id == self).unwrap_or(usize::MAX)
    }

    /// The backend's name as used on the command line.
    pub fn name(self) -> &'static str {
        self.0
    }

    /// The cargo feature that compiles it in (`None`: always compiled).
    pub fn feature(self) -> Option<&'static str> {
        self.registration().compiled.feature
    }

    /// Whether it is usable in this build (for `sqp` and `bnb`, which are
    /// always compiled: whether a convex backend is compiled in for them to call).
    pub fn is_compiled(self) -> bool {
        self.registration().usable()
    }

    /// What it declares it accepts (for `sqp` and `bnb`: over `clarabel`).
    pub fn capabilities(self) -> Capabilities {
        self.registration().capabilities
    }

    /// The attributes the chooser picks it for (empty: any problem it accepts).
    pub fn chosen_for(self) -> Attributes {
        self.registration().chosen_for
    }
}

impl fmt::Display for BackendId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Debug for BackendId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "BackendId({})", self.name())
    }
}

/// In the chooser's order of preference.
impl Ord for BackendId {
    fn cmp(&self, other: &Self) -> Ordering {
        self.position().cmp(&other.position())
    }
}

impl PartialOrd for BackendId {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl FromStr for BackendId {
    type Err = SolveError;
    fn from_str(s: &str) -> Result<Self, SolveError> {
        BackendId::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| SolveError::UnknownBackend(s.to_string()))
    }
}

impl Serialize for BackendId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for BackendId {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        s.parse().map_err(serde::de::Error::custom)
    }
}
