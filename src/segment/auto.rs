//! Choosing one number of segments for a whole set of demonstrations.

/// Floor on the residual standard deviation, in normalised units (0.1% of
/// each feature's range), used by [`choose_count`]: an error below
/// `n · NOISE_FLOOR²` counts as that much, so noiseless signals (error ≈ 0
/// up to rounding) neither take the logarithm of zero nor reward extra
/// segments for fitting what is below the resolution of the data. Simulated
/// demonstrations are "noiseless" only up to contact jitter, a block
/// settling or creeping by micrometres in ranges of tens of centimetres
/// (1e-5 to 1e-4 of the range); a floor at rounding level would split
/// their modes at every such wobble.
pub const NOISE_FLOOR: f64 = 1e-3;

/// Chooses the number of segments `K` shared by a set of demonstrations
/// by minimising a BIC criterion summed over the demos.
///
/// Each demo `d` with `n_d = T_d · k` observations (`k` = the number of
/// active features, see [`super::FeatureScales::active`]) and minimal
/// error `E_d(K)` is modelled as lines plus Gaussian noise of its own
/// unknown variance. Each segment has `2k` line parameters, and each of
/// the `K − 1` switch times counts as one more, so `p_K = 2kK + K − 1` and
///
/// ```text
/// BIC(K) = Σ_d  n_d ln( max(E_d(K), n_d·NOISE_FLOOR²) / n_d )  +  penalty · p_K · ln n_d
/// ```
///
/// `errors[d][K - 1]` is `E_d(K)` for `K = 1, 2, …`; the candidates are
/// the `K` in `1..=min_d errors[d].len()` with `2 p_K <= min_d n_d` (at
/// least half the observations left as residual degrees of freedom; `K = 1`
/// is always a candidate). Returns the minimising `K` (the smallest
/// on ties) and the criterion for every candidate; `(1, [])` when there
/// is no candidate.
pub fn choose_count(
    errors: &[&[f64]],
    observations: &[usize],
    active_features: usize,
    penalty: f64,
) -> (usize, Vec<f64>) {
    let k = active_features.max(1) as f64;
    let params = |segments: usize| 2.0 * k * segments as f64 + (segments - 1) as f64;
    // Keep at least half of every demo's observations as residual degrees
    // of freedom: beyond that the variance estimate E / n collapses (lines
    // through two points fit exactly) and the criterion is meaningless.
    let smallest_n = observations.iter().copied().min().unwrap_or(0) as f64;
    let mut candidates = errors.iter().map(|e| e.len()).min().unwrap_or(0);
    while candidates > 1 && 2.0 * params(candidates) > smallest_n {
        candidates -= 1;
    }
    let mut criterion = Vec::with_capacity(candidates);
    for segments in 1..=candidates {
        let params = params(segments);
        let mut total = 0.0;
        for (e, &n) in errors.iter().zip(observations) {
            let n = n.max(1) as f64;
            let floor = n * NOISE_FLOOR * NOISE_FLOOR;
            total += n * (e[segments - 1].max(floor) / n).ln() + penalty * params * n.ln();
        }
        criterion.push(total);
    }
    let mut best = 0;
    for (i, &c) in criterion.iter().enumerate() {
        if c < criterion[best] {
            best = i;
        }
    }
    (best + 1, criterion)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_the_elbow_and_ignores_fitting_rounding_noise() {
        // Error drops a lot up to K = 3, then only by noise-sized amounts.
        let e = [100.0, 10.0, 1.0, 0.99, 0.98];
        let (k, c) = choose_count(&[&e], &[200], 2, 1.0);
        assert_eq!(k, 3);
        assert_eq!(c.len(), 5);
        let exact = [5.0, 1e-25, 1e-27];
        assert_eq!(choose_count(&[&exact, &exact], &[100, 100], 2, 1.0).0, 2);
        assert_eq!(choose_count(&[], &[], 2, 1.0).0, 1);
    }
}
