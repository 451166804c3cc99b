//! Expressions of the coordinates in case files, e.g. `"A*(cos(2*PI*x/l)+1)"`, evaluated with
//! the exmex crate. Variables: `x`, `y`, `z`, `t` and the case's named constants; functions
//! and constants as exmex provides them (sin, cos, exp, sqrt, abs, signum, PI, E, ...).
//! A piecewise field is written with `signum`, or limited to a box with the case file's
//! `support` key.

use exmex::prelude::*;
use std::collections::BTreeMap;

/// Replaces the number literals with an exponent (`1e-6`, `2.5E+3`), which exmex's number
/// pattern does not read, by names bound to their values. Everything else is copied as it is.
fn name_exponent_literals(src: &str) -> (String, BTreeMap<String, f64>) {
    let b = src.as_bytes();
    let digits_from = |mut k: usize| {
        while k < b.len() && b[k].is_ascii_digit() {
            k += 1;
        }
        k
    };
    let mut out = String::with_capacity(src.len());
    let mut literals = BTreeMap::new();
    let (mut copied, mut k) = (0, 0);
    while k < b.len() {
        let in_name = k > 0 && (b[k - 1].is_ascii_alphanumeric() || b[k - 1] == b'_');
        let starts_number =
            b[k].is_ascii_digit() || (b[k] == b'.' && b.get(k + 1).is_some_and(u8::is_ascii_digit));
        if in_name || !starts_number {
            k += 1;
            continue;
        }
        // mantissa, then an exponent only if digits follow the e and its sign
        let start = k;
        while k < b.len() && (b[k].is_ascii_digit() || b[k] == b'.') {
            k += 1;
        }
        if matches!(b.get(k), Some(b'e' | b'E')) {
            let sign = usize::from(matches!(b.get(k + 1), Some(b'+' | b'-')));
            let end = digits_from(k + 1 + sign);
            if end > k + 1 + sign {
                if let Ok(v) = src[start..end].parse::<f64>() {
                    out.push_str(&src[copied..start]);
                    let name = format!("lithos_literal_{}", literals.len());
                    out.push_str(&name);
                    literals.insert(name, v);
                    copied = end;
                }
                k = end;
            }
        }
    }
    out.push_str(&src[copied..]);
    (out, literals)
}

/// A parsed expression bound to the variables it uses.
#[derive(Clone, Debug)]
pub struct Expr {
    source: String,
    flat: exmex::FlatEx<f64>,
    /// For each variable of the expression (exmex sorts them), where its value comes from.
    slots: Vec<Slot>,
}

/// Why an expression cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExprError {
    #[error("cannot parse \"{text}\": {reason}")]
    Parse { text: String, reason: String },
    #[error("unknown name `{name}` in \"{text}\": allowed are x, y, z, t{constants}")]
    UnknownName {
        name: String,
        text: String,
        /// " and the constants a, b" or nothing.
        constants: String,
    },
    #[error("cannot evaluate \"{text}\": {reason}")]
    Eval { text: String, reason: String },
    #[error("\"{text}\" is not finite at ({}, {}, {})", .at[0], .at[1], .at[2])]
    NotFinite { text: String, at: [f64; 3] },
}

#[derive(Clone, Debug)]
enum Slot {
    Coord(usize),
    Time,
    Const(f64),
}

impl Expr {
    /// Parses `src`; unknown names are an error listing what is allowed.
    pub fn parse(src: &str, constants: &BTreeMap<String, f64>) -> Result<Self, ExprError> {
        let (text, literals) = name_exponent_literals(src);
        let flat = exmex::parse::<f64>(&text).map_err(|e| ExprError::Parse {
            text: src.into(),
            reason: e.to_string(),
        })?;
        let mut slots = vec![];
        for v in flat.var_names() {
            let s = match v.as_str() {
                "x" => Slot::Coord(0),
                "y" => Slot::Coord(1),
                "z" => Slot::Coord(2),
                "t" => Slot::Time,
                other => match literals.get(other).or_else(|| constants.get(other)) {
                    Some(c) => Slot::Const(*c),
                    None => {
                        let known: Vec<&str> = constants.keys().map(|k| k.as_str()).collect();
                        return Err(ExprError::UnknownName {
                            name: other.into(),
                            text: src.into(),
                            constants: if known.is_empty() {
                                String::new()
                            } else {
                                format!(" and the constants {}", known.join(", "))
                            },
                        });
                    }
                },
            };
            slots.push(s);
        }
        Ok(Self {
            source: src.to_string(),
            flat,
            slots,
        })
    }

    pub fn source(&self) -> &str {
        &self.source
    }

    /// Value at point `p` (padded to 3) and time `t`.
    pub fn eval(&self, p: [f64; 3], t: f64) -> Result<f64, ExprError> {
        let vals: Vec<f64> = self
            .slots
            .iter()
            .map(|s| match s {
                Slot::Coord(k) => p[*k],
                Slot::Time => t,
                Slot::Const(c) => *c,
            })
            .collect();
        let v = self.flat.eval(&vals).map_err(|e| ExprError::Eval {
            text: self.source.clone(),
            reason: e.to_string(),
        })?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(ExprError::NotFinite {
                text: self.source.clone(),
                at: p,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Literals with exponents read as numbers, names with digits stay names.
    #[test]
    fn exponent_literals_are_numbers() {
        let mut c = BTreeMap::new();
        c.insert("a2e3".to_string(), 7.0);
        for (src, want) in [
            ("1e-6*x", 2e-6),
            ("2.5E3+x", 2502.0),
            ("x*1.0e+2", 200.0),
            ("3e2", 300.0),
            (".5e1-x", 3.0),
            ("a2e3*x", 14.0),
            ("2*x", 4.0),
        ] {
            let e = Expr::parse(src, &c).unwrap();
            let v = e.eval([2.0, 0.0, 0.0], 0.0).unwrap();
            assert!(
                (v - want).abs() <= 1e-12 * want.abs(),
                "{src}: {v} vs {want}"
            );
        }
        let e = Expr::parse("1e-6*q", &c).unwrap_err();
        assert!(
            matches!(&e, ExprError::UnknownName { name, .. } if name == "q"),
            "{e:?}"
        );
        assert!(e.to_string().contains("unknown name `q`"), "{e}");
    }
}
