//! Trajectory-shaped QPs on every compiled backend.
//!
//! A point mass with `k/2` positions and `k/2` velocities (odd `k`: one
//! extra passive feature), continuity `p_{t+1} = p_t + v_t` at every pair,
//! the initial state, a final position goal, cost `sum |v_t|^2 + 1e-6 |x|^2`.
//! The "boxed" variant adds bounds on ~10% of the velocity variables.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use modeplan::backends::{self, BackendId};
use modeplan::ir::Problem;
use modeplan::solver::Settings;
use modeplan::task::{CostSpec, Goal};
use modeplan::traj::{self, Layout};

fn trajectory_qp(steps: usize, k: usize, boxed: bool) -> Problem {
    let l = Layout::new(steps, k);
    let d = k / 2;
    let mut p = l.new_problem();
    let mut w = Vec::new();
    for i in 0..d {
        let mut row = vec![0.0; 2 * k];
        row[i] = 1.0; // p_t
        row[d + i] = 1.0; // v_t
        row[k + i] = -1.0; // -p_{t+1}
        w.push(row);
    }
    traj::add_mode(&mut p, &l, &w, 0..steps - 1).unwrap();
    let x0: Vec<f64> = (0..k).map(|i| if i < d { 0.1 * i as f64 } else { 0.0 }).collect();
    traj::add_initial(&mut p, &l, &x0, &[]).unwrap();
    let goal = Goal::Point {
        t: -1,
        features: (0..d).collect(),
        value: (0..d).map(|i| 1.0 + 0.2 * i as f64).collect(),
    };
    traj::add_goal(&mut p, &l, &goal).unwrap();
    let cost = CostSpec {
        squared: (d..2 * d).collect(),
        differences: vec![],
    };
    traj::add_cost(&mut p, &l, &cost, 1e-6).unwrap();
    if boxed {
        for t in (1..steps).step_by(10) {
            for i in d..2 * d {
                let v = p.var(l.index(t, i)).unwrap();
                p.set_bounds(v, -0.02, 0.02);
            }
        }
    }
    p
}

fn bench(c: &mut Criterion) {
    let settings = Settings::default();
    for &(steps, k) in &[(20usize, 6usize), (50, 7), (500, 7), (5000, 7)] {
        for boxed in [false, true] {
            let p = trajectory_qp(steps, k, boxed);
            let name = format!("qp/T{steps}_k{k}{}", if boxed { "_boxed" } else { "" });
            let mut g = c.benchmark_group(name);
            g.sample_size(if steps >= 500 { 10 } else { 30 });
            for id in BackendId::ALL {
                let Ok(b) = backends::backend(id) else { continue };
                if steps == 5000 && id != BackendId::ALL[0] {
                    continue; // the linear-growth check is for the first (direct) backend only
                }
                if b.solve(&p, &settings, None).map(|s| s.is_solved()) != Ok(true) {
                    continue; // unsupported attribute (e.g. kkt with bounds)
                }
                g.bench_function(BenchmarkId::from_parameter(id.name()), |bch| {
                    bch.iter(|| b.solve(&p, &settings, None).unwrap())
                });
            }
            g.finish();
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
