//! Batches: solve and differentiate many problems in parallel (rayon). Each
//! problem is independent and sums of shared gradients are taken in index
//! order, so results are identical to the sequential path.
use rayon::prelude::*;

use super::{DiffError, DiffQp, DiffSettings, Gradients};
use crate::ir::Problem;

/// One solved and differentiated problem of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchItem {
    /// The solved problem (keeps its factorisation).
    pub qp: DiffQp,
    /// The loss the callback returned.
    pub loss: f64,
    /// The gradients of that loss.
    pub grads: Gradients,
}

/// Solves every problem (in parallel), results in input order.
pub fn solve_batch(problems: &[Problem], settings: &DiffSettings) -> Vec<Result<DiffQp, DiffError>> {
    problems.par_iter().map(|p| DiffQp::solve(p, settings)).collect()
}

/// Backward passes for `dl_dz[i]` at `qps[i]` (in parallel).
pub fn backward_batch(qps: &[DiffQp], dl_dz: &[Vec<f64>]) -> Result<Vec<Gradients>, DiffError> {
    if qps.len() != dl_dz.len() {
        return Err(DiffError::Dimension(format!(
            "{} problems, {} loss gradients",
            qps.len(),
            dl_dz.len()
        )));
    }
    qps.par_iter()
        .zip(dl_dz.par_iter())
        .map(|(q, g)| q.backward(g))
        .collect()
}

/// Solves every problem, evaluates `loss(i, z_i) -> (ℓ_i, ∂ℓ_i/∂z)` and
/// runs the backward pass, in parallel. The first error (in input order)
/// is returned.
pub fn solve_and_differentiate<F>(
    problems: &[Problem],
    settings: &DiffSettings,
    loss: F,
) -> Result<Vec<BatchItem>, DiffError>
where
    F: Fn(usize, &[f64]) -> (f64, Vec<f64>) + Sync,
{
    problems
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let qp = DiffQp::solve(p, settings)?;
            let (l, g) = loss(i, qp.x());
            let grads = qp.backward(&g)?;
            Ok(BatchItem { qp, loss: l, grads })
        })
        .collect()
}

/// Sums per-problem gradients of shared parameters: `map(i, grads_i)`
/// returns problem `i`'s contribution to the `num_params` shared
/// parameters (evaluated in parallel); contributions are summed in index
/// order (never averaged), so the result does not depend on the thread count.
pub fn sum_shared<F>(grads: &[Gradients], num_params: usize, map: F) -> Result<Vec<f64>, DiffError>
where
    F: Fn(usize, &Gradients) -> Vec<f64> + Sync,
{
    let parts: Vec<Vec<f64>> = grads.par_iter().enumerate().map(|(i, g)| map(i, g)).collect();
    let mut total = vec![0.0; num_params];
    for (i, p) in parts.iter().enumerate() {
        if p.len() != num_params {
            return Err(DiffError::Dimension(format!(
                "problem {i} contributed {} parameters, expected {num_params}",
                p.len()
            )));
        }
        for (t, v) in total.iter_mut().zip(p) {
            *t += v;
        }
    }
    Ok(total)
}
