//! SQP backend: Hock–Schittkowski problems with quadratic constraints
//! (published optima), a path around a sphere obstacle, limits, local
//! infeasibility and multi-start.
#![cfg(any(feature = "clarabel", feature = "osqp"))]

use std::time::Duration;

use modeplan::backends::{self, BackendId, SolveRequest, Sqp, SqpOptions};
use modeplan::ir::{LinExpr, Problem, QuadExpr, VarId};
use modeplan::solver::{Settings, Solution, Solver, Status, WarmStart};

fn solve_from(p: &Problem, x0: &[f64], settings: &Settings) -> Solution {
    let warm = WarmStart {
        x: x0.to_vec(),
        ..WarmStart::default()
    };
    SolveRequest::new(p)
        .backend(BackendId::Sqp)
        .settings(settings)
        .warm_start(&warm)
        .solve()
        .unwrap()
}

fn quad(terms: &[(VarId, VarId, f64)], lin: &[(VarId, f64)]) -> QuadExpr {
    let mut e = QuadExpr::new();
    for &(i, j, c) in terms {
        e.add_quad(i, j, c);
    }
    e.linear = LinExpr::from_terms(lin.iter().copied());
    e
}

fn assert_optimum(sol: &Solution, p: &Problem, f_star: f64, x_star: &[f64]) {
    println!(
        "f* = {f_star}: {} iterations, |f - f*| = {:.1e}",
        sol.iterations,
        (sol.objective - f_star).abs()
    );
    assert_eq!(sol.status, Status::Optimal, "{sol:?}");
    assert!(
        (sol.objective - f_star).abs() <= 1e-6,
        "objective {} vs {f_star}",
        sol.objective
    );
    for (a, b) in sol.x.iter().zip(x_star) {
        assert!((a - b).abs() <= 1e-6, "x {:?} vs {x_star:?}", sol.x);
    }
    assert!(
        p.max_violation(&sol.x) <= 1e-8,
        "violation {}",
        p.max_violation(&sol.x)
    );
}

/// HS 12: min 0.5 x1^2 + x2^2 - x1 x2 - 7 x1 - 7 x2, 4 x1^2 + x2^2 <= 25.
/// Optimum (2, 3), f = -30, from (0, 0).
fn hs12() -> Problem {
    let mut p = Problem::new();
    let v = p.add_free_vars(2);
    p.add_objective(quad(
        &[(v[0], v[0], 0.5), (v[1], v[1], 1.0), (v[0], v[1], -1.0)],
        &[(v[0], -7.0), (v[1], -7.0)],
    ));
    p.add_quadratic_constraint(quad(&[(v[0], v[0], 4.0), (v[1], v[1], 1.0)], &[]), 25.0);
    p
}

#[test]
fn hs12_from_the_origin() {
    let p = hs12();
    let sol = solve_from(&p, &[0.0, 0.0], &Settings::default());
    assert_optimum(&sol, &p, -30.0, &[2.0, 3.0]);
}

/// HS 18: min 0.01 x1^2 + x2^2, x1 x2 >= 25, x1^2 + x2^2 >= 25,
/// 2 <= x1 <= 50, 0 <= x2 <= 50. Optimum (sqrt 250, sqrt 2.5), f = 5, from (2, 2).
#[test]
#[cfg_attr(not(feature = "clarabel"), ignore = "over osqp: numerical_error")]
fn hs18_nonconvex() {
    let mut p = Problem::new();
    let x1 = p.add_var("x1", 2.0, 50.0);
    let x2 = p.add_var("x2", 0.0, 50.0);
    p.add_objective(quad(&[(x1, x1, 0.01), (x2, x2, 1.0)], &[]));
    p.add_quadratic_constraint(quad(&[(x1, x2, -1.0)], &[]), -25.0);
    p.add_quadratic_constraint(quad(&[(x1, x1, -1.0), (x2, x2, -1.0)], &[]), -25.0);
    let sol = solve_from(&p, &[2.0, 2.0], &Settings::default());
    assert_optimum(&sol, &p, 5.0, &[250f64.sqrt(), 2.5f64.sqrt()]);
}

fn hs23() -> Problem {
    let mut p = Problem::new();
    let x1 = p.add_var("x1", -50.0, 50.0);
    let x2 = p.add_var("x2", -50.0, 50.0);
    p.add_objective(quad(&[(x1, x1, 1.0), (x2, x2, 1.0)], &[]));
    p.add_constraint((x1 + x2).ge(1.0));
    p.add_quadratic_constraint(quad(&[(x1, x1, -1.0), (x2, x2, -1.0)], &[]), -1.0);
    p.add_quadratic_constraint(quad(&[(x1, x1, -9.0), (x2, x2, -1.0)], &[]), -9.0);
    p.add_quadratic_constraint(quad(&[(x1, x1, -1.0)], &[(x2, 1.0)]), 0.0);
    p.add_quadratic_constraint(quad(&[(x2, x2, -1.0)], &[(x1, 1.0)]), 0.0);
    p
}

/// HS 23: min x1^2 + x2^2 with five (four non-convex) constraints. Optimum
/// (1, 1), f = 2, from (3, 1).
#[test]
#[cfg_attr(
    not(feature = "clarabel"),
    ignore = "over osqp: not optimal on every run (osqp's adaptive step depends on timing)"
)]
fn hs23_nonconvex() {
    let p = hs23();
    let sol = solve_from(&p, &[3.0, 1.0], &Settings::default());
    assert_optimum(&sol, &p, 2.0, &[1.0, 1.0]);
}

/// HS 43 (Rosen–Suzuki): optimum (0, 1, 2, -1), f = -44, from 0.
#[test]
fn hs43_rosen_suzuki() {
    let mut p = Problem::new();
    let x = p.add_free_vars(4);
    let sq = |w: [f64; 4]| -> Vec<(VarId, VarId, f64)> { (0..4).map(|i| (x[i], x[i], w[i])).collect() };
    let lin = |w: [f64; 4]| -> Vec<(VarId, f64)> { (0..4).map(|i| (x[i], w[i])).collect() };
    p.add_objective(quad(&sq([1.0, 1.0, 2.0, 1.0]), &lin([-5.0, -5.0, -21.0, 7.0])));
    p.add_quadratic_constraint(quad(&sq([1.0, 1.0, 1.0, 1.0]), &lin([1.0, -1.0, 1.0, -1.0])), 8.0);
    p.add_quadratic_constraint(
        quad(&sq([1.0, 2.0, 1.0, 2.0]), &lin([-1.0, 0.0, 0.0, -1.0])),
        10.0,
    );
    p.add_quadratic_constraint(quad(&sq([2.0, 1.0, 1.0, 0.0]), &lin([2.0, -1.0, 0.0, -1.0])), 5.0);
    let sol = solve_from(&p, &[0.0; 4], &Settings::default());
    assert_optimum(&sol, &p, -44.0, &[0.0, 1.0, 2.0, -1.0]);
    // Multipliers (1, 0, 2): grad f + 1 grad c1 + 2 grad c3 = 0 at x*.
    for (m, want) in sol.duals.quadratic.iter().zip([1.0, 0.0, 2.0]) {
        assert!((m - want).abs() <= 1e-6, "multipliers {:?}", sol.duals.quadratic);
    }
}

/// Keeps every point `p_t` (`t` in `ts`) outside the sphere `||p - c|| >= r`,
/// written as the non-convex `-(p - c)'(p - c) <= -r^2`.
fn add_sphere_avoidance(p: &mut Problem, points: &[Vec<VarId>], center: &[f64], radius: f64) {
    for pt in points {
        let mut e = QuadExpr::new();
        for (&v, &c) in pt.iter().zip(center) {
            e.add_square(&(v - c), -1.0);
        }
        p.add_quadratic_constraint(&e, -radius * radius);
    }
}

/// A 3-D point-to-goal path of `t` points (ends fixed) minimising the sum
/// of squared segment lengths around a sphere that the straight line crosses.
#[test]
#[cfg_attr(not(feature = "clarabel"), ignore = "over osqp: iteration_limit")]
fn path_around_sphere() {
    let (a, b) = ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]);
    let (center, r) = ([0.0, 0.05, 0.0], 0.3);
    let t = 21;
    let mut p = Problem::new();
    let pts: Vec<Vec<VarId>> = (0..t)
        .map(|k| {
            (0..3)
                .map(|d| match k {
                    0 => p.add_var("", a[d], a[d]),
                    k if k == t - 1 => p.add_var("", b[d], b[d]),
                    _ => p.add_free_var(),
                })
                .collect()
        })
        .collect();
    for k in 0..t - 1 {
        for (&a, &b) in pts[k + 1].iter().zip(&pts[k]) {
            p.add_squared_cost(&(a - b), 1.0);
        }
    }
    add_sphere_avoidance(&mut p, &pts[1..t - 1], &center, r);
    let line: Vec<f64> = (0..t)
        .flat_map(|k| {
            let s = k as f64 / (t - 1) as f64;
            (0..3).map(move |d| a[d] + s * (b[d] - a[d]))
        })
        .collect();
    assert!(
        p.max_violation(&line) > 0.05,
        "the straight line must cross the sphere"
    );
    let sol = solve_from(&p, &line, &Settings::default());
    assert_eq!(sol.status, Status::Optimal, "{sol:?}");
    println!("sphere path: {} iterations", sol.iterations);
    let point = |k: usize| [sol.x[3 * k], sol.x[3 * k + 1], sol.x[3 * k + 2]];
    let dist = |u: [f64; 3], v: [f64; 3]| (0..3).map(|d| (u[d] - v[d]).powi(2)).sum::<f64>().sqrt();
    let mut length = 0.0;
    for k in 0..t {
        assert!(dist(point(k), center) >= r - 1e-8, "point {k} inside the sphere");
        if k + 1 < t {
            length += dist(point(k), point(k + 1));
        }
    }
    // The path passes on the far side of the offset centre, in the plane z = 0.
    assert!(point(t / 2)[1] < -0.2 && point(t / 2)[2].abs() < 1e-6);
    // Shortest continuous path: two tangents and an arc.
    let e: f64 = center[1];
    let da = (1.0 + e * e).sqrt();
    let tangent = (da * da - r * r).sqrt();
    let arc = r * (std::f64::consts::PI - 2.0 * e.atan() - 2.0 * (r / da).acos());
    let shortest = 2.0 * tangent + arc;
    assert!(
        (length - shortest).abs() <= 0.01 * shortest,
        "length {length} vs {shortest}"
    );
}

#[test]
fn iteration_and_time_limits() {
    let p = hs23();
    let s = Settings {
        max_iter: Some(1),
        ..Settings::default()
    };
    let sol = solve_from(&p, &[3.0, 1.0], &s);
    assert_eq!(sol.status, Status::IterationLimit);
    assert_eq!(sol.iterations, 1);
    assert_eq!(sol.x.len(), 2);
    let s = Settings {
        time_limit: Some(Duration::ZERO),
        ..Settings::default()
    };
    assert_eq!(solve_from(&p, &[3.0, 1.0], &s).status, Status::TimeLimit);
}

#[test]
#[cfg_attr(
    not(feature = "clarabel"),
    ignore = "over osqp: numerical_error, not primal_infeasible"
)]
fn infeasible_problems() {
    // x^2 >= 4 with -1 <= x <= 1: the l1 violation is stationary at x = 0.
    let mut p = Problem::new();
    let x = p.add_var("x", -1.0, 1.0);
    p.add_squared_cost(&(x - 0.5), 1.0);
    p.add_quadratic_constraint(quad(&[(x, x, -1.0)], &[]), -4.0);
    let sol = backends::solve(&p).unwrap();
    assert_eq!(sol.status, Status::PrimalInfeasible);
    // Contradictory linear rows: proven by the projection.
    let mut p = Problem::new();
    let x = p.add_free_var();
    p.add_constraint(LinExpr::from(x).ge(1.0));
    p.add_constraint(LinExpr::from(x).le(0.0));
    p.add_quadratic_constraint(quad(&[(x, x, -1.0)], &[]), -4.0);
    assert_eq!(backends::solve(&p).unwrap().status, Status::PrimalInfeasible);
}

#[test]
fn chooser_picks_sqp_for_nonconvex_constraints() {
    let p = hs23();
    assert_eq!(backends::choose(&p).unwrap(), BackendId::Sqp);
    let sol = backends::solve(&p).unwrap();
    assert_eq!(sol.backend, "sqp");
}

#[test]
fn multistart_escapes_a_local_optimum() {
    // min (x - 2)^2 with x^2 >= 1 on [-3, 3]: from -2 the local optimum is
    // x = -1 (f = 9); the global one is x = 2 (f = 0).
    let mut p = Problem::new();
    let x = p.add_var("x", -3.0, 3.0);
    p.add_squared_cost(&(x - 2.0), 1.0);
    p.add_quadratic_constraint(quad(&[(x, x, -1.0)], &[]), -1.0);
    let warm = WarmStart {
        x: vec![-2.0],
        ..WarmStart::default()
    };
    let inner = || backends::backend(backends::convex_backend_id().unwrap()).unwrap();
    let one = Sqp::new(inner())
        .solve(&p, &Settings::default(), Some(&warm))
        .unwrap();
    assert_eq!(one.status, Status::Optimal);
    assert!((one.x[0] + 1.0).abs() < 1e-6, "{:?}", one.x);
    let opts = SqpOptions {
        starts: 8,
        start_spread: 4.0,
        seed: 7,
        ..SqpOptions::default()
    };
    let many = Sqp::with_options(inner(), opts.clone())
        .solve(&p, &Settings::default(), Some(&warm))
        .unwrap();
    assert_eq!(many.status, Status::Optimal);
    assert!(
        (many.x[0] - 2.0).abs() < 1e-6 && many.objective.abs() < 1e-9,
        "{:?}",
        many.x
    );
    let again = Sqp::with_options(inner(), opts)
        .solve(&p, &Settings::default(), Some(&warm))
        .unwrap();
    assert_eq!(again.x, many.x, "deterministic");
}

/// `x ∈ [0, 5]`, `y`, `z` free: `min (x+1)^2 + (y-3)^2 + (z-a)^2` with the
/// linear row `x + y <= 1` and one quadratic row on `z` (and `x`). At the
/// optimum the lower bound of `x`, the row and the quadratic row are all
/// active, so every kind of dual is non-zero.
fn three_active(a: f64, quadratic: impl Fn(VarId, VarId) -> (QuadExpr, f64)) -> Problem {
    let mut p = Problem::new();
    let x = p.add_var("x", 0.0, 5.0);
    let y = p.add_free_var();
    let z = p.add_free_var();
    p.add_squared_cost(&(x + 1.0), 1.0);
    p.add_squared_cost(&(y - 3.0), 1.0);
    p.add_squared_cost(&(z - a), 1.0);
    p.add_constraint((x + y).le(1.0));
    let (q, b) = quadratic(x, z);
    p.add_quadratic_constraint(&q, b);
    p
}

/// Convex: `x^2 + z^2 <= 0.81`. By hand: `x = 0, y = 1, z = 0.9`;
/// stationarity in `y`: `2(y - 3) + y_lin = 0`, so `y_lin = 4`; in `z`:
/// `2(z - 3) + 2 mu z = 0`, so `mu = 7/3`; in `x`: `2(x + 1) + y_lin + w = 0`,
/// so `w = -6` (lower bound active: negative, the module's convention).
fn convex_three_active() -> Problem {
    three_active(3.0, |x, z| (quad(&[(x, x, 1.0), (z, z, 1.0)], &[]), 0.81))
}

/// Non-convex: `(z - 5)^2 >= 4` (`z <= 3` or `z >= 7`) with `z` pulled to 4;
/// from `z = 0` the local optimum is `z = 3`: `2(z - 4) - 2 mu (z - 5) = 0`,
/// so `mu = 1/2`; `y_lin = 4` and `w = -6` as above.
fn nonconvex_three_active() -> Problem {
    three_active(4.0, |_, z| {
        let mut q = QuadExpr::new();
        q.add_square(&(z - 5.0), -1.0);
        (q, -4.0)
    })
}

/// The KKT conditions of `p` at `sol` with its own duals (the solver
/// module's convention), checked without any solver: stationarity
/// `Px + q + A'y + sum mu_j (2 Q_j x + a_j) + w = 0`, signs and
/// complementary slackness of every dual.
fn assert_kkt(p: &Problem, sol: &Solution, tol: f64) {
    let (x, d) = (&sol.x, &sol.duals);
    assert_eq!(
        (d.linear.len(), d.quadratic.len(), d.bounds.len()),
        (p.linear().len(), p.quadratic().len(), p.num_vars()),
        "{}: one dual per handle",
        sol.backend
    );
    assert!(p.max_violation(x) <= tol, "violation {}", p.max_violation(x));
    let mut r = p.p_upper_csc().sym_upper_mul_vec(x);
    for (ri, qi) in r.iter_mut().zip(&p.objective().q) {
        *ri += qi;
    }
    for (ri, ay) in r.iter_mut().zip(p.linear_csc().tmul_vec(&d.linear)) {
        *ri += ay;
    }
    for (row, &mu) in p.quadratic().iter().zip(&d.quadratic) {
        assert!(mu >= -tol, "quadratic dual {mu} < 0");
        let c = row.eval(x) - row.rhs;
        assert!((mu * c).abs() <= tol, "quadratic row: mu {mu}, value {c}");
        for &(i, j, q) in &row.q_upper {
            r[i] += 2.0 * mu * q * x[j];
            if i != j {
                r[j] += 2.0 * mu * q * x[i];
            }
        }
        for &(i, a) in &row.coeffs {
            r[i] += mu * a;
        }
    }
    for (row, &y) in p.linear().iter().zip(&d.linear) {
        let ax = row.eval(x);
        if !row.is_equality() {
            // y > 0 only at the upper side, y < 0 only at the lower side.
            assert!(
                y <= tol || (ax - row.upper).abs() <= tol,
                "row dual {y}, a'x {ax}"
            );
            assert!(
                y >= -tol || (ax - row.lower).abs() <= tol,
                "row dual {y}, a'x {ax}"
            );
        }
    }
    for ((ri, &w), (v, &xi)) in r.iter_mut().zip(&d.bounds).zip(p.vars().iter().zip(x)) {
        assert!(w <= tol || (xi - v.upper).abs() <= tol, "bound dual {w} at {xi}");
        assert!(w >= -tol || (xi - v.lower).abs() <= tol, "bound dual {w} at {xi}");
        *ri += w;
    }
    let worst = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        worst <= tol,
        "{}: stationarity residual {worst} ({r:?})",
        sol.backend
    );
}

fn assert_duals(sol: &Solution, linear: &[f64], quadratic: &[f64], bounds: &[f64], tol: f64) {
    let close =
        |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(a, b)| (a - b).abs() <= tol);
    assert!(
        close(&sol.duals.linear, linear),
        "{}: linear {:?}, want {linear:?}",
        sol.backend,
        sol.duals.linear
    );
    assert!(
        close(&sol.duals.quadratic, quadratic),
        "{}: quadratic {:?}, want {quadratic:?}",
        sol.backend,
        sol.duals.quadratic
    );
    assert!(
        close(&sol.duals.bounds, bounds),
        "{}: bounds {:?}, want {bounds:?}",
        sol.backend,
        sol.duals.bounds
    );
}

#[test]
fn duals_meet_the_kkt_conditions_and_the_hand_solution() {
    let p = convex_three_active();
    let sol = solve_from(&p, &[0.0; 3], &Settings::default());
    assert_optimum(&sol, &p, 1.0 + 4.0 + 2.1 * 2.1, &[0.0, 1.0, 0.9]);
    assert_kkt(&p, &sol, 1e-6);
    assert_duals(&sol, &[4.0], &[7.0 / 3.0], &[-6.0, 0.0, 0.0], 1e-6);
    let p = nonconvex_three_active();
    let sol = solve_from(&p, &[0.0; 3], &Settings::default());
    assert_optimum(&sol, &p, 1.0 + 4.0 + 1.0, &[0.0, 1.0, 3.0]);
    assert_kkt(&p, &sol, 1e-6);
    assert_duals(&sol, &[4.0], &[0.5], &[-6.0, 0.0, 0.0], 1e-6);
}

/// On a convex problem the interior-point backend is an independent
/// reference for every dual of SQP.
#[cfg(feature = "clarabel")]
#[test]
fn duals_match_clarabel_on_a_convex_problem() {
    let p = convex_three_active();
    let sqp = solve_from(&p, &[0.0; 3], &Settings::default());
    let ipm = SolveRequest::new(&p)
        .backend(BackendId::Clarabel)
        .solve()
        .unwrap();
    assert_eq!((sqp.status, ipm.status), (Status::Optimal, Status::Optimal));
    // The interior point stops at its own tolerance: compared to 1e-5.
    assert_kkt(&p, &ipm, 1e-5);
    assert_duals(
        &sqp,
        &ipm.duals.linear,
        &ipm.duals.quadratic,
        &ipm.duals.bounds,
        1e-5,
    );
}

/// The subproblems run on the build's convex backend: clarabel when it is
/// compiled in, else osqp (the `--no-default-features --features osqp`
/// pass of `.ci/run`). The registry's `sqp` agrees with `Sqp` over that
/// backend named explicitly (to the tolerance: osqp's adaptive step
/// depends on timing, so two runs need not match to the bit).
#[test]
fn subproblems_run_on_the_builds_convex_backend() {
    let want = crate::common::convex_backend_of_this_build();
    assert_eq!(backends::convex_backend_id(), Some(want));
    let p = hs12();
    let registry = solve_from(&p, &[0.0, 0.0], &Settings::default());
    let warm = WarmStart {
        x: vec![0.0, 0.0],
        ..WarmStart::default()
    };
    let named = Sqp::new(backends::backend(want).unwrap())
        .solve(&p, &Settings::default(), Some(&warm))
        .unwrap();
    assert_eq!(
        (registry.status, named.status),
        (Status::Optimal, Status::Optimal)
    );
    for (a, b) in registry.x.iter().zip(&named.x) {
        assert!((a - b).abs() <= 1e-5, "{:?} vs {:?}", registry.x, named.x);
    }
}
