//! Choosing each mode's rows by **held-out reconstruction** (the default
//! [`Selection::HeldOut`]).
//!
//! The paper's learner minimises the reconstruction loss of the trajectory
//! QP's argmin. A mode needs only the rows that, together with the cost,
//! reproduce demonstrations it has not seen; every extra relation the
//! training demonstrations happen to satisfy (a constant velocity, a
//! start tied to its own goal) is a constraint the planner must then obey
//! too. So the count of rows per mode is chosen by the loss, not by the
//! spectrum:
//!
//! 1. **Candidates.** For each held-out demonstration `d`, each mode's
//!    candidates are the right singular vectors of the scaled step pairs
//!    `[x_t; x_{t+1}]` of the *other* demonstrations, smallest singular
//!    value first, with the fixed rows (continuity, invariances) excluded
//!    as in [`super::init::spectrum`]: the data's near-null space, exact or
//!    at noise level alike.
//! 2. **Loss.** `L(c) = sum_d ||x̂_d(c) - x_d||`: the argmin of demo `d`'s
//!    trajectory QP (its own start, goals and switch times) with the first
//!    `c_j` candidates of each mode `j` learned without it
//!    (leave-one-demonstration-out). With a single demonstration the loss
//!    is in-sample.
//! 3. **Coordinate descent on the counts.** Every mode starts at `k` rows
//!    (as many as determine `x_{t+1}` from `x_t`; at most the number of
//!    candidates). In turn, each mode tries every count from 0 to its
//!    number of candidates with the others held, and takes the fewest rows
//!    whose loss is within [`MIN_GAIN`] (relative) of the lowest, when that
//!    lowers the loss by at least `MIN_GAIN` or keeps it within `MIN_GAIN`
//!    with fewer rows. Sweeps repeat until none changes a count (at most
//!    [`MAX_SWEEPS`]). A mode's counts are solved in parallel; the result
//!    does not depend on the thread count.
//!
//!    Growing the counts one row at a time from zero does not work: the
//!    relations of a task help only together (on pick, "the block stays"
//!    in the approach, "the gripper is at the block" in the close, "the
//!    block moves with the gripper" in the carry), so no single added row
//!    lowers the loss much. Measured on five realistic pick
//!    demonstrations, forward selection stopped at 2 rows in all and a
//!    held-out loss of 10.3, against 2.3 for the coordinate descent.
//!
//! The final rows are the first `c_j` candidates computed from all
//! demonstrations.
use rayon::prelude::*;

use super::init::spectrum;
use super::loss::Problem;
use super::train::unscale;
use super::LearnError;
use crate::linalg::small::{norm, orthonormal_basis};

/// Relative lowering of the held-out loss a row must bring to be kept.
pub const MIN_GAIN: f64 = 1e-3;
/// Most sweeps of the coordinate descent over the modes' counts.
pub const MAX_SWEEPS: usize = 4;

/// How each mode's number of rows is chosen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Selection {
    /// Coordinate descent on the held-out reconstruction loss (module docs).
    HeldOut,
    /// Read off each mode's spectrum by the settings' null rule, then the
    /// plan-compatibility pass (the first version's learner).
    #[default]
    Spectrum,
}

/// What the selection measured.
#[derive(Debug, Clone, PartialEq)]
pub struct SelectionReport {
    /// Rows chosen per mode.
    pub counts: Vec<usize>,
    /// Held-out loss with no mode rows (the cost and fixed rows alone).
    pub initial_loss: f64,
    /// Held-out loss of the chosen counts.
    pub loss: f64,
    /// Loss evaluations made.
    pub evaluations: usize,
}

/// The scaled step pairs of mode `j` over the demonstrations `keep` says.
pub(super) fn mode_pairs(prob: &Problem<'_>, j: usize, keep: impl Fn(usize) -> bool) -> Vec<Vec<f64>> {
    let scales = &prob.scales;
    let mut pairs = Vec::new();
    for (d, demo) in prob.demos.iter().enumerate().filter(|(d, _)| keep(*d)) {
        for t in prob.segs[d][j].pairs.clone() {
            let mut row: Vec<f64> = demo.states[t].iter().zip(scales).map(|(v, s)| v / s).collect();
            row.extend(demo.states[t + 1].iter().zip(scales).map(|(v, s)| v / s));
            pairs.push(row);
        }
    }
    pairs
}

/// Candidate rows (scaled, best first) of each mode from the pairs `keep` says.
///
/// The pairs are scaled by each feature's RMS, as the rest of training is.
/// Scaling them by an estimate of each feature's noise instead (its median
/// absolute second difference) was measured worse: on five realistic pick
/// demonstrations with the expert's switch times, a held-out loss of 2.44
/// against 2.17.
pub(super) fn candidates(
    prob: &Problem<'_>,
    m: usize,
    fixed_scaled: &[Vec<f64>],
    keep: impl Fn(usize) -> bool + Copy,
) -> Vec<Vec<Vec<f64>>> {
    let n = 2 * prob.scales.len();
    let free = n.saturating_sub(fixed_scaled.len());
    let fixed_basis = orthonormal_basis(fixed_scaled);
    (0..m)
        .map(|j| {
            let (_, v) = spectrum(&mode_pairs(prob, j, keep), fixed_scaled, n);
            // The spectrum excludes the fixed directions only to within its
            // weighting: project them out exactly.
            v.into_iter()
                .take(free)
                .map(|mut r| {
                    for b in &fixed_basis {
                        let d: f64 = r.iter().zip(b).map(|(x, y)| x * y).sum();
                        r.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
                    }
                    let nr = norm(&r).max(f64::MIN_POSITIVE);
                    r.iter().map(|x| x / nr).collect()
                })
                .collect()
        })
        .collect()
}

/// Chooses the rows of each mode by held-out reconstruction (module docs).
pub(super) fn select_counts(
    prob: &Problem<'_>,
    m: usize,
    fixed_scaled: &[Vec<f64>],
) -> Result<SelectionReport, LearnError> {
    let n_demos = prob.demos.len();
    let folds: Vec<Vec<Vec<Vec<f64>>>> = if n_demos < 2 {
        vec![candidates(prob, m, fixed_scaled, |_| true)]
    } else {
        (0..n_demos)
            .into_par_iter()
            .map(|d| candidates(prob, m, fixed_scaled, |e| e != d))
            .collect()
    };
    let max: Vec<usize> = (0..m)
        .map(|j| folds.iter().map(|f| f[j].len()).min().unwrap_or(0))
        .collect();
    let loss = |c: &[usize]| -> Result<f64, LearnError> {
        let parts: Vec<Result<f64, LearnError>> = (0..n_demos)
            .into_par_iter()
            .map(|d| {
                let fold = &folds[if n_demos < 2 { 0 } else { d }];
                let modes: Vec<Vec<Vec<f64>>> = fold
                    .iter()
                    .zip(c)
                    .map(|(cands, &cj)| unscale(&cands[..cj], &prob.scales))
                    .collect();
                match prob.demo_loss(d, &modes, false) {
                    Ok((l, ..)) => Ok(l),
                    // Rows that contradict the goals of an unseen demo
                    // (hard rows only) explain nothing.
                    Err(LearnError::Infeasible { .. }) => Ok(f64::INFINITY),
                    Err(e) => Err(e),
                }
            })
            .collect();
        // Summed in demo order: deterministic whatever the thread count.
        parts.into_iter().try_fold(0.0, |acc, l| Ok(acc + l?))
    };
    let k = prob.scales.len();
    let mut counts: Vec<usize> = max.iter().map(|&x| x.min(k)).collect();
    let initial_loss = loss(&vec![0; m])?;
    let mut best = loss(&counts)?;
    let mut evaluations = 2;
    for _sweep in 0..MAX_SWEEPS {
        let mut changed = false;
        for j in 0..m {
            let options: Vec<usize> = (0..=max[j]).collect();
            let losses: Vec<Result<f64, LearnError>> = options
                .par_iter()
                .map(|&c| {
                    if c == counts[j] {
                        return Ok(best);
                    }
                    let mut t = counts.clone();
                    t[j] = c;
                    loss(&t)
                })
                .collect();
            evaluations += options.len() - 1;
            let losses: Vec<f64> = losses.into_iter().collect::<Result<_, _>>()?;
            let lowest = losses.iter().copied().fold(f64::INFINITY, f64::min);
            // The fewest rows within MIN_GAIN of the lowest loss.
            let Some(c) = options
                .iter()
                .copied()
                .find(|&c| losses[c] <= lowest * (1.0 + MIN_GAIN))
            else {
                continue;
            };
            let better = losses[c] < best * (1.0 - MIN_GAIN);
            let fewer = c < counts[j] && losses[c] <= best * (1.0 + MIN_GAIN);
            if c != counts[j] && (better || fewer) {
                counts[j] = c;
                best = losses[c];
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    Ok(SelectionReport {
        counts,
        initial_loss,
        loss: best,
        evaluations,
    })
}
