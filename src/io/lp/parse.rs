//! Tokens and expressions of the CPLEX LP format (used by [`super`]).
use super::LpError;

/// A token.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Tok {
    /// A number (`inf` / `infinity` included).
    Num(f64),
    /// A name.
    Ident(String),
    /// `+` (1) or `-` (-1).
    Sign(f64),
    /// `*`.
    Star,
    /// `^`.
    Caret,
    /// `[`.
    Open,
    /// `]`.
    Close,
    /// `/`.
    Slash,
    /// `:`.
    Colon,
    /// `<=`, `=<`, `<`.
    Le,
    /// `>=`, `=>`, `>`.
    Ge,
    /// `=`.
    Eq,
    /// `->`.
    Arrow,
}

/// A token and its line.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Token {
    pub(crate) tok: Tok,
    pub(crate) line: usize,
}

fn name_char(c: char, first: bool) -> bool {
    c.is_ascii_alphabetic()
        || "_!\"#$%&(),;?@'{}|~".contains(c)
        || (!first && (c.is_ascii_digit() || c == '.'))
}

/// Splits one line (comments already removed) into tokens.
pub(crate) fn lex(s: &str, line: usize) -> Result<Vec<Token>, LpError> {
    let c: Vec<char> = s.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    let push = |out: &mut Vec<Token>, tok| out.push(Token { tok, line });
    while i < c.len() {
        let ch = c[i];
        let next = c.get(i + 1).copied();
        if ch.is_whitespace() {
            i += 1;
            continue;
        }
        if ch.is_ascii_digit() || (ch == '.' && next.is_some_and(|d| d.is_ascii_digit())) {
            let start = i;
            while i < c.len() && c[i].is_ascii_digit() {
                i += 1;
            }
            if i < c.len() && c[i] == '.' {
                i += 1;
                while i < c.len() && c[i].is_ascii_digit() {
                    i += 1;
                }
            }
            if i < c.len() && (c[i] == 'e' || c[i] == 'E') {
                let mut j = i + 1;
                if j < c.len() && (c[j] == '+' || c[j] == '-') {
                    j += 1;
                }
                if j < c.len() && c[j].is_ascii_digit() {
                    while j < c.len() && c[j].is_ascii_digit() {
                        j += 1;
                    }
                    i = j;
                } else if j > i + 1 || (j < c.len() && !name_char(c[j], false)) || j == c.len() {
                    // `1e+`, `1e` at the end or before an operator: a broken exponent.
                    let text: String = c[start..j.min(c.len())].iter().collect();
                    return Err(LpError::BadNumber { line, text });
                }
            }
            if i < c.len() && (c[i] == '.' || c[i].is_ascii_digit()) {
                let end = (i..c.len()).find(|&k| c[k].is_whitespace()).unwrap_or(c.len());
                return Err(LpError::BadNumber {
                    line,
                    text: c[start..end].iter().collect(),
                });
            }
            let text: String = c[start..i].iter().collect();
            let v: f64 = text.parse().map_err(|_| LpError::BadNumber {
                line,
                text: text.clone(),
            })?;
            if !v.is_finite() {
                return Err(LpError::BadNumber { line, text });
            }
            push(&mut out, Tok::Num(v));
            continue;
        }
        if name_char(ch, true) {
            let start = i;
            while i < c.len() && name_char(c[i], false) {
                i += 1;
            }
            let name: String = c[start..i].iter().collect();
            let lower = name.to_ascii_lowercase();
            if lower == "inf" || lower == "infinity" {
                push(&mut out, Tok::Num(f64::INFINITY));
            } else {
                push(&mut out, Tok::Ident(name));
            }
            continue;
        }
        let (tok, len) = match (ch, next) {
            ('-', Some('>')) => (Tok::Arrow, 2),
            ('+', _) => (Tok::Sign(1.0), 1),
            ('-', _) => (Tok::Sign(-1.0), 1),
            ('<', Some('=')) | ('=', Some('<')) => (Tok::Le, 2),
            ('>', Some('=')) | ('=', Some('>')) => (Tok::Ge, 2),
            ('<', _) => (Tok::Le, 1),
            ('>', _) => (Tok::Ge, 1),
            ('=', _) => (Tok::Eq, 1),
            ('*', _) => (Tok::Star, 1),
            ('^', _) => (Tok::Caret, 1),
            ('[', _) => (Tok::Open, 1),
            (']', _) => (Tok::Close, 1),
            ('/', _) => (Tok::Slash, 1),
            (':', _) => (Tok::Colon, 1),
            _ => {
                return Err(LpError::Syntax {
                    line,
                    message: format!("unexpected character `{ch}`"),
                });
            }
        };
        push(&mut out, tok);
        i += len;
    }
    Ok(out)
}

/// An expression with variables by name.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct RawExpr {
    pub(crate) linear: Vec<(String, f64)>,
    /// `(a, b, c)`: `c * a * b`.
    pub(crate) quad: Vec<(String, String, f64)>,
    pub(crate) constant: f64,
}

/// An expression with variables by index.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Expr {
    pub(crate) linear: Vec<(usize, f64)>,
    pub(crate) quad: Vec<(usize, usize, f64)>,
    pub(crate) constant: f64,
}

struct Cursor<'a> {
    t: &'a [Token],
    i: usize,
    line: usize,
}

impl Cursor<'_> {
    fn peek(&self) -> Option<&Tok> {
        self.t.get(self.i).map(|t| &t.tok)
    }
    fn bump(&mut self) -> Option<&Tok> {
        let t = self.t.get(self.i);
        if let Some(t) = t {
            self.line = t.line;
            self.i += 1;
        }
        t.map(|t| &t.tok)
    }
    fn err(&self, m: &str) -> LpError {
        let line = self.t.get(self.i).map_or(self.line, |t| t.line);
        LpError::Syntax {
            line,
            message: m.to_string(),
        }
    }
    /// Signs (at least one unless `first`), then an optional coefficient:
    /// `(signed value, whether a number was given)`.
    fn sign_coef(&mut self, first: bool) -> Result<(f64, bool), LpError> {
        let mut sign = 1.0;
        let mut any = false;
        while let Some(Tok::Sign(s)) = self.peek() {
            sign *= *s;
            any = true;
            self.bump();
        }
        if !any && !first {
            return Err(self.err("expected `+` or `-` between terms (or an unknown section keyword)"));
        }
        if let Some(Tok::Num(v)) = self.peek() {
            let v = *v;
            if !v.is_finite() {
                return Err(self.err("infinite coefficient"));
            }
            self.bump();
            if self.peek() == Some(&Tok::Star) {
                self.bump();
            }
            return Ok((sign * v, true));
        }
        Ok((sign, false))
    }
    fn ident(&mut self) -> Option<String> {
        if let Some(Tok::Ident(n)) = self.peek() {
            let n = n.clone();
            self.bump();
            return Some(n);
        }
        None
    }
}

/// Parses a linear expression with optional bracketed quadratic parts. In
/// the objective a bracket must be followed by `/ 2` (CPLEX's rule).
pub(crate) fn parse_expr(toks: &[Token], objective: bool) -> Result<RawExpr, LpError> {
    let mut c = Cursor {
        t: toks,
        i: 0,
        line: toks.first().map_or(0, |t| t.line),
    };
    let mut e = RawExpr::default();
    let mut first = true;
    while c.peek().is_some() {
        let (coef, had_number) = c.sign_coef(first)?;
        first = false;
        if c.peek() == Some(&Tok::Open) {
            c.bump();
            let mut terms = Vec::new();
            let mut inner_first = true;
            while c.peek() != Some(&Tok::Close) {
                if c.peek().is_none() {
                    return Err(c.err("missing `]`"));
                }
                let (k, _) = c.sign_coef(inner_first)?;
                inner_first = false;
                let a = c.ident().ok_or_else(|| c.err("expected a variable in [ ]"))?;
                match c.bump() {
                    Some(Tok::Caret) => match c.bump() {
                        Some(Tok::Num(p)) if *p == 2.0 => terms.push((a.clone(), a, k)),
                        _ => return Err(c.err("only `^ 2` is supported")),
                    },
                    Some(Tok::Star) => {
                        let b = c.ident().ok_or_else(|| c.err("expected a variable after `*`"))?;
                        terms.push((a, b, k));
                    }
                    _ => return Err(c.err("expected `^ 2` or `* variable` in [ ]")),
                }
            }
            c.bump();
            let mut factor = 1.0;
            if c.peek() == Some(&Tok::Slash) {
                c.bump();
                match c.bump() {
                    Some(Tok::Num(d)) if *d != 0.0 && d.is_finite() => factor = 1.0 / *d,
                    _ => return Err(c.err("expected a non-zero number after `/`")),
                }
            } else if objective {
                return Err(c.err("quadratic objective terms must be written `[ ... ] / 2`"));
            }
            e.quad
                .extend(terms.into_iter().map(|(a, b, k)| (a, b, coef * factor * k)));
            continue;
        }
        if let Some(name) = c.ident() {
            if matches!(c.peek(), Some(Tok::Caret | Tok::Star)) {
                return Err(c.err("quadratic terms must be inside `[ ]`"));
            }
            e.linear.push((name, coef));
        } else if had_number && coef.is_finite() {
            e.constant += coef;
        } else {
            return Err(c.err("expected a term"));
        }
    }
    Ok(e)
}
