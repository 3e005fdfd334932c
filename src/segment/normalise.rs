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

/// Scales for signals with `k` features.
///
/// [`Normalisation::Range`]: feature `j` is divided by
/// `max(range_j, min_scale_ratio · max_i range_i)`, where `range_j` is
/// `max − min` of feature `j` over all demos; every feature then spans at
/// most `[0, 1]`, and one that is constant up to jitter is not magnified
/// beyond `1 / min_scale_ratio`. If every feature is constant all scales
/// are 1. [`Normalisation::None`]: all scales are 1. A feature is active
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
        Normalisation::Range if largest > 0.0 => ranges.iter().map(|&r| r.max(floor)).collect(),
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
        let s = feature_scales(&[a.clone(), b], 4, Normalisation::Range, 1e-3);
        assert_eq!(s.scales[0], 4.0);
        assert_eq!(s.scales[1], 4e-3); // constant: the floor
        assert_eq!(s.scales[2], 1.0);
        assert_eq!(s.scales[3], 4e-3); // jitter is not magnified to full scale
        assert_eq!(s.active, 2);
        let s = feature_scales(&[a], 4, Normalisation::None, 1e-3);
        assert_eq!(s.scales, vec![1.0; 4]);
        let flat = vec![vec![1.0, 1.0]; 3];
        let s = feature_scales(&[flat], 2, Normalisation::Range, 1e-3);
        assert_eq!(s.scales, vec![1.0; 2]);
        assert_eq!(s.active, 1);
    }
}
