//! Fitting the weight of the acceleration term to the demonstrations.
//!
//! The task's cost (`sum |x_{t+1} - x_t|^2` over the gripper, the paper's)
//! is least for one constant velocity between two rests. A robot under a
//! real controller speeds up and slows down instead, so without more the
//! trajectory QP's argmin runs ahead of a demonstration early in a phase and
//! behind it late, by centimetres, and only extra rows (which then bind
//! every plan) could pin its timing. An acceleration term
//! (`crate::traj::add_acceleration`) with weight `w` makes the cheapest
//! motion ramp as demonstrations do. `w` is chosen by the paper's loss: the
//! reconstruction error of the demonstrations through the argmin, with the
//! model's rows, over [`WEIGHTS`]; the smallest weight whose loss is within
//! [`super::MIN_GAIN`] of the lowest is kept, so constant-velocity
//! demonstrations keep 0.
use super::loss::Problem;
use super::LearnError;

/// The weights tried: 0, then half decades from 0.1 to 10^4. (The loss
/// need not be monotone in the weight: on idealised Reach it rises from 0
/// to 3 and then falls to its lowest at 10^4, which a local search from 0
/// would miss.)
pub const WEIGHTS: [f64; 12] = [0.0, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1e3, 3e3, 1e4];

/// The fitted weight and the loss at each of [`WEIGHTS`] (`None` where a
/// training QP is infeasible).
#[derive(Debug, Clone, PartialEq)]
pub struct AccelerationFit {
    /// The chosen weight.
    pub weight: f64,
    /// The loss with each weight of [`WEIGHTS`].
    pub losses: Vec<Option<f64>>,
}

/// Chooses the acceleration weight for the rows `modes` (unscaled).
pub(super) fn fit_acceleration(
    prob: &Problem<'_>,
    modes: &[Vec<Vec<f64>>],
) -> Result<AccelerationFit, LearnError> {
    let mut losses = Vec::with_capacity(WEIGHTS.len());
    for &w in &WEIGHTS {
        let trial = prob.with_acceleration(w);
        match trial.total(modes, false) {
            Ok((l, ..)) => losses.push(Some(l)),
            Err(LearnError::Infeasible { .. }) => losses.push(None),
            Err(e) => return Err(e),
        }
    }
    let lowest = losses.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    let weight = WEIGHTS
        .iter()
        .zip(&losses)
        .find(|(_, l)| l.is_some_and(|l| l <= lowest * (1.0 + super::MIN_GAIN)))
        .map_or(0.0, |(w, _)| *w);
    Ok(AccelerationFit { weight, losses })
}
