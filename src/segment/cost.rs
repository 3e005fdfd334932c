//! The segment cost: the least-squares error of fitting every feature by a
//! line on a segment, in O(k) per segment (independent of its length)
//! after O(Tk) prefix sums.
//!
//! The line is in an abscissa `u_t` given per step: time (`u_t = t`, the
//! paper's piecewise-linear fit) or any non-decreasing parameter, such as
//! the length of the path travelled so far ([`super::Abscissa::Path`]),
//! under which a straight motion is one line whatever its speed profile.
//! For a segment `[a, b)` of `n = b - a` steps and feature `j`, the fit of
//! `y_j ≈ α_j + β_j u` leaves the residual
//!
//! ```text
//! E_j(a, b) = Σ (y - ȳ)²  -  (Σ (u - ū)(y - ȳ))² / Σ (u - ū)²
//! ```
//!
//! (the second term is dropped when `u` is constant on the segment: then
//! only the mean is fitted), and the segment cost is `E(a, b) = Σ_j E_j(a,
//! b)`. Every sum comes from prefix sums. To limit cancellation, the
//! abscissa is centred on its mean over the signal, each feature on its
//! mean over the signal, prefix sums are accumulated with Neumaier
//! compensation, and a result below the rounding level (`32 ε` times the
//! prefix sum of squares it comes from) is set to zero. The absolute error
//! is then a few units of `ε · T · max_t |y_t - ȳ|²` per feature.
use super::{check_signal, SegmentError};

/// Relative rounding level of a segment cost: an error below this times
/// the prefix sum of squares it was computed from is cancellation noise and
/// counts as exactly 0 (an exact line fits exactly, whatever the segment).
const ROUNDING: f64 = 32.0 * f64::EPSILON;

/// Relative spread of the abscissa on a segment below which it counts as
/// constant (only the mean is fitted).
const FLAT_ABSCISSA: f64 = 1e-12;

/// Prefix sums of one signal (T steps × k features) giving [`SegmentCost::cost`] in O(k).
#[derive(Debug, Clone)]
pub struct SegmentCost {
    len: usize,
    /// Rows `0..fitted` are fitted; later rows count as part of a segment
    /// but add no error (see [`SegmentCost::with_scales_fitting`]).
    fitted: usize,
    k: usize,
    /// Feature-major: `sy[j * (T + 1) + t] = Σ_{s<t} y_s[j]`.
    sy: Vec<f64>,
    /// Feature-major: `suy[j * (T + 1) + t] = Σ_{s<t} u_s y_s[j]` (`u` centred).
    suy: Vec<f64>,
    /// `squares[t] = Σ_{s<t} Σ_j y_s[j]²`.
    squares: Vec<f64>,
    /// `su[t] = Σ_{s<t} u_s`.
    su: Vec<f64>,
    /// `suu[t] = Σ_{s<t} u_s²`.
    suu: Vec<f64>,
    /// `inv_n[n] = 1 / n`.
    inv_n: Vec<f64>,
}

/// A running sum with error compensation (Knuth's branch-free TwoSum).
#[derive(Clone, Copy, Default)]
struct Compensated {
    sum: f64,
    carry: f64,
}

impl Compensated {
    fn add(&mut self, x: f64) {
        let t = self.sum + x;
        let b = t - self.sum;
        self.carry += (self.sum - (t - b)) + (x - b);
        self.sum = t;
    }

    fn value(self) -> f64 {
        self.sum + self.carry
    }
}

/// Prefix sums of `values` (compensated), `out[t] = Σ_{s<t} values[s]`.
fn prefix(values: impl Iterator<Item = f64>, len: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(len + 1);
    out.push(0.0);
    let mut acc = Compensated::default();
    for v in values {
        acc.add(v);
        out.push(acc.value());
    }
    out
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
        Self::with_scales_fitting(signal, scales, signal.len())
    }

    /// As [`SegmentCost::with_scales`], fitting only rows `0..fitted` (at
    /// most `T`, at least 1): a segment `[a, b)` then costs the error of its
    /// rows below `fitted`, so later rows belong to the last segment without
    /// constraining its line. Time and features are centred on the fitted
    /// rows. Segmenting uses it to leave out a demonstration's last row,
    /// whose forward velocities are placeholders (see the [module docs](super)).
    pub fn with_scales_fitting(
        signal: &[Vec<f64>],
        scales: &[f64],
        fitted: usize,
    ) -> Result<Self, SegmentError> {
        let time: Vec<f64> = (0..signal.len()).map(|t| t as f64).collect();
        Self::with_abscissa(signal, scales, fitted, &time)
    }

    /// As [`SegmentCost::with_scales_fitting`], with lines in the abscissa
    /// `u` (one value per step, finite and non-decreasing) instead of time.
    pub fn with_abscissa(
        signal: &[Vec<f64>],
        scales: &[f64],
        fitted: usize,
        u: &[f64],
    ) -> Result<Self, SegmentError> {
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
        if u.len() != signal.len() || u.iter().any(|v| !v.is_finite()) || u.windows(2).any(|w| w[1] < w[0]) {
            return Err(SegmentError::InvalidSettings {
                field: "abscissa",
                reason: format!(
                    "expected {} finite, non-decreasing values, got {}",
                    signal.len(),
                    u.len()
                ),
            });
        }
        let len = signal.len();
        let fitted = fitted.clamp(1, len);
        let w = len + 1;
        let centre = u[..fitted].iter().sum::<f64>() / fitted as f64;
        // Rows from `fitted` on add nothing to any sum.
        let uc: Vec<f64> = (0..len)
            .map(|t| if t < fitted { u[t] - centre } else { 0.0 })
            .collect();
        let mut sy = vec![0.0; k * w];
        let mut suy = vec![0.0; k * w];
        let mut sq = vec![Compensated::default(); w];
        for j in 0..k {
            let mean = signal[..fitted].iter().map(|r| r[j]).sum::<f64>() / fitted as f64;
            let inv_scale = 1.0 / scales[j];
            let (mut a, mut b) = (Compensated::default(), Compensated::default());
            for (t, row) in signal.iter().enumerate() {
                let y = if t < fitted {
                    (row[j] - mean) * inv_scale
                } else {
                    0.0
                };
                a.add(y);
                b.add(uc[t] * y);
                sy[j * w + t + 1] = a.value();
                suy[j * w + t + 1] = b.value();
                sq[t + 1].add(y * y);
            }
        }
        let squares = prefix(sq[1..].iter().map(|c| c.value()), len);
        let su = prefix(uc.iter().copied(), len);
        let suu = prefix(uc.iter().map(|v| v * v), len);
        let inv_n = (0..w)
            .map(|n| if n == 0 { 0.0 } else { 1.0 / n as f64 })
            .collect();
        Ok(SegmentCost {
            len,
            fitted,
            k,
            sy,
            suy,
            squares,
            su,
            suu,
            inv_n,
        })
    }

    /// Number of rows fitted (`T` unless [`SegmentCost::with_scales_fitting`] said fewer).
    pub fn fitted_rows(&self) -> usize {
        self.fitted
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

    /// Mean and inverse spread of the abscissa on `a..b` (`n = b - a`
    /// fitted steps): `(ū, 1 / Σ (u - ū)²)`, the latter 0 when `u` is
    /// constant there.
    fn abscissa_moments(&self, a: usize, b: usize, inv_n: f64) -> (f64, f64) {
        let su = self.su[b] - self.su[a];
        let suu = self.suu[b] - self.suu[a];
        let sxx = suu - su * su * inv_n;
        let inv = if sxx > FLAT_ABSCISSA * suu.max(f64::MIN_POSITIVE) && sxx > 0.0 {
            1.0 / sxx
        } else {
            0.0
        };
        (su * inv_n, inv)
    }

    /// The least-squares error of the best line through every feature on
    /// steps `a..b` (those of them that are fitted). Zero for segments of
    /// fewer than 3 fitted steps (a line fits them exactly); NaN if `a > b`
    /// or `b > T`.
    pub fn cost(&self, a: usize, b: usize) -> f64 {
        if a > b || b > self.len {
            return f64::NAN;
        }
        let b = b.min(self.fitted);
        let n = b.saturating_sub(a);
        if n < 3 {
            return 0.0;
        }
        let w = self.len + 1;
        let inv_n = self.inv_n[n];
        let (u_bar, inv_sxx) = self.abscissa_moments(a, b, inv_n);
        let mut explained = 0.0;
        for j in 0..self.k {
            let sy = self.sy[j * w + b] - self.sy[j * w + a];
            let suy = self.suy[j * w + b] - self.suy[j * w + a] - u_bar * sy;
            explained += sy * sy * inv_n + suy * suy * inv_sxx;
        }
        let e = self.squares[b] - self.squares[a] - explained;
        if e <= ROUNDING * self.squares[b] {
            0.0
        } else {
            e
        }
    }

    /// The costs `E(a, b)` of every segment ending at `b` and starting in
    /// `starts` (`out[i]` for `a = starts.start + i`), as [`SegmentCost::cost`]
    /// gives them but vectorised over `a`. Leaves `out` unchanged if the
    /// range is invalid (`starts.end > b + 1`, `b > T`, or `out` too short).
    pub fn costs_ending_at(&self, b: usize, starts: std::ops::Range<usize>, out: &mut [f64]) {
        let (lo, hi) = (starts.start, starts.end);
        if lo > hi || hi > b + 1 || b > self.len || out.len() < hi - lo {
            return;
        }
        // Rows from `fitted` on add nothing: cost the segments up to there,
        // and those starting beyond it are empty.
        let b = b.min(self.fitted);
        let cut = hi.min(b + 1).max(lo);
        out[cut - lo..hi - lo].fill(0.0);
        let hi = cut;
        if hi == lo {
            return;
        }
        let out = &mut out[..hi - lo];
        let w = self.len + 1;
        let sq_b = self.squares[b];
        // Per start: 1 / n, the abscissa's mean and inverse spread.
        let moments: Vec<(f64, f64, f64)> = (lo..hi)
            .map(|a| {
                let inv_n = self.inv_n[b - a];
                let (u_bar, inv_sxx) = self.abscissa_moments(a, b, inv_n);
                (inv_n, u_bar, inv_sxx)
            })
            .collect();
        for (o, sq_a) in out.iter_mut().zip(&self.squares[lo..hi]) {
            *o = sq_b - sq_a;
        }
        for j in 0..self.k {
            let sy_j = &self.sy[j * w + lo..j * w + hi];
            let suy_j = &self.suy[j * w + lo..j * w + hi];
            let (sy_b, suy_b) = (self.sy[j * w + b], self.suy[j * w + b]);
            for (((o, &sy_a), &suy_a), &(i_n, u_bar, i_sxx)) in
                out.iter_mut().zip(sy_j).zip(suy_j).zip(&moments)
            {
                let sy = sy_b - sy_a;
                let suy = suy_b - suy_a - u_bar * sy;
                *o -= sy * sy * i_n + suy * suy * i_sxx;
            }
        }
        let tol = ROUNDING * sq_b;
        for (i, o) in out.iter_mut().enumerate() {
            if b - (lo + i) < 3 || *o <= tol {
                *o = 0.0;
            }
        }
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
        assert!((c.total() - expected).abs() < 1e-3 * expected, "{}", c.total());
    }

    #[test]
    fn vectorised_costs_match_single_costs() {
        let signal: Vec<Vec<f64>> = (0..40)
            .map(|t| {
                let x = t as f64;
                vec![(0.3 * x).sin(), 0.01 * x * x, (x * 1.7).cos() + 3.0]
            })
            .collect();
        let c = SegmentCost::new(&signal).unwrap();
        let mut out = vec![-1.0; 41];
        for b in 0..=40 {
            for lo in 0..=b {
                for hi in lo..=b + 1 {
                    c.costs_ending_at(b, lo..hi, &mut out);
                    for a in lo..hi {
                        let single = c.cost(a, b);
                        assert!((out[a - lo] - single).abs() <= 1e-12 * (1.0 + single));
                    }
                }
            }
        }
    }

    #[test]
    fn a_straight_path_is_one_line_in_its_length_whatever_its_speed() {
        // Two features along one straight line with a smooth speed ramp:
        // not a line in time, exactly a line in the distance travelled.
        let signal: Vec<Vec<f64>> = (0..20)
            .map(|t| {
                let x = t as f64 / 19.0;
                let s = x * x * (3.0 - 2.0 * x);
                vec![1.0 + 2.0 * s, -3.0 * s]
            })
            .collect();
        let mut u = vec![0.0];
        for t in 1..signal.len() {
            let d = (signal[t][0] - signal[t - 1][0]).hypot(signal[t][1] - signal[t - 1][1]);
            u.push(u[t - 1] + d);
        }
        let in_time = SegmentCost::new(&signal).unwrap();
        let along = SegmentCost::with_abscissa(&signal, &[1.0, 1.0], 20, &u).unwrap();
        assert!(in_time.total() > 1e-2, "{}", in_time.total());
        assert!(along.total() < 1e-12, "{}", along.total());
        // A constant stretch fits its mean; a decreasing abscissa is refused.
        let flat = vec![vec![1.0]; 5];
        let c = SegmentCost::with_abscissa(&flat, &[1.0], 5, &[0.0; 5]).unwrap();
        assert_eq!(c.total(), 0.0);
        assert!(SegmentCost::with_abscissa(&flat, &[1.0], 5, &[0.0, 1.0, 0.5, 2.0, 3.0]).is_err());
        assert!(SegmentCost::with_abscissa(&flat, &[1.0], 5, &[0.0; 4]).is_err());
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
