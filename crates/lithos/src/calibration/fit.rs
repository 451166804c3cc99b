//! Monotone curves through the points of a sweep, and their inversion.
//!
//! A sweep gives, at each lever value `x_i` (ks/kn, Rs/Rn, ...), the mean `y_i` of a property
//! over several seeds and its spread `s_i`. The relation is monotone in theory where it is
//! identifiable (nu falls with ks/kn), but the seed noise need not be. The fit:
//!
//! 1. **Pool adjacent violators** (isotonic regression, weights `1/s_i^2`): the monotone
//!    sequence closest to the means in the weighted least-squares sense. It moves a point only
//!    where its neighbours contradict the trend, by no more than the noise requires, and
//!    assumes no functional form, where a polynomial or power law would impose one on
//!    relations (Phi_nu, Phi_c) that have no known closed form.
//! 2. **Monotone cubic Hermite interpolation** (Fritsch-Carlson) through the pooled points:
//!    smooth, exact at the points, and monotone between them, so that it can be inverted
//!    without spurious roots.
//!
//! A pooled run of equal values is a plateau: there the property does not depend on the lever
//! (Rs/Rn above about 2, where no bond breaks in shear), and the inversion says so with the
//! range of the lever that gives the value, instead of a number.

/// A monotone curve `y(x)` through a sweep's pooled points.
#[derive(Clone, Debug, PartialEq)]
pub struct MonotoneCurve {
    /// The lever values, increasing.
    pub x: Vec<f64>,
    /// The pooled (monotone) values at `x`.
    pub y: Vec<f64>,
    /// Hermite slopes at `x`.
    slope: Vec<f64>,
    /// +1 rising, -1 falling (0: constant).
    pub direction: f64,
    /// |mean - pooled| at each point, against its spread: the fit's residual.
    pub residual: Vec<f64>,
}

/// What a target value of the property says about the lever.
#[derive(Clone, Debug, PartialEq)]
pub enum Inversion {
    /// The one lever value that gives it.
    Value(f64),
    /// Every lever value in `[lo, hi]` gives it (a plateau): not identifiable to better.
    Plateau { lo: f64, hi: f64 },
    /// Outside what the sweep reaches, `[min, max]` of the property.
    OutOfReach { min: f64, max: f64 },
}

/// Why a sweep cannot be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("a curve needs at least 2 points, {0} given")]
    TooFew(usize),
    #[error("the lever values must be finite and distinct, in increasing order")]
    Levers,
    #[error("the means and spreads must be finite, the spreads >= 0")]
    Values,
}

impl MonotoneCurve {
    /// The monotone fit of means `y` with spreads `spread` at increasing lever values `x`, in
    /// the direction of the overall trend (`y` at the end against the start, weighted).
    pub fn fit(x: &[f64], y: &[f64], spread: &[f64]) -> Result<Self, FitError> {
        let n = x.len();
        if n < 2 || y.len() != n || spread.len() != n {
            return Err(FitError::TooFew(n.min(y.len()).min(spread.len())));
        }
        if x.iter().any(|v| !v.is_finite()) || x.windows(2).any(|w| w[1] <= w[0]) {
            return Err(FitError::Levers);
        }
        if y.iter().chain(spread).any(|v| !v.is_finite()) || spread.iter().any(|s| *s < 0.0) {
            return Err(FitError::Values);
        }
        // weights 1/s^2; a point without spread weighs as the smallest positive spread's
        let s_min = spread
            .iter()
            .copied()
            .filter(|s| *s > 0.0)
            .fold(f64::INFINITY, f64::min);
        let w: Vec<f64> = spread
            .iter()
            .map(|s| {
                let s = if *s > 0.0 { *s } else { s_min.min(1.0) };
                1.0 / (s * s)
            })
            .collect();
        // the trend: the least-squares slope's sign
        let sw: f64 = w.iter().sum();
        let xm = x.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
        let ym = y.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / sw;
        let cov: f64 = (0..n).map(|i| w[i] * (x[i] - xm) * (y[i] - ym)).sum();
        let direction = if cov > 0.0 {
            1.0
        } else if cov < 0.0 {
            -1.0
        } else {
            0.0
        };
        // isotonic regression of direction * y (rising), by pooling adjacent violators
        let sign = if direction == 0.0 { 1.0 } else { direction };
        let mut blocks: Vec<(f64, f64, usize)> = vec![]; // (value, weight, count)
        for i in 0..n {
            blocks.push((sign * y[i], w[i], 1));
            while blocks.len() > 1 {
                let (b, a) = (blocks[blocks.len() - 1], blocks[blocks.len() - 2]);
                if a.0 <= b.0 {
                    break;
                }
                let wt = a.1 + b.1;
                let merged = ((a.0 * a.1 + b.0 * b.1) / wt, wt, a.2 + b.2);
                blocks.pop();
                *blocks.last_mut().unwrap() = merged;
            }
        }
        let pooled: Vec<f64> = blocks
            .iter()
            .flat_map(|b| std::iter::repeat_n(sign * b.0, b.2))
            .collect();
        let residual = (0..n).map(|i| (y[i] - pooled[i]).abs()).collect();
        let slope = fritsch_carlson(x, &pooled);
        Ok(Self {
            x: x.to_vec(),
            y: pooled,
            slope,
            direction,
            residual,
        })
    }

    /// The curve at `x`, inside the sweep's range (clamped to its ends outside).
    pub fn eval(&self, x: f64) -> f64 {
        let n = self.x.len();
        if x <= self.x[0] {
            return self.y[0];
        }
        if x >= self.x[n - 1] {
            return self.y[n - 1];
        }
        let k = self.x.partition_point(|v| *v <= x) - 1;
        let h = self.x[k + 1] - self.x[k];
        let t = (x - self.x[k]) / h;
        let (t2, t3) = (t * t, t * t * t);
        (2.0 * t3 - 3.0 * t2 + 1.0) * self.y[k]
            + (t3 - 2.0 * t2 + t) * h * self.slope[k]
            + (-2.0 * t3 + 3.0 * t2) * self.y[k + 1]
            + (t3 - t2) * h * self.slope[k + 1]
    }

    /// The range of the property over the sweep.
    pub fn range(&self) -> (f64, f64) {
        let (a, b) = (self.y[0], self.y[self.y.len() - 1]);
        (a.min(b), a.max(b))
    }

    /// The lever value that gives `target`: the root of the monotone interpolant (bisection
    /// to 1e-12 of the lever's range), a plateau's range where the pooled values equal it, or
    /// what the sweep reaches where it is outside.
    pub fn invert(&self, target: f64) -> Inversion {
        let (min, max) = self.range();
        if !(min..=max).contains(&target) {
            return Inversion::OutOfReach { min, max };
        }
        // a plateau at the target: every lever value on it gives it
        let on: Vec<usize> = (0..self.x.len()).filter(|&i| self.y[i] == target).collect();
        if on.len() >= 2 {
            return Inversion::Plateau {
                lo: self.x[on[0]],
                hi: self.x[on[on.len() - 1]],
            };
        }
        let sign = if self.direction < 0.0 { -1.0 } else { 1.0 };
        let (mut lo, mut hi) = (self.x[0], self.x[self.x.len() - 1]);
        let tol = 1e-12 * (hi - lo);
        while hi - lo > tol {
            let mid = 0.5 * (lo + hi);
            if sign * (self.eval(mid) - target) < 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Inversion::Value(0.5 * (lo + hi))
    }
}

/// Fritsch-Carlson slopes of the monotone cubic Hermite interpolant through `(x, y)`: the
/// harmonic-type weighted mean of the neighbouring secants where they agree in sign, zero at
/// an extremum or on a plateau, three-point one-sided at the ends (zero where of the wrong
/// sign, at most three times the end secant).
fn fritsch_carlson(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let h: Vec<f64> = (0..n - 1).map(|k| x[k + 1] - x[k]).collect();
    let delta: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    let mut m = vec![0.0; n];
    // the ends: the three-point one-sided slope (as MATLAB's pchip), clamped below
    m[0] = delta[0];
    m[n - 1] = delta[n - 2];
    if n > 2 {
        m[0] = ((2.0 * h[0] + h[1]) * delta[0] - h[0] * delta[1]) / (h[0] + h[1]);
        let (a, b) = (h[n - 2], h[n - 3]);
        m[n - 1] = ((2.0 * a + b) * delta[n - 2] - a * delta[n - 3]) / (a + b);
    }
    for k in 1..n - 1 {
        if delta[k - 1] * delta[k] > 0.0 {
            // Fritsch-Butland: a weighted harmonic mean, which keeps the cubic monotone
            let (w1, w2) = (2.0 * h[k] + h[k - 1], h[k] + 2.0 * h[k - 1]);
            m[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k]);
        }
    }
    // the end slopes within three times their secant, as the monotonicity region requires
    for (k, d) in [(0, delta[0]), (n - 1, delta[n - 2])] {
        if d == 0.0 || m[k] * d < 0.0 {
            m[k] = 0.0;
        } else if m[k] / d > 3.0 {
            m[k] = 3.0 * d;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth monotone relation sampled without noise at ten points: the interpolant passes
    /// through them, follows the function between them within 5e-4 (2.5e-4 measured, in the
    /// first interval, where it curves most), and inverts to the lever within 1e-3.
    #[test]
    fn a_smooth_relation_is_followed_and_inverted() {
        // a falling relation, like Poisson's ratio against ks/kn
        let f = |x: f64| 0.4 / (1.0 + 2.0 * x);
        let x: Vec<f64> = (0..10).map(|k| 0.1 + 0.1 * k as f64).collect();
        let y: Vec<f64> = x.iter().map(|v| f(*v)).collect();
        let c = MonotoneCurve::fit(&x, &y, &vec![0.01; x.len()]).unwrap();
        assert_eq!(c.direction, -1.0);
        assert!(c.residual.iter().all(|r| *r == 0.0));
        // (a tenth of the seed spread of nu on a paper-size packing, about 0.005)
        let worst = (0..=90)
            .map(|k| 0.1 + 0.01 * k as f64)
            .map(|xv| (c.eval(xv) - f(xv)).abs())
            .fold(0.0, f64::max);
        assert!(worst < 5e-4, "{worst}");
        for want in [0.15, 0.3, 0.77] {
            match c.invert(f(want)) {
                Inversion::Value(v) => assert!((v - want).abs() < 1e-3, "{want}: {v}"),
                other => panic!("{other:?}"),
            }
        }
    }

    /// Noisy means that contradict the trend are pooled (their weighted mean), the curve is
    /// monotone everywhere, and the residual is the pooling's move.
    #[test]
    fn noise_against_the_trend_is_pooled() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [1.0, 2.2, 2.0, 3.0, 4.0];
        let c = MonotoneCurve::fit(&x, &y, &[0.1, 0.1, 0.1, 0.1, 0.1]).unwrap();
        assert_eq!(c.y, vec![1.0, 2.1, 2.1, 3.0, 4.0]);
        assert!((c.residual[1] - 0.1).abs() < 1e-12 && (c.residual[2] - 0.1).abs() < 1e-12);
        let mut prev = f64::NEG_INFINITY;
        for k in 0..=400 {
            let v = c.eval(1.0 + 0.01 * k as f64);
            assert!(v >= prev - 1e-15, "not monotone at {k}");
            prev = v;
        }
        // unequal spreads: the better-known point moves less
        let c = MonotoneCurve::fit(&x, &y, &[0.1, 0.1, 0.05, 0.1, 0.1]).unwrap();
        assert!((c.y[1] - (2.2 * 100.0 + 2.0 * 400.0) / 500.0).abs() < 1e-12);
    }

    /// A plateau (the property independent of the lever) is reported as the range it spans;
    /// a target outside the sweep as the range the sweep reaches.
    #[test]
    fn plateaus_and_targets_out_of_reach_are_said_so() {
        let x = [0.25, 0.5, 1.0, 2.0, 3.0, 4.0];
        let y = [0.10, 0.14, 0.17, 0.19, 0.19, 0.19];
        let c = MonotoneCurve::fit(&x, &y, &[0.005; 6]).unwrap();
        assert_eq!(c.invert(0.19), Inversion::Plateau { lo: 2.0, hi: 4.0 });
        assert_eq!(
            c.invert(0.096),
            Inversion::OutOfReach {
                min: 0.10,
                max: 0.19
            }
        );
        match c.invert(0.155) {
            Inversion::Value(v) => assert!(v > 0.5 && v < 1.0 && (c.eval(v) - 0.155).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            MonotoneCurve::fit(&[1.0, 1.0], &[0.0, 1.0], &[0.1, 0.1]),
            Err(FitError::Levers)
        );
        assert_eq!(
            MonotoneCurve::fit(&[1.0], &[0.0], &[0.1]),
            Err(FitError::TooFew(1))
        );
    }
}
