//! Backward pass ([`DiffQp::backward`]) and forward-mode directional
//! derivative ([`DiffQp::forward`]) on the IR's own structure.
use super::qp::{Active, DiffQp, Side};
use super::DiffError;
use crate::linalg::eqp::inf_norm;

/// Gradient with respect to one linear constraint `l <= a'x <= u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowGradient {
    /// The active side (`None`: inactive, every gradient of the row is zero).
    pub side: Option<Side>,
    /// The adjoint `w` of the row.
    pub adjoint: f64,
    /// The row's multiplier `y` at the solution.
    pub dual: f64,
    /// `∂ℓ/∂(value of the active side)`: `∂ℓ/∂b` for an equality, `∂ℓ/∂u`
    /// or `∂ℓ/∂l` for an active upper / lower side (`−w`; 0 when inactive).
    pub rhs: f64,
}

/// Gradient with respect to the bounds of one variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundGradient {
    /// The active bound (`None`: inactive).
    pub side: Option<Side>,
    /// `∂ℓ/∂l_v`.
    pub lower: f64,
    /// `∂ℓ/∂u_v`.
    pub upper: f64,
}

/// `∂ℓ/∂(problem data)` for a loss gradient `∂ℓ/∂z`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gradients {
    z: Vec<f64>,
    /// `d_z`, which is also `∂ℓ/∂q`.
    pub dz: Vec<f64>,
    /// On the pattern of `P`'s upper triangle (`Problem::p_upper_csc`):
    /// `(i, j, ∂ℓ/∂v)` for an upper-triangle entry `v` that stands for
    /// `P_ij = P_ji = v`: `dz_i z_i` on the diagonal, `dz_i z_j + z_i dz_j` off it.
    pub p_upper: Vec<(usize, usize, f64)>,
    /// One per linear constraint ([`crate::ir::LinId::index`]).
    pub linear: Vec<RowGradient>,
    /// One per variable.
    pub bounds: Vec<BoundGradient>,
}

impl Gradients {
    /// `∂ℓ/∂q`.
    pub fn q(&self) -> &[f64] {
        &self.dz
    }

    /// `∂ℓ/∂P_ij` of the symmetric matrix, `½(dz_i z_j + z_i dz_j)` (any `i, j`).
    pub fn p_sym(&self, i: usize, j: usize) -> f64 {
        0.5 * (self.dz[i] * self.z[j] + self.z[i] * self.dz[j])
    }

    /// `∂ℓ/∂a_{row, var}` for any variable (zero entries of the row included):
    /// `w z_var + y dz_var` when the row is active, 0 otherwise.
    pub fn row_coeff(&self, row: usize, var: usize) -> f64 {
        match self.linear.get(row) {
            Some(g) if g.side.is_some() => g.adjoint * self.z[var] + g.dual * self.dz[var],
            _ => 0.0,
        }
    }

    /// `∂ℓ/∂a_row` as a dense vector over all variables.
    pub fn row_dense(&self, row: usize) -> Vec<f64> {
        (0..self.z.len()).map(|v| self.row_coeff(row, v)).collect()
    }

    /// The directional derivative `⟨∂ℓ/∂data, δ⟩` for a perturbation `δ`.
    pub fn dot(&self, d: &Perturbation) -> f64 {
        let mut s = 0.0;
        for &(i, j, v) in &d.p_upper {
            s += v * if i == j {
                self.p_sym(i, i)
            } else {
                2.0 * self.p_sym(i, j)
            };
        }
        s += d.q.iter().map(|&(i, v)| v * self.dz[i]).sum::<f64>();
        s += d
            .coeffs
            .iter()
            .map(|&(r, c, v)| v * self.row_coeff(r, c))
            .sum::<f64>();
        s += d
            .rhs
            .iter()
            .map(|&(r, v)| v * self.linear.get(r).map_or(0.0, |g| g.rhs))
            .sum::<f64>();
        for &(var, v) in &d.bounds {
            if let Some(g) = self.bounds.get(var) {
                s += v * match g.side {
                    Some(Side::Lower) => g.lower,
                    Some(_) => g.upper,
                    None => 0.0,
                };
            }
        }
        s
    }
}

/// A perturbation of the problem data, for [`DiffQp::forward`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Perturbation {
    /// `(i, j, δv)` in the convention of `Objective::p_upper` (`i <= j`;
    /// off-diagonal entries move `P_ij` and `P_ji`).
    pub p_upper: Vec<(usize, usize, f64)>,
    /// `(i, δq_i)`.
    pub q: Vec<(usize, f64)>,
    /// `(row, var, δa)` for linear constraints.
    pub coeffs: Vec<(usize, usize, f64)>,
    /// `(row, δ)`: moves the value of the row's active side (`b` for an
    /// equality; the active `u` or `l` otherwise; ignored when inactive).
    pub rhs: Vec<(usize, f64)>,
    /// `(var, δ)`: moves the variable's active bound (ignored when inactive).
    pub bounds: Vec<(usize, f64)>,
}

fn check_vec(what: &str, v: &[f64], n: usize) -> Result<(), DiffError> {
    if v.len() != n {
        return Err(DiffError::Dimension(format!(
            "{what} has {} entries, expected {n}",
            v.len()
        )));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(DiffError::Dimension(format!("{what} has a non-finite entry")));
    }
    Ok(())
}

impl DiffQp {
    fn solve_checked(&self, rx: &[f64], ry: &[f64]) -> Result<(Vec<f64>, Vec<f64>), DiffError> {
        let s = self.system.solve(rx, ry)?;
        let scale = 1.0 + inf_norm(rx).max(inf_norm(ry));
        let residual = s.res_x.max(s.res_y);
        if residual.is_nan() || residual > self.backward_tol * scale {
            return Err(DiffError::NotUnique { residual });
        }
        Ok((s.x, s.y))
    }

    /// The backward pass for `dl_dz = ∂ℓ/∂z`, reusing the factorisation of
    /// the reduced KKT system (module docs of [`crate::diff`]).
    pub fn backward(&self, dl_dz: &[f64]) -> Result<Gradients, DiffError> {
        let z = self.x();
        let n = z.len();
        check_vec("dl_dz", dl_dz, n)?;
        let rx: Vec<f64> = dl_dz.iter().map(|g| -g).collect();
        let ry = vec![0.0; self.active.len()];
        let (dz, w) = self.solve_checked(&rx, &ry)?;
        let mut linear = vec![
            RowGradient {
                side: None,
                adjoint: 0.0,
                dual: 0.0,
                rhs: 0.0
            };
            self.num_linear
        ];
        let mut bounds = vec![
            BoundGradient {
                side: None,
                lower: 0.0,
                upper: 0.0
            };
            n
        ];
        for (r, act) in self.active.iter().enumerate() {
            match *act {
                Active::Row(i, side) => {
                    linear[i] = RowGradient {
                        side: Some(side),
                        adjoint: w[r],
                        dual: self.y[r],
                        rhs: -w[r],
                    }
                }
                Active::Bound(v, side) => {
                    let g = &mut bounds[v];
                    g.side = Some(side);
                    if side == Side::Lower {
                        g.lower = -w[r];
                    } else {
                        g.upper = -w[r];
                    }
                }
            }
        }
        let p_upper = self
            .p_pattern
            .iter()
            .map(|&(i, j)| {
                let v = if i == j {
                    dz[i] * z[i]
                } else {
                    dz[i] * z[j] + z[i] * dz[j]
                };
                (i, j, v)
            })
            .collect();
        Ok(Gradients {
            z: z.to_vec(),
            dz,
            p_upper,
            linear,
            bounds,
        })
    }

    /// The forward-mode derivative: `δz` for the data perturbation `d`
    /// (first order, active set held fixed), from the same factorisation.
    pub fn forward(&self, d: &Perturbation) -> Result<Vec<f64>, DiffError> {
        let z = self.x();
        let n = z.len();
        let bad = |what: &str| DiffError::Dimension(format!("perturbation refers to a missing {what}"));
        let mut rx = vec![0.0; n];
        for &(i, j, v) in &d.p_upper {
            if i >= n || j >= n || !v.is_finite() {
                return Err(bad("variable"));
            }
            rx[i] -= v * z[j];
            if i != j {
                rx[j] -= v * z[i];
            }
        }
        for &(i, v) in &d.q {
            *rx.get_mut(i).ok_or_else(|| bad("variable"))? -= v;
        }
        // Reduced row of each linear row / bound.
        let mut row_pos = vec![usize::MAX; self.num_linear];
        let mut bound_pos = vec![usize::MAX; n];
        for (r, act) in self.active.iter().enumerate() {
            match *act {
                Active::Row(i, _) => row_pos[i] = r,
                Active::Bound(v, _) => bound_pos[v] = r,
            }
        }
        let mut ry = vec![0.0; self.active.len()];
        for &(row, var, v) in &d.coeffs {
            if row >= self.num_linear || var >= n || !v.is_finite() {
                return Err(bad("row or variable"));
            }
            let r = row_pos[row];
            if r != usize::MAX {
                rx[var] -= v * self.y[r];
                ry[r] -= v * z[var];
            }
        }
        for &(row, v) in &d.rhs {
            let r = *row_pos.get(row).ok_or_else(|| bad("row"))?;
            if r != usize::MAX {
                ry[r] += v;
            }
        }
        for &(var, v) in &d.bounds {
            let r = *bound_pos.get(var).ok_or_else(|| bad("variable"))?;
            if r != usize::MAX {
                ry[r] += v;
            }
        }
        Ok(self.solve_checked(&rx, &ry)?.0)
    }
}
