//! Branch and bound against brute-force enumeration on random small convex
//! MIQPs (binaries, complementarity pairs, indicators), limits and statuses.
#![cfg(any(feature = "clarabel", feature = "osqp"))]

use std::time::Duration;

use modeplan::backends::{self, BackendId, BackendOptions, BnbOptions, SolveRequest};
use modeplan::ir::{LinExpr, Problem, VarId};
use modeplan::solver::{Duals, Settings, Solution, SolutionDetails, Status};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::miqp::{box_path, build, random_data, Data};

/// The optimum by enumerating every binary assignment and pair side.
fn brute_force(d: &Data) -> Option<f64> {
    let mut best: Option<f64> = None;
    for bits in 0..(1u32 << d.nb) {
        for sides in 0..(1u32 << d.comps.len()) {
            lower_leaf(&mut best, &build(d, Some(bits), Some(sides)));
        }
    }
    best
}

/// Solves an enumeration's leaf (a convex QP) and keeps the lower
/// objective in `best`; an infeasible leaf leaves it.
fn lower_leaf(best: &mut Option<f64>, leaf: &Problem) {
    let sol = SolveRequest::new(leaf)
        .backend(convex())
        .settings(&settings())
        .solve()
        .unwrap();
    match sol.status {
        Status::Optimal | Status::AlmostOptimal => {
            *best = Some(best.map_or(sol.objective, |b: f64| b.min(sol.objective)));
        }
        Status::PrimalInfeasible => {}
        other => panic!("leaf QP: {other}"),
    }
}

/// The convex backend of this build: the one `bnb` runs its relaxations on.
fn convex() -> BackendId {
    backends::convex_backend_id().expect("a convex backend is compiled in")
}

fn settings() -> Settings {
    Settings::default()
}

/// Gaps tighter than the defaults.
fn options() -> BackendOptions {
    BackendOptions {
        bnb: BnbOptions {
            mip_gap_abs: 1e-7,
            mip_gap_rel: 1e-7,
            ..BnbOptions::default()
        },
        ..BackendOptions::default()
    }
}

fn bnb(p: &Problem, s: &Settings) -> Solution {
    bnb_with(p, s, &options())
}

fn bnb_with(p: &Problem, s: &Settings, o: &BackendOptions) -> Solution {
    SolveRequest::new(p)
        .backend(BackendId::Bnb)
        .settings(s)
        .options(o)
        .solve()
        .unwrap()
}

fn check_against_brute_force(d: &Data) -> usize {
    let p = build(d, None, None);
    let sol = bnb(&p, &settings());
    match brute_force(d) {
        Some(best) => {
            assert_eq!(sol.status, Status::Optimal, "brute force {best}: {sol:?}");
            let tol = 1e-6 * (1.0 + best.abs());
            assert!(
                (sol.objective - best).abs() <= tol,
                "bnb {} vs brute force {best}",
                sol.objective
            );
            assert!(
                p.max_violation(&sol.x) <= 1e-6,
                "violation {}",
                p.max_violation(&sol.x)
            );
            let bound = sol.bound().unwrap();
            assert!(
                bound <= sol.objective + 1e-9 && bound >= best - tol,
                "bound {bound}"
            );
        }
        None => assert_eq!(sol.status, Status::PrimalInfeasible, "{sol:?}"),
    }
    sol.iterations
}

#[test]
#[cfg_attr(
    not(feature = "clarabel"),
    ignore = "over osqp the brute-force leaf QPs stop at osqp's iteration limit"
)]
fn random_miqps_match_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut by_size: Vec<(usize, usize)> = Vec::new();
    for case in 0..60 {
        let nb = 1 + case % 12;
        let d = random_data(&mut rng, nb, 0, 0);
        by_size.push((nb, check_against_brute_force(&d)));
    }
    for nb in [4, 8, 12] {
        let nodes: Vec<usize> = by_size
            .iter()
            .filter(|(b, _)| *b == nb)
            .map(|(_, n)| *n)
            .collect();
        println!("{nb} binaries: nodes {nodes:?} (2^{nb} = {} leaves)", 1 << nb);
    }
}

#[test]
#[cfg_attr(
    not(feature = "clarabel"),
    ignore = "over osqp the brute-force leaf QPs stop at osqp's iteration limit"
)]
fn random_complementarity_and_indicator_problems_match_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for case in 0..20 {
        let nb = 1 + case % 5;
        let d = random_data(&mut rng, nb, 1 + case % 3, 1 + case % 3);
        check_against_brute_force(&d);
    }
}

#[test]
#[cfg_attr(
    not(feature = "clarabel"),
    ignore = "over osqp the brute-force leaf QPs stop at osqp's iteration limit"
)]
fn node_limit_returns_incumbent_and_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let d = random_data(&mut rng, 12, 0, 0);
    let best = brute_force(&d).unwrap();
    let p = build(&d, None, None);
    let full = bnb(&p, &settings());
    assert!(
        full.iterations > 3,
        "needs more than the limit: {}",
        full.iterations
    );
    let limited = |n: usize| {
        let mut o = options();
        o.bnb.node_limit = n;
        let sol = bnb_with(&p, &settings(), &o);
        assert_eq!((sol.status, sol.iterations), (Status::NodeLimit, n));
        let bound = sol.bound().unwrap();
        assert!(
            bound <= best + 1e-6,
            "{n} nodes: bound {bound} above the optimum {best}"
        );
        sol
    };
    // Three nodes are too few for the first dive to fix 12 binaries: no
    // incumbent, an empty `x` and no objective.
    let sol = limited(3);
    assert!(sol.x.is_empty() && sol.objective.is_nan(), "{sol:?}");
    assert!(
        matches!(sol.details, SolutionDetails::BranchAndBound { gap: None, .. }),
        "{:?}",
        sol.details
    );
    // The root and one node per binary finish the first dive: an
    // incumbent, integral, feasible and no better than the optimum.
    let sol = limited(13);
    assert_eq!(sol.x.len(), p.num_vars(), "an incumbent after 13 nodes: {sol:?}");
    assert!(sol.x[d.nc..]
        .iter()
        .all(|v| v.abs() < 1e-6 || (v - 1.0).abs() < 1e-6));
    assert!(sol.objective >= best - 1e-6 && p.max_violation(&sol.x) <= 1e-6);
    assert!((sol.objective - p.objective_value(&sol.x)).abs() <= 1e-9 * (1.0 + best.abs()));
    assert!(sol.bound().unwrap() <= sol.objective);
    let t = Settings {
        time_limit: Some(Duration::ZERO),
        ..settings()
    };
    assert_eq!(bnb(&p, &t).status, Status::TimeLimit);
}

#[test]
fn infeasible_and_unbounded() {
    let mut p = Problem::new();
    let a = p.add_binary("a");
    let b = p.add_binary("b");
    p.add_constraint((a + b).eq(1.5));
    let sol = backends::solve(&p).unwrap();
    // A MILP: HiGHS's when it is compiled in.
    let milp = if BackendId::Highs.is_compiled() {
        "highs"
    } else {
        "bnb"
    };
    assert_eq!((sol.backend, sol.status), (milp, Status::PrimalInfeasible));
    let mut p = Problem::new();
    let z = p.add_binary("z");
    let x = p.add_free_var();
    p.add_linear_objective(&(LinExpr::from(x) + z));
    assert_eq!(bnb(&p, &settings()).status, Status::DualInfeasible);
}

#[test]
fn chooser_picks_bnb_for_discrete_attributes() {
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_complementarity(LinExpr::from(x), LinExpr::from(y));
    assert_eq!(backends::choose(&p).unwrap(), BackendId::Bnb);
    let mut p = Problem::new();
    let z = p.add_binary("z");
    let x = p.add_var("x", -1.0, 1.0);
    p.add_indicator(z, true, LinExpr::from(x).ge(0.5));
    assert_eq!(backends::choose(&p).unwrap(), BackendId::Bnb);
}

/// Larger random problems (no brute force; their timings are in
/// `benches/bnb.rs`): each is solved, the incumbent integral and feasible
/// within the requested gap of the proven bound, and pruning keeps the tree
/// smaller than the full one.
#[test]
fn larger_random_miqps_are_solved_with_pruning() {
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    for nb in [12, 16, 20] {
        for _ in 0..3 {
            let d = random_data(&mut rng, nb, 0, 0);
            let p = build(&d, None, None);
            let sol = bnb(&p, &settings());
            let full_tree = (1usize << (nb + 1)) - 1;
            assert!(
                sol.iterations < full_tree,
                "{nb} binaries: {} nodes",
                sol.iterations
            );
            if sol.status == Status::PrimalInfeasible {
                assert!(sol.x.is_empty());
                continue;
            }
            assert_eq!(sol.status, Status::Optimal, "{sol:?}");
            assert!(
                p.max_violation(&sol.x) <= 1e-6,
                "violation {}",
                p.max_violation(&sol.x)
            );
            assert!(sol.x[d.nc..]
                .iter()
                .all(|v| v.abs() < 1e-6 || (v - 1.0).abs() < 1e-6));
            let gap = sol.objective - sol.bound().unwrap();
            let o = options().bnb;
            assert!(
                (0.0..=o.mip_gap_abs.max(o.mip_gap_rel * sol.objective.abs()) + 1e-12).contains(&gap),
                "gap {gap}"
            );
        }
    }
}

/// Random 0-1 knapsacks with a convex coupling term, against direct
/// enumeration (no QP needed): weak relaxations, so node counts grow with
/// the number of binaries.
#[test]
#[cfg_attr(not(feature = "clarabel"), ignore = "fails over osqp")]
fn knapsack_scaling_matches_enumeration() {
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    for nb in [10, 14, 18] {
        let mut counts = Vec::new();
        for _ in 0..3 {
            let c: Vec<f64> = (0..nb).map(|_| rng.random_range(1.0..10.0)).collect();
            let a: Vec<f64> = (0..nb).map(|_| rng.random_range(1.0..10.0)).collect();
            let cap = 0.4 * a.iter().sum::<f64>();
            let mut p = Problem::new();
            let z: Vec<VarId> = (0..nb).map(|_| p.add_binary("")).collect();
            let sum = LinExpr::from_terms(z.iter().map(|&v| (v, 1.0)));
            p.add_squared_cost(&(sum - (nb as f64 / 3.0)), 0.1);
            p.add_linear_objective(LinExpr::from_terms(z.iter().zip(&c).map(|(&v, &ci)| (v, -ci))));
            p.add_constraint(LinExpr::from_terms(z.iter().zip(&a).map(|(&v, &ai)| (v, ai))).le(cap));
            let mut best = f64::INFINITY;
            for bits in 0..(1u32 << nb) {
                let x: Vec<f64> = (0..nb).map(|i| f64::from((bits >> i) & 1)).collect();
                if p.max_violation(&x) <= 0.0 {
                    best = best.min(p.objective_value(&x));
                }
            }
            let sol = bnb(&p, &settings());
            assert_eq!(sol.status, Status::Optimal);
            assert!(
                (sol.objective - best).abs() <= 1e-6 * (1.0 + best.abs()),
                "{} vs {best}",
                sol.objective
            );
            counts.push(sol.iterations);
        }
        println!(
            "knapsack, {nb} binaries: nodes {counts:?} (2^{nb} = {} leaves)",
            1u64 << nb
        );
    }
}

#[test]
fn binaries_with_nonconvex_constraints_are_a_typed_error() {
    let mut p = Problem::new();
    let z = p.add_binary("z");
    let x = p.add_var("x", -2.0, 2.0);
    let mut q = modeplan::ir::QuadExpr::new();
    q.add_quad(x, x, -1.0);
    p.add_quadratic_constraint(&q, -1.0);
    p.add_linear_objective(&(LinExpr::from(x) + z));
    let e = backends::solve(&p).unwrap_err();
    assert!(
        matches!(
            e,
            modeplan::solver::SolveError::Unsupported { backend: "bnb", .. }
        ),
        "{e}"
    );
}

/// A 2-D point-to-goal path around a box obstacle that the straight line
/// crosses: each interior point picks a face with a binary (`z = 1 ⇒` the
/// point is beyond that face, via indicators) and at least one face holds.
#[test]
#[cfg_attr(not(feature = "clarabel"), ignore = "over osqp it runs for minutes")]
fn path_around_box_with_binaries() {
    let (a, b) = ([-1.0, 0.1], [1.0, 0.1]);
    let h = 0.3;
    let t = 8;
    let (p, pts) = box_path(a, b, [0.0, 0.0], [h, h], t, None);
    let sol = bnb(&p, &settings());
    assert_eq!(sol.status, Status::Optimal, "{sol:?}");
    println!("box path: {} binaries, {} nodes", 4 * (t - 2), sol.iterations);
    for (k, pt) in pts.iter().enumerate() {
        let (x, y) = (sol.x[pt[0].index()], sol.x[pt[1].index()]);
        let outside = x <= -h + 1e-6 || x >= h - 1e-6 || y <= -h + 1e-6 || y >= h - 1e-6;
        assert!(outside, "point {k} ({x}, {y}) inside the box");
    }
    // The path goes over the top (the goal side of the offset).
    assert!(pts[1..t - 1].iter().any(|pt| sol.x[pt[1].index()] >= h - 1e-6));
    assert!(pts.iter().all(|pt| sol.x[pt[1].index()] > -h));
}

/// Branch and bound's disjunction branching (one child per face) finds the
/// optimum that enumerating every interior point's face finds, on random
/// boxes, ends and horizons.
#[test]
#[cfg_attr(not(feature = "clarabel"), ignore = "over osqp it runs for minutes")]
fn random_paths_around_boxes_match_enumerating_the_faces() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut nodes = Vec::new();
    for case in 0..12 {
        let t = 3 + case % 3;
        let mut r = |lo: f64, hi: f64| rng.random_range(lo..hi);
        let c = [r(-0.3, 0.3), r(-0.3, 0.3)];
        let h = [r(0.1, 0.6), r(0.1, 0.6)];
        let a = [r(-2.0, -1.0), r(-1.0, 1.0)];
        let b = [r(1.0, 2.0), r(-1.0, 1.0)];
        let n = t - 2;
        let mut best: Option<f64> = None;
        for code in 0..4usize.pow(n as u32) {
            let faces: Vec<usize> = (0..n).map(|k| (code / 4usize.pow(k as u32)) % 4).collect();
            lower_leaf(&mut best, &box_path(a, b, c, h, t, Some(&faces)).0);
        }
        let best = best.expect("a path outside the box exists (its points may go round)");
        let (p, _) = box_path(a, b, c, h, t, None);
        let sol = bnb(&p, &settings());
        assert_eq!(sol.status, Status::Optimal, "case {case}: {sol:?}");
        let tol = 1e-6 * (1.0 + best.abs());
        assert!(
            (sol.objective - best).abs() <= tol,
            "case {case}: bnb {} vs enumeration {best}",
            sol.objective
        );
        assert!(p.max_violation(&sol.x) <= 1e-6, "case {case}");
        nodes.push(sol.iterations);
    }
    println!("paths around boxes: nodes {nodes:?}");
}

/// Branch and bound documents that it returns no duals: every result,
/// optimal or stopped by its node limit, has empty dual vectors (a caller
/// cannot mistake stale relaxation multipliers for duals of the MIQP).
#[test]
fn no_duals_are_returned() {
    // Rows through a point with binary entries: always feasible.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let d = random_data(&mut rng, 6, 0, 0);
    let p = build(&d, None, None);
    let sol = bnb(&p, &settings());
    assert_eq!(sol.status, Status::Optimal, "{sol:?}");
    assert_eq!(sol.duals, Duals::default());
    let mut o = options();
    o.bnb.node_limit = 2;
    let sol = bnb_with(&p, &settings(), &o);
    assert_eq!(sol.status, Status::NodeLimit);
    assert_eq!(sol.duals, Duals::default());
}

/// The relaxations run on the build's convex backend: clarabel when it is
/// compiled in, else osqp (the `--no-default-features --features osqp`
/// pass of `.ci/run`), over which a convex quadratic row is refused.
#[test]
fn relaxations_run_on_the_builds_convex_backend() {
    let want = crate::common::convex_backend_of_this_build();
    assert_eq!(backends::convex_backend_id(), Some(want));
    let mut p = Problem::new();
    let z = p.add_binary("z");
    let x = p.add_var("x", -2.0, 2.0);
    p.add_squared_cost(&(LinExpr::from(x) - z - 0.5), 1.0);
    let mut q = modeplan::ir::QuadExpr::new();
    q.add_quad(x, x, 1.0);
    p.add_quadratic_constraint(&q, 1.0);
    let got = SolveRequest::new(&p).backend(BackendId::Bnb).solve();
    match want {
        BackendId::Clarabel => {
            let sol = got.unwrap();
            assert_eq!(sol.status, Status::Optimal);
            assert!((sol.value(x) - 0.5).abs() < 1e-6, "{:?}", sol.x);
        }
        _ => assert!(
            matches!(
                got,
                Err(modeplan::solver::SolveError::Unsupported {
                    backend: "bnb",
                    attribute: modeplan::ir::Attribute::ConvexQuadraticConstraints
                })
            ),
            "{got:?}"
        ),
    }
}
