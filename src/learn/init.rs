//! Initialisers for mode constraints: data-driven (the smallest right
//! singular vectors of a mode's stacked scaled pairs `[x_t; x_{t+1}]`) and
//! random.
//!
//! # Choosing the number of constraints per mode
//!
//! With the singular values ascending, `s_1 <= ... <= s_n` (`n = 2k`, the
//! fixed constraints excluded), `C` is the number of values below
//! `NULL_REL * s_n`: the directions the data obeys to within `1e-5` of its
//! own scale (simulated contacts jitter at about `1e-7`; a real constraint
//! that the data only roughly obeys sits orders of magnitude higher). At
//! least one constraint is kept. Fixed constraints are excluded from the
//! candidates by appending them, scaled far above the data, to the stacked
//! pairs. The spectrum is saved with the model, so the choice can be checked.
//!
//! That is [`NullRule::Relative`]. [`NullRule::Gap`] instead
//! cuts the spectrum at its last clear gap (consecutive values at least
//! [`NULL_GAP`] apart) below [`NULL_MAX_REL`] of the largest value, so it
//! also keeps relations the data obeys only to, say, `1e-5` of its scale
//! (a released block settling on the table) when nothing lies between them
//! and the data's own directions; it falls back to the relative rule when
//! the spectrum has no such gap. The default, [`NullRule::Noise`], reads
//! no spectrum: the sparse relations (`src/learn/sparse.rs`).
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::linalg::small::{norm, svd_right};

/// Relative size below which a singular value counts as zero.
pub const NULL_REL: f64 = 1e-5;
/// [`NullRule::Gap`]: relative size above which a value never counts as zero.
pub const NULL_MAX_REL: f64 = 1e-3;
/// [`NullRule::Gap`]: ratio between consecutive singular values that counts as a gap.
pub const NULL_GAP: f64 = 1e3;

/// How the number of constraints is read off a mode's spectrum (see the module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum NullRule {
    /// The values below [`NULL_REL`] of the largest.
    Relative,
    /// Up to the last gap of [`NULL_GAP`] below [`NULL_MAX_REL`] of the largest.
    Gap,
    /// Not read off the spectrum: the sparse relations the data meet to
    /// within their observation noise (`src/learn/sparse.rs`); where a
    /// count is needed from a spectrum (a random start), as `Relative`.
    #[default]
    Noise,
}

/// Singular values (ascending) and matching right singular vectors of the
/// stacked pairs, with the fixed rows pushed to the top of the spectrum.
pub fn spectrum(pairs: &[Vec<f64>], fixed: &[Vec<f64>], n: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    let (s0, _) = svd_right(pairs, n);
    let big = 1e3 * s0.first().copied().unwrap_or(1.0).max(1.0);
    let mut rows = pairs.to_vec();
    for f in fixed {
        let nf = norm(f).max(1e-300);
        rows.push(f.iter().map(|v| big * v / nf).collect());
    }
    let (mut s, mut v) = svd_right(&rows, n);
    s.reverse();
    v.reverse();
    (s, v)
}

/// The number of constraints the spectrum supports (see the module docs).
pub fn choose_count(ascending: &[f64], fixed: usize, rule: NullRule) -> usize {
    let n = ascending.len().saturating_sub(fixed);
    if n == 0 {
        return 1;
    }
    let s = &ascending[..n];
    let top = s[n - 1];
    let relative = || s.iter().filter(|&&v| v < NULL_REL * top).count();
    let count = match rule {
        NullRule::Relative | NullRule::Noise => relative(),
        NullRule::Gap => (1..n)
            .rev()
            .find(|&c| s[c - 1] < NULL_MAX_REL * top && s[c] >= NULL_GAP * s[c - 1].max(f64::MIN_POSITIVE))
            .unwrap_or_else(relative),
    };
    count.clamp(1, n.max(1))
}

/// `c` random unit rows of length `n`.
pub fn random_rows(c: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..c)
        .map(|_| {
            // Sum of uniforms: a cheap, deterministic bell-shaped draw.
            let r: Vec<f64> = (0..n)
                .map(|_| (0..4).map(|_| rng.random::<f64>() - 0.5).sum())
                .collect();
            let nr = norm(&r).max(1e-300);
            r.iter().map(|v| v / nr).collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gap_picks_the_null_space_dimension() {
        let r = NullRule::Relative;
        assert_eq!(choose_count(&[1e-14, 2e-14, 3e-14, 0.4, 0.9, 1.0], 0, r), 3);
        // Contact jitter (1e-7 relative) still counts as zero; 1e-3 does not.
        assert_eq!(choose_count(&[1e-15, 3e-7, 4e-7, 2e-6, 2e-3, 0.5, 25.0], 0, r), 4);
        assert_eq!(choose_count(&[0.3, 0.5, 1.0], 0, r), 1);
        // Fixed rows at the top are ignored.
        assert_eq!(choose_count(&[1e-12, 0.5, 1.0, 1e6], 1, r), 1);
    }

    #[test]
    fn gap_rule_cuts_at_the_last_clear_gap() {
        let g = NullRule::Gap;
        // A released block settling (1e-4..3e-4 of a top of 10) sits between
        // two gaps: the relative rule stops below it, the gap rule above.
        let s = [1e-17, 4e-16, 7e-7, 1e-4, 2e-4, 3e-4, 0.7, 1.0, 7.0, 10.0];
        assert_eq!(choose_count(&s, 0, NullRule::Relative), 3);
        assert_eq!(choose_count(&s, 0, g), 6);
        // A value of 1e-2 of a top of 30 is above NULL_MAX_REL: never a row.
        assert_eq!(choose_count(&[1e-15, 2e-15, 1e-2, 4e-2, 1.0, 30.0], 0, g), 2);
        // Small gaps only (ratios under 1e3): the relative rule decides.
        assert_eq!(choose_count(&[1e-7, 1e-5, 1e-3, 0.1, 1.0], 0, g), 1);
        assert_eq!(choose_count(&[0.3, 0.5, 1.0], 0, g), 1);
    }

    #[test]
    fn spectrum_finds_continuity() {
        // pairs of (p, v) -> (p + v, v'): p_{t+1} - p_t - v_t = 0 holds exactly.
        let mut pairs = Vec::new();
        for i in 0..20 {
            let (p, v) = (0.1 * i as f64, 0.03 + 0.01 * ((i * 7) % 5) as f64);
            let v2 = 0.02 * ((i * 3) % 4) as f64;
            pairs.push(vec![p, v, p + v, v2]);
        }
        let (s, v) = spectrum(&pairs, &[], 4);
        assert!(s[0] < 1e-12 * s[3], "{s:?}");
        assert_eq!(choose_count(&s, 0, NullRule::Relative), 1);
        let w = &v[0];
        let ratio = w[0] / w[2];
        assert!(
            (ratio + 1.0).abs() < 1e-9 && (w[1] / w[2] + 1.0).abs() < 1e-9,
            "{w:?}"
        );
    }
}
