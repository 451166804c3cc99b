//! Hertz's normal force and Mindlin's no-slip tangential stiffness for spheres
//! (docs/theory.md "Contact models"): `F_n = 4/3 E* sqrt(R* delta) delta`,
//! `k_t = 8 G* sqrt(R* delta)`, `R* = r_i r_j / (r_i + r_j)` (a wall: `r`).

use super::parts::{harmonic, NormalPart, NormalSpring, TangentialPart};

/// Hertz: `F_n = 4/3 E* a delta`, `a = sqrt(R* delta)`; energy
/// `8/15 E* sqrt(R*) delta^(5/2) = 2/5 F_n delta`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HertzNormal {
    /// `E* = E / (2 (1 - nu^2))` for two bodies of one material.
    pub e_star: f64,
    /// The overlap, relative to `R*`, whose tangent stiffness bounds the time step before
    /// contacts reach it (a Hertz spring has no stiffness at first touch).
    pub bound_overlap: f64,
}

impl HertzNormal {
    /// Spheres of Young's modulus `e` and Poisson's ratio `nu`.
    pub fn of(e: f64, nu: f64, bound_overlap: f64) -> Self {
        Self {
            e_star: e / (2.0 * (1.0 - nu * nu)),
            bound_overlap,
        }
    }
}

impl NormalPart for HertzNormal {
    const NAME: &'static str = "hertz";

    #[inline(always)]
    fn spring(&self, overlap: f64, r_star: f64) -> NormalSpring {
        let a = (r_star * overlap).sqrt();
        let fn_mag = 4.0 / 3.0 * self.e_star * a * overlap;
        NormalSpring {
            fn_mag,
            // the integral of F_n: 8/15 E* sqrt(R*) delta^(5/2) = 2/5 F_n delta
            energy: 0.4 * fn_mag * overlap,
        }
    }

    /// `dF_n/d delta = 2 E* sqrt(R* delta)`.
    #[inline(always)]
    fn stiffness(&self, overlap: f64, r_star: f64) -> f64 {
        2.0 * self.e_star * (r_star * overlap).sqrt()
    }

    /// `dF_n/d delta = 2 E* sqrt(R* delta_b)`, `delta_b = max(delta, bound_overlap R*)`.
    fn bound_stiffness(&self, overlap: f64, r_star: f64) -> f64 {
        let a = (r_star * overlap.max(self.bound_overlap * r_star)).sqrt();
        2.0 * self.e_star * a
    }

    fn damping_ratio(e: f64) -> f64 {
        super::damping::hertz_ratio(e)
    }

    /// Two elastic bodies: `1/E* = 1/E*_a + 1/E*_b` over two halves, the harmonic mean.
    fn mix(&self, other: &Self) -> Self {
        Self {
            e_star: harmonic(self.e_star, other.e_star),
            bound_overlap: self.bound_overlap.min(other.bound_overlap),
        }
    }
}

/// Mindlin (no slip): `k_t = 8 G* sqrt(R* delta)`. The spring keeps its displacement and
/// takes the stiffness of the current overlap (as LIGGGHTS' `hertz/history`); the work a
/// changing stiffness does on a loaded spring is not an elastic potential, so a sticking
/// contact's tangential energy is booked as the spring holds it, `1/2 k_t |u_t|^2`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MindlinTangential {
    /// `G* = E / (4 (2 - nu)(1 + nu))` for two bodies of one material.
    pub g_star: f64,
    /// As Hertz's: the overlap, relative to `R*`, of the time-step bound.
    pub bound_overlap: f64,
}

impl MindlinTangential {
    pub fn of(e: f64, nu: f64, bound_overlap: f64) -> Self {
        Self {
            g_star: e / (4.0 * (2.0 - nu) * (1.0 + nu)),
            bound_overlap,
        }
    }
}

impl TangentialPart for MindlinTangential {
    const NAME: &'static str = "mindlin";

    #[inline(always)]
    fn stiffness(&self, overlap: f64, r_star: f64) -> f64 {
        8.0 * self.g_star * (r_star * overlap).sqrt()
    }

    fn bound_stiffness(&self, overlap: f64, r_star: f64) -> f64 {
        let a = (r_star * overlap.max(self.bound_overlap * r_star)).sqrt();
        8.0 * self.g_star * a
    }

    /// None: the stiffness vanishes with the overlap (the spring's last energy, of order
    /// delta^(5/2) of the last overlap, stays in the ledger's residual).
    #[inline(always)]
    fn opening_stiffness(&self) -> f64 {
        0.0
    }

    fn mix(&self, other: &Self) -> Self {
        Self {
            g_star: harmonic(self.g_star, other.g_star),
            bound_overlap: self.bound_overlap.min(other.bound_overlap),
        }
    }
}
