//! Convexity checks: is a symmetric matrix (given by its upper triangle) PSD?
//!
//! The test is a Cholesky factorisation of `S + eps I` with
//! `eps = 1e-10 * max(1, max |S_ii|)`: it succeeds for every PSD matrix and
//! fails for every matrix with an eigenvalue below `-eps` (up to rounding),
//! so matrices with tiny negative eigenvalues (`> -eps`) are accepted as
//! PSD. The factorisation is banded (cost `O(n b^2)` for bandwidth `b`), so
//! trajectory-shaped costs are checked in linear time.

/// Relative shift used by the PSD test.
pub const PSD_TOLERANCE: f64 = 1e-10;

/// Largest `n * (b + 1)` band storage the check will allocate (about 400 MB).
pub const MAX_BAND_ENTRIES: usize = 50_000_000;

/// Outcome of a PSD check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PsdCheck {
    /// Positive semidefinite (within [`PSD_TOLERANCE`]).
    Psd,
    /// Not PSD: the Cholesky pivot at this index failed.
    NotPsd {
        /// The failing pivot's index.
        index: usize,
        /// The pivot value.
        pivot: f64,
    },
    /// Too large to check: the band would need this many entries.
    TooLarge {
        /// Band entries required.
        entries: usize,
    },
}

/// PSD test of a symmetric `n x n` matrix from upper-triangle entries
/// `(i, j, v)` with `i <= j` (repeated entries are summed).
pub fn check_psd(n: usize, upper: &[(usize, usize, f64)]) -> PsdCheck {
    let b = upper
        .iter()
        .map(|&(i, j, _)| j.saturating_sub(i))
        .max()
        .unwrap_or(0);
    let entries = n.saturating_mul(b + 1);
    if entries > MAX_BAND_ENTRIES {
        return PsdCheck::TooLarge { entries };
    }
    // band[j * (b + 1) + (j - i)] = S_ij for j - b <= i <= j.
    let w = b + 1;
    let mut band = vec![0.0; entries];
    for &(i, j, v) in upper {
        if i < n && j < n && i <= j {
            band[j * w + (j - i)] += v;
        }
    }
    let scale = (0..n).map(|j| band[j * w].abs()).fold(1.0_f64, f64::max);
    let eps = PSD_TOLERANCE * scale;
    for j in 0..n {
        band[j * w] += eps;
    }
    // Column-oriented banded Cholesky: S = R'R, R upper, stored in band.
    for j in 0..n {
        let lo = j.saturating_sub(b);
        for i in lo..=j {
            // R_ij = (S_ij - sum_{k<i} R_ki R_kj) / R_ii
            let klo = lo.max(i.saturating_sub(b));
            let mut s = band[j * w + (j - i)];
            for k in klo..i {
                s -= band[i * w + (i - k)] * band[j * w + (j - k)];
            }
            if i == j {
                if s.is_nan() || s <= 0.0 {
                    return PsdCheck::NotPsd {
                        index: j,
                        pivot: s - eps,
                    };
                }
                band[j * w] = s.sqrt();
            } else {
                band[j * w + (j - i)] = s / band[i * w];
            }
        }
    }
    PsdCheck::Psd
}

/// PSD test for the small matrices of quadratic constraints (indices are
/// compressed to the variables that appear).
pub fn small_is_psd(upper: &[(usize, usize, f64)]) -> bool {
    let mut idx: Vec<usize> = upper.iter().flat_map(|&(i, j, _)| [i, j]).collect();
    idx.sort_unstable();
    idx.dedup();
    let pos = |v: usize| idx.binary_search(&v).unwrap_or(0);
    let local: Vec<(usize, usize, f64)> = upper.iter().map(|&(i, j, v)| (pos(i), pos(j), v)).collect();
    matches!(check_psd(idx.len(), &local), PsdCheck::Psd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn definite_semidefinite_and_indefinite() {
        assert_eq!(
            check_psd(2, &[(0, 0, 2.0), (0, 1, 1.0), (1, 1, 2.0)]),
            PsdCheck::Psd
        );
        // [[1, 1], [1, 1]] is PSD and singular.
        assert_eq!(
            check_psd(2, &[(0, 0, 1.0), (0, 1, 1.0), (1, 1, 1.0)]),
            PsdCheck::Psd
        );
        assert!(matches!(
            check_psd(2, &[(0, 0, 1.0), (0, 1, 2.0), (1, 1, 1.0)]),
            PsdCheck::NotPsd { index: 1, .. }
        ));
        assert!(matches!(check_psd(1, &[(0, 0, -1e-3)]), PsdCheck::NotPsd { .. }));
        assert_eq!(check_psd(3, &[]), PsdCheck::Psd);
    }

    #[test]
    fn long_tridiagonal_difference_cost_is_psd() {
        // sum (x_{t+1} - x_t)^2 over 10_000 steps: singular (constants), PSD.
        let n = 10_000;
        let mut t = Vec::new();
        for i in 0..n - 1 {
            t.push((i, i, 2.0));
            t.push((i + 1, i + 1, 2.0));
            t.push((i, i + 1, -2.0));
        }
        assert_eq!(check_psd(n, &t), PsdCheck::Psd);
    }

    #[test]
    fn small_nonconvex_obstacle_form() {
        // -(x^2 + y^2) <= -r^2 is the outside of a disc: not convex.
        assert!(!small_is_psd(&[(3, 3, -1.0), (7, 7, -1.0)]));
        assert!(small_is_psd(&[(3, 3, 1.0), (7, 7, 1.0)]));
    }
}
