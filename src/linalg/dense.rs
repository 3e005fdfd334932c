//! A dense KKT system `K = [P C'; C 0]` for small, dense QPs with a
//! positive definite `P`, solved by block elimination over dense Cholesky
//! factorisations (faer), with rows that can be added and removed cheaply.
//!
//! # Structure
//!
//! The rows `C = [A; G]` are split into a fixed block `A` (the equalities,
//! `m` rows) and a working block `G` (`k` rows, the active inequality sides
//! of an active-set method). With `P = L L'`, `W_A = L⁻¹A'`,
//! `S_A = W_A' W_A = L_S L_S'`, and for every working row `g`:
//! `u = L⁻¹g`, `p = S_A⁻¹ W_A' u`, `v = u − W_A p`, the Schur complement of
//! the working block is `T = V'V` (`V = [v_1 … v_k]`), factorised as
//! `L_T L_T'`. Factorising `P` and `A` costs `O(n³ + n²m)` once; adding a
//! row costs `O(n² + nm + m² + nk + k³)`, removing one `O(nk² + k³)`, and a
//! solve `O(n² + nm + m² + k(n + m))`.
//!
//! # Dependence
//!
//! A row (of `A` or `G`) whose pivot `d` satisfies
//! `d² <= DEPENDENT_TOL · (its diagonal entry)` is refused with
//! [`LinalgError::BadPivot`]: the caller falls back to the regularised
//! sparse system ([`super::KktSystem`]), which reports the rank. So a
//! [`DenseKkt`] always has full row rank, and `P` must be positive definite
//! (same test on its pivots).
//!
//! Solves are refined against the unregularised `K` (at most `max_refine`
//! steps, stopping when the residual no longer halves), like
//! [`super::KktSystem::solve`], but only while the residual is above
//! [`REFINE_TOL`]` · (1 + ‖rhs‖∞)` (the dense factorisation of a full-rank
//! system usually meets that without any step).
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::solvers::Llt;
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};

use super::kkt::{inf_norm as norm, refine, KktSolve};
use super::LinalgError;

/// Relative squared pivot below which a row (or a direction of `P`) is
/// treated as dependent (module docs).
pub const DEPENDENT_TOL: f64 = 1e-11;

/// Residual (relative to `1 + ‖rhs‖∞`) below which a solve is not refined.
pub const REFINE_TOL: f64 = 1e-13;

/// A factorised dense KKT system (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct DenseKkt {
    n: usize,
    p: Mat<f64>,
    l: Mat<f64>,
    a: Mat<f64>,
    wa: Mat<f64>,
    lsa: Mat<f64>,
    rows: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
    pw: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    /// `L⁻ᵀ v` of every working row.
    nv: Vec<Vec<f64>>,
    lt: Mat<f64>,
    max_refine: usize,
}

/// The solution of the equality rows alone for one right-hand side, from
/// which [`DenseKkt::iterate`] gets the solution for the working rows in
/// `O((n + m) k + k³)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Base {
    t: Vec<f64>,
    r1: Vec<f64>,
    s1: Vec<f64>,
    x: Vec<f64>,
}

fn col(x: &[f64]) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(x, x.len(), 1)
}

fn col_mut(x: &mut [f64]) -> MatMut<'_, f64> {
    let n = x.len();
    MatMut::from_column_major_slice_mut(x, n, 1)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `L` of `M = L L'`, refusing small pivots (module docs); `offset` is
/// added to the index reported in an error.
fn cholesky(m: MatRef<'_, f64>, offset: usize) -> Result<Mat<f64>, LinalgError> {
    let f = Llt::new(m, Side::Lower).map_err(|e| {
        let index = match e {
            faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index } => index,
        };
        LinalgError::BadPivot {
            index: offset + index,
            value: 0.0,
        }
    })?;
    let l = f.L().to_owned();
    for i in 0..l.nrows() {
        let d = l[(i, i)];
        let scale = m[(i, i)];
        if !d.is_finite() || scale.is_nan() || scale <= 0.0 || d * d <= DEPENDENT_TOL * scale {
            return Err(LinalgError::BadPivot {
                index: offset + i,
                value: d * d,
            });
        }
    }
    Ok(l)
}

/// Solves `L x = b` in place.
fn lower_solve(l: MatRef<'_, f64>, x: &mut [f64]) {
    if !x.is_empty() {
        solve_lower_triangular_in_place(l, col_mut(x), Par::Seq);
    }
}

/// Solves `L' x = b` in place.
fn lower_t_solve(l: MatRef<'_, f64>, x: &mut [f64]) {
    if !x.is_empty() {
        solve_upper_triangular_in_place(l.transpose(), col_mut(x), Par::Seq);
    }
}

/// `out = M' x` (`M` is `len(x) × len(out)`).
fn tmul(m: MatRef<'_, f64>, x: &[f64], out: &mut [f64]) {
    if !out.is_empty() {
        if x.is_empty() {
            out.fill(0.0);
        } else {
            matmul(col_mut(out), Accum::Replace, m.transpose(), col(x), 1.0, Par::Seq);
        }
    }
}

/// `out += alpha M x`.
fn mul_add(m: MatRef<'_, f64>, x: &[f64], alpha: f64, out: &mut [f64]) {
    if !x.is_empty() && !out.is_empty() {
        matmul(col_mut(out), Accum::Add, m, col(x), alpha, Par::Seq);
    }
}

impl DenseKkt {
    /// Factorises `P` (`n × n`, both triangles filled) and the equality rows
    /// `a` (`m × n`). Fails with [`LinalgError::BadPivot`] when `P` is not
    /// positive definite (index `< n`) or the rows of `a` are dependent
    /// (index `n + row`).
    pub fn new(p: Mat<f64>, a: Mat<f64>, max_refine: usize) -> Result<DenseKkt, LinalgError> {
        let n = p.nrows();
        if p.ncols() != n {
            return Err(LinalgError::NotSquare {
                nrows: n,
                ncols: p.ncols(),
            });
        }
        if a.ncols() != n {
            return Err(LinalgError::Dimension(format!(
                "P is {n}x{n}, A has {} columns",
                a.ncols()
            )));
        }
        let m = a.nrows();
        let l = cholesky(p.as_ref(), 0)?;
        let mut wa = a.transpose().to_owned();
        if m > 0 {
            solve_lower_triangular_in_place(l.as_ref(), wa.as_mut(), Par::Seq);
        }
        // Lower triangle of S_A = W_A' W_A (all the Cholesky reads).
        let mut s = Mat::<f64>::zeros(m, m);
        if m > 0 {
            triangular::matmul(
                s.as_mut(),
                BlockStructure::TriangularLower,
                Accum::Replace,
                wa.transpose(),
                BlockStructure::Rectangular,
                wa.as_ref(),
                BlockStructure::Rectangular,
                1.0,
                Par::Seq,
            );
        }
        let lsa = cholesky(s.as_ref(), n)?;
        Ok(DenseKkt {
            n,
            p,
            l,
            a,
            wa,
            lsa,
            rows: Vec::new(),
            u: Vec::new(),
            pw: Vec::new(),
            v: Vec::new(),
            nv: Vec::new(),
            lt: Mat::zeros(0, 0),
            max_refine,
        })
    }

    /// Number of variables.
    pub fn num_vars(&self) -> usize {
        self.n
    }

    /// Number of rows (equalities and working rows).
    pub fn num_rows(&self) -> usize {
        self.a.nrows() + self.rows.len()
    }

    /// The rank of the rows: all of them (dependent rows are refused).
    pub fn rank(&self) -> usize {
        self.num_rows()
    }

    fn refactor_t(&self, v: &[Vec<f64>]) -> Result<Mat<f64>, LinalgError> {
        let k = v.len();
        let t = Mat::from_fn(k, k, |i, j| dot(&v[i], &v[j]));
        cholesky(t.as_ref(), self.n + self.a.nrows())
    }

    /// Appends the working row `g`. A row dependent on the current rows is
    /// refused and the system left unchanged.
    pub fn push_row(&mut self, g: Vec<f64>) -> Result<(), LinalgError> {
        if g.len() != self.n {
            return Err(LinalgError::Dimension(format!(
                "row has {} entries, expected {}",
                g.len(),
                self.n
            )));
        }
        let m = self.a.nrows();
        let mut u = g.clone();
        lower_solve(self.l.as_ref(), &mut u);
        let mut pw = vec![0.0; m];
        tmul(self.wa.as_ref(), &u, &mut pw);
        lower_solve(self.lsa.as_ref(), &mut pw);
        lower_t_solve(self.lsa.as_ref(), &mut pw);
        let mut v = u.clone();
        mul_add(self.wa.as_ref(), &pw, -1.0, &mut v);
        let mut nv = v.clone();
        lower_t_solve(self.l.as_ref(), &mut nv);
        let mut vs = self.v.clone();
        vs.push(v);
        let lt = self.refactor_t(&vs)?;
        self.lt = lt;
        self.v = vs;
        self.rows.push(g);
        self.u.push(u);
        self.pw.push(pw);
        self.nv.push(nv);
        Ok(())
    }

    /// Removes working row `j` (`0`: the first one pushed still present).
    pub fn remove_row(&mut self, j: usize) -> Result<(), LinalgError> {
        if j >= self.rows.len() {
            return Err(LinalgError::Dimension(format!("no working row {j}")));
        }
        let mut vs = self.v.clone();
        vs.remove(j);
        self.lt = self.refactor_t(&vs)?;
        self.v = vs;
        self.rows.remove(j);
        self.u.remove(j);
        self.pw.remove(j);
        self.nv.remove(j);
        Ok(())
    }

    /// The solution of `[P A'; A 0] [x; y] = [rx; ry_eq]` (working rows
    /// ignored), kept for [`DenseKkt::iterate`]; no refinement.
    pub fn base(&self, rx: &[f64], ry_eq: &[f64]) -> Result<Base, LinalgError> {
        let m = self.a.nrows();
        if rx.len() != self.n || ry_eq.len() != m {
            return Err(LinalgError::Dimension(format!(
                "right-hand side has {} + {} entries, expected {} + {m}",
                rx.len(),
                ry_eq.len(),
                self.n
            )));
        }
        let mut t = rx.to_vec();
        lower_solve(self.l.as_ref(), &mut t);
        let mut r1 = vec![0.0; m];
        tmul(self.wa.as_ref(), &t, &mut r1);
        for (r, b) in r1.iter_mut().zip(ry_eq) {
            *r -= b;
        }
        let mut s1 = r1.clone();
        lower_solve(self.lsa.as_ref(), &mut s1);
        lower_t_solve(self.lsa.as_ref(), &mut s1);
        let mut x = t.clone();
        mul_add(self.wa.as_ref(), &s1, -1.0, &mut x);
        lower_t_solve(self.l.as_ref(), &mut x);
        Ok(Base { t, r1, s1, x })
    }

    /// The (unrefined) solution of `K [x; y] = [rx; ry_eq, ry_work]` from
    /// `base` (computed for `rx, ry_eq`), in `O((n + m) k + k³)`.
    pub fn iterate(&self, base: &Base, ry_work: &[f64]) -> Result<(Vec<f64>, Vec<f64>), LinalgError> {
        if ry_work.len() != self.rows.len() || base.t.len() != self.n || base.s1.len() != self.a.nrows() {
            return Err(LinalgError::Dimension("iterate does not match the system".into()));
        }
        let mut yw: Vec<f64> = self
            .u
            .iter()
            .zip(&self.pw)
            .zip(ry_work)
            .map(|((u, pw), b)| dot(u, &base.t) - b - dot(pw, &base.r1))
            .collect();
        lower_solve(self.lt.as_ref(), &mut yw);
        lower_t_solve(self.lt.as_ref(), &mut yw);
        let mut y = base.s1.clone();
        let mut x = base.x.clone();
        for ((pw, nv), &w) in self.pw.iter().zip(&self.nv).zip(&yw) {
            for (a, p) in y.iter_mut().zip(pw) {
                *a -= p * w;
            }
            for (xv, nvv) in x.iter_mut().zip(nv) {
                *xv -= nvv * w;
            }
        }
        y.extend(yw);
        Ok((x, y))
    }

    /// `K [x; y] = [P x + C'y; C x]`.
    pub fn mul(&self, x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let m = self.a.nrows();
        let mut kx = vec![0.0; self.n];
        mul_add(self.p.as_ref(), x, 1.0, &mut kx);
        if m > 0 {
            matmul(
                col_mut(&mut kx),
                Accum::Add,
                self.a.transpose(),
                col(&y[..m]),
                1.0,
                Par::Seq,
            );
        }
        for (g, &yi) in self.rows.iter().zip(&y[m..]) {
            for (k, gv) in kx.iter_mut().zip(g) {
                *k += gv * yi;
            }
        }
        let mut ky = vec![0.0; m];
        mul_add(self.a.as_ref(), x, 1.0, &mut ky);
        ky.extend(self.rows.iter().map(|g| dot(g, x)));
        (kx, ky)
    }

    fn solve_once(&self, rx: &[f64], ry: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let m = self.a.nrows();
        let mut t = rx.to_vec();
        lower_solve(self.l.as_ref(), &mut t);
        let mut r1 = vec![0.0; m];
        tmul(self.wa.as_ref(), &t, &mut r1);
        for (r, b) in r1.iter_mut().zip(ry) {
            *r -= b;
        }
        let mut yw: Vec<f64> = self
            .u
            .iter()
            .zip(&self.pw)
            .zip(&ry[m..])
            .map(|((u, pw), b)| dot(u, &t) - b - dot(pw, &r1))
            .collect();
        lower_solve(self.lt.as_ref(), &mut yw);
        lower_t_solve(self.lt.as_ref(), &mut yw);
        let mut ya = r1;
        lower_solve(self.lsa.as_ref(), &mut ya);
        lower_t_solve(self.lsa.as_ref(), &mut ya);
        for (pw, &w) in self.pw.iter().zip(&yw) {
            for (a, p) in ya.iter_mut().zip(pw) {
                *a -= p * w;
            }
        }
        let mut x = t;
        mul_add(self.wa.as_ref(), &ya, -1.0, &mut x);
        for (u, &w) in self.u.iter().zip(&yw) {
            for (xv, uv) in x.iter_mut().zip(u) {
                *xv -= uv * w;
            }
        }
        lower_t_solve(self.l.as_ref(), &mut x);
        ya.extend(yw);
        (x, ya)
    }

    /// Solves `K [x; y] = [rx; ry]` with iterative refinement (`y`: the
    /// equality rows first, then the working rows in their order).
    pub fn solve(&self, rx: &[f64], ry: &[f64]) -> Result<KktSolve, LinalgError> {
        self.solve_refined(rx, ry, self.max_refine)
    }

    /// [`DenseKkt::solve`] with at most `max_refine` refinement steps
    /// (0: one solve, its residuals still reported).
    pub fn solve_refined(&self, rx: &[f64], ry: &[f64], max_refine: usize) -> Result<KktSolve, LinalgError> {
        if rx.len() != self.n || ry.len() != self.num_rows() {
            return Err(LinalgError::Dimension(format!(
                "right-hand side has {} + {} entries, system has {} + {}",
                rx.len(),
                ry.len(),
                self.n,
                self.num_rows()
            )));
        }
        let floor = REFINE_TOL * (1.0 + norm(rx).max(norm(ry)));
        Ok(refine(
            |a, b| self.solve_once(a, b),
            |x, y| self.mul(x, y),
            rx,
            ry,
            max_refine,
            floor,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_a_hand_solved_system_with_rows_added_and_removed() {
        // min x0^2 + x1^2 + x2^2 - 2 x0 - 4 x1 s.t. x0 + x1 = 1 -> x = (0, 1, 0), y = 2.
        let p = Mat::from_fn(3, 3, |i, j| if i == j { 2.0 } else { 0.0 });
        let a = Mat::from_fn(1, 3, |_, j| if j < 2 { 1.0 } else { 0.0 });
        let mut k = DenseKkt::new(p, a, 5).unwrap();
        let s = k.solve(&[2.0, 4.0, 0.0], &[1.0]).unwrap();
        assert!(s.x[0].abs() < 1e-12 && (s.x[1] - 1.0).abs() < 1e-12 && s.x[2].abs() < 1e-12);
        assert!((s.y[0] - 2.0).abs() < 1e-12);
        // add x2 = 1: the equality part is unchanged.
        k.push_row(vec![0.0, 0.0, 1.0]).unwrap();
        let s = k.solve(&[2.0, 4.0, 0.0], &[1.0, 1.0]).unwrap();
        assert!(
            (s.x[2] - 1.0).abs() < 1e-12 && (s.y[1] + 2.0).abs() < 1e-12,
            "{s:?}"
        );
        // a dependent row is refused, the system unchanged.
        assert!(k.push_row(vec![1.0, 1.0, 1.0]).is_err());
        assert_eq!(k.num_rows(), 2);
        let base = k.base(&[2.0, 4.0, 0.0], &[1.0]).unwrap();
        let (x, y) = k.iterate(&base, &[1.0]).unwrap();
        assert!((x[2] - 1.0).abs() < 1e-12 && (y[1] + 2.0).abs() < 1e-12 && (y[0] - 2.0).abs() < 1e-12);
        k.remove_row(0).unwrap();
        let (x, _) = k.iterate(&base, &[]).unwrap();
        assert!(x[2].abs() < 1e-12);
        let s = k.solve(&[2.0, 4.0, 0.0], &[1.0]).unwrap();
        assert!((s.x[1] - 1.0).abs() < 1e-12 && s.res_x < 1e-12);
    }

    #[test]
    fn singular_p_and_dependent_equalities_are_refused() {
        let p = Mat::from_fn(2, 2, |_, _| 1.0);
        assert!(matches!(
            DenseKkt::new(p, Mat::zeros(0, 2), 5),
            Err(LinalgError::BadPivot { index: 1, .. })
        ));
        let p = Mat::from_fn(2, 2, |i, j| if i == j { 1.0 } else { 0.0 });
        let a = Mat::from_fn(2, 2, |_, j| j as f64 + 1.0);
        assert!(matches!(
            DenseKkt::new(p, a, 5),
            Err(LinalgError::BadPivot { index: 3, .. })
        ));
    }
}
