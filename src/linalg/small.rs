//! Small dense vector algebra: right singular vectors, norms, orthonormal
//! bases and principal angles between spans.

/// Singular values (descending) and right singular vectors (`v[j]` is the
/// vector of `s[j]`) of an `m x n` row-major matrix, by one-sided Jacobi.
///
/// Kept beside faer rather than replaced by its SVD: the data-driven
/// initialiser takes a basis of each mode's (near-)null space from here,
/// and within a repeated singular value any rotation of that basis is an
/// equally valid answer. faer's SVD returns another rotation, which changes
/// the learned rows (same span) and, through the rows training drops one at
/// a time, the experiments' results (docs/RESULTS.md), so the switch belongs
/// with a change of the learner, where results are measured anew.
#[allow(clippy::needless_range_loop)]
pub fn svd_right(rows: &[Vec<f64>], n: usize) -> (Vec<f64>, Vec<Vec<f64>>) {
    // Work on columns: a[j] is column j of the data matrix.
    let m = rows.len();
    let mut a: Vec<Vec<f64>> = (0..n)
        .map(|j| rows.iter().map(|r| r.get(j).copied().unwrap_or(0.0)).collect())
        .collect();
    let mut v: Vec<Vec<f64>> = (0..n)
        .map(|j| (0..n).map(|i| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    for _sweep in 0..80 {
        let mut rotated = false;
        for p in 0..n {
            for q in p + 1..n {
                let (mut alpha, mut beta, mut gamma) = (0.0, 0.0, 0.0);
                for i in 0..m {
                    alpha += a[p][i] * a[p][i];
                    beta += a[q][i] * a[q][i];
                    gamma += a[p][i] * a[q][i];
                }
                if gamma.abs() <= 1e-15 * (alpha * beta).sqrt() || gamma == 0.0 {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let t = if zeta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                for i in 0..m {
                    let (x, y) = (a[p][i], a[q][i]);
                    a[p][i] = c * x - s * y;
                    a[q][i] = s * x + c * y;
                }
                for row in v.iter_mut() {
                    let (x, y) = (row[p], row[q]);
                    row[p] = c * x - s * y;
                    row[q] = s * x + c * y;
                }
            }
        }
        if !rotated {
            break;
        }
    }
    let mut sv: Vec<(f64, usize)> = (0..n)
        .map(|j| (a[j].iter().map(|x| x * x).sum::<f64>().sqrt(), j))
        .collect();
    sv.sort_by(|x, y| y.0.total_cmp(&x.0));
    let s = sv.iter().map(|x| x.0).collect();
    let vecs = sv
        .iter()
        .map(|&(_, j)| (0..n).map(|i| v[i][j]).collect())
        .collect();
    (s, vecs)
}

/// Largest absolute entry (0 for an empty vector; NaN entries are skipped
/// by `max`, so check finiteness separately where it matters).
pub fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Euclidean norm.
pub fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Principal angles (radians, ascending) between the row spaces of `a` and
/// `b` (each a list of vectors of the same length).
pub fn principal_angles(a: &[Vec<f64>], b: &[Vec<f64>]) -> Vec<f64> {
    let qa = orthonormal_basis(a);
    let qb = orthonormal_basis(b);
    if qa.is_empty() || qb.is_empty() {
        return Vec::new();
    }
    let m: Vec<Vec<f64>> = qa
        .iter()
        .map(|x| qb.iter().map(|y| dot(x, y)).collect())
        .collect();
    let (s, _) = svd_right(&m, qb.len());
    let k = qa.len().min(qb.len());
    let mut ang: Vec<f64> = s.iter().take(k).map(|c| c.clamp(-1.0, 1.0).acos()).collect();
    ang.sort_by(f64::total_cmp);
    ang
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// `v`'s part outside the span of the orthonormal `basis` (Gram–Schmidt,
/// twice).
pub fn outside_span(basis: &[Vec<f64>], v: &[f64]) -> Vec<f64> {
    let mut w = v.to_vec();
    for _ in 0..2 {
        for u in basis {
            let d = dot(&w, u);
            for (wi, ui) in w.iter_mut().zip(u) {
                *wi -= d * ui;
            }
        }
    }
    w
}

/// Gram–Schmidt (twice) basis of the span of `vs`, dropping dependent vectors.
pub fn orthonormal_basis(vs: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut q: Vec<Vec<f64>> = Vec::new();
    for v in vs {
        let w = outside_span(&q, v);
        let n = norm(&w);
        if n > 1e-10 * norm(v).max(1e-300) {
            q.push(w.iter().map(|x| x / n).collect());
        }
    }
    q
}

/// The median of the absolute values (the upper one of an even count); 0
/// when empty.
pub fn median_abs(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.iter_mut().for_each(|x| *x = x.abs());
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svd_of_rank_one() {
        let rows = vec![vec![1.0, 2.0, 2.0], vec![2.0, 4.0, 4.0]];
        let (s, v) = svd_right(&rows, 3);
        assert!((s[0] - 45f64.sqrt()).abs() < 1e-12);
        assert!(s[1].abs() < 1e-12 && s[2].abs() < 1e-12);
        let v0 = &v[0];
        assert!((v0[0].abs() - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn angles_between_spans() {
        let a = vec![vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.0]];
        let b = vec![vec![1.0, 1.0, 0.0], vec![1.0, -1.0, 0.0]];
        assert!(principal_angles(&a, &b).iter().all(|&t| t < 1e-7));
        let c = vec![vec![0.0, 0.0, 1.0]];
        assert!((principal_angles(&a, &c)[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }
}
