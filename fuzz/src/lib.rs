//! Shared helpers of the fuzz targets: a byte reader that decodes
//! arbitrary input into small numbers, and the consistency checks.
use std::time::Duration;

use modeplan::backends::{BackendOptions, BnbOptions};
use modeplan::ir::{LinExpr, Problem, QuadExpr, VarId};
use modeplan::solver::Settings;

/// Reads small values from the fuzzer's bytes; past the end every read gives 0.
pub struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    /// A reader over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Bytes { data, pos: 0 }
    }

    /// One byte (0 past the end).
    pub fn u8(&mut self) -> u8 {
        let b = self.data.get(self.pos).copied().unwrap_or(0);
        self.pos += 1;
        b
    }

    /// An integer in `0..n` (`n >= 1`).
    pub fn below(&mut self, n: usize) -> usize {
        usize::from(self.u8()) % n.max(1)
    }

    /// A boolean.
    pub fn bool(&mut self) -> bool {
        self.u8() & 1 == 1
    }

    /// A number: mostly small multiples of 0.25 in [-4, 4), sometimes an
    /// extreme value (0, ±1e30, ±inf, NaN, tiny) to exercise validation.
    pub fn f64(&mut self) -> f64 {
        let b = self.u8();
        match b {
            0..=239 => (f64::from(b % 32) - 16.0) / 4.0,
            240 => 0.0,
            241 => 1e30,
            242 => -1e30,
            243 => f64::INFINITY,
            244 => f64::NEG_INFINITY,
            245 => f64::NAN,
            246 => 1e-300,
            247 => 1e8,
            _ => f64::from(self.u8()) - 128.0,
        }
    }

    /// Whether any bytes are left.
    pub fn is_empty(&self) -> bool {
        self.pos >= self.data.len()
    }
}

/// Solver settings with small limits, so that every solve is bounded.
pub fn small_settings() -> Settings {
    Settings {
        max_iter: Some(20),
        time_limit: Some(Duration::from_millis(50)),
        ..Settings::default()
    }
}

/// Backend options with small limits (branch and bound: 20 nodes).
pub fn small_options() -> BackendOptions {
    BackendOptions {
        bnb: BnbOptions {
            node_limit: 20,
            ..BnbOptions::default()
        },
        ..BackendOptions::default()
    }
}

/// Panics unless every number is finite.
pub fn assert_finite(what: &str, xs: &[f64]) {
    if let Some(i) = xs.iter().position(|v| !v.is_finite()) {
        panic!("{what}[{i}] = {} is not finite", xs[i]);
    }
}

/// Checks a solve's result against its problem: a solved result has a
/// finite point of the right length that (nearly) meets the constraints
/// and whose objective is the problem's objective there; a B&B bound is
/// not above the incumbent.
pub fn check_solution(p: &modeplan::ir::Problem, sol: &modeplan::solver::Solution) {
    let n = p.num_vars();
    if !sol.x.is_empty() {
        assert_eq!(sol.x.len(), n, "{}: point of the wrong length", sol.backend);
    }
    if sol.is_solved() {
        assert_eq!(sol.x.len(), n, "{}: solved without a point", sol.backend);
        assert_finite("x", &sol.x);
        assert!(
            sol.objective.is_finite(),
            "{}: objective {}",
            sol.backend,
            sol.objective
        );
        let f = p.objective_value(&sol.x);
        let scale = 1.0 + f.abs() + sol.objective.abs();
        assert!(
            (f - sol.objective).abs() <= 1e-5 * scale,
            "{}: objective {} but f(x) = {f}",
            sol.backend,
            sol.objective
        );
        if !well_scaled(p) {
            return;
        }
        let xmax = sol.x.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let viol = p.max_violation(&sol.x);
        assert!(
            viol <= 1e-3 * xmax,
            "{}: status {} with violation {viol}",
            sol.backend,
            sol.status
        );
        if let Some(b) = sol.bound() {
            assert!(
                b <= sol.objective + 1e-5 * scale,
                "{}: bound {b} above objective {}",
                sol.backend,
                sol.objective
            );
        }
    }
}

/// Whether every finite number of the problem is at most 1e6 in magnitude
/// (tolerance checks on results are only meaningful then).
pub fn well_scaled(p: &modeplan::ir::Problem) -> bool {
    let ok = |v: f64| !v.is_finite() || v.abs() <= 1e6;
    let o = p.objective();
    o.p_upper.iter().all(|t| ok(t.2))
        && o.q.iter().all(|&v| ok(v))
        && ok(o.c)
        && p.vars().iter().all(|v| ok(v.lower) && ok(v.upper))
        && p.linear()
            .iter()
            .all(|r| ok(r.lower) && ok(r.upper) && r.coeffs.iter().all(|c| ok(c.1)))
        && p.quadratic()
            .iter()
            .all(|r| ok(r.rhs) && r.coeffs.iter().all(|c| ok(c.1)) && r.q_upper.iter().all(|t| ok(t.2)))
}

/// Decodes bytes into a small problem (at most 5 variables, 4 linear rows,
/// 2 quadratic rows, 1 complementarity pair and 2 indicators), numbers
/// from [`Bytes::f64`] so that NaN, infinities and huge values occur.
pub fn decode_problem(b: &mut Bytes) -> Problem {
    let mut p = Problem::new();
    let n = 1 + b.below(5);
    let mut vars = Vec::new();
    for i in 0..n {
        let v = match b.below(6) {
            0 => p.add_binary(&format!("b{i}")),
            1 => p.add_free_var(),
            _ => {
                let (l, u) = (b.f64(), b.f64());
                p.add_var(
                    &format!("x{i}"),
                    l.min(u),
                    if b.bool() { f64::INFINITY } else { u.max(l) },
                )
            }
        };
        vars.push(v);
    }
    let lin = |b: &mut Bytes, vars: &[VarId]| {
        let mut e = LinExpr::new();
        for _ in 0..1 + b.below(3) {
            e.add_term(vars[b.below(vars.len())], b.f64());
        }
        e
    };
    for _ in 0..b.below(4) {
        match b.below(3) {
            0 => {
                let e = lin(b, &vars);
                p.add_squared_cost(&e, b.f64().abs());
            }
            1 => {
                let (i, j) = (vars[b.below(n)], vars[b.below(n)]);
                // the entry P_ij (and P_ji) of 1/2 x'Px
                let v = b.f64();
                p.add_objective(if i == j { 0.5 * v } else { v } * (i * j));
            }
            _ => {
                let i = vars[b.below(n)];
                p.add_linear_objective(b.f64() * i);
            }
        }
    }
    for _ in 0..b.below(5) {
        let e = lin(b, &vars);
        let c = match b.below(4) {
            0 => e.eq(b.f64()),
            1 => e.le(b.f64()),
            2 => e.ge(b.f64()),
            _ => {
                let (l, u) = (b.f64(), b.f64());
                e.between(l, u)
            }
        };
        p.add_constraint(c);
    }
    for _ in 0..b.below(3) {
        let mut q = QuadExpr::new();
        for _ in 0..1 + b.below(3) {
            q.add_quad(vars[b.below(n)], vars[b.below(n)], b.f64());
        }
        let rhs = b.f64();
        p.add_quadratic_constraint(&q, rhs);
    }
    if b.below(4) == 0 {
        let (f, g) = (lin(b, &vars), lin(b, &vars));
        p.add_complementarity(&f, &g);
    }
    let binaries = p.binaries();
    if !binaries.is_empty() {
        for _ in 0..b.below(3) {
            let z = vars[binaries[b.below(binaries.len())]];
            let active = b.bool();
            let e = lin(b, &vars);
            let c = e.le(b.f64());
            p.add_indicator(z, active, c);
        }
    }
    p
}

/// Whether every non-zero finite number of the problem lies in [1e-6, 1e6]
/// in magnitude (for comparing two backends' verdicts).
pub fn tame(p: &Problem) -> bool {
    let ok = |v: f64| !v.is_finite() || v == 0.0 || (1e-6..=1e6).contains(&v.abs());
    well_scaled(p)
        && p.objective().p_upper.iter().all(|t| ok(t.2))
        && p.objective().q.iter().all(|&v| ok(v))
        && p.linear()
            .iter()
            .all(|r| ok(r.lower) && ok(r.upper) && r.coeffs.iter().all(|c| ok(c.1)))
}
