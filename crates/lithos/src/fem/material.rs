//! Materials of the finite elements, behind one small trait.
//!
//! Stresses and strains are in Voigt order `[xx, yy, zz, yz, xz, xy]` with engineering shear
//! strains, in 2D as in 3D: a plane-strain element reports `sigma_zz`, a plane-stress one
//! `epsilon_zz`, and von Mises uses all six components.

/// Voigt vector `[xx, yy, zz, yz, xz, xy]`.
pub type Voigt = [f64; 6];

/// How a 2D element closes the third direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kinematics2D {
    /// epsilon_zz = 0 (sigma_zz = nu (sigma_xx + sigma_yy) for elasticity).
    PlaneStrain,
    /// sigma_zz = 0.
    PlaneStress,
}

/// A constitutive law. `State` is what it keeps per integration point (nothing for
/// elasticity; plastic strain and hardening for a later plasticity model).
pub trait Material: Send + Sync {
    type State: Clone + Default + Send + Sync;
    fn density(&self) -> f64;
    /// Stress at an integration point from the small strain (for a 2D element the input has
    /// epsilon_zz = 0 and no out-of-plane shears; the law fills in what its kinematics imply).
    /// Returns the stress and writes the completed strain back into `strain`.
    fn stress(&self, strain: &mut Voigt, state: &mut Self::State) -> Voigt;
    /// `stress` of `W` points at once, component-major (`fem::lanes`); a
    /// law may override it with a loop over the lanes that the compiler vectorises, doing
    /// `stress`'s operations in its order (the same bits).
    #[inline(always)]
    fn stress_lanes<const W: usize>(
        &self,
        strain: &mut [[f64; W]; 6],
        state: &mut [Self::State],
    ) -> [[f64; W]; 6] {
        let mut s = [[0.0; W]; 6];
        for (l, st) in state.iter_mut().enumerate().take(W) {
            let mut eps = [0.0; 6];
            for c in 0..6 {
                eps[c] = strain[c][l];
            }
            let sl = self.stress(&mut eps, st);
            for c in 0..6 {
                strain[c][l] = eps[c];
                s[c][l] = sl[c];
            }
        }
        s
    }
    /// Dilatational wave speed, for the critical time step.
    fn wave_speed(&self) -> f64;
}

/// Isotropic linear elasticity. Made by [`LinearElastic::new`], which computes Lamé's
/// constants once (they were two divisions at every integration point).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearElastic {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub density: f64,
    /// `None` for 3D solids.
    pub plane: Option<Kinematics2D>,
    lambda: f64,
    mu: f64,
    /// Plane stress: `epsilon_zz / (epsilon_xx + epsilon_yy) = -lambda / (lambda + 2 mu)`.
    zz_ratio: f64,
}

impl LinearElastic {
    pub fn new(
        youngs_modulus: f64,
        poisson_ratio: f64,
        density: f64,
        plane: Option<Kinematics2D>,
    ) -> Self {
        let (e, nu) = (youngs_modulus, poisson_ratio);
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let mu = e / (2.0 * (1.0 + nu));
        Self {
            youngs_modulus,
            poisson_ratio,
            density,
            plane,
            lambda,
            mu,
            zz_ratio: -lambda / (lambda + 2.0 * mu),
        }
    }

    pub fn lame(&self) -> (f64, f64) {
        (self.lambda, self.mu)
    }
}

impl Material for LinearElastic {
    type State = ();
    fn density(&self) -> f64 {
        self.density
    }
    fn stress(&self, eps: &mut Voigt, _state: &mut ()) -> Voigt {
        let (lambda, mu) = (self.lambda, self.mu);
        if self.plane == Some(Kinematics2D::PlaneStress) {
            // sigma_zz = 0: epsilon_zz = -lambda/(lambda + 2 mu) (eps_xx + eps_yy)
            eps[2] = self.zz_ratio * (eps[0] + eps[1]);
        }
        let tr = eps[0] + eps[1] + eps[2];
        let mut s = [0.0; 6];
        for k in 0..3 {
            s[k] = lambda * tr + 2.0 * mu * eps[k];
            s[k + 3] = mu * eps[k + 3];
        }
        if self.plane == Some(Kinematics2D::PlaneStress) {
            s[2] = 0.0; // exactly, not to round-off
        }
        s
    }
    /// `stress` lane by lane: the same operations in the same order.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // one index over the components' lanes
    fn stress_lanes<const W: usize>(
        &self,
        eps: &mut [[f64; W]; 6],
        _state: &mut [()],
    ) -> [[f64; W]; 6] {
        let (lambda, mu) = (self.lambda, self.mu);
        let stress_free_zz = self.plane == Some(Kinematics2D::PlaneStress);
        if stress_free_zz {
            for l in 0..W {
                eps[2][l] = self.zz_ratio * (eps[0][l] + eps[1][l]);
            }
        }
        let mut s = [[0.0; W]; 6];
        for l in 0..W {
            let tr = eps[0][l] + eps[1][l] + eps[2][l];
            for k in 0..3 {
                s[k][l] = lambda * tr + 2.0 * mu * eps[k][l];
                s[k + 3][l] = mu * eps[k + 3][l];
            }
            if stress_free_zz {
                s[2][l] = 0.0;
            }
        }
        s
    }
    fn wave_speed(&self) -> f64 {
        let (e, nu, rho) = (self.youngs_modulus, self.poisson_ratio, self.density);
        match self.plane {
            Some(Kinematics2D::PlaneStress) => (e / (rho * (1.0 - nu * nu))).sqrt(),
            _ => (e * (1.0 - nu) / (rho * (1.0 + nu) * (1.0 - 2.0 * nu))).sqrt(),
        }
    }
}

/// Von Mises equivalent stress of a Voigt stress.
pub fn von_mises(s: &Voigt) -> f64 {
    let d = (s[0] - s[1]).powi(2) + (s[1] - s[2]).powi(2) + (s[2] - s[0]).powi(2);
    (0.5 * d + 3.0 * (s[3] * s[3] + s[4] * s[4] + s[5] * s[5])).sqrt()
}
