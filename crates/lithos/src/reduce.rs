//! Sums whose bits do not depend on the order of their terms.
//!
//! A floating-point sum rounds at every addition, so its bits depend on the order and the
//! grouping of its terms. lithos keeps the same bits on any number of threads, and is to
//! keep them on any number of processes, whose shares of the particles are not fixed
//! groups: the totals of the quantities that cross a decomposition (the energy ledger's
//! terms, a wall's or a tool's force, which a servo feeds back into the motion) are made
//! with `ExactSum`, which adds exactly and rounds once. Its value is a function of the set
//! of terms alone: any order, any split into partial sums merged with `merge`, gives the
//! same bits.
//!
//! Written by hand because the method is short and the crates that offer it (as `xsum` in
//! C) are not maintained Rust crates: the accumulator is Neal's "small superaccumulator"
//! (R. M. Neal, "Fast exact summation using small and large superaccumulators", 2015):
//! the binary fixed-point number of every double's range, in signed 64-bit digits of 32
//! bits each, whose 31 spare bits absorb 2^30 additions before a carry pass.

/// Bits of a digit; a digit's spare bits hold the carries of `CARRY_EVERY` additions.
const DIGIT_BITS: u32 = 32;
/// The fixed point's digits: a double's significand (53 bits) times 2^(e - 1075) for the
/// biased exponents e = 1..=2046, its least significant bit at position e - 1 (0 to 2045),
/// spans 85 bits shifted, so at most three digits from digit (e - 1) / 32; two more hold
/// the carries and the sign.
const DIGITS: usize = 67;
/// Additions between two carry passes: each adds less than 2^32 to a digit, so 2^30 of them
/// stay below 2^62 in magnitude.
const CARRY_EVERY: u32 = 1 << 30;

/// An exact sum of doubles (module doc): `add` the terms in any order, `value` rounds the
/// exact total once.
#[derive(Clone, Debug)]
pub struct ExactSum {
    digits: [i64; DIGITS],
    /// Additions since the last carry pass.
    pending: u32,
    /// The sum of the infinite and NaN terms, which IEEE arithmetic sums in any order to
    /// the same result (inf, -inf or NaN).
    special: f64,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self {
            digits: [0; DIGITS],
            pending: 0,
            special: 0.0,
        }
    }
}

impl ExactSum {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds `x` exactly.
    #[inline]
    pub fn add(&mut self, x: f64) {
        let bits = x.to_bits();
        let biased = ((bits >> 52) & 0x7ff) as u32;
        if biased == 0x7ff {
            self.special += x;
            return;
        }
        let mut m = bits & ((1u64 << 52) - 1);
        // subnormals share the smallest normal exponent, without the implicit bit
        let e = if biased == 0 {
            1
        } else {
            m |= 1 << 52;
            biased
        };
        if m == 0 {
            return;
        }
        let pos = e - 1;
        let (d, shift) = ((pos / DIGIT_BITS) as usize, pos % DIGIT_BITS);
        let w = (m as u128) << shift;
        let mask = (1u128 << DIGIT_BITS) - 1;
        let parts = [
            (w & mask) as i64,
            ((w >> DIGIT_BITS) & mask) as i64,
            (w >> (2 * DIGIT_BITS)) as i64,
        ];
        let negative = bits >> 63 == 1;
        for (k, p) in parts.into_iter().enumerate() {
            if negative {
                self.digits[d + k] -= p;
            } else {
                self.digits[d + k] += p;
            }
        }
        self.pending += 1;
        if self.pending == CARRY_EVERY {
            self.carry();
        }
    }

    /// Adds every term of `xs`.
    pub fn extend(&mut self, xs: impl IntoIterator<Item = f64>) {
        for x in xs {
            self.add(x);
        }
    }

    /// Adds another sum's terms (exactly: the result is that of adding them one by one).
    pub fn merge(&mut self, o: &ExactSum) {
        let mut o = o.clone();
        o.carry();
        self.carry();
        for (a, b) in self.digits.iter_mut().zip(o.digits) {
            *a += b;
        }
        self.special += o.special;
        self.pending = 1;
        self.carry();
    }

    /// Propagates the carries: every digit but the last in 0..2^32, the last holding the
    /// sign. The digits are then the one representation of the exact total.
    fn carry(&mut self) {
        for k in 0..DIGITS - 1 {
            let c = self.digits[k] >> DIGIT_BITS;
            self.digits[k] -= c << DIGIT_BITS;
            self.digits[k + 1] += c;
        }
        self.pending = 0;
    }

    /// The exact total rounded to the nearest double (ties to even; a total in the
    /// subnormal range may round twice). A total beyond the doubles' range is infinite;
    /// infinite or NaN terms give their IEEE sum.
    pub fn value(&self) -> f64 {
        let mut n = self.clone();
        n.carry();
        if n.special != 0.0 || n.special.is_nan() {
            return n.special;
        }
        // the magnitude's digits, all in 0..2^32 after the carry pass
        let negative = n.digits[DIGITS - 1] < 0;
        if negative {
            for d in n.digits.iter_mut() {
                *d = -*d;
            }
            n.carry();
        }
        let Some(h) = n.digits.iter().rposition(|&d| d != 0) else {
            return 0.0;
        };
        // the top three digits (at least 64 significant bits when h >= 2) in a u128, the
        // rest as a sticky bit below the rounding position: u128 -> f64 then rounds once,
        // to nearest, as the exact total would
        let low = h.saturating_sub(2);
        let mut top = 0u128;
        for k in (low..=h).rev() {
            top = (top << DIGIT_BITS) | n.digits[k] as u128;
        }
        if n.digits[..low].iter().any(|&d| d != 0) {
            top |= 1;
        }
        let m = top as f64 * pow2(DIGIT_BITS as i32 * low as i32 - 1074);
        if negative {
            -m
        } else {
            m
        }
    }
}

impl ExactSum {
    /// The special terms as counts that add: (+inf, -inf, NaN) terms, the NaN count standing
    /// for the sum's NaN however it came (a NaN term, or inf and -inf).
    fn special_counts(&self) -> [i64; 3] {
        let s = self.special;
        if s.is_nan() {
            [0, 0, 1]
        } else if s == f64::INFINITY {
            [1, 0, 0]
        } else if s == f64::NEG_INFINITY {
            [0, 1, 0]
        } else {
            [0, 0, 0]
        }
    }
}

/// The IEEE sum of special terms from their counts (`ExactSum::special_counts`).
fn special_of([pos, neg, nan]: [i64; 3]) -> f64 {
    match (pos > 0, neg > 0, nan > 0) {
        (_, _, true) | (true, true, _) => f64::NAN,
        (true, false, false) => f64::INFINITY,
        (false, true, false) => f64::NEG_INFINITY,
        _ => 0.0,
    }
}

/// 2^e for e in the digits' range, as a product of two doubles in range (2^-1074 itself
/// is subnormal: one factor would underflow).
fn pow2(e: i32) -> f64 {
    let half = e / 2;
    f64::powi(2.0, half) * f64::powi(2.0, e - half)
}

/// `N` exact sums side by side: the components of a vector, or a pass's several totals.
#[derive(Clone, Debug)]
pub struct ExactSums<const N: usize>(pub [ExactSum; N]);

impl<const N: usize> Default for ExactSums<N> {
    fn default() -> Self {
        Self(std::array::from_fn(|_| ExactSum::new()))
    }
}

impl<const N: usize> ExactSums<N> {
    /// Adds `x[k]` to sum `k`.
    #[inline]
    pub fn add(&mut self, x: [f64; N]) {
        for (s, x) in self.0.iter_mut().zip(x) {
            s.add(x);
        }
    }

    pub fn merge(&mut self, o: &Self) {
        for (s, o) in self.0.iter_mut().zip(&o.0) {
            s.merge(o);
        }
    }

    /// The sums as integers that add (`from_digits` of the element-wise sum over processes
    /// is the sum of every process's terms): each sum's digits, carried, then its counts of
    /// +inf, -inf and NaN terms.
    pub fn to_digits(&self) -> Vec<i64> {
        let mut out = Vec::with_capacity(N * (DIGITS + 3));
        for s in &self.0 {
            let mut c = s.clone();
            c.carry();
            out.extend_from_slice(&c.digits);
            out.extend_from_slice(&c.special_counts());
        }
        out
    }

    /// The sums of `to_digits`' integers (added over processes).
    pub fn from_digits(d: &[i64]) -> Self {
        Self(std::array::from_fn(|k| {
            let w = &d[k * (DIGITS + 3)..(k + 1) * (DIGITS + 3)];
            let mut s = ExactSum::new();
            s.digits.copy_from_slice(&w[..DIGITS]);
            s.special = special_of([w[DIGITS], w[DIGITS + 1], w[DIGITS + 2]]);
            // the digits of many processes may each be near 2^32: carry before adding more
            s.carry();
            s
        }))
    }

    /// Each total rounded once (`ExactSum::value`).
    pub fn values(&self) -> [f64; N] {
        std::array::from_fn(|k| self.0[k].value())
    }
}

/// The exact sum of `xs`, rounded once (`ExactSum`).
pub fn exact_sum(xs: impl IntoIterator<Item = f64>) -> f64 {
    let mut s = ExactSum::new();
    s.extend(xs);
    s.value()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    /// Terms on a grid of 2^-60 with integer multiples up to 2^62: their exact sum is an
    /// i128, an independent reference.
    #[test]
    fn equals_the_integer_sum_on_a_grid() {
        let mut rng = Pcg64::seed_from_u64(7);
        for _ in 0..200 {
            let n = rng.random_range(1..400);
            let ints: Vec<i64> = (0..n)
                .map(|_| {
                    let bits = rng.random_range(0..53);
                    let m = rng.random_range(0..(1i64 << bits));
                    if rng.random::<bool>() {
                        -m
                    } else {
                        m
                    }
                })
                .collect();
            let scale = f64::powi(2.0, -60);
            let exact: i128 = ints.iter().map(|&m| m as i128).sum();
            let s = exact_sum(ints.iter().map(|&m| m as f64 * scale));
            // the i128 total rounded once to a double, then scaled (exact: a power of two)
            assert_eq!(s, exact as f64 * scale, "n {n}");
        }
    }

    /// The same bits in any order and any split into merged parts, where the plain sum
    /// differs.
    #[test]
    fn order_and_grouping_do_not_change_the_bits() {
        let mut rng = Pcg64::seed_from_u64(11);
        let xs: Vec<f64> = (0..5000)
            .map(|_| {
                let e = rng.random_range(-40..40);
                rng.random_range(-1.0..1.0) * f64::powi(2.0, e)
            })
            .collect();
        let reference = exact_sum(xs.iter().copied());
        let mut plain_differs = false;
        let plain = xs.iter().sum::<f64>();
        for round in 0..20 {
            let mut ys = xs.clone();
            // Fisher-Yates with the test's generator
            for k in (1..ys.len()).rev() {
                ys.swap(k, rng.random_range(0..=k));
            }
            plain_differs |= ys.iter().sum::<f64>() != plain;
            let parts = 1 + round;
            let mut total = ExactSum::new();
            for part in ys.chunks(ys.len().div_ceil(parts)) {
                let mut s = ExactSum::new();
                s.extend(part.iter().copied());
                total.merge(&s);
            }
            assert_eq!(
                total.value().to_bits(),
                reference.to_bits(),
                "round {round}"
            );
        }
        assert!(
            plain_differs,
            "the test's terms must be ones whose plain sum varies"
        );
        // and within an ulp of the plain sum in f64's widest accumulation, the sorted one
        let mut sorted = xs.clone();
        sorted.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        let careful = sorted.iter().sum::<f64>();
        assert!((reference - careful).abs() <= 1e-12 * xs.iter().map(|x| x.abs()).sum::<f64>());
    }

    /// Cancellation to a tiny remainder, extremes of the range, signed zeros and specials.
    #[test]
    fn cancellation_extremes_and_specials() {
        assert_eq!(exact_sum([1e300, 1.0, -1e300]), 1.0);
        assert_eq!(exact_sum([1.0, 1e-300, -1.0]), 1e-300);
        let tiny = f64::from_bits(1); // the smallest subnormal
        assert_eq!(exact_sum([tiny, tiny, tiny]), 3.0 * tiny);
        assert_eq!(exact_sum([f64::MAX, -f64::MAX, f64::MAX]), f64::MAX);
        assert_eq!(exact_sum([f64::MAX, f64::MAX]), f64::INFINITY);
        assert_eq!(exact_sum([-f64::MAX, -f64::MAX]), f64::NEG_INFINITY);
        assert_eq!(exact_sum([0.1, 0.2, -0.3]), {
            // the exact sum of the three doubles, 2^-56 - 2^-54 ... computed in integers
            let q = |x: f64| (x * f64::powi(2.0, 60)) as i128; // exact: all three on 2^-60's grid
            (q(0.1) + q(0.2) + q(-0.3)) as f64 * f64::powi(2.0, -60)
        });
        assert_eq!(exact_sum([]), 0.0);
        assert_eq!(exact_sum([-0.0]), 0.0);
        assert_eq!(exact_sum([1.0, f64::INFINITY]), f64::INFINITY);
        assert!(exact_sum([f64::INFINITY, f64::NEG_INFINITY]).is_nan());
        assert!(exact_sum([f64::NAN, 1.0]).is_nan());
    }

    /// Past the carry interval the digits stay exact (2^30 additions of the largest digit
    /// part would otherwise overflow): checked through `carry` directly.
    #[test]
    fn carries_keep_the_total() {
        let mut s = ExactSum::new();
        let x = 1.0 - f64::EPSILON / 2.0; // all 53 significand bits set
        for _ in 0..1000 {
            s.add(x);
            s.carry();
            s.add(x);
        }
        assert_eq!(s.value(), 2000.0 * x);
    }
}
