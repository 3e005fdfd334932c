//! The segment cost: the least-squares error of fitting every feature by a
//! line in time on a segment, in O(k) per segment (independent of its
//! length) after O(Tk) prefix sums.
//!
//! For a segment `[a, b)` of `n = b - a` steps and feature `j`, the fit of
//! `y_j(t) ≈ α_j + β_j t` leaves the residual
//!
//! ```text
//! E_j(a, b) = Σ (y - ȳ)²  -  (Σ (t - t̄)(y - ȳ))² / Σ (t - t̄)²
//! ```
//!
//! and the segment cost is `E(a, b) = Σ_j E_j(a, b)`. Every sum comes from
//! prefix sums; `Σ (t - t̄)² = n (n² - 1) / 12` is exact. To limit
//! cancellation, time is centred on the middle of the signal, each feature
//! on its mean over the signal, prefix sums are accumulated with Neumaier
//! compensation, and the result is clamped at zero. The absolute error is
//! then a few units of `ε · T · max_t |y_t - ȳ|²` per feature.
use super::{check_signal, SegmentError};

/// Prefix sums of one signal (T steps × k features) giving [`SegmentCost::cost`] in O(k).
#[derive(Debug, Clone)]
pub struct SegmentCost {
    len: usize,
    k: usize,
    centre: f64,
    /// Row `t` (stride `2k`): `Σ_{s<t} y_s[j]` for every j, then `Σ_{s<t} u_s y_s[j]`.
    linear: Vec<f64>,
    /// `Σ_{s<t} Σ_j y_s[j]²`.
    squares: Vec<f64>,
}

/// A running sum with Neumaier compensation.
#[derive(Clone, Copy, Default)]
struct Compensated {
    sum: f64,
    carry: f64,
}

impl Compensated {
    fn add(&mut self, x: f64) {
        let t = self.sum + x;
        if self.sum.abs() >= x.abs() {
            self.carry += (self.sum - t) + x;
        } else {
            self.carry += (x - t) + self.sum;
        }
        self.sum = t;
    }

    fn value(self) -> f64 {
        self.sum + self.carry
    }
}

impl SegmentCost {
    /// Prefix sums of `signal` (rows are steps) as given, without scaling.
    pub fn new(signal: &[Vec<f64>]) -> Result<Self, SegmentError> {
        let k = signal.first().map_or(0, Vec::len);
        Self::with_scales(signal, &vec![1.0; k])
    }

    /// Prefix sums of `signal` with feature `j` divided by `scales[j]`
    /// (see [`super::Normalisation`]). Errors on an empty, ragged or
    /// non-finite signal, or scales that are not positive and finite.
    pub fn with_scales(signal: &[Vec<f64>], scales: &[f64]) -> Result<Self, SegmentError> {
        let k = check_signal(signal, 0)?;
        if scales.len() != k {
            return Err(SegmentError::InvalidSettings {
                field: "scales",
                reason: format!("expected {k} scales, got {}", scales.len()),
            });
        }
        if let Some(s) = scales.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(SegmentError::InvalidSettings {
                field: "scales",
                reason: format!("scales must be positive and finite, got {s}"),
            });
        }
        let len = signal.len();
        let mut mean = vec![0.0; k];
        for row in signal {
            for (m, y) in mean.iter_mut().zip(row) {
                *m += y;
            }
        }
        let inv_len = 1.0 / len as f64;
        for m in &mut mean {
            *m *= inv_len;
        }
        let centre = (len as f64 - 1.0) / 2.0;
        let mut linear = vec![0.0; (len + 1) * 2 * k];
        let mut squares = vec![0.0; len + 1];
        let mut acc = vec![Compensated::default(); 2 * k];
        let mut acc_sq = Compensated::default();
        for (t, row) in signal.iter().enumerate() {
            let u = t as f64 - centre;
            for j in 0..k {
                let y = (row[j] - mean[j]) / scales[j];
                acc[j].add(y);
                acc[k + j].add(u * y);
                acc_sq.add(y * y);
            }
            let out = &mut linear[(t + 1) * 2 * k..(t + 2) * 2 * k];
            for (o, a) in out.iter_mut().zip(&acc) {
                *o = a.value();
            }
            squares[t + 1] = acc_sq.value();
        }
        Ok(SegmentCost {
            len,
            k,
            centre,
            linear,
            squares,
        })
    }

    /// Number of steps `T`.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the signal has no steps (never true for a constructed cost).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of features `k`.
    pub fn num_features(&self) -> usize {
        self.k
    }

    /// The least-squares error of the best line through every feature on
    /// steps `a..b`. Zero for segments of fewer than 3 steps (a line fits
    /// them exactly); NaN if `a > b` or `b > T`.
    pub fn cost(&self, a: usize, b: usize) -> f64 {
        if a > b || b > self.len {
            return f64::NAN;
        }
        let n = b - a;
        if n < 3 {
            return 0.0;
        }
        let k2 = 2 * self.k;
        let lo = &self.linear[a * k2..(a + 1) * k2];
        let hi = &self.linear[b * k2..(b + 1) * k2];
        let nf = n as f64;
        let inv_n = 1.0 / nf;
        let inv_sxx = 12.0 / (nf * (nf * nf - 1.0));
        // Mean of the centred time on the segment.
        let u_bar = (a + b - 1) as f64 / 2.0 - self.centre;
        let (sy_hi, suy_hi) = hi.split_at(self.k);
        let (sy_lo, suy_lo) = lo.split_at(self.k);
        let mut explained = 0.0;
        for j in 0..self.k {
            let sy = sy_hi[j] - sy_lo[j];
            let suy = suy_hi[j] - suy_lo[j] - u_bar * sy;
            explained += sy * sy * inv_n + suy * suy * inv_sxx;
        }
        (self.squares[b] - self.squares[a] - explained).max(0.0)
    }

    /// The cost of the whole signal as one segment.
    pub fn total(&self) -> f64 {
        self.cost(0, self.len)
    }

    /// The total cost of the segmentation with these switch times (the
    /// first step of each segment after the first).
    pub fn cost_of(&self, switch_times: &[usize]) -> f64 {
        let mut start = 0;
        let mut total = 0.0;
        for &s in switch_times.iter().chain(std::iter::once(&self.len)) {
            total += self.cost(start, s);
            start = s;
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_cost_nothing_and_a_kink_costs_something() {
        let signal: Vec<Vec<f64>> = (0..10)
            .map(|t| {
                let t = t as f64;
                vec![2.0 * t + 1.0, -0.5 * t, if t < 5.0 { t } else { 10.0 - t }]
            })
            .collect();
        let c = SegmentCost::new(&signal).unwrap();
        assert!(c.cost(0, 5) < 1e-12);
        assert!(c.cost(5, 10) < 1e-12);
        assert!(c.cost(0, 10) > 1.0);
        assert_eq!(c.cost(3, 5), 0.0);
        assert!(c.cost(5, 3).is_nan());
        assert!(c.cost(0, 11).is_nan());
        assert!(c.cost_of(&[5]) < 1e-12);
    }

    #[test]
    fn large_offsets_do_not_cancel() {
        // A 1e8 offset and a 1e-3 wiggle: centring keeps the wiggle's cost.
        let signal: Vec<Vec<f64>> = (0..200)
            .map(|t| vec![1e8 + 1e-3 * f64::from(t % 2) + 5.0 * f64::from(t)])
            .collect();
        let c = SegmentCost::new(&signal).unwrap();
        let expected = 200.0 * 0.25e-6; // residual of a ±0.5e-3 square wave
        assert!(
            (c.total() - expected).abs() < 1e-3 * expected,
            "{}",
            c.total()
        );
    }

    #[test]
    fn rejects_bad_signals() {
        assert!(SegmentCost::new(&[]).is_err());
        assert!(SegmentCost::new(&[vec![1.0], vec![1.0, 2.0]]).is_err());
        assert!(SegmentCost::new(&[vec![1.0], vec![f64::NAN]]).is_err());
        assert!(SegmentCost::with_scales(&[vec![1.0], vec![2.0]], &[0.0]).is_err());
        assert!(SegmentCost::with_scales(&[vec![1.0], vec![2.0]], &[1.0, 1.0]).is_err());
    }
}
