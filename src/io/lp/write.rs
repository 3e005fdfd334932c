//! [`Problem::write_lp`]: the problem in CPLEX LP format, for checking it
//! in any external solver.
//!
//! Variables keep their names when those are valid, unique LP names (else
//! `x<index>`) and their order (the objective lists every variable, with
//! coefficient 0 where it has none); every variable gets an explicit bound line (LP's default
//! lower bound is 0). A range row `l <= a'x <= u` becomes two rows
//! `<name>_lo` and `<name>_hi`. A complementarity pair `0 <= f ⊥ g >= 0`
//! has no LP form: it is written exactly as `f >= 0`, `g >= 0`, a fresh
//! binary `cc<k>` and the indicators `cc<k> = 1 -> f = 0`,
//! `cc<k> = 0 -> g = 0` (reading the file back gives that equivalent
//! problem, not the pair).
use std::collections::HashSet;
use std::fmt::Write;

use crate::ir::{Problem, VarKind};

const RESERVED: [&str; 16] = [
    "inf", "infinity", "free", "st", "end", "bounds", "bound", "binaries", "binary", "bin", "min", "max",
    "minimize", "maximize", "generals", "general",
];

fn valid_name(s: &str) -> bool {
    let mut ch = s.chars();
    let Some(first) = ch.next() else { return false };
    (first.is_ascii_alphabetic() || first == '_')
        && !matches!(first, 'e' | 'E')
        && s.len() <= 255
        && ch.all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
        && !RESERVED.contains(&s.to_ascii_lowercase().as_str())
}

fn num(v: f64) -> String {
    if v == f64::INFINITY {
        "inf".into()
    } else if v == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        format!("{v:?}")
    }
}

struct Writer<'a> {
    names: &'a [String],
    out: String,
}

impl Writer<'_> {
    /// ` + 2.0 x - 1.5 y` (at least one term: `0.0 x0` for an empty sum).
    fn linear(&mut self, coeffs: &[(usize, f64)]) {
        if coeffs.is_empty() {
            let _ = write!(
                self.out,
                " 0.0 {}",
                self.names.first().map_or("x0", String::as_str)
            );
        }
        for &(i, c) in coeffs {
            let sign = if c < 0.0 { '-' } else { '+' };
            let _ = write!(self.out, " {sign} {} {}", num(c.abs()), self.names[i]);
        }
    }

    /// ` + [ q x^2 + r x * y ]` from `(i, j, coefficient of x_i x_j)`.
    fn quad(&mut self, terms: &[(usize, usize, f64)]) {
        if terms.is_empty() {
            return;
        }
        self.out.push_str(" + [");
        for &(i, j, c) in terms {
            let sign = if c < 0.0 { '-' } else { '+' };
            let (a, b) = (&self.names[i], &self.names[j]);
            if i == j {
                let _ = write!(self.out, " {sign} {} {a} ^ 2", num(c.abs()));
            } else {
                let _ = write!(self.out, " {sign} {} {a} * {b}", num(c.abs()));
            }
        }
        self.out.push_str(" ]");
    }

    fn row(&mut self, name: &str, coeffs: &[(usize, f64)], lower: f64, upper: f64, prefix: &str) {
        let sides: Vec<(String, &str, f64)> = if lower == upper {
            vec![(name.to_string(), "=", lower)]
        } else {
            let mut v = Vec::new();
            let both = lower.is_finite() && upper.is_finite();
            if lower.is_finite() {
                v.push((
                    if both {
                        format!("{name}_lo")
                    } else {
                        name.to_string()
                    },
                    ">=",
                    lower,
                ));
            }
            if upper.is_finite() {
                v.push((
                    if both {
                        format!("{name}_hi")
                    } else {
                        name.to_string()
                    },
                    "<=",
                    upper,
                ));
            }
            if v.is_empty() {
                v.push((name.to_string(), ">=", f64::NEG_INFINITY));
            }
            v
        };
        for (n, sense, rhs) in sides {
            let _ = write!(self.out, " {n}:");
            if !prefix.is_empty() {
                let _ = write!(self.out, " {prefix}");
            }
            self.linear(coeffs);
            let _ = writeln!(self.out, " {sense} {}", num(rhs));
        }
    }
}

/// Upper-triangle entries summed per `(i, j)`, sorted, zeros dropped.
fn summed(entries: &[(usize, usize, f64)]) -> Vec<(usize, usize, f64)> {
    let mut t: Vec<(usize, usize, f64)> = entries.iter().map(|&(i, j, v)| (i.min(j), i.max(j), v)).collect();
    t.sort_by_key(|a| (a.0, a.1));
    let mut out: Vec<(usize, usize, f64)> = Vec::with_capacity(t.len());
    for (i, j, v) in t {
        match out.last_mut() {
            Some(l) if l.0 == i && l.1 == j => l.2 += v,
            _ => out.push((i, j, v)),
        }
    }
    out.retain(|t| t.2 != 0.0);
    out
}

impl Problem {
    /// The LP names [`Problem::write_lp`] gives the variables.
    pub fn lp_names(&self) -> Vec<String> {
        let mut taken: HashSet<String> = HashSet::new();
        let mut keep = vec![false; self.vars.len()];
        for (i, v) in self.vars.iter().enumerate() {
            if let Some(n) = &v.name {
                if valid_name(n) && !n.starts_with("cc") && taken.insert(n.clone()) {
                    keep[i] = true;
                }
            }
        }
        (0..self.vars.len())
            .map(|i| match (&self.vars[i].name, keep[i]) {
                (Some(n), true) => n.clone(),
                _ => {
                    let mut n = format!("x{i}");
                    let mut k = 1;
                    while taken.contains(&n) {
                        n = format!("x{i}_{k}");
                        k += 1;
                    }
                    taken.insert(n.clone());
                    n
                }
            })
            .collect()
    }

    /// The problem in CPLEX LP format (see [`crate::io`] for the reader).
    pub fn write_lp(&self) -> String {
        let mut names = self.lp_names();
        let ncc = self.complementarity.len();
        for k in 0..ncc {
            names.push(format!("cc{k}"));
        }
        let mut w = Writer {
            names: &names,
            out: String::new(),
        };
        w.out.push_str("\\ modeplan problem\nMinimize\n obj:");
        let o = &self.objective;
        // Every variable appears here, in index order, so that a reader
        // (which numbers variables by first appearance) keeps the order.
        let lin: Vec<(usize, f64)> = o.q.iter().copied().enumerate().collect();
        w.linear(&lin);
        // 1/2 x'Px = [ P_ii x_i^2 + 2 P_ij x_i x_j ] / 2.
        let p: Vec<(usize, usize, f64)> = summed(&o.p_upper)
            .into_iter()
            .map(|(i, j, v)| (i, j, if i == j { v } else { 2.0 * v }))
            .collect();
        w.quad(&p);
        if !p.is_empty() {
            w.out.push_str(" / 2");
        }
        if o.c != 0.0 {
            let _ = write!(w.out, " {} {}", if o.c < 0.0 { '-' } else { '+' }, num(o.c.abs()));
        }
        w.out.push_str("\nSubject To\n");
        for (k, r) in self.linear.iter().enumerate() {
            w.row(&format!("c{k}"), &r.coeffs, r.lower, r.upper, "");
        }
        for (k, q) in self.quadratic.iter().enumerate() {
            let _ = write!(w.out, " q{k}:");
            w.linear(&q.coeffs);
            let t: Vec<(usize, usize, f64)> = q
                .q_upper
                .iter()
                .map(|&(i, j, v)| (i, j, if i == j { v } else { 2.0 * v }))
                .collect();
            w.quad(&t);
            let _ = writeln!(w.out, " <= {}", num(q.rhs));
        }
        for (k, ind) in self.indicators.iter().enumerate() {
            let prefix = format!("{} = {} ->", names[ind.binary], u8::from(ind.active_value));
            w.row(
                &format!("i{k}"),
                &ind.row.coeffs,
                ind.row.lower,
                ind.row.upper,
                &prefix,
            );
        }
        for (k, c) in self.complementarity.iter().enumerate() {
            let z = &names[self.vars.len() + k];
            w.row(&format!("cf{k}"), &c.f.coeffs, -c.f.constant, f64::INFINITY, "");
            w.row(&format!("cg{k}"), &c.g.coeffs, -c.g.constant, f64::INFINITY, "");
            w.row(
                &format!("cfz{k}"),
                &c.f.coeffs,
                -c.f.constant,
                -c.f.constant,
                &format!("{z} = 1 ->"),
            );
            w.row(
                &format!("cgz{k}"),
                &c.g.coeffs,
                -c.g.constant,
                -c.g.constant,
                &format!("{z} = 0 ->"),
            );
        }
        w.out.push_str("Bounds\n");
        for (i, v) in self.vars.iter().enumerate() {
            let n = &names[i];
            let line = match (v.kind, v.lower, v.upper) {
                (VarKind::Binary, l, u) if l == 0.0 && u == 1.0 => continue,
                (_, l, u) if l == u => format!(" {n} = {}", num(l)),
                (_, l, u) if l == f64::NEG_INFINITY && u == f64::INFINITY => format!(" {n} free"),
                (_, l, u) if u == f64::INFINITY => format!(" {n} >= {}", num(l)),
                (_, l, u) => format!(" {} <= {n} <= {}", num(l), num(u)),
            };
            w.out.push_str(&line);
            w.out.push('\n');
        }
        let bins: Vec<&String> = (0..self.vars.len())
            .filter(|&i| self.vars[i].kind == VarKind::Binary)
            .map(|i| &names[i])
            .chain(names[self.vars.len()..].iter())
            .collect();
        if !bins.is_empty() {
            w.out.push_str("Binaries\n");
            for chunk in bins.chunks(8) {
                let line: Vec<&str> = chunk.iter().map(|s| s.as_str()).collect();
                let _ = writeln!(w.out, " {}", line.join(" "));
            }
        }
        w.out.push_str("End\n");
        w.out
    }
}
