//! Sparse symmetric `LDL'` factorisation without pivoting (up-looking, over
//! the elimination tree), for quasi-definite matrices whose ordering is
//! chosen by the caller.
//!
//! The input is the upper triangle of the (already permuted) matrix in CSC
//! form, diagonal included. The factor keeps `L` unit lower triangular
//! (strictly lower part stored by columns) and the diagonal `D`.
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

/// A numeric `LDL'` factor.
#[derive(Debug, Clone, PartialEq)]
pub struct Ldl {
    sym: Symbolic,
    li: Vec<usize>,
    lx: Vec<f64>,
    d: Vec<f64>,
}

impl Ldl {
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
        Ok(Ldl { sym, li, lx, d })
    }

    /// The pivots `D`.
    pub fn diag(&self) -> &[f64] {
        &self.d
    }

    /// Solves `L D L' x = b` in place.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let n = self.sym.n;
        let lp = &self.sym.lp;
        for i in 0..n {
            let xi = x[i];
            if xi != 0.0 {
                for p in lp[i]..lp[i + 1] {
                    x[self.li[p]] -= self.lx[p] * xi;
                }
            }
        }
        for (xi, di) in x.iter_mut().zip(&self.d) {
            *xi /= di;
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for p in lp[i]..lp[i + 1] {
                s -= self.lx[p] * x[self.li[p]];
            }
            x[i] = s;
        }
    }

    /// Stored entries of `L`.
    pub fn nnz_l(&self) -> usize {
        self.sym.nnz_l()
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
    fn zero_pivot_is_an_error() {
        let a = CscMatrix::from_triplets(2, 2, &[(0, 0, 0.0), (0, 1, 1.0), (1, 1, 1.0)]);
        let e = Ldl::factor(Symbolic::analyse(&a).unwrap(), &a).unwrap_err();
        assert_eq!(e, LinalgError::BadPivot { index: 0, value: 0.0 });
    }
}
