//! The paper's linear springs, eqs. (20)-(21): `F_n = k_n delta`, `k_t` constant.

use super::parts::{harmonic, NormalPart, NormalSpring, TangentialPart};

/// `F_n = k_n delta`, energy `k_n delta^2 / 2`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearNormal {
    /// Normal stiffness k_n (2D: Pa = N/m per unit thickness; 3D: N/m).
    pub kn: f64,
}

impl NormalPart for LinearNormal {
    const NAME: &'static str = "linear";

    #[inline(always)]
    fn spring(&self, overlap: f64, _r_star: f64) -> NormalSpring {
        NormalSpring {
            fn_mag: self.kn * overlap,
            energy: 0.5 * self.kn * overlap * overlap,
        }
    }

    #[inline(always)]
    fn stiffness(&self, _overlap: f64, _r_star: f64) -> f64 {
        self.kn
    }

    fn bound_stiffness(&self, _overlap: f64, _r_star: f64) -> f64 {
        self.kn
    }

    fn damping_ratio(e: f64) -> f64 {
        super::damping::linear_ratio(e)
    }

    fn mix(&self, other: &Self) -> Self {
        Self {
            kn: harmonic(self.kn, other.kn),
        }
    }
}

/// A constant tangential stiffness k_t.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearTangential {
    pub kt: f64,
}

impl TangentialPart for LinearTangential {
    const NAME: &'static str = "linear";

    #[inline(always)]
    fn stiffness(&self, _overlap: f64, _r_star: f64) -> f64 {
        self.kt
    }

    fn bound_stiffness(&self, _overlap: f64, _r_star: f64) -> f64 {
        self.kt
    }

    #[inline(always)]
    fn opening_stiffness(&self) -> f64 {
        self.kt
    }

    fn mix(&self, other: &Self) -> Self {
        Self {
            kt: harmonic(self.kt, other.kt),
        }
    }
}
