//! A small compressed-sparse-column matrix used to hand problem data to backends.

/// A sparse matrix in compressed sparse column form (rows sorted in each
/// column, no duplicates).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CscMatrix {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Column pointers, `ncols + 1` entries.
    pub colptr: Vec<usize>,
    /// Row index of each stored entry.
    pub rowind: Vec<usize>,
    /// Value of each stored entry.
    pub values: Vec<f64>,
}

impl CscMatrix {
    /// An empty `nrows x ncols` matrix.
    pub fn zeros(nrows: usize, ncols: usize) -> Self {
        CscMatrix {
            nrows,
            ncols,
            colptr: vec![0; ncols + 1],
            rowind: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Builds a matrix from `(row, col, value)` triplets, summing duplicates.
    /// Entries that sum to exactly zero are kept (the pattern is structural).
    /// Triplets out of range are the caller's bug: they are skipped here and
    /// the IR validates indices before building.
    pub fn from_triplets(nrows: usize, ncols: usize, triplets: &[(usize, usize, f64)]) -> Self {
        let mut count = vec![0usize; ncols + 1];
        for &(r, c, _) in triplets {
            if r < nrows && c < ncols {
                count[c + 1] += 1;
            }
        }
        for c in 0..ncols {
            count[c + 1] += count[c];
        }
        let mut next = count.clone();
        let nnz = count[ncols];
        let mut rows = vec![0usize; nnz];
        let mut vals = vec![0.0; nnz];
        for &(r, c, v) in triplets {
            if r < nrows && c < ncols {
                rows[next[c]] = r;
                vals[next[c]] = v;
                next[c] += 1;
            }
        }
        let mut colptr = Vec::with_capacity(ncols + 1);
        let mut rowind = Vec::with_capacity(nnz);
        let mut values = Vec::with_capacity(nnz);
        colptr.push(0);
        let mut buf: Vec<(usize, f64)> = Vec::new();
        for c in 0..ncols {
            buf.clear();
            buf.extend((count[c]..count[c + 1]).map(|p| (rows[p], vals[p])));
            buf.sort_by_key(|e| e.0);
            for &(r, v) in &buf {
                if rowind.len() > colptr[c] && rowind.last() == Some(&r) {
                    if let Some(last) = values.last_mut() {
                        *last += v;
                    }
                } else {
                    rowind.push(r);
                    values.push(v);
                }
            }
            colptr.push(rowind.len());
        }
        CscMatrix {
            nrows,
            ncols,
            colptr,
            rowind,
            values,
        }
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// The stored entries of column `c` as `(row, value)`.
    pub fn col(&self, c: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let (a, b) = (self.colptr[c], self.colptr[c + 1]);
        self.rowind[a..b]
            .iter()
            .copied()
            .zip(self.values[a..b].iter().copied())
    }

    /// Entry `(r, c)` (zero when not stored).
    pub fn get(&self, r: usize, c: usize) -> f64 {
        if c >= self.ncols {
            return 0.0;
        }
        let (a, b) = (self.colptr[c], self.colptr[c + 1]);
        match self.rowind[a..b].binary_search(&r) {
            Ok(p) => self.values[a + p],
            Err(_) => 0.0,
        }
    }

    /// `y = M x`.
    #[allow(clippy::needless_range_loop)]
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.nrows];
        for c in 0..self.ncols {
            let xc = x[c];
            for (r, v) in self.col(c) {
                y[r] += v * xc;
            }
        }
        y
    }

    /// `y = M' x`.
    pub fn tmul_vec(&self, x: &[f64]) -> Vec<f64> {
        (0..self.ncols)
            .map(|c| self.col(c).map(|(r, v)| v * x[r]).sum())
            .collect()
    }

    /// `y = S x` where `self` stores the upper triangle of a symmetric `S`.
    pub fn sym_upper_mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.nrows];
        for c in 0..self.ncols {
            for (r, v) in self.col(c) {
                y[r] += v * x[c];
                if r != c {
                    y[c] += v * x[r];
                }
            }
        }
        y
    }

    /// The transpose.
    pub fn transpose(&self) -> CscMatrix {
        let mut t = Vec::with_capacity(self.nnz());
        for c in 0..self.ncols {
            for (r, v) in self.col(c) {
                t.push((c, r, v));
            }
        }
        CscMatrix::from_triplets(self.ncols, self.nrows, &t)
    }

    /// A dense row-major copy (for small matrices and tests).
    #[allow(clippy::needless_range_loop)]
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        let mut d = vec![vec![0.0; self.ncols]; self.nrows];
        for c in 0..self.ncols {
            for (r, v) in self.col(c) {
                d[r][c] += v;
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triplets_are_summed_and_sorted() {
        let m = CscMatrix::from_triplets(3, 2, &[(2, 0, 1.0), (0, 0, 2.0), (2, 0, 3.0), (1, 1, -1.0)]);
        assert_eq!(m.colptr, vec![0, 2, 3]);
        assert_eq!(m.rowind, vec![0, 2, 1]);
        assert_eq!(m.values, vec![2.0, 4.0, -1.0]);
        assert_eq!(m.get(2, 0), 4.0);
        assert_eq!(m.get(1, 0), 0.0);
        assert_eq!(m.mul_vec(&[1.0, 2.0]), vec![2.0, -2.0, 4.0]);
        assert_eq!(m.tmul_vec(&[1.0, 1.0, 1.0]), vec![6.0, -1.0]);
        assert_eq!(m.transpose().transpose(), m);
    }

    #[test]
    fn symmetric_upper_product() {
        // S = [[2, 1], [1, 3]]
        let m = CscMatrix::from_triplets(2, 2, &[(0, 0, 2.0), (0, 1, 1.0), (1, 1, 3.0)]);
        assert_eq!(m.sym_upper_mul_vec(&[1.0, 1.0]), vec![3.0, 4.0]);
    }
}
