//! The dense active-set forward path of `modeplan::diff` against clarabel
//! (solved and polished on its active set) on random strictly convex QPs
//! with active inequalities, ranges and bounds.
#![cfg(feature = "clarabel")]
use modeplan::diff::{DenseMode, DiffQp, DiffSettings};
use modeplan::ir::{LinExpr, Problem};
use proptest::prelude::*;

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

/// A dense QP: `P = M M'/n + I`, equalities through a point `z0`,
/// one-sided and two-sided rows whose sides sit within `spread` of `G z0`
/// (so that some are active at the optimum), and `bounded` variables with
/// bounds `[-0.3, 0.3]`.
fn dense_qp(seed: u64, n: usize, m_eq: usize, m_in: usize, bounded: usize, spread: f64) -> Problem {
    let mut r = Rng(seed);
    let m: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| r.next()).collect()).collect();
    let mut p = Problem::new();
    let v = p.add_free_vars(n);
    for i in 0..n {
        for j in i..n {
            let s = (0..n).map(|k| m[i][k] * m[j][k]).sum::<f64>() / n as f64;
            // 1/2 x'Px: P_ii / 2 x_i^2, P_ij x_i x_j above the diagonal.
            let c = if i == j { 0.5 * (s + 1.0) } else { s };
            p.add_objective(c * (v[i] * v[j]));
        }
        p.add_linear_objective(2.0 * r.next() * v[i]);
    }
    let z0: Vec<f64> = (0..n).map(|_| 0.2 * r.next()).collect();
    let dot = |a: &[f64]| a.iter().zip(&z0).map(|(x, y)| x * y).sum::<f64>();
    for _ in 0..m_eq {
        let a: Vec<f64> = (0..n).map(|_| r.next()).collect();
        let b = dot(&a);
        p.add_constraint(LinExpr::from_terms(v.iter().copied().zip(a)).eq(b));
    }
    for k in 0..m_in {
        let a: Vec<f64> = (0..n).map(|_| r.next()).collect();
        let gz = dot(&a);
        let up = gz + spread * 0.5 * (r.next() + 1.0);
        let lo = if k % 3 == 2 {
            gz - spread * 0.5 * (r.next() + 1.0)
        } else {
            f64::NEG_INFINITY
        };
        p.add_constraint(LinExpr::from_terms(v.iter().copied().zip(a)).between(lo, up));
    }
    for &vi in v.iter().take(bounded) {
        p.set_bounds(vi, -0.3, 0.3);
    }
    p
}

fn reference() -> DiffSettings {
    DiffSettings {
        dense: DenseMode::Never,
        active_set_iter: 0,
        ..DiffSettings::default()
    }
}

/// Same optimum, active set, multipliers and gradients as clarabel + polish.
fn agree(p: &Problem, c: &[f64]) -> Result<(), TestCaseError> {
    let dense = DiffQp::solve(p, &DiffSettings::default()).unwrap();
    prop_assert_eq!(dense.solution().backend, "dense-active-set");
    let slow = DiffQp::solve(p, &reference()).unwrap();
    prop_assert_eq!(slow.solution().backend, "polished");
    prop_assert_eq!(dense.linear_sides(), slow.linear_sides());
    for (a, b) in dense.x().iter().zip(slow.x()) {
        prop_assert!((a - b).abs() <= 1e-8, "x {a} vs {b}");
    }
    let (yd, ys) = (&dense.solution().duals, &slow.solution().duals);
    for (a, b) in yd
        .linear
        .iter()
        .zip(&ys.linear)
        .chain(yd.bounds.iter().zip(&ys.bounds))
    {
        prop_assert!((a - b).abs() <= 1e-7 * (1.0 + b.abs()), "dual {a} vs {b}");
    }
    let (gd, gs) = (dense.backward(c).unwrap(), slow.backward(c).unwrap());
    for (a, b) in gd.q().iter().zip(gs.q()) {
        prop_assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()), "dq {a} vs {b}");
    }
    for r in 0..p.linear().len() {
        prop_assert!((gd.linear[r].rhs - gs.linear[r].rhs).abs() <= 1e-8 * (1.0 + gs.linear[r].rhs.abs()));
        for (a, b) in gd.row_dense(r).iter().zip(gs.row_dense(r)) {
            prop_assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()), "row {r}: {a} vs {b}");
        }
    }
    for (a, b) in gd.bounds.iter().zip(&gs.bounds) {
        prop_assert_eq!(a.side, b.side);
        prop_assert!((a.lower - b.lower).abs() <= 1e-8 && (a.upper - b.upper).abs() <= 1e-8);
    }
    for (a, b) in gd.p_upper.iter().zip(&gs.p_upper) {
        prop_assert!(a.0 == b.0 && a.1 == b.1 && (a.2 - b.2).abs() <= 1e-8 * (1.0 + b.2.abs()));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(18), ..ProptestConfig::default() })]

    #[test]
    fn dense_path_agrees_with_clarabel(
        seed in any::<u64>(), n in 24usize..40, m_eq in 0usize..12, m_in in 1usize..10, bounded in 0usize..6,
    ) {
        let p = dense_qp(seed, n, m_eq, m_in, bounded, 0.3);
        let c: Vec<f64> = { let mut r = Rng(seed ^ 9); (0..n).map(|_| r.next()).collect() };
        agree(&p, &c)?;
    }
}

#[test]
fn qpth_sized_problems_take_the_dense_path_with_active_inequalities() {
    let mut active = 0;
    for seed in 0..3 {
        let p = dense_qp(seed, 120, 80, 12, 0, 1.0);
        let c: Vec<f64> = (0..120).map(|i| (i as f64 * 0.3).sin()).collect();
        agree(&p, &c).unwrap();
        let qp = DiffQp::solve(&p, &DiffSettings::default()).unwrap();
        active += qp.num_active() - 80;
    }
    assert!(active > 0, "no inequality active in any case");
}

#[test]
fn duplicated_active_rows_are_solved() {
    // The same inequality twice, active: one copy is weakly active (or the
    // dense path refuses the dependent working row and the sparse paths
    // take over); either way the optimum and finite gradients come back.
    let mut p = dense_qp(5, 30, 5, 0, 0, 0.0);
    let row = LinExpr::from_terms((0..30).map(|j| (p.var(j).unwrap(), 1.0)));
    p.add_constraint(row.clone().le(-1.0));
    p.add_constraint(row.le(-1.0));
    let qp = DiffQp::solve(&p, &DiffSettings::default()).unwrap();
    let slow = DiffQp::solve(&p, &reference()).unwrap();
    for (a, b) in qp.x().iter().zip(slow.x()) {
        assert!((a - b).abs() <= 1e-8, "{a} vs {b}");
    }
    let s: f64 = qp.x().iter().sum();
    assert!((s + 1.0).abs() <= 1e-8, "{s}");
    let g = qp.backward(&[1.0; 30]).unwrap();
    assert!(g.q().iter().all(|v| v.is_finite()));
}
