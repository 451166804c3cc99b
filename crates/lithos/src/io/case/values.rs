//! The value types of the case file: each checks its value as the file is read, so that a
//! wrong value is refused by the parser with its key and line, and the build gets numbers it
//! can use as they are.
//!
//! A vector's length depends on the case's dimension, which the typed sections cannot see:
//! serde's derived code takes no context. `CaseFile::parse` reads `dimension` first and holds
//! it here, in a thread-local, while it reads the rest (`with_dimension`); a `Components` read
//! outside it (a case built by code) keeps whatever length it has.

use serde::de::{SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};
use std::cell::Cell;
use std::ops::Deref;

thread_local! {
    /// The dimension of the case being read; 0 outside `CaseFile::parse`.
    static DIMENSION: Cell<usize> = const { Cell::new(0) };
}

/// Runs `f` with the vectors checked against `dimension` (2 or 3; others check nothing).
pub(super) fn with_dimension<T>(dimension: usize, f: impl FnOnce() -> T) -> T {
    struct Reset(usize);
    impl Drop for Reset {
        fn drop(&mut self) {
            DIMENSION.with(|d| d.set(self.0));
        }
    }
    let _reset = Reset(DIMENSION.with(|d| d.replace(dimension)));
    f()
}

fn dimension() -> Option<usize> {
    match DIMENSION.with(|d| d.get()) {
        d @ (2 | 3) => Some(d),
        _ => None,
    }
}

/// The check runs inside the parser's visit of the value, not after it: so the parser
/// places the error at the value itself (an array's element, not the whole array).
struct Checked<F>(F);

impl<'de, T, F: FnOnce(f64) -> Result<T, ValueError>> Visitor<'de> for Checked<F> {
    type Value = T;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a number")
    }
    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<T, E> {
        (self.0)(v).map_err(E::custom)
    }
    fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<T, E> {
        self.visit_f64(v as f64)
    }
    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<T, E> {
        self.visit_f64(v as f64)
    }
}

/// A list of entries checked inside the parser's visit (see `Checked`).
struct CheckedList<T, F>(F, std::marker::PhantomData<T>);

impl<'de, T: Deserialize<'de>, R, F: FnOnce(Vec<T>) -> Result<R, ValueError>> Visitor<'de>
    for CheckedList<T, F>
{
    type Value = R;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("an array")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<R, A::Error> {
        let mut v = Vec::with_capacity(seq.size_hint().unwrap_or(3));
        while let Some(x) = seq.next_element()? {
            v.push(x);
        }
        (self.0)(v).map_err(serde::de::Error::custom)
    }
}

fn checked_list<'de, De: Deserializer<'de>, T: Deserialize<'de>, R>(
    d: De,
    check: impl FnOnce(Vec<T>) -> Result<R, ValueError>,
) -> Result<R, De::Error> {
    d.deserialize_seq(CheckedList(check, std::marker::PhantomData))
}

/// A value out of its range: what it is and what it must be.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct ValueError(String);

/// A scalar checked at read: the type, its rule and the words that state it.
macro_rules! checked_scalar {
    ($(#[$doc:meta])* $name:ident, $v:ident => $ok:expr, $rule:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, PartialOrd)]
        pub struct $name(f64);

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
                d.deserialize_f64(Checked(Self::new))
            }
        }

        impl $name {
            /// The rule a value must meet, as the error messages state it.
            pub const RULE: &'static str = $rule;

            /// The value, checked (an error names the rule).
            pub fn new($v: f64) -> Result<Self, ValueError> {
                if $ok {
                    Ok(Self($v))
                } else {
                    Err(ValueError(format!("is {}; it must be {}", $v, $rule)))
                }
            }

            pub fn get(self) -> f64 {
                self.0
            }
        }

        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                self.0.fmt(f)
            }
        }

        impl From<$name> for f64 {
            fn from(v: $name) -> f64 {
                v.0
            }
        }
    };
}

checked_scalar! {
    /// A finite number > 0 (stiffnesses, densities, lengths, times).
    Positive, v => v.is_finite() && v > 0.0, "a finite number > 0"
}

checked_scalar! {
    /// A finite number >= 0 (friction, strengths, gaps).
    NonNegative, v => v.is_finite() && v >= 0.0, "a finite number >= 0"
}

checked_scalar! {
    /// A number in [0, 1) (the damping coefficients).
    Fraction, v => (0.0..1.0).contains(&v), "in 0 <= value < 1"
}

checked_scalar! {
    /// A number in (0, 1) (a porosity, a fraction of the peak).
    OpenFraction, v => v > 0.0 && v < 1.0, "in 0 < value < 1"
}

checked_scalar! {
    /// A coefficient of restitution, 0 < e <= 1.
    Restitution, v => v > 0.0 && v <= 1.0, "in 0 < value <= 1"
}

checked_scalar! {
    /// Any finite number.
    Finite, v => v.is_finite(), "a finite number"
}

checked_scalar! {
    /// A Poisson's ratio of an isotropic solid, -1 < nu < 0.5.
    PoissonRatio, v => -1.0 < v && v < 0.5, "in -1 < value < 0.5"
}

/// Zero: the default of the keys that may be left out (no friction, no damping).
impl Default for NonNegative {
    fn default() -> Self {
        Self(0.0)
    }
}

impl Default for Fraction {
    fn default() -> Self {
        Self(0.0)
    }
}

/// The scalar inside an optional checked value, or `default`.
pub fn or<T: Into<f64>>(v: Option<T>, default: f64) -> f64 {
    v.map(Into::into).unwrap_or(default)
}

/// A list with one entry per axis of the case (a point, a velocity, periodicity flags):
/// checked at read against the case's dimension, numbers finite.
#[derive(Debug, Clone, PartialEq)]
pub struct PerAxis<T>(Vec<T>);

/// A point, direction or velocity: as many finite components as the case has dimensions.
pub type Components = PerAxis<f64>;

/// What one entry must be.
pub trait Entry: Copy + std::fmt::Debug {
    /// Why `self` is refused, if it is.
    fn refused(&self) -> Option<String>;
}

impl Entry for f64 {
    fn refused(&self) -> Option<String> {
        (!self.is_finite()).then(|| format!("component {self} is not finite"))
    }
}

impl Entry for bool {
    fn refused(&self) -> Option<String> {
        None
    }
}

impl<T: Entry> PerAxis<T> {
    /// Entries not checked against a dimension (a case built by code).
    pub fn new(v: Vec<T>) -> Self {
        Self(v)
    }
}

fn check_entries<T: Entry>(v: &[T], expected: Option<usize>, what: &str) -> Result<(), ValueError> {
    if let Some(d) = expected {
        if v.len() != d {
            return Err(ValueError(format!(
                "has {} components {v:?}; a {}D case needs {d}{what}",
                v.len(),
                dimension().unwrap_or(d)
            )));
        }
    }
    match v.iter().find_map(Entry::refused) {
        Some(e) => Err(ValueError(e)),
        None => Ok(()),
    }
}

impl<'de, T: Entry + Deserialize<'de>> Deserialize<'de> for PerAxis<T> {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        checked_list(d, |v: Vec<T>| {
            check_entries(&v, dimension(), "")?;
            Ok(Self(v))
        })
    }
}

impl<T> Deref for PerAxis<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.0
    }
}

/// An angular velocity: one component (about z) in 2D, three in 3D.
#[derive(Debug, Clone, PartialEq)]
pub struct Spin(Vec<f64>);

impl Spin {
    pub fn new(v: Vec<f64>) -> Self {
        Self(v)
    }
}

impl<'de> Deserialize<'de> for Spin {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        checked_list(d, |v: Vec<f64>| {
            let (expected, what) = match dimension() {
                Some(2) => (Some(1), " (the spin about z)"),
                Some(3) => (Some(3), ""),
                _ => (None, ""),
            };
            check_entries(&v, expected, what)?;
            Ok(Self(v))
        })
    }
}

impl Deref for Spin {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.0
    }
}

/// A calibration lever (`[calibration] ks_kn`, `rs_rn`, `bond_gap`): a number holds it at
/// that value; an array `[lo, hi]` (0 <= lo < hi, finite) lets the calibration choose it in
/// that range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lever {
    Fixed(f64),
    Free { lo: f64, hi: f64 },
}

impl Lever {
    /// The rule a value must meet, as the error messages state it.
    pub const RULE: &'static str =
        "a finite number >= 0 (held) or a range [lo, hi] with 0 <= lo < hi (calibrated)";

    pub fn is_free(self) -> bool {
        matches!(self, Lever::Free { .. })
    }

    /// The range's ends, or the value held twice.
    pub fn bounds(self) -> (f64, f64) {
        match self {
            Lever::Fixed(v) => (v, v),
            Lever::Free { lo, hi } => (lo, hi),
        }
    }

    /// The value held, or the middle of the range.
    pub fn middle(self) -> f64 {
        match self {
            Lever::Fixed(v) => v,
            Lever::Free { lo, hi } => 0.5 * (lo + hi),
        }
    }
}

struct LeverVisitor;

impl<'de> Visitor<'de> for LeverVisitor {
    type Value = Lever;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(Lever::RULE)
    }
    fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Lever, E> {
        if v.is_finite() && v >= 0.0 {
            Ok(Lever::Fixed(v))
        } else {
            Err(E::custom(format!("is {v}; it must be {}", Lever::RULE)))
        }
    }
    fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Lever, E> {
        self.visit_f64(v as f64)
    }
    fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Lever, E> {
        self.visit_f64(v as f64)
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Lever, A::Error> {
        let mut v: Vec<f64> = vec![];
        while let Some(x) = seq.next_element::<f64>()? {
            v.push(x);
        }
        match v[..] {
            [lo, hi] if lo.is_finite() && hi.is_finite() && 0.0 <= lo && lo < hi => {
                Ok(Lever::Free { lo, hi })
            }
            _ => Err(serde::de::Error::custom(format!(
                "is {v:?}; it must be {}",
                Lever::RULE
            ))),
        }
    }
}

impl<'de> Deserialize<'de> for Lever {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        d.deserialize_any(LeverVisitor)
    }
}

/// A function of time in a case file: a number (a constant) or an expression of `t` and the
/// case's constants (`"0.2 * sin(2 * PI * 50 * t)"`), parsed when the case is built.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeFunction {
    Constant(f64),
    Expression(String),
}

impl<'de> Deserialize<'de> for TimeFunction {
    fn deserialize<De: Deserializer<'de>>(d: De) -> Result<Self, De::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = TimeFunction;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an expression of t (a string)")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<TimeFunction, E> {
                if v.is_finite() {
                    Ok(TimeFunction::Constant(v))
                } else {
                    Err(E::custom(format!("{v} is not finite")))
                }
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<TimeFunction, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<TimeFunction, E> {
                self.visit_f64(v as f64)
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<TimeFunction, E> {
                Ok(TimeFunction::Expression(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}
