//! Synthetic piecewise-linear signals with known switch times, for tests
//! and benchmarks.
//!
//! They imitate demonstrations: even-numbered features behave like
//! velocities or a grasp flag (a level per segment that jumps by 0.5 to
//! 1.0 at every switch, plus a small drift within the segment), odd ones
//! like positions (continuous, with a slope whose sign flips at every
//! switch). Every switch is therefore visible as a jump of at least 0.3 in
//! each even feature; the continuous kinks alone would not locate a switch
//! to one step under noise. Every segment has at least `min_len` steps.
use rand::Rng;

use super::SegmentError;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSpec {
    /// Number of steps `T`.
    pub len: usize,
    /// Number of features `k` (at least 1).
    pub features: usize,
    /// Number of segments `K` (at least 1).
    pub segments: usize,
    /// Minimum segment length (at least 2).
    pub min_len: usize,
    /// Standard deviation of the added Gaussian noise as a fraction of each
    /// feature's noiseless range (0 for none).
    pub noise: f64,
}

/// A generated signal.
#[derive(Debug, Clone, PartialEq)]
pub struct Synthetic {
    /// `T` rows of `k` values.
    pub signal: Vec<Vec<f64>>,
    /// The true switch times.
    pub switch_times: Vec<usize>,
}

/// A standard normal draw (Box–Muller).
fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Generates a signal as described in the module docs. Errors if
/// `segments · min_len > len`, or a field is out of range.
pub fn piecewise_linear<R: Rng + ?Sized>(rng: &mut R, spec: &SynthSpec) -> Result<Synthetic, SegmentError> {
    let bad = |field, reason: &str| SegmentError::InvalidSettings {
        field,
        reason: reason.to_string(),
    };
    if spec.features == 0 {
        return Err(bad("features", "must be at least 1"));
    }
    if spec.segments == 0 {
        return Err(bad("segments", "must be at least 1"));
    }
    if spec.min_len < 2 {
        return Err(bad("min_len", "must be at least 2"));
    }
    if !(spec.noise.is_finite() && spec.noise >= 0.0) {
        return Err(bad("noise", "must be finite and non-negative"));
    }
    if spec.segments * spec.min_len > spec.len {
        return Err(SegmentError::TooManySegments {
            demo: 0,
            requested: spec.segments,
            max: spec.len / spec.min_len,
            len: spec.len,
            min_len: spec.min_len,
        });
    }
    let extra = spec.len - spec.segments * spec.min_len;
    let mut cuts: Vec<usize> = (1..spec.segments).map(|_| rng.random_range(0..=extra)).collect();
    cuts.sort_unstable();
    let mut bounds = vec![0];
    for (i, &c) in cuts.iter().enumerate() {
        bounds.push((i + 1) * spec.min_len + c);
    }
    bounds.push(spec.len);

    let mut signal = vec![vec![0.0; spec.features]; spec.len];
    for j in 0..spec.features {
        if j % 2 == 0 {
            let mut level: f64 = rng.random_range(-1.0..1.0);
            for w in bounds.windows(2) {
                let (start, end) = (w[0], w[1]);
                let length = (end - start) as f64;
                let drift = rng.random_range(-0.2..0.2) / length;
                let mid = (start + end - 1) as f64 / 2.0;
                for (t, row) in signal.iter_mut().enumerate().take(end).skip(start) {
                    row[j] = level + drift * (t as f64 - mid);
                }
                let step = rng.random_range(0.5..1.0);
                let up = if level > 0.5 {
                    false
                } else if level < -0.5 {
                    true
                } else {
                    rng.random_bool(0.5)
                };
                level += if up { step } else { -step };
            }
        } else {
            let mut value: f64 = rng.random_range(-1.0..1.0);
            let mut sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            for w in bounds.windows(2) {
                let slope = sign * rng.random_range(0.5..1.5) / spec.len as f64;
                for row in signal.iter_mut().take(w[1]).skip(w[0]) {
                    row[j] = value;
                    value += slope;
                }
                sign = -sign;
            }
        }
    }
    if spec.noise > 0.0 {
        for j in 0..spec.features {
            let (lo, hi) = signal
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                    (lo.min(r[j]), hi.max(r[j]))
                });
            let sigma = spec.noise * (hi - lo);
            for row in &mut signal {
                row[j] += sigma * normal(rng);
            }
        }
    }
    Ok(Synthetic {
        signal,
        switch_times: bounds[1..bounds.len() - 1].to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn respects_the_spec() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let spec = SynthSpec {
            len: 40,
            features: 3,
            segments: 4,
            min_len: 5,
            noise: 0.0,
        };
        let s = piecewise_linear(&mut rng, &spec).unwrap();
        assert_eq!(s.signal.len(), 40);
        assert_eq!(s.switch_times.len(), 3);
        let mut prev = 0;
        for &t in s.switch_times.iter().chain(std::iter::once(&40)) {
            assert!(t - prev >= 5);
            prev = t;
        }
        for &t in &s.switch_times {
            assert!((s.signal[t][0] - s.signal[t - 1][0]).abs() >= 0.3);
        }
        let too_many = SynthSpec { segments: 9, ..spec };
        assert!(piecewise_linear(&mut rng, &too_many).is_err());
    }
}
