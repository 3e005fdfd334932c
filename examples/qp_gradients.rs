//! Solves and differentiates the QPs of a gradient file.
//!
//! `cargo run --release --example qp_gradients -- IN.json` reads a document
//! shaped like `../shared/reference/qp_gradients.json` and writes the same
//! document to stdout with its own answers:
//! - `"general"` cases (`min 1/2 z'Qz + q'z  s.t.  Az = b, Gz <= h` with a loss
//!   gradient `dl_dz`): `z`, `nu`, `lam` and `grad` {Q, q, A, b, G, h};
//! - `"trajectory"` cases (a trajectory QP with constraint matrix `W` shared
//!   across time steps): `x`, `loss = ||x - x_demo||_2` and `grad_W`.
//!
//! Answers present in the input are never read. Empty `A` or `G` work.
use std::error::Error;

use modeplan::diff::{DiffQp, DiffSettings, Gradients};
use modeplan::ir::{LinExpr, Problem, VarId};
use serde_json::{json, Value};

type Res<T> = Result<T, Box<dyn Error>>;

fn vector(v: &Value, key: &str) -> Res<Vec<f64>> {
    v.get(key)
        .and_then(Value::as_array)
        .ok_or_else(|| format!("missing array `{key}`"))?
        .iter()
        .map(|x| x.as_f64().ok_or_else(|| format!("`{key}`: not a number").into()))
        .collect()
}

fn matrix(v: &Value, key: &str, ncols: usize) -> Res<Vec<Vec<f64>>> {
    let rows = v
        .get(key)
        .and_then(Value::as_array)
        .ok_or_else(|| format!("missing array `{key}`"))?;
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        let row: Vec<f64> = r
            .as_array()
            .ok_or_else(|| format!("`{key}`: row is not an array"))?
            .iter()
            .map(|x| x.as_f64().ok_or_else(|| format!("`{key}`: not a number")))
            .collect::<Result<_, _>>()?;
        if row.len() != ncols {
            return Err(format!("`{key}`: row of {} entries, expected {ncols}", row.len()).into());
        }
        out.push(row);
    }
    Ok(out)
}

fn dense_row(x: &[VarId], row: &[f64]) -> LinExpr {
    LinExpr::from_terms(x.iter().copied().zip(row.iter().copied()))
}

fn general(case: &mut Value) -> Res<()> {
    let q = vector(case, "q")?;
    let n = q.len();
    let qm = matrix(case, "Q", n)?;
    let a = matrix(case, "A", n)?;
    let b = vector(case, "b")?;
    let g = matrix(case, "G", n)?;
    let h = vector(case, "h")?;
    let dl_dz = vector(case, "dl_dz")?;
    if qm.len() != n || a.len() != b.len() || g.len() != h.len() {
        return Err("inconsistent dimensions".into());
    }
    let mut p = Problem::new();
    let x = p.add_free_vars(n);
    for (i, row) in qm.iter().enumerate() {
        for (j, &v) in row.iter().enumerate().skip(i) {
            // 1/2 x'Qx: Q_ii / 2 x_i^2, Q_ij x_i x_j above the diagonal.
            let c = if i == j { 0.5 } else { 1.0 } * v;
            p.add_objective(c * (x[i] * x[j]));
        }
        p.add_linear_objective(q[i] * x[i]);
    }
    for (row, &bi) in a.iter().zip(&b) {
        p.add_constraint(dense_row(&x, row).eq(bi));
    }
    for (row, &hi) in g.iter().zip(&h) {
        p.add_constraint(dense_row(&x, row).le(hi));
    }
    let qp = DiffQp::solve(&p, &DiffSettings::default())?;
    let gr = qp.backward(&dl_dz)?;
    let y = &qp.solution().duals.linear;
    let (ma, mg) = (a.len(), g.len());
    let rows = |range: std::ops::Range<usize>| -> Vec<Vec<f64>> { range.map(|r| gr.row_dense(r)).collect() };
    let rhs = |range: std::ops::Range<usize>| -> Vec<f64> { range.map(|r| gr.linear[r].rhs).collect() };
    let grad_q: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| gr.p_sym(i, j)).collect()).collect();
    case["z"] = json!(qp.x());
    case["nu"] = json!(y[..ma]);
    case["lam"] = json!(y[ma..ma + mg].iter().map(|v| v.max(0.0)).collect::<Vec<_>>());
    case["grad"] = json!({
        "Q": grad_q,
        "q": gr.q(),
        "A": rows(0..ma),
        "b": rhs(0..ma),
        "G": rows(ma..ma + mg),
        "h": rhs(ma..ma + mg),
    });
    Ok(())
}

/// The trajectory QP of a case: `x[t*k + i]`; cost `sum_t |v_t|^2` over
/// features 2, 3 plus the regulariser, read (as the reference file's
/// trajectories confirm) in the `1/2 x'Qx` convention: `Q = 2 diag(velocity
/// features) + reg I`; `x_0 = x0`; position (features 0, 1) at
/// the last step = goal; `W [x_t; x_{t+1}] = 0` for every `t < T - 1`.
/// Returns the problem and the handle index of row `r` at step `t` (`ids[t][r]`).
fn trajectory_qp(
    t_len: usize,
    k: usize,
    reg: f64,
    w: &[Vec<f64>],
    x0: &[f64],
    goal: &[f64],
) -> (Problem, Vec<Vec<usize>>) {
    let mut p = Problem::new();
    let x = p.add_free_vars(t_len * k);
    for t in 0..t_len {
        for i in 0..k {
            let v = x[t * k + i];
            let vel = if i == 2 || i == 3 { 1.0 } else { 0.0 };
            // Q_vv = 2 vel + reg in 1/2 x'Qx.
            p.add_objective((0.5 * (2.0 * vel + reg)) * (v * v));
        }
    }
    for (i, &v) in x0.iter().enumerate() {
        p.add_constraint(LinExpr::from(x[i]).eq(v));
    }
    for (i, &g) in goal.iter().enumerate() {
        p.add_constraint(LinExpr::from(x[(t_len - 1) * k + i]).eq(g));
    }
    let mut ids = Vec::new();
    for t in 0..t_len - 1 {
        let step: Vec<usize> = w
            .iter()
            .map(|row| {
                let e = LinExpr::from_terms(row.iter().enumerate().map(|(j, &c)| (x[t * k + j], c)));
                p.add_constraint(e.eq(0.0)).index()
            })
            .collect();
        ids.push(step);
    }
    (p, ids)
}

fn grad_w(gr: &Gradients, ids: &[Vec<usize>], k: usize, width: usize) -> Vec<Vec<f64>> {
    let nrows = ids.first().map_or(0, Vec::len);
    (0..nrows)
        .map(|r| {
            (0..width)
                .map(|j| {
                    ids.iter()
                        .enumerate()
                        .map(|(t, step)| gr.row_coeff(step[r], t * k + j))
                        .sum()
                })
                .collect()
        })
        .collect()
}

fn trajectory(case: &mut Value) -> Res<()> {
    let int = |key: &str| {
        case.get(key)
            .and_then(Value::as_u64)
            .map(|v| v as usize)
            .ok_or(format!("missing `{key}`"))
    };
    let (t_len, k) = (int("T")?, int("k")?);
    let reg = case.get("reg").and_then(Value::as_f64).ok_or("missing `reg`")?;
    let w = matrix(case, "W", 2 * k)?;
    let x0 = vector(case, "x0")?;
    let goal = vector(case, "goal")?;
    let x_demo = vector(case, "x_demo")?;
    if t_len < 2 || x0.len() != k || goal.len() > k || x_demo.len() != t_len * k {
        return Err("inconsistent trajectory dimensions".into());
    }
    let (p, ids) = trajectory_qp(t_len, k, reg, &w, &x0, &goal);
    let qp = DiffQp::solve(&p, &DiffSettings::default())?;
    let diff: Vec<f64> = qp.x().iter().zip(&x_demo).map(|(a, b)| a - b).collect();
    let loss = diff.iter().map(|d| d * d).sum::<f64>().sqrt();
    let dl_dx: Vec<f64> = diff.iter().map(|d| d / loss).collect();
    let gr = qp.backward(&dl_dx)?;
    case["x"] = json!(qp.x());
    case["loss"] = json!(loss);
    case["grad_W"] = json!(grad_w(&gr, &ids, k, 2 * k));
    Ok(())
}

/// Fills in every case's answers (the test suite calls this directly).
pub fn answer(doc: &mut Value) -> Res<()> {
    let cases = doc
        .get_mut("cases")
        .and_then(Value::as_array_mut)
        .ok_or("missing `cases`")?;
    for (i, case) in cases.iter_mut().enumerate() {
        let kind = case.get("kind").and_then(Value::as_str).unwrap_or("").to_string();
        let r = match kind.as_str() {
            "general" => general(case),
            "trajectory" => trajectory(case),
            other => Err(format!("unknown kind `{other}`").into()),
        };
        r.map_err(|e| format!("case {i}: {e}"))?;
    }
    Ok(())
}

#[allow(dead_code)] // the test suite includes this file for `answer`
fn main() -> Res<()> {
    let path = std::env::args().nth(1).ok_or("usage: qp_gradients IN.json")?;
    let mut doc: Value = serde_json::from_str(&std::fs::read_to_string(&path)?)?;
    answer(&mut doc)?;
    println!("{}", serde_json::to_string_pretty(&doc)?);
    Ok(())
}
