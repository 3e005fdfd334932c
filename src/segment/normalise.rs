//! Per-feature scaling before fitting, so that features on different scales
//! (metres, a finger opening, a 0/1 grasp flag) weigh alike.
use super::Normalisation;

/// The scale each feature is divided by, and which features vary.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureScales {
    /// Positive divisor of each feature.
    pub scales: Vec<f64>,
    /// Number of features whose range is above the floor (the others are
    /// treated as constant; they add almost nothing to any cost). At least
    /// 1, so that it can count observations.
    pub active: usize,
}

/// Estimated standard deviation of the observation noise of feature `j`:
/// the median absolute second difference over all demos, divided by
/// `0.6745 · √6` (a second difference of white noise of deviation `σ` has
/// deviation `√6 σ`, and the median absolute value of a Gaussian is
/// `0.6745` of its deviation). The median ignores the few steps where the
/// motion itself accelerates; 0 for noiseless signals.
pub fn noise_level<S: AsRef<[Vec<f64>]>>(demos: &[S], j: usize) -> f64 {
    let d2: Vec<f64> = demos
        .iter()
        .flat_map(|d| {
            d.as_ref()
                .windows(3)
                .map(move |w| w[2][j] - 2.0 * w[1][j] + w[0][j])
        })
        .collect();
    crate::linalg::small::median_abs(d2) / (0.6745 * 6f64.sqrt())
}

/// The fewest noise deviations ([`noise_level`]) a feature's scale spans
/// when segmenting along the path. A block that stays on the table has a
/// height range of a few deviations of its observation noise: divided by
/// that range alone, its noise would outweigh every motion. It also sets
/// the criterion's resolution: with 1 mm of noise every position is divided
/// by at least 1 m, so the residual a controller's lag leaves at a phase's
/// ends (about a millimetre) stays below the criterion's floor
/// (`NOISE_FLOOR`). Measured on the realistic demonstrations (pick seeds
/// 0 to 4, 2-D pick and push and reach seeds 0 to 2): with 700 or 1000
/// every set segments into the expert's phases within 2 steps; with 300 or
/// 500, 2-D pick gets 3 segments and one reach set 2.
pub const NOISE_SPAN: f64 = 1000.0;

/// Scales for signals with `k` features.
///
/// [`Normalisation::Range`]: feature `j` is divided by
/// `max(range_j, noise_span · noise_j, min_scale_ratio · max_i range_i)`,
/// where `range_j` is `max − min` of feature `j` over all demos and
/// `noise_j` its [`noise_level`] (`noise_span` 0: not estimated); every
/// feature then spans at most `[0, 1]`, one that is constant up to jitter
/// is not magnified beyond `1 / min_scale_ratio`, and none carries noise
/// above `1 / noise_span` in scaled units. Segmenting along the path uses
/// [`NOISE_SPAN`], in time 0 (the paper's range scaling). If every feature
/// is constant all scales are 1. [`Normalisation::None`]: all scales are 1. A feature is active
/// when its range exceeds the floor (under `None`, when it is non-zero).
///
/// Range scaling is sensitive to outliers: a single spike sets the scale
/// of its feature. Signals must be rectangular with `k` features (checked
/// by the callers).
pub fn feature_scales<S: AsRef<[Vec<f64>]>>(
    demos: &[S],
    k: usize,
    normalisation: Normalisation,
    min_scale_ratio: f64,
    noise_span: f64,
) -> FeatureScales {
    let mut lo = vec![f64::INFINITY; k];
    let mut hi = vec![f64::NEG_INFINITY; k];
    for demo in demos {
        for row in demo.as_ref() {
            for (j, &x) in row.iter().enumerate().take(k) {
                lo[j] = lo[j].min(x);
                hi[j] = hi[j].max(x);
            }
        }
    }
    let ranges: Vec<f64> = lo
        .iter()
        .zip(&hi)
        .map(|(l, h)| if h >= l { h - l } else { 0.0 })
        .collect();
    let largest = ranges.iter().cloned().fold(0.0, f64::max);
    let floor = min_scale_ratio * largest;
    let active = ranges.iter().filter(|&&r| r > floor && r > 0.0).count().max(1);
    let scales = match normalisation {
        Normalisation::Range if largest > 0.0 => ranges
            .iter()
            .enumerate()
            .map(|(j, &r)| match noise_span > 0.0 {
                true => r.max(floor).max(noise_span * noise_level(demos, j)),
                false => r.max(floor),
            })
            .collect(),
        _ => vec![1.0; k],
    };
    FeatureScales { scales, active }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_are_ranges_with_a_floor() {
        let a = vec![vec![0.0, 5.0, 1.0, 3.0], vec![2.0, 5.0, 0.0, 3.0 + 1e-9]];
        let b = vec![vec![-2.0, 5.0, 1.0, 3.0]];
        let s = feature_scales(&[a.clone(), b], 4, Normalisation::Range, 1e-3, 0.0);
        assert_eq!(s.scales[0], 4.0);
        assert_eq!(s.scales[1], 4e-3); // constant: the floor
        assert_eq!(s.scales[2], 1.0);
        assert_eq!(s.scales[3], 4e-3); // jitter is not magnified to full scale
        assert_eq!(s.active, 2);
        let s = feature_scales(&[a], 4, Normalisation::None, 1e-3, 0.0);
        assert_eq!(s.scales, vec![1.0; 4]);
        // Noise of deviation 1e-3 on a feature of range ~6e-3: its scale is
        // NOISE_SPAN noise deviations, not its range.
        let noisy: Vec<Vec<f64>> = (0..200)
            .map(|t| {
                let e = 1e-3 * (((t * 7919) % 101) as f64 / 50.0 - 1.0) * 1.7;
                vec![t as f64 * 0.01, e]
            })
            .collect();
        let s = feature_scales(
            std::slice::from_ref(&noisy),
            2,
            Normalisation::Range,
            1e-3,
            NOISE_SPAN,
        );
        let (lo, hi) = noisy
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), r| {
                (l.min(r[1]), h.max(r[1]))
            });
        let by_range = feature_scales(std::slice::from_ref(&noisy), 2, Normalisation::Range, 1e-3, 0.0);
        assert_eq!(by_range.scales[1], hi - lo);
        let sigma = noise_level(&[noisy], 1);
        assert!(sigma > 2e-4 && sigma < 5e-3, "{sigma}");
        assert_eq!(s.scales[1], NOISE_SPAN * sigma);
        assert_eq!(s.scales[0], 1.99);
        let flat = vec![vec![1.0, 1.0]; 3];
        let s = feature_scales(&[flat], 2, Normalisation::Range, 1e-3, 0.0);
        assert_eq!(s.scales, vec![1.0; 2]);
        assert_eq!(s.active, 1);
    }
}
