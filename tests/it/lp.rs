//! CPLEX LP reader / writer: parsing, typed errors with line numbers,
//! write -> read round trips (same problem, same optimum), and `solve_lp_text`.
use modeplan::io::{read_lp, LpError};
use modeplan::ir::{LinExpr, Problem, QuadExpr, VarId, VarKind};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const EXAMPLE: &str = r"\ a small MIQP
Maximize
 obj: 3 x + 2 y - 4 b + [ - 2 x ^ 2 - 2 x * y - 2 y^2 ] / 2
Subject To
 cap: x + y <= 4
 low: x - y >= -1
 c3: x + 2 y
     + 3 b = 2.5e0
Bounds
 0 <= x <= 3
 y free
Binaries
 b
End
";

#[test]
fn reads_the_example() {
    let m = read_lp(EXAMPLE).unwrap();
    assert!(m.maximize);
    assert_eq!(m.var_names, ["x", "y", "b"]);
    assert_eq!(m.linear_names, ["cap", "low", "c3"]);
    let p = &m.problem;
    assert_eq!(p.vars()[2].kind, VarKind::Binary);
    assert_eq!((p.vars()[0].lower, p.vars()[0].upper), (0.0, 3.0));
    assert_eq!(p.vars()[1].lower, f64::NEG_INFINITY);
    // Minimised objective = -(3x + 2y - 4b - x^2 - xy - y^2).
    let x = [1.0, 0.5, 0.0];
    let f = -(3.0 + 1.0 - 0.0 - 1.0 - 0.5 - 0.25);
    assert!((p.objective_value(&x) - f).abs() < 1e-12);
    assert_eq!(p.linear()[2].coeffs, vec![(0, 1.0), (1, 2.0), (2, 3.0)]);
    assert_eq!((p.linear()[1].lower, p.linear()[1].upper), (-1.0, f64::INFINITY));
}

fn err(text: &str) -> LpError {
    read_lp(text).unwrap_err()
}

#[test]
fn typed_errors_with_lines() {
    let e = err("Minimize\n obj: x\nSubject To\n c: x >= 1\nRanges\n r: x <= 2\nEnd\n");
    assert_eq!(
        e,
        LpError::UnknownSection {
            line: 5,
            name: "Ranges".into()
        }
    );
    let e = err("Minimize\n obj: x + y\nSubject To\n a: x >= 1\n a: y >= 1\nEnd\n");
    assert_eq!(
        e,
        LpError::DuplicateRow {
            line: 5,
            name: "a".into()
        }
    );
    let e = err("Minimize\n obj: x + z\nBounds\n z <= 5\nBinaries\n z\nEnd\n");
    assert!(
        matches!(e, LpError::BinaryBounds { line: 4, ref name, upper, .. } if name == "z" && upper == 5.0),
        "{e:?}"
    );
    let e = err("Minimize\n obj: 1.2.3 x\nEnd\n");
    assert_eq!(
        e,
        LpError::BadNumber {
            line: 2,
            text: "1.2.3".into()
        }
    );
    let e = err("Minimize\n obj: 2e+ x\nEnd\n");
    assert!(matches!(e, LpError::BadNumber { line: 2, .. }), "{e:?}");
    let e = err("Minimize\n obj: x\nGenerals\n x\nEnd\n");
    assert!(matches!(e, LpError::Unsupported { line: 3, .. }), "{e:?}");
    assert!(e.to_string().contains("general integer"), "{e}");
    let e = err("Minimize\n obj: x\nSubject To\n q: [ x^2 ] = 1\nEnd\n");
    assert!(matches!(e, LpError::Unsupported { line: 4, .. }), "{e:?}");
    assert_eq!(err("Subject To\n c: x >= 1\nEnd\n"), LpError::NoObjective);
    let e = err("Minimize\n obj: x\nBounds\n x <= -1\nEnd\n");
    assert!(matches!(e, LpError::CrossedBounds { line: 4, .. }), "{e:?}");
    let e = err("Minimize\n obj: [ x^2 ]\nEnd\n");
    assert!(
        matches!(e, LpError::Syntax { line: 2, ref message } if message.contains("/ 2")),
        "{e:?}"
    );
    let e = err("Minimize\n obj: x y\nEnd\n");
    assert!(matches!(e, LpError::Syntax { line: 2, .. }), "{e:?}");
    let e = err("Foo\nMinimize\n obj: x\nEnd\n");
    assert_eq!(
        e,
        LpError::UnknownSection {
            line: 1,
            name: "Foo".into()
        }
    );
    let e = err("Minimize\n obj: x\nSubject To\n c: x + >= 1\nEnd\n");
    assert!(matches!(e, LpError::Syntax { line: 4, .. }), "{e:?}");
    let e = err("Minimize\n obj: x\nSubject To\n c: x <= 1\nEnd\n x >= 0\n");
    assert!(matches!(e, LpError::Syntax { line: 6, .. }), "{e:?}");
}

#[test]
fn quadratic_constraints_and_indicators() {
    let text = "Minimize\n obj: - x - y\nSubject To\n disc: [ x^2 + y^2 ] <= 2\n out: [ x^2 ] >= 0.25\n \
                on: z = 1 -> x + y <= 1\nBounds\n x free\n y free\nBinaries\n z\nEnd\n";
    let m = read_lp(text).unwrap();
    let p = &m.problem;
    assert_eq!(m.quadratic_names, ["disc", "out"]);
    assert!(p.quadratic()[0].convex && !p.quadratic()[1].convex);
    assert_eq!(p.quadratic()[1].q_upper, vec![(0, 0, -1.0)]);
    assert_eq!(p.quadratic()[1].rhs, -0.25);
    assert_eq!(p.indicators().len(), 1);
    assert!(p.indicators()[0].active_value);
}

/// A random problem with awkward names, every bound and row kind, binaries,
/// convex quadratic rows and indicators.
fn random_problem(seed: u64) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pool = [
        "x",
        "y",
        "",
        "2bad",
        "e1",
        "free",
        "x",
        "a.b",
        "x0",
        "with space",
        "z_9",
    ];
    let mut p = Problem::new();
    let nc = rng.random_range(1..=4);
    let nb = rng.random_range(0..=3);
    let mut v: Vec<VarId> = Vec::new();
    for _ in 0..nc {
        let name = pool[rng.random_range(0..pool.len())];
        let a = f64::from(rng.random_range(-40..0)) / 8.0;
        let b = f64::from(rng.random_range(1..40)) / 8.0;
        let (lo, hi) = match rng.random_range(0..5) {
            0 => (f64::NEG_INFINITY, f64::INFINITY),
            1 => (a, f64::INFINITY),
            2 => (f64::NEG_INFINITY, b),
            3 => (a, a),
            _ => (a, b),
        };
        v.push(p.add_var(name, lo, hi));
    }
    for _ in 0..nb {
        v.push(p.add_binary(pool[rng.random_range(0..pool.len())]));
    }
    let n = v.len();
    let rexpr = |rng: &mut ChaCha8Rng| {
        let mut e = LinExpr::new();
        for &vi in &v {
            if rng.random_bool(0.7) {
                e.add_term(vi, rng.random_range(-3.0..3.0));
            }
        }
        e
    };
    for _ in 0..n {
        let e = rexpr(&mut rng) + rng.random_range(-1.0..1.0);
        p.add_squared_cost(&e, rng.random_range(0.1..2.0));
    }
    p.add_linear_objective(&(rexpr(&mut rng) + rng.random_range(-5.0..5.0)));
    for _ in 0..rng.random_range(0..5) {
        let e = rexpr(&mut rng);
        let (a, b) = (rng.random_range(-20.0..-10.0), rng.random_range(10.0..20.0));
        p.add_constraint(match rng.random_range(0..5) {
            0 => e.le(b),
            1 => e.ge(a),
            2 => e.between(a, b),
            3 => e.between(f64::NEG_INFINITY, f64::INFINITY),
            _ => {
                let mut e = e;
                e.add_term(v[0], 1.0);
                e.eq(0.0)
            }
        });
    }
    if rng.random_bool(0.5) {
        let mut q = QuadExpr::new();
        for &vi in &v {
            q.add_square(&(vi - rng.random_range(-1.0..1.0)), rng.random_range(0.5..1.5));
        }
        if n > 1 {
            q.add_quad(v[0], v[1], 0.1);
        }
        p.add_quadratic_constraint(&q, 400.0);
    }
    if nb > 0 && rng.random_bool(0.7) {
        let e = rexpr(&mut rng);
        p.add_indicator(
            v[nc],
            rng.random_bool(0.5),
            e.between(-30.0, rng.random_range(5.0..30.0)),
        );
    }
    p
}

/// Canonical view: rows with a finite range split into `>=` and `<=` (as written).
/// A row: coefficients, lower, upper.
type Row = (Vec<(usize, f64)>, f64, f64);

fn split(rows: &[Row]) -> Vec<Row> {
    let mut out = Vec::new();
    for (c, l, u) in rows {
        if l != u && l.is_finite() && u.is_finite() {
            out.push((c.clone(), *l, f64::INFINITY));
            out.push((c.clone(), f64::NEG_INFINITY, *u));
        } else {
            out.push((c.clone(), *l, *u));
        }
    }
    out
}

fn summed_p(p: &Problem) -> Vec<(usize, usize, f64)> {
    let mut t: Vec<(usize, usize, f64)> = p.objective().p_upper.clone();
    t.sort_by_key(|a| (a.0, a.1));
    let mut out: Vec<(usize, usize, f64)> = Vec::new();
    for (i, j, v) in t {
        match out.last_mut() {
            Some(l) if (l.0, l.1) == (i, j) => l.2 += v,
            _ => out.push((i, j, v)),
        }
    }
    out.retain(|t| t.2 != 0.0);
    out
}

fn assert_same_problem(a: &Problem, b: &Problem) {
    assert_eq!(a.num_vars(), b.num_vars());
    for (u, v) in a.vars().iter().zip(b.vars()) {
        assert_eq!((u.kind, u.lower, u.upper), (v.kind, v.lower, v.upper));
    }
    assert_eq!(summed_p(a), summed_p(b));
    assert_eq!(a.objective().q, b.objective().q);
    assert_eq!(a.objective().c, b.objective().c);
    let rows = |p: &Problem| {
        p.linear()
            .iter()
            .map(|r| (r.coeffs.clone(), r.lower, r.upper))
            .collect::<Vec<_>>()
    };
    assert_eq!(split(&rows(a)), rows(b));
    assert_eq!(a.quadratic(), b.quadratic());
    let inds = |p: &Problem| {
        p.indicators()
            .iter()
            .map(|i| {
                (
                    (i.binary, i.active_value),
                    (i.row.coeffs.clone(), i.row.lower, i.row.upper),
                )
            })
            .collect::<Vec<_>>()
    };
    let (ia, ib) = (inds(a), inds(b));
    let sa: Vec<_> = ia
        .iter()
        .flat_map(|(k, r)| split(std::slice::from_ref(r)).into_iter().map(move |r| (*k, r)))
        .collect();
    assert_eq!(sa, ib);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, rng_seed: proptest::test_runner::RngSeed::Fixed(16), ..ProptestConfig::default() })]
    #[test]
    fn write_read_round_trip(seed in any::<u64>()) {
        let p = random_problem(seed);
        let text = p.write_lp();
        let m = read_lp(&text).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        assert_same_problem(&p, &m.problem);
        prop_assert_eq!(&m.var_names, &p.lp_names());
        // Ranges come back split, so the text is a fixed point from the second write on.
        let text2 = m.problem.write_lp();
        let m2 = read_lp(&text2).map_err(|e| TestCaseError::fail(format!("{e}")))?;
        prop_assert_eq!(m2.problem.write_lp(), text2);
        #[cfg(feature = "clarabel")]
        {
            let (s1, s2) = (modeplan::backends::solve(&p).unwrap(), modeplan::backends::solve(&m.problem).unwrap());
            prop_assert_eq!(s1.status, s2.status);
            if s1.is_solved() {
                prop_assert!((s1.objective - s2.objective).abs() <= 1e-6 * (1.0 + s1.objective.abs()));
            }
        }
    }
}

#[cfg(feature = "clarabel")]
#[test]
fn complementarity_written_as_indicators_keeps_the_optimum() {
    let mut p = Problem::new();
    let x = p.add_var("x", 0.0, 4.0);
    let y = p.add_var("y", 0.0, 4.0);
    p.add_squared_cost(&(x - 2.0), 1.0);
    p.add_squared_cost(&(y - 3.0), 1.0);
    p.add_complementarity(x, y);
    let m = read_lp(&p.write_lp()).unwrap();
    let (a, b) = (
        modeplan::backends::solve(&p).unwrap(),
        modeplan::backends::solve(&m.problem).unwrap(),
    );
    assert_eq!(a.status, modeplan::solver::Status::Optimal);
    assert!(
        (a.objective - 4.0).abs() < 1e-6 && (b.objective - 4.0).abs() < 1e-6,
        "{a:?} {b:?}"
    );
}

#[cfg(feature = "clarabel")]
#[test]
fn solve_lp_text_reports_solution_json() {
    let v = modeplan::io::solve_lp_text(EXAMPLE, None).unwrap();
    assert_eq!(v["format"], "modeplan.solution/1");
    assert_eq!(v["status"], "optimal");
    assert_eq!(v["backend"], "bnb");
    assert_eq!(v["proven_optimal"], true);
    // b = 1 forces x + 2y = -0.5; b = 0 gives x + 2y = 2.5: compare with
    // the best of the two continuous QPs.
    let obj = v["objective"].as_f64().unwrap();
    let b = v["x"]["b"].as_f64().unwrap();
    let (x, y) = (v["x"]["x"].as_f64().unwrap(), v["x"]["y"].as_f64().unwrap());
    assert!((x + 2.0 * y + 3.0 * b - 2.5).abs() < 1e-6);
    let f = 3.0 * x + 2.0 * y - 4.0 * b - x * x - x * y - y * y;
    assert!((obj - f).abs() < 1e-6, "objective in the file's (max) sense");
    let mut best = f64::NEG_INFINITY;
    for bv in [0.0, 1.0] {
        let text = EXAMPLE
            .replace("Binaries\n b\n", "")
            .replace(" y free\n", &format!(" y free\n b = {bv}\n"));
        let w = modeplan::io::solve_lp_text(&text, Some(modeplan::backends::BackendId::Clarabel)).unwrap();
        if w["status"] == "optimal" {
            best = best.max(w["objective"].as_f64().unwrap());
        }
    }
    assert!((obj - best).abs() < 1e-6, "{obj} vs {best}");
    let e = modeplan::io::solve_lp_text("Minimize\n obj: x\nGenerals\n x\nEnd\n", None).unwrap_err();
    assert!(e.to_string().starts_with("line 3:"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(17), ..ProptestConfig::default() })]
    /// Mutated files never panic, and any problem read is valid.
    #[test]
    fn mutated_files_do_not_panic(cuts in proptest::collection::vec((0usize..400, 0usize..6, "[ -~\n]{0,4}"), 1..6)) {
        let mut text = EXAMPLE.to_string();
        for (at, del, ins) in cuts {
            let at = at.min(text.len());
            let end = (at + del).min(text.len());
            text.replace_range(at..end, &ins);
        }
        if let Ok(m) = read_lp(&text) {
            prop_assert!(m.problem.validate().is_ok(), "{:?}\n{text}", m.problem.validate());
            prop_assert_eq!(m.var_names.len(), m.problem.num_vars());
        }
    }
}
