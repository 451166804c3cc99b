//! Expressions of the coordinates in case files, e.g. `"A*(cos(2*PI*x/l)+1)"`, evaluated with
//! the exmex crate. Variables: `x`, `y`, `z`, `t` and the case's named constants; functions
//! and constants as exmex provides them (sin, cos, exp, sqrt, abs, signum, PI, E, ...).
//! A piecewise field is written with `signum`, or limited to a box with the case file's
//! `support` key.

use exmex::prelude::*;
use std::collections::BTreeMap;

/// A parsed expression bound to the variables it uses.
#[derive(Clone, Debug)]
pub struct Expr {
    source: String,
    flat: exmex::FlatEx<f64>,
    /// For each variable of the expression (exmex sorts them), where its value comes from.
    slots: Vec<Slot>,
}

#[derive(Clone, Debug)]
enum Slot {
    Coord(usize),
    Time,
    Const(f64),
}

impl Expr {
    /// Parses `src`; unknown names are an error listing what is allowed.
    pub fn parse(src: &str, constants: &BTreeMap<String, f64>) -> Result<Self, String> {
        let flat = exmex::parse::<f64>(src).map_err(|e| format!("cannot parse \"{src}\": {e}"))?;
        let mut slots = vec![];
        for v in flat.var_names() {
            let s = match v.as_str() {
                "x" => Slot::Coord(0),
                "y" => Slot::Coord(1),
                "z" => Slot::Coord(2),
                "t" => Slot::Time,
                other => match constants.get(other) {
                    Some(c) => Slot::Const(*c),
                    None => {
                        let known: Vec<&str> = constants.keys().map(|k| k.as_str()).collect();
                        return Err(format!(
                            "unknown name `{other}` in \"{src}\": allowed are x, y, z, t{}{}",
                            if known.is_empty() {
                                ""
                            } else {
                                " and the constants "
                            },
                            known.join(", ")
                        ));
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
    pub fn eval(&self, p: [f64; 3], t: f64) -> Result<f64, String> {
        let vals: Vec<f64> = self
            .slots
            .iter()
            .map(|s| match s {
                Slot::Coord(k) => p[*k],
                Slot::Time => t,
                Slot::Const(c) => *c,
            })
            .collect();
        let v = self
            .flat
            .eval(&vals)
            .map_err(|e| format!("cannot evaluate \"{}\": {e}", self.source))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!(
                "\"{}\" is not finite at ({}, {}, {})",
                self.source, p[0], p[1], p[2]
            ))
        }
    }
}
