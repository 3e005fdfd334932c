//! Whether a set of rows explains a mode's demonstrated paths jointly.
//!
//! Each row of a mode may hold to within the noise on its own while the
//! rows together imply a law the demonstrations break. On a carry with a
//! lagging grasp, "the block trails the gripper by a tenth of its step"
//! and "the offset stays what it is" both hold to the millimetre, yet
//! together they say "the gripper's speed is constant", which a carry that
//! speeds up and slows down breaks by centimetres. A plan under both rows
//! then has to stop in one step at the mode's end.
//!
//! The test asks the paths themselves. It measures how far each path must
//! move to meet every row at every one of its pairs, in noise deviations:
//! `min sum_t sum_i ((x_ti - d_ti) / sigma_i)^2` subject to
//! `W [x_t; x_{t+1}] = 0`. That minimum is `r' (A S A')^+ r`, where
//! `r = A d` stacks the rows' residuals over the pairs and `S` holds the
//! noise variances. On noise alone it has the rank of `A S A'` as its mean.
//! The rows explain a path when the ratio of the two is at most
//! [`JOINT_FACTOR`]. They explain the mode when they explain its median
//! path: a segmentation that puts one demonstration's switch a pair off
//! does not decide it.
use faer::{Mat, Side};

/// Largest ratio of a path's least squared move, in noise deviations, to
/// the number of independent conditions the rows put on it.
pub const JOINT_FACTOR: f64 = 4.0;

/// Eigenvalues of `A S A'` below this fraction of the largest belong to
/// conditions that other pairs' rows already impose.
const RANK_TOL: f64 = 1e-9;

/// The least squared move (noise deviations) that makes `path` (states in
/// scaled units, `k` wide) meet every unit row of `rows` (`2k` wide) at
/// each of its pairs, over the number of independent conditions; `None`
/// when the rows impose none.
pub(super) fn move_ratio(rows: &[Vec<f64>], path: &[Vec<f64>], sigma: &[f64]) -> Option<f64> {
    let k = sigma.len();
    let pairs = path.len().saturating_sub(1);
    let n = rows.len() * pairs;
    if n == 0 {
        return None;
    }
    let dot = |w: &[f64], x: &[f64]| w.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
    let weighted = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .zip(sigma)
            .map(|((x, y), s)| x * y * s * s)
            .sum::<f64>()
    };
    // Condition (t, a) is row a at pair t; r = A d.
    let at = |t: usize, a: usize| t * rows.len() + a;
    let mut r = vec![0.0; n];
    let mut c = Mat::<f64>::zeros(n, n);
    for t in 0..pairs {
        for (a, wa) in rows.iter().enumerate() {
            r[at(t, a)] = dot(&wa[..k], &path[t]) + dot(&wa[k..], &path[t + 1]);
            for (b, wb) in rows.iter().enumerate() {
                // Same pair: both states shared.
                c[(at(t, a), at(t, b))] = weighted(&wa[..k], &wb[..k]) + weighted(&wa[k..], &wb[k..]);
                // The next pair shares state t + 1.
                if t + 1 < pairs {
                    let v = weighted(&wa[k..], &wb[..k]);
                    c[(at(t, a), at(t + 1, b))] = v;
                    c[(at(t + 1, b), at(t, a))] = v;
                }
            }
        }
    }
    let eig = c.self_adjoint_eigen(Side::Lower).ok()?;
    let (s, u) = (eig.S().column_vector(), eig.U());
    let top = (0..n).map(|e| s[e]).fold(0.0, f64::max);
    if top.is_nan() || top <= 0.0 {
        return None;
    }
    let (mut stat, mut rank) = (0.0, 0usize);
    for e in (0..n).filter(|&e| s[e] > RANK_TOL * top) {
        let proj: f64 = (0..n).map(|i| u[(i, e)] * r[i]).sum();
        stat += proj * proj / s[e];
        rank += 1;
    }
    Some(stat / rank as f64)
}

/// Whether `rows` explain the median of `paths` ([`move_ratio`] at most
/// [`JOINT_FACTOR`]); paths too short for a pair do not count, and with
/// none that do, the rows are taken as explained.
pub(super) fn explains(rows: &[Vec<f64>], paths: &[Vec<Vec<f64>>], sigma: &[f64]) -> bool {
    let mut ratios: Vec<f64> = paths.iter().filter_map(|p| move_ratio(rows, p, sigma)).collect();
    if ratios.is_empty() {
        return true;
    }
    ratios.sort_by(f64::total_cmp);
    ratios[ratios.len() / 2] <= JOINT_FACTOR
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic bell-shaped draw of deviation `sd`.
    fn noise(state: &mut u64, sd: f64) -> f64 {
        (0..4)
            .map(|_| {
                *state ^= *state << 13;
                *state ^= *state >> 7;
                *state ^= *state << 17;
                (*state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .sum::<f64>()
            * sd
            / (4.0f64 / 12.0).sqrt()
    }

    /// A gripper that speeds up and slows down (steps 0 to 1 and back) and
    /// a block that trails it by a tenth of its step, observed with noise
    /// of deviation 0.05.
    fn lagging_carry(seed: u64) -> Vec<Vec<f64>> {
        let mut s = seed | 1;
        let steps = 16;
        let speed = |t: usize| (std::f64::consts::PI * t as f64 / steps as f64).sin();
        let mut g = 0.0;
        (0..=steps)
            .map(|t| {
                let v = if t < steps { speed(t) } else { 0.0 };
                let row = vec![g + noise(&mut s, 0.05), g - 0.1 * v + noise(&mut s, 0.05)];
                g += v;
                row
            })
            .collect()
    }

    fn unit(v: Vec<f64>) -> Vec<f64> {
        let n = crate::linalg::small::norm(&v);
        v.into_iter().map(|x| x / n).collect()
    }

    #[test]
    fn each_law_alone_is_explained_and_the_two_together_are_not() {
        let sigma = [0.05, 0.05];
        let paths: Vec<Vec<Vec<f64>>> = (1..6).map(lagging_carry).collect();
        // Columns [g, b, g', b']. The lag law: b - g + 0.1 (g' - g) = 0.
        let lag_exact = unit(vec![-1.1, 1.0, 0.1, 0.0]);
        // The offset stays: (b' - g') - (b - g) = 0.
        let offset = unit(vec![1.0, -1.0, -1.0, 1.0]);
        assert!(explains(std::slice::from_ref(&lag_exact), &paths, &sigma));
        // The offset changes by a tenth of the speed's change, at most
        // 0.02 a pair: small next to the noise.
        assert!(explains(std::slice::from_ref(&offset), &paths, &sigma));
        let both = move_ratio(&[lag_exact.clone(), offset.clone()], &paths[0], &sigma).unwrap();
        assert!(both > 10.0 * JOINT_FACTOR, "{both}");
        assert!(!explains(&[lag_exact, offset], &paths, &sigma));
    }

    #[test]
    fn noise_alone_gives_a_ratio_near_one() {
        // A resting block: b' - b = 0 holds up to noise.
        let mut s = 7u64;
        let ratios: Vec<f64> = (0..20)
            .map(|_| {
                let path: Vec<Vec<f64>> = (0..30).map(|_| vec![noise(&mut s, 0.01)]).collect();
                move_ratio(&[unit(vec![-1.0, 1.0])], &path, &[0.01]).unwrap()
            })
            .collect();
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        assert!((mean - 1.0).abs() < 0.25, "{mean} {ratios:?}");
    }

    #[test]
    fn relations_among_constants_chained_across_pairs_are_explained() {
        // Two features resting at 1 and 0.2 with noise: b' = 0.2 a',
        // b' = 0.2 a and b = 0.2 a' all hold, and together they say both
        // rest, which they do.
        let mut s = 11u64;
        let sd = 0.01;
        let path: Vec<Vec<f64>> = (0..20)
            .map(|_| vec![1.0 + noise(&mut s, sd), 0.2 + noise(&mut s, sd)])
            .collect();
        let rows = [
            unit(vec![0.0, 0.0, -0.2, 1.0]),
            unit(vec![-0.2, 0.0, 0.0, 1.0]),
            unit(vec![0.0, 1.0, -0.2, 0.0]),
        ];
        let r = move_ratio(&rows, &path, &[sd, sd]).unwrap();
        assert!(r < JOINT_FACTOR, "{r}");
    }

    #[test]
    fn rows_repeated_across_pairs_count_once() {
        // g - b = 0 and g' - b' = 0 are one condition per state shared
        // by consecutive pairs; an exact path needs no move.
        let path: Vec<Vec<f64>> = (0..10).map(|t| vec![t as f64, t as f64]).collect();
        let rows = [unit(vec![1.0, -1.0, 0.0, 0.0]), unit(vec![0.0, 0.0, 1.0, -1.0])];
        let r = move_ratio(&rows, &path, &[0.01, 0.01]).unwrap();
        assert!(r < 1e-12, "{r}");
        assert_eq!(move_ratio(&rows, &path[..1], &[0.01, 0.01]), None);
    }
}
