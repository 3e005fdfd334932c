//! Per-backend options, passed through the registry
//! ([`super::SolveRequest::options`], [`super::backend_with`]).
//!
//! Every field defaults to the values the backends used before they had
//! options, so `BackendOptions::default()` solves exactly as the plain
//! registry does.
use crate::linalg::KktSettings;
use crate::solver::SolveError;

use super::bnb::BnbOptions;
use super::sqp::SqpOptions;

/// Options of every registered backend; a backend reads its own field (and
/// `sqp` and `bnb` hand the convex backend its field too).
///
/// ```
/// use modeplan::backends::{BackendOptions, BnbOptions, SqpOptions};
/// let o = BackendOptions {
///     sqp: SqpOptions { starts: 4, ..SqpOptions::default() },
///     bnb: BnbOptions { node_limit: 50, ..BnbOptions::default() },
///     ..BackendOptions::default()
/// };
/// assert!(o.validate().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BackendOptions {
    /// The direct `kkt` backend: regularisation and refinement.
    pub kkt: KktSettings,
    /// The `clarabel` interior-point backend.
    pub clarabel: ClarabelOptions,
    /// The `osqp` ADMM backend.
    pub osqp: OsqpOptions,
    /// The `highs` backend.
    pub highs: HighsOptions,
    /// The `sqp` backend.
    pub sqp: SqpOptions,
    /// The `bnb` backend (node limit and gaps included).
    pub bnb: BnbOptions,
}

impl BackendOptions {
    /// Checks every backend's options (not only those of the backend used).
    pub fn validate(&self) -> Result<(), SolveError> {
        self.kkt.validate()?;
        self.clarabel.validate()?;
        self.osqp.validate()?;
        self.highs.validate()?;
        self.sqp.validate()?;
        self.bnb.validate()
    }
}

/// Options of the `clarabel` backend (the rest of Clarabel's settings
/// follow [`crate::solver::Settings`] or Clarabel's defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct ClarabelOptions {
    /// Equilibrate (rescale) the data before solving (Clarabel's default: on).
    pub equilibrate: bool,
    /// Drop rows with infinite bounds before solving (Clarabel's default: on).
    pub presolve: bool,
    /// Largest fraction of the step to the cone boundary, in `(0, 1]`
    /// (`None`: Clarabel's default).
    pub max_step_fraction: Option<f64>,
    /// Constant static regularisation of the KKT system, `> 0`
    /// (`None`: Clarabel's default).
    pub static_regularization: Option<f64>,
}

impl Default for ClarabelOptions {
    fn default() -> Self {
        ClarabelOptions {
            equilibrate: true,
            presolve: true,
            max_step_fraction: None,
            static_regularization: None,
        }
    }
}

impl ClarabelOptions {
    /// Checks that every option is in range.
    pub fn validate(&self) -> Result<(), SolveError> {
        let bad = |m: &str| Err(SolveError::InvalidSettings(format!("clarabel: {m}")));
        if self
            .max_step_fraction
            .is_some_and(|f| !(f.is_finite() && f > 0.0 && f <= 1.0))
        {
            return bad("max_step_fraction must be in (0, 1]");
        }
        if self
            .static_regularization
            .is_some_and(|r| !(r.is_finite() && r > 0.0))
        {
            return bad("static_regularization must be finite and > 0");
        }
        Ok(())
    }
}

/// Options of the `osqp` backend (the rest of OSQP's settings follow
/// [`crate::solver::Settings`] or OSQP's defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct OsqpOptions {
    /// Polish the ADMM solution (a polished solution is `Optimal`, else
    /// `AlmostOptimal`).
    pub polish: bool,
    /// Initial ADMM step size `rho`, `> 0` (`None`: OSQP's default).
    pub rho: Option<f64>,
    /// Relaxation parameter, in `(0, 2)` (`None`: OSQP's default).
    pub alpha: Option<f64>,
}

impl Default for OsqpOptions {
    fn default() -> Self {
        OsqpOptions {
            polish: true,
            rho: None,
            alpha: None,
        }
    }
}

impl OsqpOptions {
    /// Checks that every option is in range.
    pub fn validate(&self) -> Result<(), SolveError> {
        let bad = |m: &str| Err(SolveError::InvalidSettings(format!("osqp: {m}")));
        if self.rho.is_some_and(|r| !(r.is_finite() && r > 0.0)) {
            return bad("rho must be finite and > 0");
        }
        if self.alpha.is_some_and(|a| !(a.is_finite() && a > 0.0 && a < 2.0)) {
            return bad("alpha must be in (0, 2)");
        }
        Ok(())
    }
}

/// Options of the `highs` backend (the rest of HiGHS's options follow
/// [`crate::solver::Settings`] or HiGHS's defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct HighsOptions {
    /// Run HiGHS's presolve (HiGHS's default: on).
    pub presolve: bool,
    /// Absolute gap of a MILP (`mip_abs_gap`; 1e-6, HiGHS's default and bnb's).
    pub mip_gap_abs: f64,
    /// Relative gap of a MILP (`mip_rel_gap`; 1e-6 as bnb's, where HiGHS's
    /// own default is 1e-4).
    pub mip_gap_rel: f64,
}

impl Default for HighsOptions {
    fn default() -> Self {
        HighsOptions {
            presolve: true,
            mip_gap_abs: 1e-6,
            mip_gap_rel: 1e-6,
        }
    }
}

impl HighsOptions {
    /// Checks that every option is in range.
    pub fn validate(&self) -> Result<(), SolveError> {
        let gap_ok = |g: f64| g.is_finite() && g >= 0.0;
        if !gap_ok(self.mip_gap_abs) || !gap_ok(self.mip_gap_rel) {
            return Err(SolveError::InvalidSettings(
                "highs: MIP gaps must be finite and >= 0".into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(BackendOptions::default().validate(), Ok(()));
    }

    #[test]
    fn every_out_of_range_option_is_a_typed_error() {
        let bad: Vec<BackendOptions> = vec![
            BackendOptions {
                kkt: KktSettings {
                    rho_rel: -1.0,
                    ..KktSettings::default()
                },
                ..BackendOptions::default()
            },
            BackendOptions {
                clarabel: ClarabelOptions {
                    max_step_fraction: Some(1.5),
                    ..ClarabelOptions::default()
                },
                ..BackendOptions::default()
            },
            BackendOptions {
                clarabel: ClarabelOptions {
                    static_regularization: Some(0.0),
                    ..ClarabelOptions::default()
                },
                ..BackendOptions::default()
            },
            BackendOptions {
                osqp: OsqpOptions {
                    rho: Some(f64::NAN),
                    ..OsqpOptions::default()
                },
                ..BackendOptions::default()
            },
            BackendOptions {
                osqp: OsqpOptions {
                    alpha: Some(2.0),
                    ..OsqpOptions::default()
                },
                ..BackendOptions::default()
            },
            BackendOptions {
                highs: HighsOptions {
                    mip_gap_rel: f64::INFINITY,
                    ..HighsOptions::default()
                },
                ..BackendOptions::default()
            },
            BackendOptions {
                sqp: SqpOptions {
                    starts: 0,
                    ..SqpOptions::default()
                },
                ..BackendOptions::default()
            },
            BackendOptions {
                bnb: BnbOptions {
                    node_limit: 0,
                    ..BnbOptions::default()
                },
                ..BackendOptions::default()
            },
            BackendOptions {
                bnb: BnbOptions {
                    mip_gap_rel: -1e-3,
                    ..BnbOptions::default()
                },
                ..BackendOptions::default()
            },
        ];
        for o in bad {
            let e = o.validate().unwrap_err();
            assert!(matches!(e, SolveError::InvalidSettings(_)), "{o:?}: {e}");
        }
    }
}
