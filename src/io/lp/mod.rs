//! Reader for the CPLEX LP format: `Minimize` / `Maximize` with an
//! optional quadratic part `[ 2 x^2 + 3 x * y ] / 2`, `Subject To` with
//! named linear rows, quadratic rows (`c: x + [ x^2 + y^2 ] <= 4`) and
//! indicators (`c: z = 1 -> x + y <= 3`), `Bounds` (`free`, `-inf`, one- and
//! two-sided), `Binaries`, `End`, and `\` comments.
//!
//! Unnamed rows get CPLEX's names `c1, c2, ...`. Variables take the LP
//! default bounds `[0, +inf)` unless bounded in `Bounds`. Unsupported
//! content (general integers, semi-continuous variables, SOS, quadratic
//! equalities) and malformed input are typed errors with the line number.
//! Variable names may hold letters, digits and `_ . ! " # $ % & ( ) , ; ? @ ' { } | ~`
//! and must not start with a digit or `.`; `/` is not accepted in names.
mod error;
mod parse;
mod solve;
mod stmt;
mod write;

use crate::ir::{LinExpr, LinearConstraint, Problem, QuadExpr};
pub use error::LpError;
use parse::{lex, parse_expr, Expr, Tok};
pub use solve::{solve_lp_text, LpSolveError};
use stmt::{bound, complete, constraint, syntax, take_name, Builder, Stmt};

/// Largest LP text accepted (bytes).
pub const MAX_LP_BYTES: usize = 256 << 20;

/// A problem read from LP text.
#[derive(Debug, Clone, PartialEq)]
pub struct LpModel {
    /// The problem (always a minimisation; see `maximize`).
    pub problem: Problem,
    /// Variable names, by variable index.
    pub var_names: Vec<String>,
    /// Names of the linear rows (by [`crate::ir::LinId::index`]).
    pub linear_names: Vec<String>,
    /// Names of the quadratic rows (by [`crate::ir::QuadId::index`]).
    pub quadratic_names: Vec<String>,
    /// True when the file said `Maximize`: the problem's objective is the negated one.
    pub maximize: bool,
}

#[derive(Clone, Copy, PartialEq)]
enum Section {
    None,
    Objective,
    Constraints,
    Bounds,
    Binaries,
    End,
}

fn header(norm: &str) -> Option<Result<Section, &'static str>> {
    Some(Ok(match norm {
        "minimize" | "minimise" | "minimum" | "min" | "maximize" | "maximise" | "maximum" | "max" => {
            Section::Objective
        }
        "subject to" | "such that" | "st" | "s.t." | "st." => Section::Constraints,
        "bounds" | "bound" => Section::Bounds,
        "binaries" | "binary" | "bin" => Section::Binaries,
        "end" => Section::End,
        "generals" | "general" | "gen" | "integers" => return Some(Err("general integer variables")),
        "semi-continuous" | "semi" | "semis" => return Some(Err("semi-continuous variables")),
        "sos" => return Some(Err("SOS constraints")),
        "pwl" | "lazy constraints" | "user cuts" | "general constraints" => return Some(Err("this section")),
        _ => return None,
    }))
}

/// Long keywords that may be followed by content on the same line.
const PREFIXES: [&str; 6] = [
    "minimize ",
    "minimise ",
    "maximize ",
    "maximise ",
    "subject to ",
    "such that ",
];

fn lone_word(s: &str) -> bool {
    let t = s.trim();
    !t.is_empty() && t.chars().all(|c| c.is_ascii_alphabetic() || c == ' ' || c == '-')
}

fn objective_expr(b: &mut Builder, obj: &Stmt) -> Result<(), LpError> {
    let (_, otoks) = take_name(&obj.toks);
    let raw = parse_expr(otoks, true).map_err(|e| match e {
        LpError::Syntax { .. } if lone_word(&obj.first_text) => LpError::UnknownSection {
            line: obj.line + 1,
            name: obj.first_text.trim().to_string(),
        },
        e => e,
    })?;
    let e = b.resolve(&raw);
    b.objective = Some(e);
    Ok(())
}

/// Reads CPLEX LP text.
pub fn read_lp(text: &str) -> Result<LpModel, LpError> {
    if text.len() > MAX_LP_BYTES {
        return Err(LpError::TooLarge {
            bytes: text.len(),
            limit: MAX_LP_BYTES,
        });
    }
    let mut b = Builder::default();
    let mut section = Section::None;
    let mut seen_objective = false;
    let mut pending: Option<Stmt> = None;
    let mut objective: Option<Stmt> = None;
    let flush = |b: &mut Builder, sec: Section, st: Stmt| -> Result<(), LpError> {
        let res = match sec {
            Section::Constraints => constraint(b, &st),
            Section::Bounds => bound(b, &st),
            _ => Ok(()),
        };
        res.map_err(|e| match e {
            LpError::Syntax { .. } if lone_word(&st.first_text) => LpError::UnknownSection {
                line: st.line,
                name: st.first_text.trim().to_string(),
            },
            e => e,
        })
    };
    for (k, raw_line) in text.lines().enumerate() {
        let line = k + 1;
        let content = raw_line.split('\\').next().unwrap_or("");
        let norm = content
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
            .to_ascii_lowercase();
        if norm.is_empty() {
            continue;
        }
        let mut rest = content;
        let mut new_section = None;
        match header(&norm) {
            Some(Ok(s)) => {
                new_section = Some(s);
                rest = "";
            }
            Some(Err(what)) => {
                return Err(LpError::Unsupported {
                    line,
                    what: format!("{what} (`{}`) are", content.trim()),
                })
            }
            None => {
                if let Some(p) = PREFIXES.iter().find(|p| norm.starts_with(*p)) {
                    new_section = Some(if p.starts_with('m') {
                        Section::Objective
                    } else {
                        Section::Constraints
                    });
                    let words = p.split_whitespace().count();
                    let mut r = content.trim_start();
                    for _ in 0..words {
                        r = r.trim_start();
                        r = &r[r.find(char::is_whitespace).unwrap_or(r.len())..];
                    }
                    rest = r;
                }
            }
        }
        if let Some(s) = new_section {
            if section == Section::Objective {
                // Parsed now, so that variables are numbered by first appearance.
                if let Some(obj) = objective.take() {
                    objective_expr(&mut b, &obj)?;
                }
            }
            if let Some(st) = pending.take() {
                if section == Section::Constraints {
                    return Err(match lone_word(&st.first_text) {
                        true => LpError::UnknownSection {
                            line: st.line,
                            name: st.first_text.trim().to_string(),
                        },
                        false => syntax(st.line, "incomplete constraint"),
                    });
                }
                flush(&mut b, section, st)?;
            }
            if s == Section::Objective {
                if seen_objective {
                    return Err(syntax(line, "second objective section"));
                }
                seen_objective = true;
                b.maximize = norm.starts_with("max");
                objective = Some(Stmt {
                    toks: Vec::new(),
                    line,
                    first_text: String::new(),
                });
            } else if !seen_objective {
                return Err(LpError::NoObjective);
            }
            section = s;
            if rest.trim().is_empty() {
                continue;
            }
        }
        let toks = lex(rest, line)?;
        match section {
            Section::None => {
                return Err(match lone_word(content) {
                    true => LpError::UnknownSection {
                        line,
                        name: content.trim().to_string(),
                    },
                    false => syntax(line, "expected Minimize or Maximize"),
                })
            }
            Section::End => return Err(syntax(line, "content after End")),
            Section::Objective => {
                if let Some(o) = objective.as_mut() {
                    if o.first_text.is_empty() {
                        o.first_text = rest.to_string();
                    }
                    o.toks.extend(toks);
                }
            }
            Section::Binaries => {
                for t in toks {
                    match t.tok {
                        Tok::Ident(n) => {
                            let v = b.var(&n);
                            b.binary[v] = Some(line);
                        }
                        _ => return Err(syntax(line, "expected variable names in Binaries")),
                    }
                }
            }
            Section::Bounds => flush(
                &mut b,
                section,
                Stmt {
                    toks,
                    line,
                    first_text: rest.to_string(),
                },
            )?,
            Section::Constraints => {
                let st = pending.get_or_insert_with(|| Stmt {
                    toks: Vec::new(),
                    line,
                    first_text: rest.to_string(),
                });
                st.toks.extend(toks);
                if complete(&st.toks) {
                    if let Some(st) = pending.take() {
                        flush(&mut b, section, st)?;
                    }
                }
            }
        }
    }
    if let Some(st) = pending.take() {
        return Err(syntax(st.line, "incomplete constraint at end of file"));
    }
    if !seen_objective {
        return Err(LpError::NoObjective);
    }
    if let Some(obj) = objective.take() {
        objective_expr(&mut b, &obj)?;
    }
    finish(b)
}

fn finish(b: Builder) -> Result<LpModel, LpError> {
    let n = b.names.len();
    if n == 0 {
        return Err(LpError::NoVariables);
    }
    let mut p = Problem::new();
    for i in 0..n {
        let (name, lo, hi, line) = (&b.names[i], b.lower[i], b.upper[i], b.bound_line[i]);
        match b.binary[i] {
            Some(decl) => {
                let hi = if line == 0 { 1.0 } else { hi };
                let ok = |v: f64| v == 0.0 || v == 1.0;
                if !(ok(lo) && ok(hi) && lo <= hi) {
                    let line = if line == 0 { decl } else { line };
                    return Err(LpError::BinaryBounds {
                        line,
                        name: name.clone(),
                        lower: lo,
                        upper: hi,
                    });
                }
                let v = p.add_binary(name);
                if (lo, hi) != (0.0, 1.0) {
                    p.set_bounds(v, lo, hi);
                }
            }
            None => {
                if lo > hi || lo == f64::INFINITY || hi == f64::NEG_INFINITY {
                    return Err(LpError::CrossedBounds {
                        line,
                        name: name.clone(),
                        lower: lo,
                        upper: hi,
                    });
                }
                p.add_var(name, lo, hi);
            }
        }
    }
    let sign = if b.maximize { -1.0 } else { 1.0 };
    if let Some(o) = &b.objective {
        p.add_objective(o.to_quad(&p, sign));
    }
    let mut linear_names = Vec::new();
    for (name, coeffs, lo, hi) in b.linear {
        p.add_linear_raw(coeffs, lo, hi);
        linear_names.push(name);
    }
    let mut quadratic_names = Vec::new();
    for (name, e, rhs) in b.quadratic {
        p.add_quadratic_constraint(e.to_quad(&p, 1.0), rhs);
        quadratic_names.push(name);
    }
    for (line, z, active, coeffs, lo, hi) in b.indicators {
        let (Some(zv), true) = (p.var(z), b.binary[z].is_some()) else {
            return Err(syntax(
                line,
                format!("indicator variable `{}` is not declared binary", b.names[z]),
            ));
        };
        let expr = LinExpr::from_terms(coeffs.iter().filter_map(|&(i, c)| p.var(i).map(|v| (v, c))));
        p.add_indicator(zv, active, LinearConstraint::new(expr, lo, hi));
    }
    Ok(LpModel {
        problem: p,
        var_names: b.names,
        linear_names,
        quadratic_names,
        maximize: b.maximize,
    })
}

impl Expr {
    pub(crate) fn negated(mut self) -> Expr {
        self.linear.iter_mut().for_each(|t| t.1 = -t.1);
        self.quad.iter_mut().for_each(|t| t.2 = -t.2);
        self.constant = -self.constant;
        self
    }

    fn to_quad(&self, p: &Problem, sign: f64) -> QuadExpr {
        let mut q = QuadExpr::new();
        for &(i, j, c) in &self.quad {
            if let (Some(a), Some(b)) = (p.var(i), p.var(j)) {
                q.add_quad(a, b, sign * c);
            }
        }
        q.linear = LinExpr::from_terms(
            self.linear
                .iter()
                .filter_map(|&(i, c)| p.var(i).map(|v| (v, sign * c))),
        );
        q.linear.constant = sign * self.constant;
        q
    }
}
