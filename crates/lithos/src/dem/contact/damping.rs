//! Viscous damping of a contact's normal motion: a dashpot beside the normal spring.
//!
//! The paper damps the particles' motion globally (eqs. 25-26, `[damping]`); colliding grains
//! and a tool striking rock also lose energy in each impact, which users give as a
//! coefficient of restitution `e`. The dashpot force on j is `-c v_n n`, `v_n` the normal
//! relative velocity of the centres (separating positive), with `c = 2 zeta sqrt(m* k_n)`:
//! `m*` the pair's reduced mass (a fixed or prescribed partner counts as infinitely heavy),
//! `k_n` the normal part's tangent stiffness at the overlap and `zeta` the damping ratio.
//! The force passes through both centres: no torque. It is not cut off when it would pull
//! the surfaces together near separation: the closed form of `e` assumes it is not.
//!
//! `zeta` follows from `e` by the normal part's law: for linear springs exactly,
//! `zeta = -ln e / sqrt(pi^2 + ln^2 e)`; for Hertz's spring (whose `k_n` grows as
//! `delta^(1/2)`, so that `e` does not depend on the impact speed) from the dimensionless
//! impact `x'' = -x^(3/2) - 2 zeta sqrt(3/2) x^(1/4) x'`, solved here (`hertz_ratio`).

use super::parts::DampingPart;

/// A dashpot of damping ratio `zeta` (0: none).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ViscousNormal {
    pub ratio: f64,
}

impl DampingPart for ViscousNormal {
    const NAME: &'static str = "viscous";

    #[inline(always)]
    fn ratio(&self) -> f64 {
        self.ratio
    }

    /// The mean of the two ratios (exact for equal ones).
    fn mix(&self, other: &Self) -> Self {
        Self {
            ratio: if self.ratio == other.ratio {
                self.ratio
            } else {
                0.5 * (self.ratio + other.ratio)
            },
        }
    }
}

/// The damping ratio of linear springs that gives restitution `e` (0 < e <= 1).
pub fn linear_ratio(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI * std::f64::consts::PI + l * l).sqrt()
}

/// The restitution of a Hertzian impact with damping ratio `zeta`: the dimensionless impact
/// (see the module's doc) integrated by fourth-order Runge-Kutta from contact to separation.
pub fn hertz_restitution(zeta: f64) -> f64 {
    let c = 2.0 * zeta * 1.5f64.sqrt();
    let accel = |x: f64, v: f64| {
        let x = x.max(0.0);
        -x * x.sqrt() - c * x.sqrt().sqrt() * v
    };
    // the undamped contact lasts 3.218 time units: 20000 steps resolve it to ~1e-12
    let h = 2e-4;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    for _ in 0..200_000 {
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (
            v + 0.5 * h * k1v,
            accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v),
        );
        let (k3x, k3v) = (
            v + 0.5 * h * k2v,
            accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v),
        );
        let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && vn < 0.0 {
            // separation inside the step: the speed at x = 0, linearly between the ends
            let s = x / (x - xn);
            return -(v + s * (vn - v));
        }
        (x, v) = (xn, vn);
    }
    0.0 // over-damped: the surfaces never part with speed
}

/// The damping ratio of a Hertzian contact that gives restitution `e` (0 < e <= 1), by
/// bisection on `hertz_restitution` (monotone in `zeta`) to 1e-10.
pub fn hertz_ratio(e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while hertz_restitution(hi) > e {
        hi *= 2.0;
    }
    while hi - lo > 1e-10 {
        let mid = 0.5 * (lo + hi);
        if hertz_restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The factor the dashpot takes off the critical step of a mode: central difference with
/// damping ratio zeta is stable for `dt <= 2 / omega (sqrt(1 + zeta^2) - zeta)`.
pub fn step_factor(zeta: f64) -> f64 {
    (1.0 + zeta * zeta).sqrt() - zeta
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The linear ratio reproduces the damped oscillator's restitution
    /// `exp(-zeta pi / sqrt(1 - zeta^2))`, and the Hertzian impact without damping returns
    /// its speed (energy conserved), with damping less.
    #[test]
    fn ratios_give_their_restitution() {
        for e in [0.1, 0.5, 0.9, 0.99] {
            let z = linear_ratio(e);
            let back = (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp();
            assert!((back / e - 1.0).abs() < 1e-14, "{e} {back}");
            let zh = hertz_ratio(e);
            assert!((hertz_restitution(zh) / e - 1.0).abs() < 1e-8, "{e}");
        }
        assert_eq!(linear_ratio(1.0), 0.0);
        assert!((hertz_restitution(0.0) - 1.0).abs() < 1e-9);
        assert!(hertz_restitution(0.3) < hertz_restitution(0.2));
        assert_eq!(step_factor(0.0), 1.0);
        assert!((step_factor(0.75) - 0.5).abs() < 1e-15);
    }
}
