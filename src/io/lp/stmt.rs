//! Statements of the CPLEX LP reader: rows of `Subject To` and lines of
//! `Bounds`, collected into a [`Builder`].
use std::collections::HashMap;

use super::error::LpError;
use super::parse::{parse_expr, Expr, RawExpr, Tok, Token};

/// A linear row: name, coefficients, lower, upper.
pub(crate) type LinRow = (String, Vec<(usize, f64)>, f64, f64);
/// An indicator: line, binary, active value, coefficients, lower, upper.
pub(crate) type IndRow = (usize, usize, bool, Vec<(usize, f64)>, f64, f64);

/// A statement: tokens and the line it starts on.
pub(crate) struct Stmt {
    pub(crate) toks: Vec<Token>,
    pub(crate) line: usize,
    pub(crate) first_text: String,
}

#[derive(Default)]
pub(crate) struct Builder {
    pub(crate) index: HashMap<String, usize>,
    pub(crate) names: Vec<String>,
    pub(crate) lower: Vec<f64>,
    pub(crate) upper: Vec<f64>,
    pub(crate) bound_line: Vec<usize>,
    pub(crate) binary: Vec<Option<usize>>,
    pub(crate) rows: HashMap<String, usize>,
    pub(crate) objective: Option<Expr>,
    pub(crate) maximize: bool,
    pub(crate) linear: Vec<LinRow>,
    pub(crate) quadratic: Vec<(String, Expr, f64)>,
    pub(crate) indicators: Vec<IndRow>,
}

impl Builder {
    pub(crate) fn var(&mut self, name: &str) -> usize {
        if let Some(&i) = self.index.get(name) {
            return i;
        }
        let i = self.names.len();
        self.index.insert(name.to_string(), i);
        self.names.push(name.to_string());
        self.lower.push(0.0);
        self.upper.push(f64::INFINITY);
        self.bound_line.push(0);
        self.binary.push(None);
        i
    }

    pub(crate) fn resolve(&mut self, e: &RawExpr) -> Expr {
        Expr {
            linear: e.linear.iter().map(|(n, c)| (self.var(n), *c)).collect(),
            quad: e
                .quad
                .iter()
                .map(|(a, b, c)| (self.var(a), self.var(b), *c))
                .collect(),
            constant: e.constant,
        }
    }

    fn row_name(&mut self, name: Option<String>, line: usize) -> Result<String, LpError> {
        let name = name.unwrap_or_else(|| format!("c{}", self.rows.len() + 1));
        if self.rows.insert(name.clone(), line).is_some() {
            return Err(LpError::DuplicateRow { line, name });
        }
        Ok(name)
    }
}

pub(crate) fn syntax(line: usize, message: impl Into<String>) -> LpError {
    LpError::Syntax {
        line,
        message: message.into(),
    }
}

/// Splits `name :` off the front of a statement.
pub(crate) fn take_name(toks: &[Token]) -> (Option<String>, &[Token]) {
    match toks {
        [Token {
            tok: Tok::Ident(n), ..
        }, Token { tok: Tok::Colon, .. }, rest @ ..] => (Some(n.clone()), rest),
        _ => (None, toks),
    }
}

fn sense_pos(toks: &[Token]) -> Option<usize> {
    toks.iter()
        .rposition(|t| matches!(t.tok, Tok::Le | Tok::Ge | Tok::Eq))
}

/// True when the statement ends with a sense and a right-hand side
/// (checked at line ends, in constant time).
pub(crate) fn complete(toks: &[Token]) -> bool {
    let sense = |t: &Token| matches!(t.tok, Tok::Le | Tok::Ge | Tok::Eq);
    match toks {
        [.., s, Token { tok: Tok::Num(_), .. }] if sense(s) => true,
        [.., s, Token {
            tok: Tok::Sign(_), ..
        }, Token { tok: Tok::Num(_), .. }] => sense(s),
        _ => false,
    }
}

fn rhs_value(toks: &[Token], line: usize) -> Result<f64, LpError> {
    match toks {
        [Token { tok: Tok::Num(v), .. }] => Ok(*v),
        [Token {
            tok: Tok::Sign(s), ..
        }, Token { tok: Tok::Num(v), .. }] => Ok(s * v),
        _ => Err(syntax(line, "expected a number on the right-hand side")),
    }
}

pub(crate) fn constraint(b: &mut Builder, st: &Stmt) -> Result<(), LpError> {
    let line = st.line;
    let (name, toks) = take_name(&st.toks);
    let name = b.row_name(name, line)?;
    let (indicator, toks) = match toks.iter().position(|t| t.tok == Tok::Arrow) {
        Some(a) => match &toks[..a] {
            [Token {
                tok: Tok::Ident(z), ..
            }, Token { tok: Tok::Eq, .. }, Token { tok: Tok::Num(v), .. }]
                if *v == 0.0 || *v == 1.0 =>
            {
                (Some((b.var(z), *v == 1.0)), &toks[a + 1..])
            }
            _ => return Err(syntax(line, "expected `binary = 0` or `binary = 1` before `->`")),
        },
        None => (None, toks),
    };
    let p = sense_pos(toks).ok_or_else(|| syntax(line, "constraint without a sense (<=, >=, =)"))?;
    let rhs = rhs_value(&toks[p + 1..], line)?;
    let raw = parse_expr(&toks[..p], false)?;
    let mut e = b.resolve(&raw);
    let rhs = rhs - e.constant;
    e.constant = 0.0;
    let sense = &toks[p].tok;
    if !e.quad.is_empty() && !rhs.is_finite() {
        return Err(syntax(line, "infinite right-hand side"));
    }
    if !e.quad.is_empty() {
        if indicator.is_some() {
            return Err(LpError::Unsupported {
                line,
                what: "quadratic indicator constraints are".into(),
            });
        }
        let e = match sense {
            Tok::Le => (e, rhs),
            Tok::Ge => (e.negated(), -rhs),
            _ => {
                return Err(LpError::Unsupported {
                    line,
                    what: "quadratic equality constraints are".into(),
                })
            }
        };
        b.quadratic.push((name, e.0, e.1));
        return Ok(());
    }
    if rhs.is_nan()
        || (rhs == f64::INFINITY && !matches!(sense, Tok::Le))
        || (rhs == f64::NEG_INFINITY && !matches!(sense, Tok::Ge))
    {
        return Err(syntax(line, "infinite right-hand side"));
    }
    let (lo, hi) = match sense {
        Tok::Le => (f64::NEG_INFINITY, rhs),
        Tok::Ge => (rhs, f64::INFINITY),
        _ => (rhs, rhs),
    };
    match indicator {
        Some((z, v)) => b.indicators.push((line, z, v, e.linear, lo, hi)),
        None => b.linear.push((name, e.linear, lo, hi)),
    }
    Ok(())
}

fn bound_value(toks: &[Token], line: usize) -> Result<(f64, usize), LpError> {
    match toks {
        [Token {
            tok: Tok::Sign(s), ..
        }, Token { tok: Tok::Num(v), .. }, ..] => Ok((s * v, 2)),
        [Token { tok: Tok::Num(v), .. }, ..] => Ok((*v, 1)),
        _ => Err(syntax(line, "expected a bound value")),
    }
}

pub(crate) fn bound(b: &mut Builder, st: &Stmt) -> Result<(), LpError> {
    let line = st.line;
    let t = &st.toks;
    let set = |b: &mut Builder, v: usize, sense: &Tok, val: f64, var_left: bool| {
        let (le, ge) = match (sense, var_left) {
            (Tok::Le, true) | (Tok::Ge, false) => (true, false),
            (Tok::Ge, true) | (Tok::Le, false) => (false, true),
            _ => (true, true),
        };
        if le {
            b.upper[v] = val;
        }
        if ge {
            b.lower[v] = val;
        }
        b.bound_line[v] = line;
    };
    if let [Token {
        tok: Tok::Ident(n), ..
    }, Token {
        tok: Tok::Ident(f), ..
    }] = t.as_slice()
    {
        if f.eq_ignore_ascii_case("free") {
            let v = b.var(n);
            b.lower[v] = f64::NEG_INFINITY;
            b.upper[v] = f64::INFINITY;
            b.bound_line[v] = line;
            return Ok(());
        }
    }
    let bad = || {
        syntax(
            line,
            "expected a bound: `x free`, `x <= u`, `x >= l`, `x = v` or `l <= x <= u`",
        )
    };
    if let Some(Token {
        tok: Tok::Ident(n), ..
    }) = t.first()
    {
        let v = b.var(n);
        let sense = t.get(1).map(|s| s.tok.clone()).ok_or_else(bad)?;
        if !matches!(sense, Tok::Le | Tok::Ge | Tok::Eq) {
            return Err(bad());
        }
        let (val, used) = bound_value(&t[2..], line)?;
        if t.len() != 2 + used {
            return Err(bad());
        }
        set(b, v, &sense, val, true);
        return Ok(());
    }
    let (val, used) = bound_value(t, line)?;
    let sense = t.get(used).map(|s| s.tok.clone()).ok_or_else(bad)?;
    let Some(Token {
        tok: Tok::Ident(n), ..
    }) = t.get(used + 1)
    else {
        return Err(bad());
    };
    if !matches!(sense, Tok::Le | Tok::Ge) {
        return Err(bad());
    }
    let v = b.var(n);
    set(b, v, &sense, val, false);
    let rest = &t[used + 2..];
    if rest.is_empty() {
        return Ok(());
    }
    let sense2 = rest[0].tok.clone();
    let (val2, used2) = bound_value(&rest[1..], line)?;
    if sense2 != sense || rest.len() != 1 + used2 {
        return Err(bad());
    }
    set(b, v, &sense2, val2, true);
    Ok(())
}
