//! How the built-in experts demonstrate: realistically (the default) or
//! idealised (`modeplan demos --ideal`).
//!
//! A **realistic** expert behaves like a robot recorded under a real
//! controller:
//!
//! - every phase follows a smooth time law (smoothstep on each leg: it
//!   starts and stops at rest, with its top speed in the middle), never
//!   one constant velocity;
//! - each demonstration draws its own phase durations, every phase scaled
//!   by a factor in `[1 - DURATION_SPREAD, 1 + DURATION_SPREAD]` and the
//!   whole rescaled to the task's horizon;
//! - the gripper is driven through a lagging tracking controller: each step
//!   it covers [`TRACKING_GAIN`] of the distance to the reference (so it
//!   trails the reference while moving and settles after it stops), which
//!   is what the simulator then executes;
//! - its observations carry seeded Gaussian noise ([`DEFAULT_NOISE`] by
//!   default: 1 mm on positions, 1e-3 on the finger opening and the grasp
//!   signal), added to every feature that is neither a velocity nor the
//!   constant; velocity features are then recomputed from the noisy
//!   positions, so that recorded rows keep the trajectory convention of
//!   [`super::common`] (`p_{t+1} = p_t + v_t` exactly).
//!
//! An **idealised** expert moves each phase in one straight line at constant
//! velocity, with the nominal durations, no lag and no noise: data shaped for
//! the learner, kept for tests and as a comparison.
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::task::features::{constant_feature, position_velocity_pairs};

/// Standard deviation of the default observation noise (m; the same number
/// on the finger opening and the grasp signal).
pub const DEFAULT_NOISE: f64 = 1e-3;
/// Relative spread of a realistic expert's phase durations.
pub const DURATION_SPREAD: f64 = 0.3;
/// Fraction of the distance to the reference the tracking controller covers
/// in one step.
pub const TRACKING_GAIN: f64 = 0.6;

/// How an expert demonstrates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExpertStyle {
    /// Smooth time laws, varied durations and a lagging controller
    /// (`false`: straight constant-velocity phases of nominal length).
    pub realistic: bool,
    /// Observation noise (standard deviation; 0: none).
    pub noise: f64,
}

impl Default for ExpertStyle {
    fn default() -> Self {
        ExpertStyle {
            realistic: true,
            noise: DEFAULT_NOISE,
        }
    }
}

impl ExpertStyle {
    /// The idealised experts (no noise).
    pub fn ideal() -> ExpertStyle {
        ExpertStyle {
            realistic: false,
            noise: 0.0,
        }
    }

    /// Checks the noise level.
    pub fn validate(&self) -> Result<(), super::EnvError> {
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            return Err(super::EnvError::InvalidArgument(format!(
                "noise must be finite and >= 0, got {}",
                self.noise
            )));
        }
        Ok(())
    }

    /// Phase durations of one demonstration: the nominal ones when
    /// idealised; otherwise each scaled by a factor drawn in
    /// `1 ± DURATION_SPREAD` and rescaled to the nominal total (largest
    /// remainder), every phase keeping at least `min` steps.
    pub fn durations(&self, nominal: &[usize], min: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
        if !self.realistic || nominal.is_empty() {
            return nominal.to_vec();
        }
        let raw: Vec<f64> = nominal
            .iter()
            .map(|&n| n as f64 * rng.random_range(1.0 - DURATION_SPREAD..=1.0 + DURATION_SPREAD))
            .collect();
        super::common::allocate(&raw, nominal.iter().sum(), min)
    }

    /// Whether the time law of each leg is smooth (realistic) or constant
    /// speed (idealised).
    pub fn eased(&self) -> bool {
        self.realistic
    }

    /// The commands a lagging controller sends while tracking `reference`
    /// (which starts where the gripper is): `c_0 = r_0`, `c_{t+1} = c_t +
    /// TRACKING_GAIN (r_{t+1} - c_t)`; the reference itself when idealised.
    pub fn track(&self, reference: &[Vec<f64>]) -> Vec<Vec<f64>> {
        if !self.realistic {
            return reference.to_vec();
        }
        let mut out: Vec<Vec<f64>> = Vec::with_capacity(reference.len());
        for r in reference {
            let next = match out.last() {
                None => r.clone(),
                Some(c) => c
                    .iter()
                    .zip(r)
                    .map(|(c, r)| c + TRACKING_GAIN * (r - c))
                    .collect(),
            };
            out.push(next);
        }
        out
    }

    /// Adds the observation noise to recorded rows (see the module docs):
    /// every feature except velocities and the constant, then velocities
    /// recomputed forward from the noisy positions.
    pub fn observe(&self, rows: &mut [Vec<f64>], features: &[String], rng: &mut ChaCha8Rng) {
        if self.noise == 0.0 {
            return;
        }
        let pairs = position_velocity_pairs(features);
        let constant = constant_feature(features);
        let noisy: Vec<usize> = (0..features.len())
            .filter(|&i| Some(i) != constant && pairs.iter().all(|&(_, v)| v != i))
            .collect();
        for row in rows.iter_mut() {
            for &i in &noisy {
                row[i] += self.noise * gaussian(rng);
            }
        }
        let n = rows.len();
        for t in 0..n {
            for &(p, v) in &pairs {
                rows[t][v] = if t + 1 < n {
                    rows[t + 1][p] - rows[t][p]
                } else {
                    0.0
                };
            }
        }
    }
}

/// A standard normal draw (Box-Muller).
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn durations_vary_and_keep_the_total() {
        let s = ExpertStyle::default();
        let nominal = [14, 4, 16, 4, 11];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut seen = std::collections::BTreeSet::new();
        for _ in 0..50 {
            let d = s.durations(&nominal, 2, &mut rng);
            assert_eq!(d.iter().sum::<usize>(), 49, "{d:?}");
            assert!(d.iter().all(|&n| n >= 2), "{d:?}");
            seen.insert(d[2]);
        }
        // 16 steps ± 30 % (rescaled): from about 11 to 21.
        assert!(
            seen.len() >= 6 && *seen.first().unwrap() <= 13 && *seen.last().unwrap() >= 19,
            "{seen:?}"
        );
        assert_eq!(ExpertStyle::ideal().durations(&nominal, 2, &mut rng), nominal);
    }

    #[test]
    fn tracking_lags_and_settles() {
        let r: Vec<Vec<f64>> = [0.0, 1.0, 1.0, 1.0, 1.0, 1.0].iter().map(|&v| vec![v]).collect();
        let c = ExpertStyle::default().track(&r);
        assert_eq!(c[0][0], 0.0);
        assert!((c[1][0] - 0.6).abs() < 1e-12 && (c[2][0] - 0.84).abs() < 1e-12);
        assert!((1.0 - c[5][0]) < 0.02);
        assert_eq!(ExpertStyle::ideal().track(&r), r);
    }

    #[test]
    fn noise_spares_velocities_and_the_constant_and_keeps_continuity() {
        let names: Vec<String> = ["grip_x", "grip_vx", "one"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let mut rows: Vec<Vec<f64>> = (0..30).map(|t| vec![0.01 * t as f64, 0.01, 1.0]).collect();
        rows[29][1] = 0.0;
        let clean = rows.clone();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        ExpertStyle::default().observe(&mut rows, &names, &mut rng);
        let dev: Vec<f64> = rows.iter().zip(&clean).map(|(a, b)| a[0] - b[0]).collect();
        let rms = (dev.iter().map(|d| d * d).sum::<f64>() / 30.0).sqrt();
        assert!(rms > 3e-4 && rms < 3e-3, "{rms}");
        for t in 0..29 {
            assert!((rows[t][0] + rows[t][1] - rows[t + 1][0]).abs() < 1e-15);
            assert_eq!(rows[t][2], 1.0);
        }
        // Same seed, same noise; no noise, no change.
        let mut again = clean.clone();
        ExpertStyle::default().observe(&mut again, &names, &mut ChaCha8Rng::seed_from_u64(1));
        assert_eq!(again, rows);
        let mut quiet = clean.clone();
        ExpertStyle::ideal().observe(&mut quiet, &names, &mut rng);
        assert_eq!(quiet, clean);
    }
}
