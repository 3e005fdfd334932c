//! The KKT system of an equality-constrained QP,
//! `K = [P A'; A 0]`, factorised as the regularised quasi-definite matrix
//! `K_reg = [P + ρI  A'; A  −M]` (`M = diag(μ_r)`) with a sparse `LDL'`, and
//! solved with iterative refinement against the unregularised `K`.
//!
//! # Ordering
//!
//! Variables keep their order; each constraint row is placed right after the
//! last variable it touches (rows without entries go last). For trajectory
//! problems (variables `x[t*k + i]`, rows touching two consecutive steps)
//! the fill stays inside a band of width `O(k + rows per step)`, so the cost
//! of a factorisation grows linearly with the horizon `T`.
//!
//! # Regularisation and rank
//!
//! With `h = max_i P_ii` (1 when `P` has no positive diagonal) and `h₀` the
//! smallest positive `P_ii`, the primal regularisation is `ρ = rho_rel · h₀`
//! and the dual one of row `r` is
//! `μ_r = mu_rel · ‖a_r‖² / h` (`mu_rel / h` for an empty row). Because a row
//! comes after all of its variables, its pivot is `−(μ_r + a_r' S a_r)`
//! where `S ⪰ 0` is the inverse Hessian projected on the null space of the
//! rows before it: a row that depends linearly on earlier rows gets a pivot
//! of size `O(μ_r)`, an independent one a pivot many orders larger. A row is
//! counted as dependent when `|d_r| <= rank_factor · μ_r`; the rank reported
//! is the number of rows minus the dependent ones.
//!
//! Refinement iterates `s ← s + K_reg⁻¹ (rhs − K s)` until the residual
//! stops halving or reaches the rounding level `4 ε ‖rhs‖∞`. On a
//! consistent singular system (redundant rows, or a direction free of cost
//! and constraints with no load on it) the residual
//! still converges; on an inconsistent one it stalls, which the caller sees
//! in [`KktSolve::res_x`] / [`KktSolve::res_y`].
use crate::ir::CscMatrix;

use super::ldl::{Ldl, Symbolic};
use super::LinalgError;

/// Regularisation and refinement parameters of a [`KktSystem`].
#[derive(Debug, Clone, PartialEq)]
pub struct KktSettings {
    /// Primal regularisation relative to the smallest positive `P_ii`
    /// (trajectory problems with penalised mode rows have curvatures from
    /// ~1e6 down to ~1e-4, and a regularisation above the smallest one is
    /// more than refinement can undo).
    pub rho_rel: f64,
    /// Dual regularisation of row `r` relative to `‖a_r‖² / max_i P_ii`.
    pub mu_rel: f64,
    /// A row is dependent when its pivot is at most `rank_factor · μ_r` in size.
    pub rank_factor: f64,
    /// Largest number of refinement steps.
    pub max_refine: usize,
}

impl Default for KktSettings {
    fn default() -> Self {
        KktSettings {
            rho_rel: 1e-10,
            mu_rel: 1e-10,
            rank_factor: 1e3,
            max_refine: 20,
        }
    }
}

impl KktSettings {
    /// Checks that every parameter is finite and non-negative (the
    /// options of the `kkt` backend).
    pub fn validate(&self) -> Result<(), crate::solver::SolveError> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        if !(ok(self.rho_rel) && ok(self.mu_rel) && ok(self.rank_factor)) {
            return Err(crate::solver::SolveError::InvalidSettings(
                "kkt: rho_rel, mu_rel and rank_factor must be finite and >= 0".into(),
            ));
        }
        Ok(())
    }
}

/// The result of a refined solve `K [x; y] = [rx; ry]`.
#[derive(Debug, Clone, PartialEq)]
pub struct KktSolve {
    /// Primal block of the solution.
    pub x: Vec<f64>,
    /// Dual block of the solution.
    pub y: Vec<f64>,
    /// `‖rx − P x − A'y‖∞` after refinement.
    pub res_x: f64,
    /// `‖ry − A x‖∞` after refinement.
    pub res_y: f64,
    /// Refinement steps taken (the first solve not counted).
    pub steps: usize,
}

pub(super) use super::small::inf_norm;

/// Iterative refinement of `K [x; y] = [rx; ry]`, shared by the sparse and
/// the dense systems: `solve` applies the (regularised) factorisation,
/// `mul` the exact `K`. Starting from `solve(rx, ry)`, a correction is
/// kept while it lowers the residual's largest entry, at most `max_refine`
/// times, and refinement stops once a step fails to halve it or the
/// residual reaches `floor`; the best iterate is returned with its
/// residuals.
pub(super) fn refine(
    solve: impl Fn(&[f64], &[f64]) -> (Vec<f64>, Vec<f64>),
    mul: impl Fn(&[f64], &[f64]) -> (Vec<f64>, Vec<f64>),
    rx: &[f64],
    ry: &[f64],
    max_refine: usize,
    floor: f64,
) -> KktSolve {
    let residual = |x: &[f64], y: &[f64]| {
        let (kx, ky) = mul(x, y);
        let sx: Vec<f64> = rx.iter().zip(&kx).map(|(r, k)| r - k).collect();
        let sy: Vec<f64> = ry.iter().zip(&ky).map(|(r, k)| r - k).collect();
        (sx, sy)
    };
    let (mut x, mut y) = solve(rx, ry);
    let (mut sx, mut sy) = residual(&x, &y);
    let mut best = inf_norm(&sx).max(inf_norm(&sy));
    let mut steps = 0;
    while steps < max_refine && best > floor && best.is_finite() {
        let (dx, dy) = solve(&sx, &sy);
        let nx: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a + b).collect();
        let ny: Vec<f64> = y.iter().zip(&dy).map(|(a, b)| a + b).collect();
        let (tx, ty) = residual(&nx, &ny);
        let r = inf_norm(&tx).max(inf_norm(&ty));
        steps += 1;
        if r.is_nan() || r >= best {
            break;
        }
        let halved = r <= 0.5 * best;
        x = nx;
        y = ny;
        sx = tx;
        sy = ty;
        best = r;
        if !halved {
            break;
        }
    }
    KktSolve {
        res_x: inf_norm(&sx),
        res_y: inf_norm(&sy),
        x,
        y,
        steps,
    }
}

/// A factorised KKT system (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct KktSystem {
    n: usize,
    m: usize,
    p: CscMatrix,
    a: CscMatrix,
    /// `perm[new] = old` over the `n + m` KKT indices.
    perm: Vec<usize>,
    rho: f64,
    mu: Vec<f64>,
    ldl: Ldl,
    dependent: Vec<usize>,
    settings: KktSettings,
}

/// The interleaved ordering: each row right after its last variable.
fn ordering(n: usize, a: &CscMatrix) -> Vec<usize> {
    let m = a.nrows;
    let mut last = vec![usize::MAX; m];
    for c in 0..n {
        for (r, _) in a.col(c) {
            last[r] = c;
        }
    }
    let mut rows_after: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut empty = Vec::new();
    for (r, &l) in last.iter().enumerate() {
        if l == usize::MAX {
            empty.push(r);
        } else {
            rows_after[l].push(r);
        }
    }
    let mut perm = Vec::with_capacity(n + m);
    for (v, rows) in rows_after.iter().enumerate() {
        perm.push(v);
        perm.extend(rows.iter().map(|&r| n + r));
    }
    perm.extend(empty.iter().map(|&r| n + r));
    perm
}

/// The upper triangle of the permuted `K_reg` in CSC form, built directly
/// (column counts, scatter, one sort per column).
fn assemble(p_upper: &CscMatrix, a: &CscMatrix, iperm: &[usize], rho: f64, mu: &[f64]) -> CscMatrix {
    let (n, m) = (p_upper.ncols, a.nrows);
    let dim = n + m;
    let mut diag = vec![0.0; dim];
    for c in 0..n {
        diag[iperm[c]] = rho;
    }
    for (r, &mr) in mu.iter().enumerate() {
        diag[iperm[n + r]] = -mr;
    }
    let mut count = vec![1usize; dim];
    for c in 0..n {
        for (r, _) in p_upper.col(c) {
            if r < c {
                count[iperm[r].max(iperm[c])] += 1;
            }
        }
        for (r, _) in a.col(c) {
            count[iperm[n + r].max(iperm[c])] += 1;
        }
    }
    let mut colptr = Vec::with_capacity(dim + 1);
    colptr.push(0);
    for c in &count {
        let last = colptr.last().copied().unwrap_or(0);
        colptr.push(last + c);
    }
    let nnz = colptr[dim];
    let mut entries = vec![(0usize, 0.0f64); nnz];
    let mut next = colptr[..dim].to_vec();
    let mut put = |i: usize, j: usize, v: f64| {
        let (row, col) = (i.min(j), i.max(j));
        entries[next[col]] = (row, v);
        next[col] += 1;
    };
    for c in 0..n {
        for (r, v) in p_upper.col(c) {
            if r < c {
                put(iperm[r], iperm[c], v);
            } else if r == c {
                diag[iperm[c]] += v;
            }
        }
        for (r, v) in a.col(c) {
            put(iperm[n + r], iperm[c], v);
        }
    }
    for (j, &d) in diag.iter().enumerate() {
        put(j, j, d);
    }
    for j in 0..dim {
        entries[colptr[j]..colptr[j + 1]].sort_unstable_by_key(|e| e.0);
    }
    let (rowind, values) = entries.into_iter().unzip();
    CscMatrix {
        nrows: dim,
        ncols: dim,
        colptr,
        rowind,
        values,
    }
}

impl KktSystem {
    /// Factorises the KKT matrix of `P` (upper triangle, `n x n`) and the
    /// constraint matrix `a` (`m x n`).
    pub fn new(p_upper: &CscMatrix, a: &CscMatrix, settings: &KktSettings) -> Result<KktSystem, LinalgError> {
        let n = p_upper.ncols;
        if p_upper.nrows != n || a.ncols != n {
            return Err(LinalgError::Dimension(format!(
                "P is {}x{}, A is {}x{}",
                p_upper.nrows, n, a.nrows, a.ncols
            )));
        }
        let m = a.nrows;
        let (mut h, mut h_min): (f64, f64) = (0.0, f64::INFINITY);
        for c in 0..n {
            for (r, v) in p_upper.col(c) {
                if r == c && v.is_finite() {
                    h = h.max(v);
                    if v > 0.0 {
                        h_min = h_min.min(v);
                    }
                }
            }
        }
        if h <= 0.0 {
            h = 1.0;
        }
        if !h_min.is_finite() {
            h_min = h;
        }
        let rho = settings.rho_rel * h_min;
        let mut norms = vec![0.0; m];
        for c in 0..n {
            for (r, v) in a.col(c) {
                norms[r] += v * v;
            }
        }
        let mu: Vec<f64> = norms
            .iter()
            .map(|&s| settings.mu_rel * if s > 0.0 { s } else { 1.0 } / h)
            .collect();
        let perm = ordering(n, a);
        let mut iperm = vec![0usize; n + m];
        for (new, &old) in perm.iter().enumerate() {
            iperm[old] = new;
        }
        let k = assemble(p_upper, a, &iperm, rho, &mu);
        let ldl = Ldl::factor_auto(Symbolic::analyse(&k)?, &k)?;
        let d = ldl.diag();
        let mut dependent = Vec::new();
        for (new, &old) in perm.iter().enumerate() {
            let ok = if old < n { d[new] > 0.0 } else { d[new] < 0.0 };
            if !ok {
                return Err(LinalgError::BadPivot {
                    index: old,
                    value: d[new],
                });
            }
            if old >= n && d[new].abs() <= settings.rank_factor * mu[old - n] {
                dependent.push(old - n);
            }
        }
        dependent.sort_unstable();
        Ok(KktSystem {
            n,
            m,
            p: p_upper.clone(),
            a: a.clone(),
            perm,
            rho,
            mu,
            ldl,
            dependent,
            settings: settings.clone(),
        })
    }

    /// Number of variables.
    pub fn num_vars(&self) -> usize {
        self.n
    }

    /// Number of constraint rows.
    pub fn num_rows(&self) -> usize {
        self.m
    }

    /// The rank found for the constraint rows.
    pub fn rank(&self) -> usize {
        self.m - self.dependent.len()
    }

    /// Rows found to depend on earlier rows (in the factorisation order).
    pub fn dependent_rows(&self) -> &[usize] {
        &self.dependent
    }

    /// The primal regularisation `ρ` used.
    pub fn rho(&self) -> f64 {
        self.rho
    }

    /// Stored entries of the factor `L`.
    pub fn nnz_l(&self) -> usize {
        self.ldl.nnz_l()
    }

    /// The constraint matrix.
    pub fn a(&self) -> &CscMatrix {
        &self.a
    }

    /// `K [x; y] = [P x + A'y; A x]` (unregularised).
    pub fn mul(&self, x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut kx = self.p.sym_upper_mul_vec(x);
        for (c, kc) in kx.iter_mut().enumerate() {
            *kc += self.a.col(c).map(|(r, v)| v * y[r]).sum::<f64>();
        }
        (kx, self.a.mul_vec(x))
    }

    fn solve_reg(&self, rx: &[f64], ry: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut w: Vec<f64> = self
            .perm
            .iter()
            .map(|&old| if old < self.n { rx[old] } else { ry[old - self.n] })
            .collect();
        self.ldl.solve_in_place(&mut w);
        let mut x = vec![0.0; self.n];
        let mut y = vec![0.0; self.m];
        for (new, &old) in self.perm.iter().enumerate() {
            if old < self.n {
                x[old] = w[new];
            } else {
                y[old - self.n] = w[new];
            }
        }
        (x, y)
    }

    /// Solves `K [x; y] = [rx; ry]` with iterative refinement; the best
    /// iterate (smallest residual) is returned with its residuals.
    pub fn solve(&self, rx: &[f64], ry: &[f64]) -> Result<KktSolve, LinalgError> {
        if rx.len() != self.n || ry.len() != self.m {
            return Err(LinalgError::Dimension(format!(
                "right-hand side has {} + {} entries, system has {} + {}",
                rx.len(),
                ry.len(),
                self.n,
                self.m
            )));
        }
        // Rounding level of the right-hand side: no step can improve on it.
        let floor = 4.0 * f64::EPSILON * inf_norm(rx).max(inf_norm(ry));
        Ok(refine(
            |a, b| self.solve_reg(a, b),
            |x, y| self.mul(x, y),
            rx,
            ry,
            self.settings.max_refine,
            floor,
        ))
    }

    /// The dual regularisation of each row.
    pub fn mu(&self) -> &[f64] {
        &self.mu
    }

    /// `A' y`.
    pub fn at_mul(&self, y: &[f64]) -> Vec<f64> {
        self.a.tmul_vec(y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn system(p: &[(usize, usize, f64)], n: usize, rows: &[Vec<(usize, f64)>]) -> KktSystem {
        let pm = CscMatrix::from_triplets(n, n, p);
        let t: Vec<(usize, usize, f64)> = rows
            .iter()
            .enumerate()
            .flat_map(|(r, row)| row.iter().map(move |&(c, v)| (r, c, v)))
            .collect();
        let a = CscMatrix::from_triplets(rows.len(), n, &t);
        KktSystem::new(&pm, &a, &KktSettings::default()).unwrap()
    }

    #[test]
    fn solves_small_equality_qp() {
        // min x0^2 + x1^2 - 2 x0 - 4 x1 s.t. x0 + x1 = 1 -> x = (0, 1), y = 2.
        let k = system(&[(0, 0, 2.0), (1, 1, 2.0)], 2, &[vec![(0, 1.0), (1, 1.0)]]);
        let s = k.solve(&[2.0, 4.0], &[1.0]).unwrap();
        assert!((s.x[0]).abs() < 1e-12 && (s.x[1] - 1.0).abs() < 1e-12);
        assert!((s.y[0] - 2.0).abs() < 1e-12);
        assert_eq!(k.rank(), 1);
    }

    #[test]
    fn duplicated_row_is_detected_and_solved() {
        let row = vec![(0, 1.0), (1, 1.0)];
        let k = system(&[(0, 0, 2.0), (1, 1, 2.0)], 2, &[row.clone(), row]);
        assert_eq!(k.rank(), 1);
        assert_eq!(k.dependent_rows(), &[1]);
        let s = k.solve(&[2.0, 4.0], &[1.0, 1.0]).unwrap();
        assert!(s.res_x < 1e-12 && s.res_y < 1e-12, "{s:?}");
        assert!((s.x[1] - 1.0).abs() < 1e-10);
        assert!((s.y[0] + s.y[1] - 2.0).abs() < 1e-10);
        // inconsistent right-hand side: the residual stalls.
        let s = k.solve(&[2.0, 4.0], &[1.0, 2.0]).unwrap();
        assert!(s.res_y > 0.1, "{s:?}");
    }
}
