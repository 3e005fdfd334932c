//! Random small convex MIQPs (binaries, complementarity pairs,
//! indicators) and the continuous QPs of their leaves, shared by
//! `tests/it/bnb.rs` and `benches/bnb.rs`.
#![cfg(any(feature = "clarabel", feature = "osqp"))]

use modeplan::ir::{LinExpr, Problem, VarId};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A random convex MIQP: `nc` continuous variables in [-4, 4] then `nb`
/// binaries; cost `sum_k (F_k x - h_k)^2 + q'x`; rows `a'x <= b` feasible
/// at a random point; complementarity pairs on continuous variables
/// (`x_i + 4 ⊥ 4 - x_j`); indicators `z_k = 1 ⇒ a'x <= b`.
pub struct Data {
    /// Continuous variables.
    pub nc: usize,
    /// Binaries.
    pub nb: usize,
    /// The squared terms `(F_k, h_k)`.
    pub f: Vec<(Vec<f64>, f64)>,
    /// The linear cost.
    pub q: Vec<f64>,
    /// The rows `(a, b)`.
    pub rows: Vec<(Vec<f64>, f64)>,
    /// Complementarity pairs `(i, j)`.
    pub comps: Vec<(usize, usize)>,
    /// Indicators `(k, a, b)`.
    pub inds: Vec<(usize, Vec<f64>, f64)>,
}

/// `nb` binaries, `ncomp` complementarity pairs, `nind` indicators.
pub fn random_data(rng: &mut ChaCha8Rng, nb: usize, ncomp: usize, nind: usize) -> Data {
    let nc = rng.random_range(2..=4);
    let n = nc + nb;
    let f = (0..n)
        .map(|_| {
            (
                (0..n).map(|_| rng.random_range(-1.0..1.0)).collect(),
                rng.random_range(-2.0..2.0),
            )
        })
        .collect();
    let q = (0..n).map(|_| rng.random_range(-3.0..3.0)).collect();
    let point: Vec<f64> = (0..n)
        .map(|i| {
            if i < nc {
                rng.random_range(-2.0..2.0)
            } else {
                f64::from(rng.random_range(0..2u8))
            }
        })
        .collect();
    let rows = (0..rng.random_range(1..=4))
        .map(|_| {
            let a: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let ax: f64 = a.iter().zip(&point).map(|(a, x)| a * x).sum();
            (a, ax + rng.random_range(0.0..0.5))
        })
        .collect();
    let comps = (0..ncomp)
        .map(|_| (rng.random_range(0..nc), rng.random_range(0..nc)))
        .collect();
    let inds = (0..nind)
        .map(|_| {
            let a: Vec<f64> = (0..nc).map(|_| rng.random_range(-1.0..1.0)).collect();
            (rng.random_range(0..nb), a, rng.random_range(-1.0..0.5))
        })
        .collect();
    Data {
        nc,
        nb,
        f,
        q,
        rows,
        comps,
        inds,
    }
}

/// The MIQP, or with every binary fixed (`bits`) and every pair branched
/// (`sides[k]`: `f = 0` when true), the continuous QP of one leaf.
pub fn build(d: &Data, bits: Option<u32>, sides: Option<u32>) -> Problem {
    let mut p = Problem::new();
    let mut v: Vec<VarId> = (0..d.nc).map(|_| p.add_var("", -4.0, 4.0)).collect();
    for b in 0..d.nb {
        v.push(match bits {
            None => p.add_binary(""),
            Some(bits) => {
                let val = f64::from((bits >> b) & 1);
                p.add_var("", val, val)
            }
        });
    }
    let lin = |a: &[f64]| LinExpr::from_terms(a.iter().enumerate().map(|(i, &c)| (v[i], c)));
    for (row, h) in &d.f {
        p.add_squared_cost(&(lin(row) - *h), 1.0);
    }
    p.add_linear_objective(lin(&d.q));
    for (a, b) in &d.rows {
        p.add_constraint(lin(a).le(*b));
    }
    for (k, &(i, j)) in d.comps.iter().enumerate() {
        let (f, g) = (v[i] + 4.0, LinExpr::constant(4.0) - v[j]);
        match sides {
            None => {
                p.add_complementarity(&f, &g);
            }
            Some(s) => {
                let (zero, other) = if (s >> k) & 1 == 1 { (f, g) } else { (g, f) };
                p.add_constraint(zero.eq(0.0));
                p.add_constraint(other.ge(0.0));
            }
        }
    }
    for (z, a, b) in &d.inds {
        match bits {
            None => {
                p.add_indicator(v[d.nc + z], true, lin(a).le(*b));
            }
            Some(bits) if (bits >> z) & 1 == 1 => {
                p.add_constraint(lin(a).le(*b));
            }
            Some(_) => {}
        }
    }
    p
}

/// A path from `a` to `b` of `t` points around the box of centre `c` and
/// half sizes `h`, each
/// interior point outside it by a disjunction over the four faces (as
/// `traj::add_obstacle_bigm_at` writes them), with `faces` fixing each
/// interior point's face instead (a convex QP) when given.
pub fn box_path(
    a: [f64; 2],
    b: [f64; 2],
    c: [f64; 2],
    h: [f64; 2],
    t: usize,
    faces: Option<&[usize]>,
) -> (Problem, Vec<[VarId; 2]>) {
    let mut p = Problem::new();
    let pts: Vec<[VarId; 2]> = (0..t)
        .map(|k| {
            let var = |p: &mut Problem, d: usize| match k {
                0 => p.add_var("", a[d], a[d]),
                k if k == t - 1 => p.add_var("", b[d], b[d]),
                _ => p.add_var("", -3.0, 3.0),
            };
            [var(&mut p, 0), var(&mut p, 1)]
        })
        .collect();
    for k in 0..t - 1 {
        for (&a, &b) in pts[k + 1].iter().zip(&pts[k]) {
            p.add_squared_cost(&(a - b), 1.0);
        }
    }
    let face = |pt: &[VarId; 2], f: usize| {
        let (d, lo) = (f / 2, f % 2 == 0);
        let e = LinExpr::from(pt[d]);
        if lo {
            e.le(c[d] - h[d])
        } else {
            e.ge(c[d] + h[d])
        }
    };
    for (k, pt) in pts[1..t - 1].iter().enumerate() {
        match faces {
            Some(f) => {
                p.add_constraint(face(pt, f[k]));
            }
            None => {
                let zs: Vec<VarId> = (0..4).map(|_| p.add_binary("")).collect();
                for (f, &z) in zs.iter().enumerate() {
                    p.add_indicator(z, true, face(pt, f));
                }
                p.add_constraint(LinExpr::from_terms(zs.iter().map(|&z| (z, 1.0))).ge(1.0));
            }
        }
    }
    (p, pts)
}
