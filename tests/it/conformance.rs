//! One conformance suite, run on every compiled backend of the registry
//! (`BackendId::ALL`): a newly registered backend is tested without
//! editing this file.
//!
//! Every case is a problem with an answer that does not come from the
//! backend under test: a closed form, or for random QPs an enumeration of
//! active sets ([`reference_qp`], plain dense linear algebra, no backend).
//! A backend whose declared capabilities (`Solver::capabilities`) cover the
//! problem must reproduce the answer; one whose capabilities do not must
//! refuse the problem with `SolveError::Unsupported` naming the first
//! attribute it lacks.
use modeplan::backends::{self, BackendId, SolveRequest};
use modeplan::ir::{Attribute, IrError, LinExpr, Problem, QuadExpr};
use modeplan::solver::{Capabilities, Settings, Solution, SolveError, Status};
use proptest::prelude::*;

// ------------------------------------------------------------------ backends

/// Every backend usable in this build, in the registry's order.
fn compiled() -> Vec<BackendId> {
    BackendId::ALL.into_iter().filter(|b| b.is_compiled()).collect()
}

fn capabilities(id: BackendId) -> Capabilities {
    backends::backend(id)
        .unwrap_or_else(|e| panic!("{id} is compiled: {e}"))
        .capabilities()
}

fn solve_with(id: BackendId, p: &Problem) -> Result<Solution, SolveError> {
    SolveRequest::new(p).backend(id).solve()
}

/// Backends that return no duals (documented: branch and bound).
const NO_DUALS: &[&str] = &["bnb"];

/// What a backend may report in place of an expected verdict, because it
/// cannot prove it: ADMM stops at its iteration limit on two contradictory
/// rows; SQP is a local method and does not detect unboundedness (it stops
/// at its iteration limit far out). Every other backend and verdict: exact.
fn may_report_instead(id: BackendId, expected: Status) -> &'static [Status] {
    match (id.name(), expected) {
        ("osqp", Status::PrimalInfeasible) => &[Status::IterationLimit],
        ("sqp", Status::DualInfeasible) => &[Status::IterationLimit],
        // HiGHS's QP solver calls some unbounded QPs optimal; the backend's
        // stationarity check turns that into a numerical error.
        ("highs", Status::DualInfeasible) => &[Status::NumericalError],
        _ => &[],
    }
}

/// Runs `check` on the solution of every compiled backend whose
/// capabilities cover `p`, and asserts the typed refusal of the others.
/// Returns how many backends were checked.
fn on_every_backend(p: &Problem, mut check: impl FnMut(BackendId, Solution)) -> usize {
    let mut checked = 0;
    for id in compiled() {
        let caps = capabilities(id);
        match p.attributes().first_missing(&caps.supported) {
            None => {
                let sol = solve_with(id, p).unwrap_or_else(|e| panic!("{id}: {e}"));
                assert_eq!(sol.backend, id.name());
                check(id, sol);
                checked += 1;
            }
            Some(missing) => expect_unsupported(id, p, missing),
        }
    }
    checked
}

fn expect_unsupported(id: BackendId, p: &Problem, missing: Attribute) {
    match solve_with(id, p) {
        Err(SolveError::Unsupported { backend, attribute }) => {
            assert_eq!((backend, attribute), (id.name(), missing), "{id}");
        }
        other => panic!("{id} lacks {missing} but returned {other:?}"),
    }
}

// ------------------------------------------------------------------ answers

/// A closed-form answer.
#[derive(Default)]
struct Expect {
    x: Vec<f64>,
    objective: f64,
    /// Duals of the linear rows, of the quadratic rows and of the bounds
    /// (`None`: not checked, e.g. not unique).
    linear: Option<Vec<f64>>,
    quadratic: Option<Vec<f64>>,
    bounds: Option<Vec<f64>>,
}

const X_TOL: f64 = 1e-5;
const DUAL_TOL: f64 = 1e-4;

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
}

fn check_expect(id: BackendId, s: &Solution, e: &Expect) {
    assert!(s.is_solved(), "{id}: {}", s.status);
    assert!(close(&s.x, &e.x, X_TOL), "{id}: x {:?}, want {:?}", s.x, e.x);
    assert!(
        (s.objective - e.objective).abs() <= X_TOL * (1.0 + e.objective.abs()),
        "{id}: objective {} want {}",
        s.objective,
        e.objective
    );
    let no_duals = NO_DUALS.contains(&id.name());
    for (what, got, want) in [
        ("linear", &s.duals.linear, &e.linear),
        ("quadratic", &s.duals.quadratic, &e.quadratic),
        ("bound", &s.duals.bounds, &e.bounds),
    ] {
        let Some(want) = want else { continue };
        if no_duals {
            assert!(got.is_empty(), "{id}: {what} duals {got:?}");
        } else {
            assert!(
                close(got, want, DUAL_TOL),
                "{id}: {what} duals {got:?}, want {want:?}"
            );
        }
    }
}

fn expect_status(id: BackendId, got: Status, want: Status) {
    assert!(
        got == want || may_report_instead(id, want).contains(&got),
        "{id}: {got}, want {want}"
    );
}

// ------------------------------------------------------------------ problems

/// min (x-1)^2 + (y-2)^2  s.t.  x + y = 1   ->  x = 0, y = 1, objective 2, dual 2.
pub fn hand_equality() -> Problem {
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(x - 1.0, 1.0);
    p.add_squared_cost(y - 2.0, 1.0);
    p.add_constraint((x + y).eq(1.0));
    p
}

/// Random strictly convex QP: P = M'M + I, m_eq random equalities, and
/// (optionally) inequalities made active or inactive at a known feasible point.
pub fn random_qp(seed: &[f64], n: usize, m_eq: usize, m_in: usize) -> Problem {
    let mut it = seed
        .iter()
        .cycle()
        .copied()
        .enumerate()
        .map(|(i, s)| (s * 1.7 + i as f64 * 0.37).sin());
    let mut next = move || it.next().unwrap_or(0.0);
    let mut p = Problem::new();
    let v = p.add_free_vars(n);
    for _ in 0..n {
        let row: Vec<f64> = (0..n).map(|_| next()).collect();
        let e = LinExpr::from_terms(v.iter().copied().zip(row));
        p.add_squared_cost(&e, 0.5);
    }
    for &vi in &v {
        p.add_squared_cost(vi, 0.5);
        p.add_linear_objective(next() * vi);
    }
    let x0: Vec<f64> = (0..n).map(|_| next()).collect();
    for _ in 0..m_eq {
        let a: Vec<f64> = (0..n).map(|_| next()).collect();
        let rhs: f64 = a.iter().zip(&x0).map(|(a, x)| a * x).sum();
        p.add_constraint(LinExpr::from_terms(v.iter().copied().zip(a)).eq(rhs));
    }
    for k in 0..m_in {
        let a: Vec<f64> = (0..n).map(|_| next()).collect();
        let ax: f64 = a.iter().zip(&x0).map(|(a, x)| a * x).sum();
        let slack = if k % 2 == 0 { 0.0 } else { 0.5 };
        p.add_constraint(LinExpr::from_terms(v.iter().copied().zip(a)).le(ax + slack));
    }
    p
}

// ------------------------------------------------------------------ reference

/// Solves `M z = r` by Gaussian elimination with partial pivoting; `None`
/// when `M` is (numerically) singular.
#[allow(clippy::needless_range_loop)]
fn dense_solve(mut m: Vec<Vec<f64>>, mut r: Vec<f64>) -> Option<Vec<f64>> {
    let n = r.len();
    let scale = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs())).max(1.0);
    for c in 0..n {
        let piv = (c..n).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[piv][c].abs() <= 1e-11 * scale {
            return None;
        }
        m.swap(c, piv);
        r.swap(c, piv);
        for i in c + 1..n {
            let f = m[i][c] / m[c][c];
            if f != 0.0 {
                for j in c..n {
                    m[i][j] -= f * m[c][j];
                }
                r[i] -= f * r[c];
            }
        }
    }
    let mut z = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| m[i][j] * z[j]).sum();
        z[i] = (r[i] - s) / m[i][i];
    }
    Some(z)
}

/// The optimum of a strictly convex QP with free variables and linear rows
/// (equalities and one-sided `<=` rows), independent of every backend:
/// for each subset of the inequalities taken as active, solve the KKT
/// system of the equality-constrained QP; the optimum is the feasible
/// candidate of least objective (each candidate minimises over a subset
/// of the feasible set's affine hull pieces, and the optimum's own active
/// set, reduced to independent rows, is among the subsets).
fn reference_qp(p: &Problem) -> (Vec<f64>, f64) {
    let n = p.num_vars();
    let mut pm = vec![vec![0.0; n]; n];
    for &(i, j, v) in &p.objective().p_upper {
        pm[i][j] += v;
        if i != j {
            pm[j][i] += v;
        }
    }
    let dense = |coeffs: &[(usize, f64)]| {
        let mut a = vec![0.0; n];
        for &(i, c) in coeffs {
            a[i] += c;
        }
        a
    };
    let rows = p.linear();
    let eq: Vec<usize> = (0..rows.len()).filter(|&i| rows[i].is_equality()).collect();
    let ineq: Vec<usize> = (0..rows.len()).filter(|&i| !rows[i].is_equality()).collect();
    assert!(ineq.iter().all(|&i| rows[i].lower == f64::NEG_INFINITY));
    let mut best: Option<(Vec<f64>, f64)> = None;
    for mask in 0u32..(1 << ineq.len()) {
        let active: Vec<usize> = eq
            .iter()
            .copied()
            .chain((0..ineq.len()).filter(|k| mask >> k & 1 == 1).map(|k| ineq[k]))
            .collect();
        let m = active.len();
        let mut k = vec![vec![0.0; n + m]; n + m];
        let mut r = vec![0.0; n + m];
        for i in 0..n {
            k[i][..n].copy_from_slice(&pm[i]);
            r[i] = -p.objective().q[i];
        }
        for (a, &row) in active.iter().enumerate() {
            let coeffs = dense(&rows[row].coeffs);
            for i in 0..n {
                k[n + a][i] = coeffs[i];
                k[i][n + a] = coeffs[i];
            }
            r[n + a] = rows[row].upper;
        }
        let Some(z) = dense_solve(k, r) else { continue };
        let x = z[..n].to_vec();
        if p.max_violation(&x) > 1e-9 {
            continue;
        }
        let f = p.objective_value(&x);
        if best.as_ref().is_none_or(|(_, b)| f < *b) {
            best = Some((x, f));
        }
    }
    best.expect("a feasible QP has a candidate")
}

// ------------------------------------------------------------------ cases

#[test]
fn the_registry_lists_every_compiled_backend() {
    let names: Vec<&str> = compiled().iter().map(|b| b.name()).collect();
    assert!(names.contains(&"kkt"));
    assert_eq!(names.contains(&"clarabel"), cfg!(feature = "clarabel"));
    assert_eq!(names.contains(&"osqp"), cfg!(feature = "osqp"));
    let convex = cfg!(any(feature = "clarabel", feature = "osqp"));
    assert_eq!(names.contains(&"sqp"), convex);
    assert_eq!(names.contains(&"bnb"), convex);
}

#[test]
fn hand_solved_equality_qp() {
    let want = Expect {
        x: vec![0.0, 1.0],
        objective: 2.0,
        linear: Some(vec![2.0]),
        ..Expect::default()
    };
    let n = on_every_backend(&hand_equality(), |id, s| check_expect(id, &s, &want));
    assert!(n >= 1, "kkt at least");
}

#[test]
fn duplicated_equality_rows() {
    let mut p = hand_equality();
    let (x, y) = (p.var(0).unwrap(), p.var(1).unwrap());
    p.add_constraint((x + y).eq(1.0));
    p.add_constraint((2.0 * x + 2.0 * y).eq(2.0));
    let want = Expect {
        x: vec![0.0, 1.0],
        objective: 2.0,
        ..Expect::default()
    };
    on_every_backend(&p, |id, s| {
        check_expect(id, &s, &want);
        // The duals of duplicated rows are not unique, their combined effect is.
        if !NO_DUALS.contains(&id.name()) {
            let d = &s.duals.linear;
            assert!((d[0] + d[1] + 2.0 * d[2] - 2.0).abs() < DUAL_TOL, "{id}: {d:?}");
        }
    });
}

#[test]
fn inconsistent_equalities_are_infeasible() {
    let mut p = hand_equality();
    let (x, y) = (p.var(0).unwrap(), p.var(1).unwrap());
    p.add_constraint((x + y).eq(2.0));
    on_every_backend(&p, |id, s| expect_status(id, s.status, Status::PrimalInfeasible));
}

#[test]
fn unbounded_linear_direction() {
    // min y^2 + x s.t. y = 1: x is free and pulled to -inf.
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(y, 1.0);
    p.add_linear_objective(x);
    p.add_constraint(LinExpr::from(y).eq(1.0));
    on_every_backend(&p, |id, s| expect_status(id, s.status, Status::DualInfeasible));
}

#[test]
fn bad_inputs_are_typed_errors() {
    for id in compiled() {
        let caps = capabilities(id);
        let mut p = hand_equality();
        let x = p.var(0).unwrap();
        p.add_constraint(LinExpr::from_terms([(x, f64::NAN)]).eq(0.0));
        let e = solve_with(id, &p).unwrap_err();
        assert!(
            matches!(e, SolveError::Invalid(IrError::NonFinite { index: 1, .. })),
            "{id}: {e}"
        );

        let mut p = hand_equality();
        let x = p.var(0).unwrap();
        p.add_constraint(LinExpr::from(x).between(2.0, 1.0));
        let e = solve_with(id, &p).unwrap_err();
        assert!(
            matches!(e, SolveError::Invalid(IrError::InvalidBounds { index: 1, .. })),
            "{id}: {e}"
        );

        // 5 x y next to x^2 + y^2 makes P indefinite (and the cost
        // unbounded below on x + y = 1: -3 x^2 + 5 x + 2).
        let mut p = hand_equality();
        let (x, y) = (p.var(0).unwrap(), p.var(1).unwrap());
        p.add_objective(5.0 * (x * y));
        let r = solve_with(id, &p);
        if caps.needs_convex_cost {
            assert!(
                matches!(r, Err(SolveError::Invalid(IrError::NonConvexCost { .. }))),
                "{id}: {r:?}"
            );
        } else {
            // A backend for non-convex costs takes it.
            let s = r.unwrap_or_else(|e| panic!("{id}: {e}"));
            expect_status(id, s.status, Status::DualInfeasible);
        }

        let e = solve_with(id, &Problem::new()).unwrap_err();
        assert!(matches!(e, SolveError::Invalid(IrError::Empty)), "{id}: {e}");

        let s = Settings {
            eps_abs: -1.0,
            ..Settings::default()
        };
        let e = SolveRequest::new(&hand_equality())
            .backend(id)
            .settings(&s)
            .solve()
            .unwrap_err();
        assert!(matches!(e, SolveError::InvalidSettings(_)), "{id}: {e}");
    }
}

/// `hand_equality` plus one attribute.
fn with_attribute(a: Attribute) -> Problem {
    let mut p = hand_equality();
    let (x, y) = (p.var(0).unwrap(), p.var(1).unwrap());
    match a {
        Attribute::QuadraticCost | Attribute::LinearEqualities => {}
        Attribute::LinearInequalities => {
            p.add_constraint((x - y).le(5.0));
        }
        Attribute::VariableBounds => {
            p.add_var("b", 0.0, 1.0);
        }
        Attribute::ConvexQuadraticConstraints => {
            p.add_quadratic_constraint(x * x + y * y, 10.0);
        }
        Attribute::NonconvexQuadraticConstraints => {
            p.add_quadratic_constraint(-(x * x), -0.0);
        }
        Attribute::BinaryVariables => {
            p.add_binary("z");
        }
        Attribute::Complementarity => {
            p.add_complementarity(x + 5.0, 5.0 - y);
        }
        Attribute::Indicators => {
            let z = p.add_binary("z");
            p.add_indicator(z, true, LinExpr::from(x).le(5.0));
        }
        other => panic!("no case for {other}"),
    }
    assert!(p.attributes().contains(a), "{a}");
    p
}

#[test]
fn every_attribute_a_backend_lacks_is_refused_by_name() {
    let mut refused = 0;
    for id in compiled() {
        let caps = capabilities(id);
        for a in Attribute::ALL {
            let p = with_attribute(a);
            if let Some(missing) = p.attributes().first_missing(&caps.supported) {
                expect_unsupported(id, &p, missing);
                let e = solve_with(id, &p).unwrap_err();
                assert!(e.to_string().contains(missing.name()), "{e}");
                refused += 1;
            }
        }
    }
    // kkt alone lacks inequalities, bounds, both kinds of quadratic rows,
    // binaries, complementarity and indicators.
    assert!(refused >= 7, "{refused}");
}

#[test]
fn inequality_sides_and_bounds() {
    // x + y <= 1 active at the upper side: (0, 1), dual +2.
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(x - 1.0, 1.0);
    p.add_squared_cost(y - 2.0, 1.0);
    p.add_constraint((x + y).le(1.0));
    let want = Expect {
        x: vec![0.0, 1.0],
        objective: 2.0,
        linear: Some(vec![2.0]),
        ..Expect::default()
    };
    on_every_backend(&p, |id, s| check_expect(id, &s, &want));
    // x + y in [4, 10] active at the lower side: (1.5, 2.5), dual -1.
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(x - 1.0, 1.0);
    p.add_squared_cost(y - 2.0, 1.0);
    p.add_constraint((x + y).between(4.0, 10.0));
    let want = Expect {
        x: vec![1.5, 2.5],
        objective: 0.5,
        linear: Some(vec![-1.0]),
        ..Expect::default()
    };
    on_every_backend(&p, |id, s| check_expect(id, &s, &want));
    // Bound x in [2, 3] active at the lower side: bound dual -2.
    let mut p = Problem::new();
    let x = p.add_var("x", 2.0, 3.0);
    p.add_squared_cost(x - 1.0, 1.0);
    let want = Expect {
        x: vec![2.0],
        objective: 1.0,
        bounds: Some(vec![-2.0]),
        ..Expect::default()
    };
    on_every_backend(&p, |id, s| check_expect(id, &s, &want));
}

#[test]
fn infeasible_and_unbounded_inequality_problems() {
    let mut p = Problem::new();
    let x = p.add_var("x", 0.0, 1.0);
    p.add_squared_cost(x, 1.0);
    p.add_constraint(LinExpr::from(x).ge(2.0));
    on_every_backend(&p, |id, s| expect_status(id, s.status, Status::PrimalInfeasible));
    let mut p = Problem::new();
    let x = p.add_var("x", 0.0, f64::INFINITY);
    p.add_linear_objective(-x);
    on_every_backend(&p, |id, s| expect_status(id, s.status, Status::DualInfeasible));
}

#[test]
fn convex_quadratic_constraint() {
    // min (x-2)^2 + (y-2)^2 s.t. x^2 + y^2 <= 2: (1, 1), objective 2,
    // multiplier 1 (2(x - 2) + 2 mu x = 0).
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(x - 2.0, 1.0);
    p.add_squared_cost(y - 2.0, 1.0);
    p.add_quadratic_constraint(x * x + y * y, 2.0);
    let want = Expect {
        x: vec![1.0, 1.0],
        objective: 2.0,
        quadratic: Some(vec![1.0]),
        ..Expect::default()
    };
    on_every_backend(&p, |id, s| check_expect(id, &s, &want));
}

#[test]
fn nonconvex_quadratic_constraint() {
    // min (x - 1/2)^2 + y^2 outside the unit disc: (1, 0), objective 1/4,
    // multiplier 1/2 (2(x - 1/2) - 2 mu x = 0); the other local optimum
    // (-1, 0) is worse.
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(x - 0.5, 1.0);
    p.add_squared_cost(y, 1.0);
    let mut q = QuadExpr::new();
    q.add_quad(x, x, -1.0).add_quad(y, y, -1.0);
    p.add_quadratic_constraint(&q, -1.0);
    let want = Expect {
        x: vec![1.0, 0.0],
        objective: 0.25,
        quadratic: Some(vec![0.5]),
        ..Expect::default()
    };
    on_every_backend(&p, |id, s| check_expect(id, &s, &want));
}

#[test]
fn the_reference_enumeration_is_exact_on_hand_cases() {
    // The inequality cases above, through the reference.
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(x - 1.0, 1.0);
    p.add_squared_cost(y - 2.0, 1.0);
    p.add_constraint((x + y).le(1.0));
    let (xr, f) = reference_qp(&p);
    assert!(
        close(&xr, &[0.0, 1.0], 1e-12) && (f - 2.0).abs() < 1e-12,
        "{xr:?} {f}"
    );
    // Inactive: the unconstrained optimum.
    p.add_constraint((x - y).le(5.0));
    let (xr, _) = reference_qp(&p);
    assert!(close(&xr, &[0.0, 1.0], 1e-12), "{xr:?}");
    assert!(dense_solve(vec![vec![1.0, 2.0], vec![2.0, 4.0]], vec![1.0, 2.0]).is_none());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: proptest::test_runner::RngSeed::Fixed(12), ..ProptestConfig::default() })]
    #[test]
    fn random_qps_agree_with_the_reference(seed in proptest::collection::vec(-1.0f64..1.0, 8),
                                           n in 2usize..9, meq in 0usize..3, min in 0usize..4) {
        let p = random_qp(&seed, n, meq.min(n - 1), min);
        let (xr, fr) = reference_qp(&p);
        on_every_backend(&p, |id, s| {
            assert!(s.status.is_solved(), "{id}: {}", s.status);
            assert!(p.max_violation(&s.x) < 1e-6, "{id}: violation {}", p.max_violation(&s.x));
            assert!(close(&s.x, &xr, X_TOL), "{id}: {:?} vs {:?}", s.x, xr);
            assert!((s.objective - fr).abs() < X_TOL * (1.0 + fr.abs()), "{id}: {} vs {fr}", s.objective);
        });
    }
}

#[test]
fn missing_backends_say_not_compiled() {
    for id in BackendId::ALL {
        match backends::backend(id) {
            Ok(b) => {
                assert!(id.is_compiled());
                assert_eq!(b.name(), id.name());
            }
            Err(e) => {
                assert!(!id.is_compiled());
                assert!(matches!(e, SolveError::NotCompiled { .. }), "{e}");
                assert!(e.to_string().contains("not compiled in"));
            }
        }
    }
    assert!("nope".parse::<BackendId>().is_err());
}
