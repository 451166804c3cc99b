//! Rigid walls: lines in 2D, planes in 3D, with prescribed velocity, their own contact law,
//! and a reaction-force history.

use super::contact::{frictional_contact, ContactLaw};
use super::particles::{ramp_factor, Particles};
use crate::math::{Dim, Vector};

#[derive(Clone, Debug)]
pub struct Wall<D: Dim> {
    pub name: String,
    /// A point of the wall at the current time.
    pub point: D::V,
    /// Unit normal pointing into the particles' side.
    pub normal: D::V,
    /// Target velocity, reached after a smooth ramp of `ramp` seconds.
    pub velocity: D::V,
    pub ramp: f64,
    pub law: ContactLaw,
    /// Particles near the wall (local indices, increasing) and their tangential springs.
    pub contacts: Vec<u32>,
    pub shear: Vec<D::V>,
    /// Total force the wall exerts on the particles at the last evaluation.
    pub force_on_particles: D::V,
    /// Displacement since the start.
    pub displacement: D::V,
}

/// What one wall's contacts contributed in a step.
#[derive(Clone, Copy, Debug, Default)]
pub struct WallEnergy {
    pub elastic: f64,
    pub friction_dissipated: f64,
}

impl<D: Dim> Wall<D> {
    pub fn new(name: &str, point: D::V, normal: D::V, law: ContactLaw) -> Self {
        Self {
            name: name.to_string(),
            point,
            normal: normal * (1.0 / normal.norm()),
            velocity: D::V::zero(),
            ramp: 0.0,
            law,
            contacts: vec![],
            shear: vec![],
            force_on_particles: D::V::zero(),
            displacement: D::V::zero(),
        }
    }

    /// Wall velocity at time `t`.
    pub fn velocity_at(&self, t: f64) -> D::V {
        self.velocity * ramp_factor(t, self.ramp)
    }

    /// Signed distance of a point from the wall.
    #[inline(always)]
    pub fn distance(&self, x: D::V) -> f64 {
        (x - self.point).dot(self.normal)
    }

    /// Renumbers the particles (`new_of[old]`), keeping the contacts in increasing order.
    pub fn renumber(&mut self, new_of: &[usize]) {
        let mut rows: Vec<(u32, D::V)> = self
            .contacts
            .iter()
            .zip(&self.shear)
            .map(|(&c, &s)| (new_of[c as usize] as u32, s))
            .collect();
        rows.sort_unstable_by_key(|r| r.0);
        self.contacts = rows.iter().map(|r| r.0).collect();
        self.shear = rows.iter().map(|r| r.1).collect();
    }

    /// Calls `visit(particle, force on it, lever)` for every contact in overlap, its force
    /// as at rest (normal spring and the stored tangential spring), `lever` from the
    /// particle's centre to the contact point.
    pub fn for_each_force_at_rest(
        &self,
        x: &[D::V],
        radius: &[f64],
        mut visit: impl FnMut(usize, D::V, D::V),
    ) {
        for (&c, &sh) in self.contacts.iter().zip(&self.shear) {
            let k = c as usize;
            let overlap = radius[k] - self.distance(x[k]);
            if overlap > 0.0 {
                let f = self.normal * (self.law.kn * overlap) - sh * self.law.kt;
                visit(k, f, contact_lever(self.normal, radius[k], overlap));
            }
        }
    }

    /// Lists the particles within `radius + skin` of the wall, keeping surviving histories.
    pub fn rebuild(&mut self, p: &Particles<D>, skin: f64) {
        let old_c = std::mem::take(&mut self.contacts);
        let old_s = std::mem::take(&mut self.shear);
        let mut o = 0;
        for k in 0..p.len() {
            if p.motion[k] == super::particles::Motion::Fixed {
                continue;
            }
            if self.distance(p.x[k]) < p.radius[k] + skin {
                while o < old_c.len() && (old_c[o] as usize) < k {
                    o += 1;
                }
                let sh = if o < old_c.len() && old_c[o] as usize == k {
                    old_s[o]
                } else {
                    D::V::zero()
                };
                self.contacts.push(k as u32);
                self.shear.push(sh);
            }
        }
    }

    /// Adds the wall's contact forces at x^n to `f`, `t` (in contact order) and returns its
    /// energies. `v_wall` is the wall's velocity at t^(n-1/2), like the particles' `v`.
    #[allow(clippy::too_many_arguments)]
    pub fn compute_forces(
        &mut self,
        x: &[D::V],
        v: &[D::V],
        w: &[D::A],
        radius: &[f64],
        v_wall: D::V,
        dt: f64,
        f: &mut [D::V],
        t: &mut [D::A],
    ) -> WallEnergy {
        let mut e = WallEnergy::default();
        let mut total = D::V::zero();
        let (n, point) = (self.normal, self.point);
        for (c, sh) in self.contacts.iter().zip(self.shear.iter_mut()) {
            let k = *c as usize;
            let dist = (x[k] - point).dot(n);
            let overlap = radius[k] - dist;
            if overlap <= 0.0 {
                *sh = D::V::zero();
                continue;
            }
            let lever = contact_lever(n, radius[k], overlap);
            let v_rel = v[k] + D::ang_cross(w[k], lever) - v_wall;
            let twist = 0.5 * D::ang_along(w[k], n);
            let r = frictional_contact::<D>(&self.law, n, overlap, v_rel, twist, dt, sh);
            f[k] += r.f;
            t[k] += D::cross(lever, r.f);
            total += r.f;
            e.elastic += r.energy;
            e.friction_dissipated += r.dissipated;
        }
        self.force_on_particles = total;
        e
    }
}

/// From a particle's centre to its contact point with a wall of normal `n`: midway through
/// the overlap, on the line through the centre.
#[inline(always)]
fn contact_lever<V: Vector>(n: V, radius: f64, overlap: f64) -> V {
    n * (-(radius - 0.5 * overlap))
}
