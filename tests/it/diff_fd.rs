//! Derivatives of QP solutions against central finite differences, the
//! forward mode against the backward pass, degenerate cases and batches.
use modeplan::diff::{self, DenseMode, DiffError, DiffQp, DiffSettings, Perturbation};
use modeplan::ir::{LinExpr, Problem};
use proptest::prelude::*;

/// A QP `min 1/2 z'Pz + q'z  s.t.  Az = b, Gz <= h` in dense form.
#[derive(Debug, Clone)]
struct Qp {
    p: Vec<Vec<f64>>,
    q: Vec<f64>,
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    g: Vec<Vec<f64>>,
    h: Vec<f64>,
    /// Forward path ([`DenseMode::Always`]: the dense active-set path).
    dense: DenseMode,
}

impl Qp {
    fn n(&self) -> usize {
        self.q.len()
    }

    fn build(&self) -> Problem {
        let n = self.n();
        let mut pr = Problem::new();
        let v = pr.add_free_vars(n);
        let dot = |row: &[f64]| LinExpr::from_terms(v.iter().copied().zip(row.iter().copied()));
        for i in 0..n {
            for j in i..n {
                // 1/2 x'Px: P_ii / 2 x_i^2, P_ij x_i x_j above the diagonal.
                let c = if i == j { 0.5 } else { 1.0 } * self.p[i][j];
                pr.add_objective(c * (v[i] * v[j]));
            }
            pr.add_linear_objective(self.q[i] * v[i]);
        }
        for (row, &bi) in self.a.iter().zip(&self.b) {
            pr.add_constraint(dot(row).eq(bi));
        }
        for (row, &hi) in self.g.iter().zip(&self.h) {
            pr.add_constraint(dot(row).le(hi));
        }
        pr
    }

    fn settings(&self) -> DiffSettings {
        DiffSettings {
            dense: self.dense,
            ..DiffSettings::default()
        }
    }

    fn solve(&self) -> DiffQp {
        DiffQp::solve(&self.build(), &self.settings()).unwrap()
    }
}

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

/// Random strictly convex QP whose solution `z*` has `m_act` inequalities
/// active with multipliers in [0.5, 1.5] and the others with slack >= 0.5.
fn random_qp(seed: u64, n: usize, m_eq: usize, m_act: usize, m_inact: usize) -> Qp {
    let mut r = Rng(seed);
    let m: Vec<Vec<f64>> = (0..n).map(|_| (0..n).map(|_| r.next()).collect()).collect();
    let p: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (0..n).map(|k| m[k][i] * m[k][j]).sum::<f64>() + if i == j { 1.0 } else { 0.0 })
                .collect()
        })
        .collect();
    let z: Vec<f64> = (0..n).map(|_| r.next()).collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let a: Vec<Vec<f64>> = (0..m_eq).map(|_| (0..n).map(|_| r.next()).collect()).collect();
    let b: Vec<f64> = a.iter().map(|row| dot(row, &z)).collect();
    let g: Vec<Vec<f64>> = (0..m_act + m_inact)
        .map(|_| (0..n).map(|_| r.next()).collect())
        .collect();
    let h: Vec<f64> = g
        .iter()
        .enumerate()
        .map(|(i, row)| {
            dot(row, &z)
                + if i < m_act {
                    0.0
                } else {
                    0.5 + 0.5 * (r.next() + 1.0)
                }
        })
        .collect();
    let nu: Vec<f64> = (0..m_eq).map(|_| r.next()).collect();
    let lam: Vec<f64> = (0..m_act).map(|_| 1.0 + 0.5 * r.next()).collect();
    // q = -(P z + A'nu + G_act' lam)
    let q: Vec<f64> = (0..n)
        .map(|j| {
            let pz: f64 = (0..n).map(|k| p[j][k] * z[k]).sum();
            let an: f64 = (0..m_eq).map(|i| a[i][j] * nu[i]).sum();
            let gl: f64 = (0..m_act).map(|i| g[i][j] * lam[i]).sum();
            -(pz + an + gl)
        })
        .collect();
    Qp {
        p,
        q,
        a,
        b,
        g,
        h,
        dense: DenseMode::Auto,
    }
}

/// Smallest singular value of the matrix of the rows active at `z*` (the
/// equalities and the first `m_act` inequalities), 1 when there are none.
///
/// Finite differences check a derivative only where the active set holds
/// over the step: when these rows are nearly dependent, the multipliers
/// move by about `eps / sigma_min^2` and a step of 1e-6 can drop an active
/// row (a generated case with sigma_min = 9.4e-4 did), so such problems are
/// not drawn.
fn active_sigma_min(qp: &Qp, m_act: usize) -> f64 {
    let rows: Vec<&Vec<f64>> = qp.a.iter().chain(&qp.g[..m_act]).collect();
    if rows.is_empty() {
        return 1.0;
    }
    let n = qp.n();
    let cols: Vec<Vec<f64>> = (0..n).map(|j| rows.iter().map(|r| r[j]).collect()).collect();
    let (s, _) = modeplan::linalg::small::svd_right(&cols, rows.len());
    s[rows.len() - 1]
}

/// Least singular value of the active rows a generated problem may have.
const MIN_SIGMA: f64 = 0.05;

/// Every scalar parameter of the QP, as (getter of the analytic gradient, perturbation).
fn check_fd(qp: &Qp, c: &[f64]) {
    let sol = qp.solve();
    let gr = sol.backward(c).unwrap();
    let loss = |q: &Qp| q.solve().x().iter().zip(c).map(|(z, c)| z * c).sum::<f64>();
    let eps = 1e-6;
    let (n, ma, mg) = (qp.n(), qp.a.len(), qp.g.len());
    let mut analytic = Vec::new();
    let mut numeric = Vec::new();
    let mut fd = |f: &dyn Fn(&mut Qp, f64), g: f64| {
        let (mut up, mut dn) = (qp.clone(), qp.clone());
        f(&mut up, eps);
        f(&mut dn, -eps);
        numeric.push((loss(&up) - loss(&dn)) / (2.0 * eps));
        analytic.push(g);
    };
    for i in 0..n {
        fd(&|q: &mut Qp, e| q.q[i] += e, gr.q()[i]);
        for j in i..n {
            // symmetric perturbation of P_ij and P_ji
            let g = if i == j {
                gr.p_sym(i, i)
            } else {
                2.0 * gr.p_sym(i, j)
            };
            fd(
                &|q: &mut Qp, e| {
                    q.p[i][j] += e;
                    if i != j {
                        q.p[j][i] += e;
                    }
                },
                g,
            );
        }
    }
    for r in 0..ma {
        fd(&|q: &mut Qp, e| q.b[r] += e, gr.linear[r].rhs);
        for j in 0..n {
            fd(&|q: &mut Qp, e| q.a[r][j] += e, gr.row_coeff(r, j));
        }
    }
    for r in 0..mg {
        fd(&|q: &mut Qp, e| q.h[r] += e, gr.linear[ma + r].rhs);
        for j in 0..n {
            fd(&|q: &mut Qp, e| q.g[r][j] += e, gr.row_coeff(ma + r, j));
        }
    }
    let scale = analytic.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let err = analytic
        .iter()
        .zip(&numeric)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(
        err <= 1e-6 * scale,
        "rel err {:e}\n analytic {analytic:?}\n fd {numeric:?}",
        err / scale
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(13), ..ProptestConfig::default() })]

    #[test]
    fn equality_only_matches_finite_differences(seed in any::<u64>(), n in 2usize..8, mfrac in 0.0f64..1.0) {
        let m = ((n as f64 - 1.0) * mfrac) as usize;
        let qp = random_qp(seed, n, m, 0, 0);
        prop_assume!(active_sigma_min(&qp, 0) >= MIN_SIGMA);
        let c: Vec<f64> = { let mut r = Rng(seed ^ 7); (0..n).map(|_| r.next()).collect() };
        check_fd(&qp, &c);
    }

    #[test]
    fn forward_mode_matches_backward_and_finite_differences(seed in any::<u64>(), n in 2usize..8) {
        let qp = random_qp(seed, n, n / 2, 0, 0);
        prop_assume!(active_sigma_min(&qp, 0) >= MIN_SIGMA);
        let sol = qp.solve();
        let mut r = Rng(seed ^ 11);
        let d = Perturbation {
            p_upper: vec![(0, 1, r.next()), (1, 1, r.next())],
            q: (0..n).map(|i| (i, r.next())).collect(),
            coeffs: (0..qp.a.len()).flat_map(|row| (0..n).map(move |j| (row, j))).map(|(row, j)| (row, j, r.next())).collect(),
            rhs: (0..qp.a.len()).map(|row| (row, r.next())).collect(),
            bounds: Vec::new(),
        };
        let dz = sol.forward(&d).unwrap();
        let c: Vec<f64> = (0..n).map(|_| r.next()).collect();
        // adjoint identity: c' dz = <dl/ddata, d>
        let lhs: f64 = c.iter().zip(&dz).map(|(a, b)| a * b).sum();
        let rhs = sol.backward(&c).unwrap().dot(&d);
        prop_assert!((lhs - rhs).abs() <= 1e-9 * (1.0 + lhs.abs()), "{lhs} vs {rhs}");
        // finite differences of z along d
        let eps = 1e-6;
        let moved = |s: f64| {
            let mut q = qp.clone();
            q.p[0][1] += s * d.p_upper[0].2;
            q.p[1][0] += s * d.p_upper[0].2;
            q.p[1][1] += s * d.p_upper[1].2;
            for &(i, v) in &d.q { q.q[i] += s * v; }
            for &(row, j, v) in &d.coeffs { q.a[row][j] += s * v; }
            for &(row, v) in &d.rhs { q.b[row] += s * v; }
            q.solve().x().to_vec()
        };
        let (up, dn) = (moved(eps), moved(-eps));
        let scale = dz.iter().fold(1e-3f64, |m, v| m.max(v.abs()));
        for i in 0..n {
            let f = (up[i] - dn[i]) / (2.0 * eps);
            prop_assert!((f - dz[i]).abs() <= 1e-6 * scale, "dz {dz:?}, fd component {i} = {f}");
        }
    }
}

#[cfg(feature = "clarabel")]
proptest! {
    #![proptest_config(ProptestConfig { cases: 16, rng_seed: proptest::test_runner::RngSeed::Fixed(14), ..ProptestConfig::default() })]

    #[test]
    fn active_inequalities_match_finite_differences(
        seed in any::<u64>(), n in 3usize..7, m_eq in 0usize..2, m_act in 1usize..3, m_inact in 0usize..3,
    ) {
        let qp = random_qp(seed, n, m_eq, m_act, m_inact);
        prop_assume!(active_sigma_min(&qp, m_act) >= MIN_SIGMA);
        let sol = qp.solve();
        let sides = sol.linear_sides();
        prop_assert_eq!(sides.iter().filter(|s| s.is_some()).count(), m_eq + m_act);
        let c: Vec<f64> = { let mut r = Rng(seed ^ 5); (0..n).map(|_| r.next()).collect() };
        check_fd(&qp, &c);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, rng_seed: proptest::test_runner::RngSeed::Fixed(15), ..ProptestConfig::default() })]

    #[test]
    fn dense_path_matches_finite_differences(
        seed in any::<u64>(), n in 3usize..8, m_eq in 0usize..3, m_act in 0usize..3, m_inact in 0usize..3,
    ) {
        let m_eq = m_eq.min(n - 1);
        let m_act = m_act.min(n - m_eq);
        let mut qp = random_qp(seed, n, m_eq, m_act, m_inact);
        prop_assume!(active_sigma_min(&qp, m_act) >= MIN_SIGMA);
        qp.dense = DenseMode::Always;
        let sol = qp.solve();
        prop_assert_eq!(sol.solution().backend, "dense-active-set");
        prop_assert_eq!(sol.linear_sides().iter().filter(|s| s.is_some()).count(), m_eq + m_act);
        let c: Vec<f64> = { let mut r = Rng(seed ^ 3); (0..n).map(|_| r.next()).collect() };
        check_fd(&qp, &c);
    }

    #[test]
    fn dense_forward_mode_matches_backward(seed in any::<u64>(), n in 3usize..8, m_act in 0usize..3) {
        let mut qp = random_qp(seed, n, n / 2, m_act, 1);
        qp.dense = DenseMode::Always;
        let sol = qp.solve();
        prop_assert_eq!(sol.solution().backend, "dense-active-set");
        let mut r = Rng(seed ^ 13);
        let rows = qp.a.len() + qp.g.len();
        let d = Perturbation {
            p_upper: vec![(0, 1, r.next()), (2, 2, r.next())],
            q: (0..n).map(|i| (i, r.next())).collect(),
            coeffs: (0..rows).flat_map(|row| (0..n).map(move |j| (row, j))).map(|(row, j)| (row, j, r.next())).collect(),
            rhs: (0..rows).map(|row| (row, r.next())).collect(),
            bounds: Vec::new(),
        };
        let dz = sol.forward(&d).unwrap();
        let c: Vec<f64> = (0..n).map(|_| r.next()).collect();
        let lhs: f64 = c.iter().zip(&dz).map(|(a, b)| a * b).sum();
        let rhs = sol.backward(&c).unwrap().dot(&d);
        prop_assert!((lhs - rhs).abs() <= 1e-9 * (1.0 + lhs.abs()), "{lhs} vs {rhs}");
    }
}

#[test]
fn dense_path_falls_back_on_degenerate_problems() {
    // Redundant equalities: the dense factorisation refuses them, the
    // regularised sparse path reports the rank.
    let mut qp = random_qp(3, 6, 2, 0, 0);
    qp.dense = DenseMode::Always;
    let r0 = qp.a[0].clone();
    qp.a.push(r0.iter().map(|v| -2.0 * v).collect());
    qp.b.push(-2.0 * qp.b[0]);
    let sol = qp.solve();
    assert_eq!(sol.solution().backend, "kkt");
    assert_eq!(sol.rank(), 2);
    // Inconsistent equalities: an error, whichever path sees it.
    qp.b[2] += 1.0;
    let e = DiffQp::solve(&qp.build(), &qp.settings()).unwrap_err();
    assert!(matches!(e, DiffError::NotOptimal(_)), "{e:?}");
    // A singular P: not for the dense path, still solved.
    let mut p = Problem::new();
    let v = p.add_free_vars(2);
    p.add_squared_cost(&(v[0] - 1.0), 1.0);
    p.add_constraint((v[0] + v[1]).eq(3.0));
    let s = DiffSettings {
        dense: DenseMode::Always,
        ..DiffSettings::default()
    };
    let sol = DiffQp::solve(&p, &s).unwrap();
    assert_eq!(sol.solution().backend, "kkt");
    assert!((sol.x()[0] - 1.0).abs() < 1e-9 && (sol.x()[1] - 2.0).abs() < 1e-9);
}

#[test]
fn redundant_rows_give_finite_gradients_and_the_rank() {
    let mut qp = random_qp(3, 6, 2, 0, 0);
    // row 2 = -2 * row 0 (consistent), row 3 = row 0 + row 1
    let r0 = qp.a[0].clone();
    let r1 = qp.a[1].clone();
    qp.a.push(r0.iter().map(|v| -2.0 * v).collect());
    qp.b.push(-2.0 * qp.b[0]);
    qp.a.push(r0.iter().zip(&r1).map(|(a, b)| a + b).collect());
    qp.b.push(qp.b[0] + qp.b[1]);
    let sol = qp.solve();
    assert_eq!(sol.rank(), 2);
    assert_eq!(sol.solution().equality_rank(), Some(2));
    let c: Vec<f64> = (0..6).map(|i| (i as f64 * 0.7).cos()).collect();
    let gr = sol.backward(&c).unwrap();
    assert!(gr.q().iter().all(|v| v.is_finite()));
    for r in 0..4 {
        assert!(gr.row_dense(r).iter().all(|v| v.is_finite()) && gr.linear[r].rhs.is_finite());
    }
    // dl/dq against finite differences (z is unique)
    let loss = |q: &Qp| q.solve().x().iter().zip(&c).map(|(z, c)| z * c).sum::<f64>();
    let eps = 1e-6;
    for i in 0..6 {
        let (mut up, mut dn) = (qp.clone(), qp.clone());
        up.q[i] += eps;
        dn.q[i] -= eps;
        let f = (loss(&up) - loss(&dn)) / (2.0 * eps);
        assert!(
            (f - gr.q()[i]).abs() <= 1e-6 * (1.0 + f.abs()),
            "{f} vs {}",
            gr.q()[i]
        );
    }
    // a perturbation that keeps the rows consistent: b0 += e, b2 -= 2e, b3 += e.
    let (mut up, mut dn) = (qp.clone(), qp.clone());
    for (qq, s) in [(&mut up, eps), (&mut dn, -eps)] {
        qq.b[0] += s;
        qq.b[2] -= 2.0 * s;
        qq.b[3] += s;
    }
    let f = (loss(&up) - loss(&dn)) / (2.0 * eps);
    let g = gr.linear[0].rhs - 2.0 * gr.linear[2].rhs + gr.linear[3].rhs;
    assert!((f - g).abs() <= 1e-6 * (1.0 + f.abs()), "{f} vs {g}");
}

#[test]
fn infeasible_problem_is_an_error_not_a_gradient() {
    let mut qp = random_qp(5, 3, 1, 0, 0);
    qp.a.push(qp.a[0].clone());
    qp.b.push(qp.b[0] + 1.0);
    let e = DiffQp::solve(&qp.build(), &DiffSettings::default()).unwrap_err();
    assert!(matches!(e, DiffError::NotOptimal(_)), "{e:?}");
}

#[test]
fn non_unique_solution_seen_by_the_loss_is_an_error() {
    // min (x0 - 1)^2, x1 free of cost and constraints: z unique only in x0.
    let mut p = Problem::new();
    let v = p.add_free_vars(2);
    p.add_squared_cost(&(v[0] - 1.0), 1.0);
    let sol = DiffQp::solve(&p, &DiffSettings::default()).unwrap();
    assert!(sol.backward(&[1.0, 0.0]).is_ok());
    assert!(matches!(
        sol.backward(&[0.0, 1.0]),
        Err(DiffError::NotUnique { .. })
    ));
}

#[test]
fn batch_results_equal_the_sequential_path() {
    let qps: Vec<Qp> = (0..9).map(|s| random_qp(100 + s, 6, 3, 0, 0)).collect();
    let problems: Vec<Problem> = qps.iter().map(Qp::build).collect();
    let loss = |i: usize, z: &[f64]| -> (f64, Vec<f64>) {
        let t: Vec<f64> = (0..z.len()).map(|j| ((i + j) as f64).sin()).collect();
        let l = z.iter().zip(&t).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        (l, z.iter().zip(&t).map(|(a, b)| 2.0 * (a - b)).collect())
    };
    let batch = diff::solve_and_differentiate(&problems, &DiffSettings::default(), loss).unwrap();
    let seq: Vec<_> = problems
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let qp = DiffQp::solve(p, &DiffSettings::default()).unwrap();
            let (l, g) = loss(i, qp.x());
            (l, qp.backward(&g).unwrap())
        })
        .collect();
    for (b, (l, g)) in batch.iter().zip(&seq) {
        assert_eq!(b.loss, *l);
        assert_eq!(&b.grads, g);
    }
    // a parameter shared by all problems: the coefficient of x0 in row 0.
    let grads: Vec<_> = batch.iter().map(|b| b.grads.clone()).collect();
    let total = diff::sum_shared(&grads, 1, |_, g| vec![g.row_coeff(0, 0)]).unwrap();
    let mut want = 0.0;
    for (_, g) in &seq {
        want += g.row_coeff(0, 0);
    }
    assert_eq!(total, vec![want]);
    let again = diff::backward_batch(
        &batch.iter().map(|b| b.qp.clone()).collect::<Vec<_>>(),
        &batch.iter().map(|b| loss(0, b.qp.x()).1).collect::<Vec<_>>(),
    )
    .unwrap();
    assert_eq!(again.len(), 9);
}

/// Random QP with equalities, two-sided ranges and variable bounds, built
/// so that some ranges and bounds are active at the optimum.
#[cfg(feature = "clarabel")]
fn mixed_problem(seed: u64) -> (Problem, Vec<f64>) {
    let mut r = Rng(seed);
    let n = 7;
    let mut p = Problem::new();
    let v = p.add_free_vars(n);
    for _ in 0..n {
        let e = modeplan::ir::LinExpr::from_terms(v.iter().map(|&vi| (vi, r.next())));
        p.add_squared_cost(&e, 0.5);
    }
    for &vi in &v {
        p.add_squared_cost(modeplan::ir::LinExpr::from(vi), 0.1);
        p.add_linear_objective(3.0 * r.next() * vi);
    }
    for _ in 0..2 {
        let row = LinExpr::from_terms(v.iter().map(|&vj| (vj, r.next())));
        let b = 0.3 * r.next();
        p.add_constraint(row.eq(b));
    }
    for _ in 0..4 {
        let row = LinExpr::from_terms(v.iter().map(|&vj| (vj, r.next())));
        let l = -0.5 + 0.2 * r.next();
        p.add_constraint(row.between(l, l + 0.6));
    }
    for &vi in &v[..4] {
        p.set_bounds(vi, -0.4, 0.4);
    }
    let c: Vec<f64> = (0..n).map(|_| r.next()).collect();
    (p, c)
}

#[cfg(feature = "clarabel")]
#[test]
fn active_set_path_agrees_with_polished_clarabel() {
    let mut active_seen = 0;
    let mut with_inequalities = 0;
    for seed in 0..40 {
        let (p, c) = mixed_problem(seed);
        let fast = DiffQp::solve(&p, &DiffSettings::default()).unwrap();
        let slow_settings = DiffSettings {
            active_set_iter: 0,
            ..DiffSettings::default()
        };
        let slow = DiffQp::solve(&p, &slow_settings).unwrap();
        assert_eq!(slow.solution().backend, "polished");
        if fast.solution().backend == "kkt-active-set" {
            active_seen += 1;
        }
        if fast.num_active() > 2 {
            with_inequalities += 1;
        }
        for (a, b) in fast.x().iter().zip(slow.x()) {
            assert!(
                (a - b).abs() <= 1e-8,
                "seed {seed}: {:?} vs {:?}",
                fast.x(),
                slow.x()
            );
        }
        assert_eq!(fast.linear_sides(), slow.linear_sides(), "seed {seed}");
        let (gf, gs) = (fast.backward(&c).unwrap(), slow.backward(&c).unwrap());
        for (a, b) in gf.q().iter().zip(gs.q()) {
            assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()));
        }
        for r in 0..p.linear().len() {
            for (a, b) in gf.row_dense(r).iter().zip(gs.row_dense(r)) {
                assert!((a - b).abs() <= 1e-8 * (1.0 + b.abs()), "seed {seed} row {r}");
            }
        }
        for (a, b) in gf.bounds.iter().zip(&gs.bounds) {
            assert!((a.lower - b.lower).abs() <= 1e-8 && (a.upper - b.upper).abs() <= 1e-8);
        }
    }
    assert!(
        active_seen >= 30,
        "active-set path used {active_seen} times of 40"
    );
    assert!(
        with_inequalities >= 20,
        "only {with_inequalities} of 40 optima have an active inequality"
    );
}
