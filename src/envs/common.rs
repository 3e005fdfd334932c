//! What every world shares: the [`World`] trait, control checks, the
//! trajectory (row) convention, and waypoint interpolation for the experts.
//!
//! # Trajectory convention
//!
//! A trajectory is `T` rows of `k` features. Velocity features are
//! displacements per step and look **forward**: `v_t = p_{t+1} - p_t`, so that
//! the paper's spatiotemporal continuity `x_t + v_t - x_{t+1} = 0` holds
//! exactly on recorded demonstrations. The last row's velocities are 0.
//! [`World::observe`] instead reports the displacement of the step just taken
//! (what a sensor sees); [`forward_rows`] turns a list of observations into
//! rows.
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::EnvError;

/// A simulated world driven step by step.
pub trait World {
    /// Feature names, `k` of them, in the order of [`World::observe`].
    fn feature_names(&self) -> Vec<String>;
    /// Duration of one step in seconds.
    fn dt(&self) -> f64;
    /// Inclusive bounds of each control entry; the control length is their number.
    fn control_bounds(&self) -> Vec<(f64, f64)>;
    /// The current feature vector (velocities: displacement of the last step).
    fn observe(&self) -> Vec<f64>;
    /// Redraw the world's training scene from `seed`.
    fn reset(&mut self, seed: u64);
    /// Advance one step. The control is checked first with [`check_control`]:
    /// a NaN or out-of-range entry is an error and nothing is simulated.
    fn step(&mut self, control: &[f64]) -> Result<(), EnvError>;
}

/// Check a control against bounds: length, finiteness, range.
pub fn check_control(control: &[f64], bounds: &[(f64, f64)]) -> Result<(), EnvError> {
    if control.len() != bounds.len() {
        return Err(EnvError::ControlLength {
            expected: bounds.len(),
            got: control.len(),
        });
    }
    for (index, (&value, &(lower, upper))) in control.iter().zip(bounds).enumerate() {
        if !value.is_finite() || value < lower || value > upper {
            return Err(EnvError::ControlOutOfRange {
                index,
                value,
                lower,
                upper,
            });
        }
    }
    Ok(())
}

/// Check that a trajectory has `horizon` rows of `k` finite numbers.
pub fn check_rows(rows: &[Vec<f64>], horizon: usize, k: usize) -> Result<(), EnvError> {
    if rows.len() != horizon {
        return Err(EnvError::PlanLength {
            expected: horizon,
            got: rows.len(),
        });
    }
    for (row, r) in rows.iter().enumerate() {
        if r.len() != k {
            return Err(EnvError::InvalidState {
                row,
                reason: format!("{} numbers, expected {k}", r.len()),
            });
        }
        if let Some(i) = r.iter().position(|v| !v.is_finite()) {
            return Err(EnvError::InvalidState {
                row,
                reason: format!("feature {i} is not finite"),
            });
        }
    }
    Ok(())
}

/// Turn observations into trajectory rows: for each `(position, velocity)`
/// index pair, `row[t][velocity] = obs[t+1][position] - obs[t][position]`,
/// and 0 on the last row.
pub fn forward_rows(obs: &[Vec<f64>], pairs: &[(usize, usize)]) -> Vec<Vec<f64>> {
    let mut rows: Vec<Vec<f64>> = obs.to_vec();
    let n = rows.len();
    for t in 0..n {
        for &(p, v) in pairs {
            rows[t][v] = if t + 1 < n { obs[t + 1][p] - obs[t][p] } else { 0.0 };
        }
    }
    rows
}

/// The random generator used everywhere: ChaCha8 seeded from `seed` and a
/// stream number (e.g. the demonstration index).
pub fn rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

/// A piecewise-linear path through waypoints, sampled at `steps + 1` points
/// (the first is `points[0]`) with the steps spread over the legs in
/// proportion to their lengths (each non-empty leg gets at least one step).
/// Each leg is run at constant speed, or, when `eased`, with a smoothstep
/// time law (starting and stopping gently at every waypoint).
pub fn waypoint_path(points: &[Vec<f64>], steps: usize, eased: bool) -> Vec<Vec<f64>> {
    let mut out = Vec::with_capacity(steps + 1);
    let Some(first) = points.first() else {
        return out;
    };
    out.push(first.clone());
    if points.len() < 2 || steps == 0 {
        out.resize(steps + 1, first.clone());
        return out;
    }
    let lens: Vec<f64> = points.windows(2).map(|w| dist(&w[0], &w[1])).collect();
    let alloc = allocate(&lens, steps, 1);
    for (leg, &n) in alloc.iter().enumerate() {
        let (a, b) = (&points[leg], &points[leg + 1]);
        for s in 1..=n {
            let mut f = s as f64 / n as f64;
            if eased {
                f = f * f * (3.0 - 2.0 * f);
            }
            out.push(a.iter().zip(b).map(|(x, y)| x + f * (y - x)).collect());
        }
    }
    out
}

/// Euclidean distance.
pub fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// Split `steps` over legs in proportion to `lens` (largest remainder), at
/// least `min` steps per leg of positive length when there are enough
/// steps (steps beyond the total are taken from the longest leg above
/// `min`, or the longest of all when none is).
pub(super) fn allocate(lens: &[f64], steps: usize, min: usize) -> Vec<usize> {
    let total: f64 = lens.iter().sum();
    let mut alloc = vec![0usize; lens.len()];
    if total <= 0.0 {
        if let Some(last) = alloc.last_mut() {
            *last = steps;
        }
        return alloc;
    }
    let mut used = 0;
    let mut rema: Vec<(f64, usize)> = Vec::with_capacity(lens.len());
    for (i, l) in lens.iter().enumerate() {
        let exact = l / total * steps as f64;
        let mut n = exact.floor() as usize;
        if n < min && *l > 0.0 {
            n = min;
        }
        alloc[i] = n;
        used += n;
        rema.push((exact - exact.floor(), i));
    }
    rema.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut k = 0;
    while used < steps && !rema.is_empty() {
        alloc[rema[k % rema.len()].1] += 1;
        used += 1;
        k += 1;
    }
    while used > steps {
        let above = (0..alloc.len())
            .filter(|&i| alloc[i] > min)
            .max_by_key(|&i| alloc[i]);
        if let Some(i) = above.or_else(|| (0..alloc.len()).max_by_key(|&i| alloc[i])) {
            alloc[i] -= 1;
        }
        used -= 1;
    }
    alloc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_has_steps_plus_one_points_and_ends_at_last_waypoint() {
        let p = waypoint_path(&[vec![0.0, 0.0], vec![1.0, 0.0], vec![1.0, 3.0]], 8, true);
        assert_eq!(p.len(), 9);
        assert_eq!(p[8], vec![1.0, 3.0]);
        assert!(p.contains(&vec![1.0, 0.0]));
    }

    #[test]
    fn forward_rows_look_ahead() {
        let obs = vec![vec![0.0, 9.0], vec![1.0, 9.0], vec![3.0, 9.0]];
        let r = forward_rows(&obs, &[(0, 1)]);
        assert_eq!(r, vec![vec![0.0, 1.0], vec![1.0, 2.0], vec![3.0, 0.0]]);
    }

    #[test]
    fn control_checks() {
        let b = [(-1.0, 1.0), (0.0, 1.0)];
        assert!(check_control(&[0.5, 1.0], &b).is_ok());
        assert!(matches!(
            check_control(&[f64::NAN, 0.0], &b),
            Err(EnvError::ControlOutOfRange { index: 0, .. })
        ));
        assert!(matches!(
            check_control(&[0.0, 1.5], &b),
            Err(EnvError::ControlOutOfRange { index: 1, .. })
        ));
        assert!(matches!(
            check_control(&[0.0], &b),
            Err(EnvError::ControlLength { .. })
        ));
    }
}
