//! Sparse symmetric `LDL'` factorisation without pivoting (up-looking, over
//! the elimination tree), for quasi-definite matrices whose ordering is
//! chosen by the caller.
//!
//! The input is the upper triangle of the (already permuted) matrix in CSC
//! form, diagonal included. The factor keeps `L` unit lower triangular
//! (strictly lower part stored by columns) and the diagonal `D`.
//!
//! When the symbolic analysis predicts a factor that is essentially dense
//! (at least [`DENSE_MIN_N`] rows and [`DENSE_FILL`] of the strictly lower
//! triangle filled), the same no-pivoting `LDL'` is computed by faer's dense
//! blocked routine instead, which is much faster there. It runs with faer's
//! global parallelism, which is sequential with the faer features this crate
//! enables (no `rayon`), so results do not depend on the thread count.
use faer::linalg::solvers::{Ldlt, SolveCore};
use faer::{Conj, Mat, MatMut, Side};

use crate::ir::CscMatrix;

use super::LinalgError;

const NONE: usize = usize::MAX;

/// The symbolic part of a factorisation: elimination tree and column counts.
#[derive(Debug, Clone, PartialEq)]
pub struct Symbolic {
    n: usize,
    etree: Vec<usize>,
    /// Column pointers of `L` (`n + 1` entries).
    lp: Vec<usize>,
}

impl Symbolic {
    /// Analyses the upper triangle `a` (square, rows sorted, diagonal stored).
    pub fn analyse(a: &CscMatrix) -> Result<Symbolic, LinalgError> {
        let n = a.ncols;
        if a.nrows != n {
            return Err(LinalgError::NotSquare {
                nrows: a.nrows,
                ncols: n,
            });
        }
        let mut etree = vec![NONE; n];
        let mut work = vec![NONE; n];
        let mut lnz = vec![0usize; n];
        for j in 0..n {
            work[j] = j;
            for p in a.colptr[j]..a.colptr[j + 1] {
                let mut i = a.rowind[p];
                if i > j {
                    return Err(LinalgError::NotUpper { row: i, col: j });
                }
                while work[i] != j {
                    if etree[i] == NONE {
                        etree[i] = j;
                    }
                    lnz[i] += 1;
                    work[i] = j;
                    i = etree[i];
                    if i == NONE {
                        break;
                    }
                }
            }
        }
        let mut lp = Vec::with_capacity(n + 1);
        lp.push(0);
        for c in lnz {
            let last = lp.last().copied().unwrap_or(0);
            lp.push(last + c);
        }
        Ok(Symbolic { n, etree, lp })
    }

    /// Number of stored entries of `L` (strictly lower part).
    pub fn nnz_l(&self) -> usize {
        self.lp[self.n]
    }
}

/// Smallest dimension for which the dense path is considered.
pub const DENSE_MIN_N: usize = 64;
/// Fraction of the strictly lower triangle above which the dense path is used.
pub const DENSE_FILL: f64 = 0.25;

#[derive(Debug, Clone)]
enum Storage {
    Sparse { li: Vec<usize>, lx: Vec<f64> },
    Dense(Ldlt<f64>),
}

/// A numeric `LDL'` factor.
#[derive(Debug, Clone)]
pub struct Ldl {
    sym: Symbolic,
    storage: Storage,
    d: Vec<f64>,
}

impl PartialEq for Ldl {
    fn eq(&self, other: &Ldl) -> bool {
        let same = match (&self.storage, &other.storage) {
            (Storage::Sparse { li: a, lx: b }, Storage::Sparse { li: c, lx: d }) => a == c && b == d,
            (Storage::Dense(a), Storage::Dense(b)) => a.L() == b.L(),
            _ => false,
        };
        same && self.sym == other.sym && self.d == other.d
    }
}

impl Ldl {
    /// Factorises with the sparse or the dense path (module docs).
    pub fn factor_auto(sym: Symbolic, a: &CscMatrix) -> Result<Ldl, LinalgError> {
        let n = sym.n;
        let full = n.saturating_mul(n.saturating_sub(1)) / 2;
        if n >= DENSE_MIN_N && sym.nnz_l() as f64 >= DENSE_FILL * full as f64 {
            Self::factor_dense(sym, a)
        } else {
            Self::factor(sym, a)
        }
    }

    /// The dense path: faer's `LDL'` without pivoting.
    pub fn factor_dense(sym: Symbolic, a: &CscMatrix) -> Result<Ldl, LinalgError> {
        let n = sym.n;
        if a.ncols != n || a.nrows != n {
            return Err(LinalgError::NotSquare {
                nrows: a.nrows,
                ncols: a.ncols,
            });
        }
        let mut m = Mat::<f64>::zeros(n, n);
        for j in 0..n {
            for (i, v) in a.col(j) {
                if i > j {
                    return Err(LinalgError::NotUpper { row: i, col: j });
                }
                m[(j, i)] += v;
            }
        }
        let f = Ldlt::new(m.as_ref(), Side::Lower).map_err(|e| {
            let index = match e {
                faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index } => index,
            };
            LinalgError::BadPivot { index, value: 0.0 }
        })?;
        let dcol = f.D().column_vector();
        let d: Vec<f64> = (0..n).map(|i| dcol[i]).collect();
        if let Some(index) = d.iter().position(|v| *v == 0.0 || !v.is_finite()) {
            return Err(LinalgError::BadPivot {
                index,
                value: d[index],
            });
        }
        Ok(Ldl {
            sym,
            storage: Storage::Dense(f),
            d,
        })
    }

    /// Factorises the upper triangle `a` with the symbolic analysis `sym`
    /// (which must come from a matrix with the same pattern). Fails on a
    /// zero or non-finite pivot.
    pub fn factor(sym: Symbolic, a: &CscMatrix) -> Result<Ldl, LinalgError> {
        let n = sym.n;
        if a.ncols != n || a.nrows != n {
            return Err(LinalgError::NotSquare {
                nrows: a.nrows,
                ncols: a.ncols,
            });
        }
        let nnz = sym.nnz_l();
        let mut li = vec![0usize; nnz];
        let mut lx = vec![0.0; nnz];
        let mut d = vec![0.0; n];
        let mut dinv = vec![0.0; n];
        let mut next = sym.lp[..n].to_vec();
        let mut y = vec![0.0; n];
        let mut marked = vec![false; n];
        let mut pattern: Vec<usize> = Vec::with_capacity(n);
        let mut stack: Vec<usize> = Vec::with_capacity(n);
        for k in 0..n {
            pattern.clear();
            d[k] = 0.0;
            for p in a.colptr[k]..a.colptr[k + 1] {
                let i = a.rowind[p];
                if i == k {
                    d[k] += a.values[p];
                    continue;
                }
                if i > k {
                    return Err(LinalgError::NotUpper { row: i, col: k });
                }
                y[i] += a.values[p];
                // The pattern of row k of L: walk the etree from i up to k.
                let mut j = i;
                stack.clear();
                while j != NONE && j < k && !marked[j] {
                    marked[j] = true;
                    stack.push(j);
                    j = sym.etree[j];
                }
                while let Some(s) = stack.pop() {
                    pattern.push(s);
                }
            }
            // Columns in reverse order of discovery form a topological order.
            for &c in pattern.iter().rev() {
                let yc = y[c];
                let end = next[c];
                for p in sym.lp[c]..end {
                    y[li[p]] -= lx[p] * yc;
                }
                let l = yc * dinv[c];
                li[end] = k;
                lx[end] = l;
                d[k] -= yc * l;
                next[c] += 1;
                y[c] = 0.0;
                marked[c] = false;
            }
            if d[k] == 0.0 || !d[k].is_finite() {
                return Err(LinalgError::BadPivot {
                    index: k,
                    value: d[k],
                });
            }
            dinv[k] = 1.0 / d[k];
        }
        Ok(Ldl {
            sym,
            storage: Storage::Sparse { li, lx },
            d,
        })
    }

    /// The pivots `D`.
    pub fn diag(&self) -> &[f64] {
        &self.d
    }

    /// Solves `L D L' x = b` in place.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let n = self.sym.n;
        let (li, lx) = match &self.storage {
            Storage::Sparse { li, lx } => (li, lx),
            Storage::Dense(f) => {
                f.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(x, n, 1));
                return;
            }
        };
        let lp = &self.sym.lp;
        for i in 0..n {
            let xi = x[i];
            if xi != 0.0 {
                for p in lp[i]..lp[i + 1] {
                    x[li[p]] -= lx[p] * xi;
                }
            }
        }
        for (xi, di) in x.iter_mut().zip(&self.d) {
            *xi /= di;
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for p in lp[i]..lp[i + 1] {
                s -= lx[p] * x[li[p]];
            }
            x[i] = s;
        }
    }

    /// Stored entries of `L` (the strictly lower triangle's size on the dense path).
    pub fn nnz_l(&self) -> usize {
        match self.storage {
            Storage::Sparse { .. } => self.sym.nnz_l(),
            Storage::Dense(_) => self.sym.n * self.sym.n.saturating_sub(1) / 2,
        }
    }

    /// Whether the dense path was used.
    pub fn is_dense(&self) -> bool {
        matches!(self.storage, Storage::Dense(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sym_mul(a: &CscMatrix, x: &[f64]) -> Vec<f64> {
        a.sym_upper_mul_vec(x)
    }

    #[test]
    fn factor_and_solve_quasidefinite() {
        // [4 1 2; 1 3 0; 2 0 -1] (upper stored)
        let a = CscMatrix::from_triplets(
            3,
            3,
            &[(0, 0, 4.0), (0, 1, 1.0), (1, 1, 3.0), (0, 2, 2.0), (2, 2, -1.0)],
        );
        let f = Ldl::factor(Symbolic::analyse(&a).unwrap(), &a).unwrap();
        let b = vec![1.0, -2.0, 0.5];
        let mut x = b.clone();
        f.solve_in_place(&mut x);
        let r = sym_mul(&a, &x);
        for (ri, bi) in r.iter().zip(&b) {
            assert!((ri - bi).abs() < 1e-12);
        }
        assert!(f.diag()[2] < 0.0 && f.diag()[0] > 0.0);
    }

    #[test]
    fn banded_fill_stays_banded() {
        // tridiagonal SPD of size 200: L has n - 1 entries.
        let n = 200;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 4.0));
            if i + 1 < n {
                t.push((i, i + 1, -1.0));
            }
        }
        let a = CscMatrix::from_triplets(n, n, &t);
        let f = Ldl::factor(Symbolic::analyse(&a).unwrap(), &a).unwrap();
        assert_eq!(f.nnz_l(), n - 1);
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut x = b.clone();
        f.solve_in_place(&mut x);
        let r = sym_mul(&a, &x);
        assert!(r.iter().zip(&b).all(|(r, b)| (r - b).abs() < 1e-12));
    }

    #[test]
    fn dense_path_matches_sparse_path() {
        // dense quasi-definite matrix of size 80: SPD block 60, negative block 20.
        let n = 80;
        let mut t = Vec::new();
        for j in 0..n {
            for i in 0..=j {
                let v = ((i * 7 + j * 3) as f64).sin() * 0.1;
                let diag = if j < 60 { 10.0 } else { -10.0 };
                t.push((
                    i,
                    j,
                    if i == j {
                        diag
                    } else if i >= 60 || j < 60 {
                        v
                    } else {
                        1.0 + v
                    },
                ));
            }
        }
        let a = CscMatrix::from_triplets(n, n, &t);
        let sym = Symbolic::analyse(&a).unwrap();
        let sparse = Ldl::factor(sym.clone(), &a).unwrap();
        let dense = Ldl::factor_auto(sym, &a).unwrap();
        assert!(dense.is_dense() && !sparse.is_dense());
        for (x, y) in sparse.diag().iter().zip(dense.diag()) {
            assert!((x - y).abs() <= 1e-10 * x.abs());
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let (mut x1, mut x2) = (b.clone(), b.clone());
        sparse.solve_in_place(&mut x1);
        dense.solve_in_place(&mut x2);
        let r = sym_mul(&a, &x2);
        assert!(r.iter().zip(&b).all(|(r, b)| (r - b).abs() < 1e-10));
        assert!(x1.iter().zip(&x2).all(|(a, b)| (a - b).abs() < 1e-10));
    }

    #[test]
    fn zero_pivot_is_an_error() {
        let a = CscMatrix::from_triplets(2, 2, &[(0, 0, 0.0), (0, 1, 1.0), (1, 1, 1.0)]);
        let e = Ldl::factor(Symbolic::analyse(&a).unwrap(), &a).unwrap_err();
        assert_eq!(e, LinalgError::BadPivot { index: 0, value: 0.0 });
    }
}
