//! The reference gradients of `tests/data/qp_gradients.json` (computed
//! independently and cross-checked against qpth): "general" cases built in
//! the IR, "trajectory" cases built as the trajectory QP they describe, and
//! the `qp_gradients` example run on the file.
use modeplan::diff::{DiffQp, DiffSettings};
use modeplan::ir::{LinExpr, Problem};
use serde_json::Value;

/// The `qp_gradients` example's code, called directly by the test below.
#[cfg(feature = "clarabel")]
#[path = "../../examples/qp_gradients.rs"]
mod qp_gradients_example;

const TOL: f64 = 1e-6;

fn reference() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/qp_gradients.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn flat(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(flat).collect(),
        Value::Number(x) => vec![x.as_f64().unwrap()],
        other => panic!("not numeric: {other}"),
    }
}

fn mat(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(flat).collect()
}

/// `‖a − b‖∞ <= TOL · max(1, ‖b‖∞)`.
fn assert_close(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: length");
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let err = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        err <= TOL * scale,
        "{what}: error {err:e} (scale {scale})\n ours {a:?}\n ref  {b:?}"
    );
}

fn general_problem(c: &Value) -> (Problem, usize, usize) {
    let q = flat(&c["q"]);
    let n = q.len();
    let (qm, a, g) = (mat(&c["Q"]), mat(&c["A"]), mat(&c["G"]));
    let (b, h) = (flat(&c["b"]), flat(&c["h"]));
    let mut p = Problem::new();
    let x = p.add_free_vars(n);
    let dot = |row: &[f64]| LinExpr::from_terms(x.iter().copied().zip(row.iter().copied()));
    for (i, row) in qm.iter().enumerate() {
        for (j, &v) in row.iter().enumerate().skip(i) {
            // 1/2 x'Qx: Q_ii / 2 x_i^2, Q_ij x_i x_j above the diagonal.
            let c = if i == j { 0.5 } else { 1.0 } * v;
            p.add_objective(c * (x[i] * x[j]));
        }
        p.add_linear_objective(q[i] * x[i]);
    }
    for (row, &bi) in a.iter().zip(&b) {
        p.add_constraint(dot(row).eq(bi));
    }
    for (row, &hi) in g.iter().zip(&h) {
        p.add_constraint(dot(row).le(hi));
    }
    (p, a.len(), g.len())
}

fn check_general(c: &Value) {
    let (p, ma, mg) = general_problem(c);
    let n = p.num_vars();
    let qp = DiffQp::solve(&p, &DiffSettings::default()).unwrap();
    let gr = qp.backward(&flat(&c["dl_dz"])).unwrap();
    let y = &qp.solution().duals.linear;
    assert_close("z", qp.x(), &flat(&c["z"]));
    assert_close("nu", &y[..ma], &flat(&c["nu"]));
    assert_close("lam", &y[ma..], &flat(&c["lam"]));
    let grad = &c["grad"];
    let gq: Vec<f64> = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| gr.p_sym(i, j))
        .collect();
    assert_close("grad Q", &gq, &flat(&grad["Q"]));
    assert_close("grad q", gr.q(), &flat(&grad["q"]));
    let rows = |r: std::ops::Range<usize>| -> Vec<f64> { r.flat_map(|i| gr.row_dense(i)).collect() };
    let rhs = |r: std::ops::Range<usize>| -> Vec<f64> { r.map(|i| gr.linear[i].rhs).collect() };
    assert_close("grad A", &rows(0..ma), &flat(&grad["A"]));
    assert_close("grad b", &rhs(0..ma), &flat(&grad["b"]));
    assert_close("grad G", &rows(ma..ma + mg), &flat(&grad["G"]));
    assert_close("grad h", &rhs(ma..ma + mg), &flat(&grad["h"]));
}

fn general_cases(with_inequalities: bool) -> Vec<Value> {
    reference()["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["kind"] == "general" && flat(&c["h"]).is_empty() != with_inequalities)
        .cloned()
        .collect()
}

#[test]
fn general_equality_only_cases() {
    let cases = general_cases(false);
    assert!(!cases.is_empty());
    cases.iter().for_each(check_general);
}

#[cfg(feature = "clarabel")]
#[test]
fn general_cases_with_inequalities() {
    let cases = general_cases(true);
    assert_eq!(cases.len(), 3);
    cases.iter().for_each(check_general);
}

/// Trajectory QP: `x[t*k + i]`; cost "sum over t of |v_t|^2 (features 2,3)
/// plus reg*|x|^2" where, as the file's `x` shows (to 1e-15), the regulariser is
/// written in the `1/2 x'Qx` convention: `Q = 2 diag(velocity features) + reg I`
/// (reading it as `reg |x|^2`, i.e. `Q = ... + 2 reg I`, misses `x` by 5e-4);
/// `x_0 = x0`; last position = goal; `W [x_t; x_{t+1}] = 0` for `t < T - 1`.
#[test]
fn trajectory_cases() {
    let doc = reference();
    let cases: Vec<&Value> = doc["cases"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["kind"] == "trajectory")
        .collect();
    assert_eq!(cases.len(), 2);
    for c in cases {
        assert_eq!(c["cost"], "sum over t of |v_t|^2 (features 2,3) + reg*|x|^2");
        let (t_len, k) = (
            c["T"].as_u64().unwrap() as usize,
            c["k"].as_u64().unwrap() as usize,
        );
        let reg = c["reg"].as_f64().unwrap();
        let w = mat(&c["W"]);
        let (x0, goal, x_demo) = (flat(&c["x0"]), flat(&c["goal"]), flat(&c["x_demo"]));
        let mut p = Problem::new();
        let x = p.add_free_vars(t_len * k);
        for t in 0..t_len {
            for i in 0..k {
                let vel = if i == 2 || i == 3 { 1.0 } else { 0.0 };
                p.add_squared_cost(x[t * k + i], vel + 0.5 * reg);
            }
        }
        for i in 0..k {
            p.add_constraint(modeplan::ir::LinExpr::from(x[i]).eq(x0[i]));
        }
        for (i, &g) in goal.iter().enumerate() {
            p.add_constraint(modeplan::ir::LinExpr::from(x[(t_len - 1) * k + i]).eq(g));
        }
        let mut ids = Vec::new();
        for t in 0..t_len - 1 {
            let step: Vec<usize> = w
                .iter()
                .map(|row| {
                    let e = LinExpr::from_terms(row.iter().enumerate().map(|(j, &v)| (x[t * k + j], v)));
                    p.add_constraint(e.eq(0.0)).index()
                })
                .collect();
            ids.push(step);
        }
        let qp = DiffQp::solve(&p, &DiffSettings::default()).unwrap();
        assert_eq!(qp.solution().backend, "kkt");
        assert_close("x", qp.x(), &flat(&c["x"]));
        let d: Vec<f64> = qp.x().iter().zip(&x_demo).map(|(a, b)| a - b).collect();
        let loss = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((loss - c["loss"].as_f64().unwrap()).abs() <= TOL);
        let gr = qp
            .backward(&d.iter().map(|v| v / loss).collect::<Vec<_>>())
            .unwrap();
        let gw: Vec<f64> = (0..w.len())
            .flat_map(|r| (0..2 * k).map(move |j| (r, j)))
            .map(|(r, j)| {
                ids.iter()
                    .enumerate()
                    .map(|(t, s)| gr.row_coeff(s[r], t * k + j))
                    .sum()
            })
            .collect();
        assert_close("grad W", &gw, &flat(&c["grad_W"]));
    }
}

/// The example's code (included, not built by a nested cargo: its
/// `answer` is what its binary prints) on the reference file, compared
/// answer by answer.
#[cfg(feature = "clarabel")]
#[test]
fn example_binary_matches_reference() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/qp_gradients.json");
    let mut doc: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    // The answers in the file are blanked first: the example must not read them.
    for case in doc["cases"].as_array_mut().unwrap() {
        for key in ["z", "nu", "lam", "grad", "x", "loss", "grad_W"] {
            case.as_object_mut().unwrap().remove(key);
        }
    }
    qp_gradients_example::answer(&mut doc).unwrap();
    let ours = doc;
    let theirs = reference();
    let (a, b) = (
        ours["cases"].as_array().unwrap(),
        theirs["cases"].as_array().unwrap(),
    );
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        let keys: &[&str] = if y["kind"] == "general" {
            &["z", "nu", "lam"]
        } else {
            &["x", "loss", "grad_W"]
        };
        for key in keys {
            assert_close(key, &flat(&x[*key]), &flat(&y[*key]));
        }
        if y["kind"] == "general" {
            for key in ["Q", "q", "A", "b", "G", "h"] {
                assert_close(key, &flat(&x["grad"][key]), &flat(&y["grad"][key]));
            }
        }
    }
}
