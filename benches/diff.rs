//! Forward + backward through QP solutions (`modeplan::diff`):
//! (a) the qpth comparison size, n = 120, 80 equalities, 12 inequalities,
//!     batch of 5 (sequential, one thread, and the rayon batch; the default
//!     path, which is the dense active-set path for these problems, its
//!     forward solve alone, the sparse active-set path, and clarabel + polish);
//! (b) the Reach training QP (T = 20, k = 6, equality-only);
//! (c) a trajectory QP with T = 50, k = 7 (equality-only).
//!
//! The problems are exported to `$MODEPLAN_DIFF_EXPORT` (default
//! `<tmp>/modeplan_diff_bench.json`) for `benches/compare/qpth_bench.py`.
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use modeplan::diff::{self, DenseMode, DiffQp, DiffSettings};
use modeplan::ir::{LinExpr, Problem};
use serde_json::json;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A dense QP `min 1/2 z'Qz + q'z  s.t.  Az = b, Gz <= h` with a loss gradient.
struct Dense {
    q_mat: Vec<Vec<f64>>,
    q: Vec<f64>,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    g: Vec<Vec<f64>>,
    h: Vec<f64>,
    dl_dz: Vec<f64>,
}

impl Dense {
    /// qpth-style random problem: `Q = M M'/n + I`, `b = A z0`, `h = G z0 + s`, `s ~ U[0, 1]`.
    fn random(seed: u64, n: usize, m_eq: usize, m_in: usize) -> Dense {
        let mut r = Rng(seed);
        let m: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| r.next()).collect()).collect();
        let q_mat = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        (0..n).map(|k| m[i][k] * m[j][k]).sum::<f64>() / n as f64
                            + if i == j { 1.0 } else { 0.0 }
                    })
                    .collect()
            })
            .collect();
        let z0: Vec<f64> = (0..n).map(|_| r.next()).collect();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
        let q = (0..n).map(|_| r.next()).collect();
        let a: Vec<Vec<f64>> = (0..m_eq).map(|_| (0..n).map(|_| r.next()).collect()).collect();
        let b = a.iter().map(|row| dot(row, &z0)).collect();
        let g: Vec<Vec<f64>> = (0..m_in).map(|_| (0..n).map(|_| r.next()).collect()).collect();
        let h = g
            .iter()
            .map(|row| dot(row, &z0) + 0.5 * (r.next() + 1.0))
            .collect();
        let dl_dz = (0..n).map(|_| r.next()).collect();
        Dense {
            q_mat,
            q,
            a,
            b,
            g,
            h,
            dl_dz,
        }
    }

    fn problem(&self) -> Problem {
        let n = self.q.len();
        let mut p = Problem::new();
        let v = p.add_free_vars(n);
        let dot = |row: &[f64]| LinExpr::from_terms(v.iter().copied().zip(row.iter().copied()));
        for i in 0..n {
            for j in i..n {
                // 1/2 x'Qx: Q_ii / 2 x_i^2, Q_ij x_i x_j above the diagonal.
                let c = if i == j { 0.5 } else { 1.0 } * self.q_mat[i][j];
                p.add_objective(c * (v[i] * v[j]));
            }
            p.add_linear_objective(self.q[i] * v[i]);
        }
        for (row, &bi) in self.a.iter().zip(&self.b) {
            p.add_constraint(dot(row).eq(bi));
        }
        for (row, &hi) in self.g.iter().zip(&self.h) {
            p.add_constraint(dot(row).le(hi));
        }
        p
    }

    /// The problem and modeplan's solution `z`, for `qpth_bench.py`.
    fn export(&self) -> serde_json::Value {
        let z = DiffQp::solve(&self.problem(), &DiffSettings::default())
            .map(|qp| qp.x().to_vec())
            .unwrap_or_default();
        json!({"Q": self.q_mat, "q": self.q, "A": self.a, "b": self.b, "G": self.g, "h": self.h, "dl_dz": self.dl_dz, "z": z})
    }
}

/// A trajectory QP: features `[pos (3), vel (3), extra...]`, cost
/// `sum_t |v_t|^2 + reg/2 |x|^2`, `x_0` fixed, final position fixed,
/// continuity `p_{t+1} = p_t + v_t` and `extra_{t+1} = extra_t`.
fn trajectory(t_len: usize, k: usize, seed: u64) -> Dense {
    let mut r = Rng(seed);
    let n = t_len * k;
    let mut q_mat = vec![vec![0.0; n]; n];
    for t in 0..t_len {
        for i in 0..k {
            q_mat[t * k + i][t * k + i] = if (3..6).contains(&i) { 2.0 } else { 0.0 } + 1e-3;
        }
    }
    let mut a = Vec::new();
    let mut b = Vec::new();
    let mut unit = |idx: &[(usize, f64)], rhs: f64| {
        let mut row = vec![0.0; n];
        for &(j, v) in idx {
            row[j] = v;
        }
        a.push(row);
        b.push(rhs);
    };
    for i in 0..k {
        unit(&[(i, 1.0)], if i < 3 { r.next() } else { 0.0 });
    }
    for i in 0..3 {
        unit(&[((t_len - 1) * k + i, 1.0)], r.next());
    }
    for t in 0..t_len - 1 {
        for i in 0..3 {
            unit(
                &[(t * k + i, 1.0), (t * k + 3 + i, 1.0), ((t + 1) * k + i, -1.0)],
                0.0,
            );
        }
        for i in 6..k {
            unit(&[(t * k + i, 1.0), ((t + 1) * k + i, -1.0)], 0.0);
        }
    }
    let dl_dz = (0..n).map(|_| r.next()).collect();
    Dense {
        q_mat,
        q: vec![0.0; n],
        a,
        b,
        g: Vec::new(),
        h: Vec::new(),
        dl_dz,
    }
}

fn forward_backward(p: &Problem, dl_dz: &[f64], s: &DiffSettings) -> f64 {
    match DiffQp::solve(p, s).and_then(|qp| qp.backward(dl_dz)) {
        Ok(g) => g.q()[0],
        Err(e) => panic!("bench problem failed: {e}"),
    }
}

fn export(batch: &[Dense], reach: &Dense, t50: &Dense) {
    let path = std::env::var("MODEPLAN_DIFF_EXPORT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| std::env::temp_dir().join("modeplan_diff_bench.json"));
    let doc = json!({
        "qpth_batch5": batch.iter().map(Dense::export).collect::<Vec<_>>(),
        "reach_T20_k6": [reach.export()],
        "traj_T50_k7": [t50.export()],
    });
    if std::fs::write(&path, doc.to_string()).is_ok() {
        eprintln!("problems exported to {}", path.display());
    }
}

fn bench(c: &mut Criterion) {
    let s = DiffSettings::default();
    let batch: Vec<Dense> = (0..5).map(|i| Dense::random(42 + i, 120, 80, 12)).collect();
    let reach = trajectory(20, 6, 1);
    let t50 = trajectory(50, 7, 2);
    export(&batch, &reach, &t50);
    let problems: Vec<Problem> = batch.iter().map(Dense::problem).collect();
    for p in &problems {
        let qp = DiffQp::solve(p, &s).expect("bench problem failed");
        eprintln!(
            "case (a): path {}, {} active rows",
            qp.solution().backend,
            qp.num_active()
        );
    }
    let mut g = c.benchmark_group("diff");
    g.sample_size(20)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    g.bench_function("qpth_batch5_sequential", |bch| {
        bch.iter(|| {
            let mut acc = 0.0;
            for (p, d) in problems.iter().zip(&batch) {
                acc += forward_backward(black_box(p), &d.dl_dz, &s);
            }
            acc
        })
    });
    g.bench_function("qpth_batch5_rayon", |bch| {
        bch.iter(|| {
            let out =
                diff::solve_and_differentiate(black_box(&problems), &s, |i, _| (0.0, batch[i].dl_dz.clone()));
            out.map(|v| v.len()).unwrap_or(0)
        })
    });
    g.bench_function("qpth_batch5_sequential_forward_only", |bch| {
        bch.iter(|| {
            let mut acc = 0.0;
            for p in &problems {
                acc += DiffQp::solve(black_box(p), &s)
                    .map(|qp| qp.x()[0])
                    .unwrap_or(f64::NAN);
            }
            acc
        })
    });
    let sparse = DiffSettings {
        dense: DenseMode::Never,
        ..DiffSettings::default()
    };
    g.bench_function("qpth_batch5_sequential_sparse_active_set", |bch| {
        bch.iter(|| {
            let mut acc = 0.0;
            for (p, d) in problems.iter().zip(&batch) {
                acc += forward_backward(black_box(p), &d.dl_dz, &sparse);
            }
            acc
        })
    });
    let via_backend = DiffSettings {
        active_set_iter: 0,
        dense: DenseMode::Never,
        ..DiffSettings::default()
    };
    g.bench_function("qpth_batch5_sequential_clarabel_polish", |bch| {
        bch.iter(|| {
            let mut acc = 0.0;
            for (p, d) in problems.iter().zip(&batch) {
                acc += forward_backward(black_box(p), &d.dl_dz, &via_backend);
            }
            acc
        })
    });
    for (name, d) in [("reach_T20_k6", &reach), ("traj_T50_k7", &t50)] {
        let p = d.problem();
        g.bench_function(name, |bch| {
            bch.iter(|| forward_backward(black_box(&p), &d.dl_dz, &s))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
