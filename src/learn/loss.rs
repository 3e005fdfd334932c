//! The training problem ([`Problem`]): the demonstrations, their segments
//! and what every trajectory QP of them shares, and the paper's loss, the
//! reconstruction error of each demonstration through the argmin of its
//! trajectory QP, with its gradient with respect to every mode's rows.
use rayon::prelude::*;

use super::qp::{gradients, solve_equality};
use super::LearnError;
use crate::task::{Demo, DemoSet};
use crate::traj::{Layout, Segment, TrajectoryQp};

/// A loss, its gradient per mode (rows of `W`), and how many
/// demonstrations' gradients the diff layer could not certify and were left
/// out of it ([`super::qp::gradients`]).
type LossGrad = (f64, Vec<Vec<Vec<f64>>>, usize);

/// Relative residual below which a row holds exactly ([`Problem::exact_rows`]):
/// far above rounding, far below any observation noise.
pub(super) const EXACT: f64 = 1e-9;

/// The training problem: the demonstrations, their segments and what every
/// trajectory QP of them shares.
#[derive(Clone)]
pub(super) struct Problem<'a> {
    pub(super) demos: &'a [Demo],
    pub(super) segs: Vec<Vec<Segment>>,
    pub(super) set: &'a DemoSet,
    pub(super) scales: Vec<f64>,
    pub(super) fixed: Vec<Vec<Vec<f64>>>,
    pub(super) reg: f64,
    pub(super) weight: Option<f64>,
    /// Weight of the acceleration term of every trajectory QP.
    pub(super) acceleration: f64,
    /// Boundary rows by mode (unscaled, unit in scaled space), fixed during training.
    pub(super) boundary: Vec<Option<Vec<Vec<f64>>>>,
}

impl<'a> Problem<'a> {
    /// The same problem with another acceleration weight.
    pub(super) fn with_acceleration(&self, acceleration: f64) -> Problem<'a> {
        Problem {
            acceleration,
            ..self.clone()
        }
    }

    /// Which rows (unscaled, per mode) the demonstrations satisfy exactly:
    /// on every pair of the mode, `|w . [x_t; x_{t+1}]|` at most [`EXACT`]
    /// of `|w| |[x_t; x_{t+1}]|`, in scaled features. Such a row is an
    /// identity of the recording (velocities that are differences of
    /// positions, a constant feature), not a relation that holds to noise
    /// level: no loss can improve it, and the descent holds it.
    pub(super) fn exact_rows(&self, modes: &[Vec<Vec<f64>>]) -> Vec<Vec<bool>> {
        let k = self.scales.len();
        let scaled_norm = |v: &[f64], f: &dyn Fn(f64, f64) -> f64| {
            v.iter()
                .enumerate()
                .map(|(i, &x)| f(x, self.scales[i % k]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        let mut exact: Vec<Vec<bool>> = modes
            .iter()
            .map(|w| vec![!self.demos.is_empty(); w.len()])
            .collect();
        for (demo, segs) in self.demos.iter().zip(&self.segs) {
            for seg in segs {
                let Some(w) = modes.get(seg.mode) else { continue };
                for t in seg.pairs.clone() {
                    let u: Vec<f64> = demo.states[t]
                        .iter()
                        .chain(&demo.states[t + 1])
                        .copied()
                        .collect();
                    // The unscaled row on unscaled states is the scaled row
                    // on scaled states.
                    let un = scaled_norm(&u, &|x, s| x / s);
                    for (c, row) in w.iter().enumerate() {
                        let r: f64 = row.iter().zip(&u).map(|(a, b)| a * b).sum();
                        if r.abs() > EXACT * scaled_norm(row, &|x, s| x * s) * un {
                            exact[seg.mode][c] = false;
                        }
                    }
                }
            }
        }
        exact
    }

    /// Loss of one demo and, if asked, its gradient w.r.t. each mode's (unscaled) W.
    pub(super) fn demo_loss(
        &self,
        d: usize,
        modes: &[Vec<Vec<f64>>],
        grad: bool,
    ) -> Result<LossGrad, LearnError> {
        let demo = &self.demos[d];
        let k = self.scales.len();
        let layout = Layout::new(demo.states.len(), k);
        let qp = TrajectoryQp::new(layout, &demo.states[0], &demo.goals, &self.set.cost, &self.scales)
            .with_regularization(self.reg)
            .with_modes(modes, &self.segs[d])
            .with_fixed(&self.fixed)
            .with_boundary(&self.boundary)
            .with_acceleration(self.acceleration)
            .with_weight(self.weight);
        let (p, rows) = qp.build()?;
        let sol = solve_equality(&p)?;
        let z = sol.x();
        let target: Vec<f64> = demo.states.iter().flatten().copied().collect();
        let diff: Vec<f64> = z.iter().zip(&target).map(|(a, b)| a - b).collect();
        let loss = crate::linalg::small::norm(&diff);
        let mut g: Vec<Vec<Vec<f64>>> = modes.iter().map(|w| vec![vec![0.0; 2 * k]; w.len()]).collect();
        if grad && loss > 0.0 {
            let dl: Vec<f64> = diff.iter().map(|v| v / loss).collect();
            let Some(gr) = gradients(&sol, &dl)? else {
                return Ok((loss, g, 1));
            };
            let dz = &gr.dz;
            if let Some(rho) = self.weight {
                // P gains 2 rho S_t' W'W S_t per pair (the objective is 1/2 z'Pz);
                // dL/dP = (dz z' + z dz') / 2 gives
                // dL/dw = 2 rho sum_t (du_t (u_t . w) + u_t (du_t . w)).
                for (si, seg) in self.segs[d].iter().enumerate() {
                    let w = &modes[seg.mode];
                    for t in qp.split(si).0 {
                        let u = &z[t * k..(t + 2) * k];
                        let du = &dz[t * k..(t + 2) * k];
                        for (c, row) in w.iter().enumerate() {
                            if qp.observes_only(row, t) {
                                continue;
                            }
                            let uw: f64 = u.iter().zip(row).map(|(a, b)| a * b).sum();
                            let duw: f64 = du.iter().zip(row).map(|(a, b)| a * b).sum();
                            for (j, gj) in g[seg.mode][c].iter_mut().enumerate() {
                                *gj += 2.0 * rho * (du[j] * uw + u[j] * duw);
                            }
                        }
                    }
                }
            }
            // dL/dA[r, col] (the diff layer's row gradient); row (mode m,
            // row c, pair t) has columns t*k .. t*k + 2k, i.e. W's columns
            // in order.
            for &(m, c, t, r) in &rows.rows {
                let base = t * k;
                for (j, gj) in g[m][c].iter_mut().enumerate() {
                    *gj += gr.row_coeff(r, base + j);
                }
            }
        }
        Ok((loss, g, 0))
    }

    pub(super) fn total(&self, modes: &[Vec<Vec<f64>>], grad: bool) -> Result<LossGrad, LearnError> {
        let parts: Vec<Result<LossGrad, LearnError>> = (0..self.demos.len())
            .into_par_iter()
            .map(|d| self.demo_loss(d, modes, grad))
            .collect();
        let mut loss = 0.0;
        let mut uncertified = 0;
        let mut g: Vec<Vec<Vec<f64>>> = modes
            .iter()
            .map(|w| w.iter().map(|r| vec![0.0; r.len()]).collect())
            .collect();
        // Summed in demo order: deterministic whatever the thread count.
        for part in parts {
            let (l, gd, u) = part?;
            loss += l;
            uncertified += u;
            for (gm, dm) in g.iter_mut().zip(gd) {
                for (gr, dr) in gm.iter_mut().zip(dm) {
                    for (a, b) in gr.iter_mut().zip(dr) {
                        *a += b;
                    }
                }
            }
        }
        Ok((loss, g, uncertified))
    }
}
