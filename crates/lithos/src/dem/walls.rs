//! Rigid walls: lines in 2D, planes in 3D, with prescribed velocity, their own contact law,
//! and a reaction-force history; or curved jaws (circular arcs in 2D, cylinders in 3D), the
//! loading jaws of the Brazilian test.

use super::contact::{contact_at_rest, frictional_contact, opening_dissipation, ContactLaw};
use super::particles::{ramp_factor, Particles};
use crate::math::{Dim, Vector};
use crate::reduce::ExactSums;

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct Wall<D: Dim> {
    pub name: String,
    /// A point of the wall at the current time.
    pub point: D::V,
    /// Unit normal pointing into the particles' side.
    pub normal: D::V,
    /// Target velocity, reached after a smooth ramp of `ramp` seconds.
    pub velocity: D::V,
    pub ramp: f64,
    /// When the smooth start begins, s (0: at the start of the run).
    pub ramp_start: f64,
    pub law: ContactLaw,
    /// Particles near the wall (local indices, increasing) and their tangential springs.
    pub contacts: Vec<u32>,
    pub shear: Vec<D::V>,
    /// Total force the wall exerts on the particles at the last evaluation.
    pub force_on_particles: D::V,
    /// Displacement since the start.
    pub displacement: D::V,
    /// A curved jaw instead of a flat wall.
    pub jaw: Option<Jaw>,
}

/// A curved jaw (the ISRM Brazilian jaw): the circular arc (2D) or cylinder (3D, its axis
/// along coordinate `axis`) of radius `radius`, concave toward the particles, touching the
/// flat wall's plane at `point`, its centre of curvature at `point + normal radius`; it holds
/// the particles within `half_angle` of the normal seen from that centre.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Jaw {
    pub radius: f64,
    pub half_angle: f64,
    pub axis: Option<usize>,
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
            ramp_start: 0.0,
            law,
            contacts: vec![],
            shear: vec![],
            force_on_particles: D::V::zero(),
            displacement: D::V::zero(),
            jaw: None,
        }
    }

    /// Wall velocity at time `t`.
    pub fn velocity_at(&self, t: f64) -> D::V {
        self.velocity * ramp_factor(t - self.ramp_start, self.ramp)
    }

    /// Signed distance of a point from the wall.
    #[inline(always)]
    pub fn distance(&self, x: D::V) -> f64 {
        self.gap_normal(x).0
    }

    /// Signed distance of a point from the wall's surface and the surface's unit normal there,
    /// pointing into the particles' side. A jaw's normal points from the point toward the
    /// centre of curvature; beyond the jaw's arc the distance is infinite (no contact).
    #[inline(always)]
    pub fn gap_normal(&self, x: D::V) -> (f64, D::V) {
        surface::<D>(self.point, self.normal, self.jaw.as_ref(), x)
    }

    /// Renumbers the particles (`new_of[old]`), keeping the contacts in increasing order.
    pub fn renumber(&mut self, new_of: &[usize]) {
        renumber_contacts::<D>(&mut self.contacts, &mut self.shear, new_of);
    }

    /// The listed particles in overlap with the wall.
    pub fn contacts_in_overlap<'a>(
        &'a self,
        p: &'a Particles<D>,
    ) -> impl Iterator<Item = usize> + 'a {
        (self.contacts.iter())
            .map(|&c| c as usize)
            .filter(|&c| p.radius[c] > self.distance(p.x[c]))
    }

    /// Keeps the contacts of the particles that map (`new_of[k] != u32::MAX`; the map keeps
    /// the order), renumbered, with their springs: a split run's share of them.
    pub fn keep_mapped(&mut self, new_of: &[u32]) {
        keep_mapped_contacts::<D>(&mut self.contacts, &mut self.shear, new_of);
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
            let (dist, n) = self.gap_normal(x[k]);
            let overlap = radius[k] - dist;
            if overlap > 0.0 {
                let (f, _) = contact_at_rest::<D>(&self.law, n, overlap, radius[k], sh);
                visit(k, f, contact_lever(n, radius[k], overlap));
            }
        }
    }

    /// Lists the particles within `radius + skin` of the wall that pass `held` (a split run's
    /// own particles, not its ghosts), keeping surviving histories.
    pub fn rebuild(&mut self, p: &Particles<D>, skin: f64, held: impl Fn(usize) -> bool) {
        let near = (0..p.len()).filter(|&k| {
            p.motion[k] != super::particles::Motion::Fixed
                && held(k)
                && self.distance(p.x[k]) < p.radius[k] + skin
        });
        let near: Vec<u32> = near.map(|k| k as u32).collect();
        keep_springs::<D>(&mut self.contacts, &mut self.shear, &near);
    }

    /// Adds the wall's contact forces at x^n to `f`, `t` (in contact order) and returns the
    /// exact sums of its force on the particles and its energies, which `finish` takes (a
    /// split run merges them over the ranks between). `v_wall` is the wall's velocity at
    /// t^(n-1/2), like the particles' `v`.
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
    ) -> ExactSums<5> {
        // the total force and the energies summed exactly (`reduce::ExactSum`): the same bits
        // whichever process holds which contacts (a servo feeds the force back)
        let mut sums = ExactSums::<5>::default();
        let (point, normal, jaw) = (self.point, self.normal, self.jaw);
        for (c, sh) in self.contacts.iter().zip(self.shear.iter_mut()) {
            let k = *c as usize;
            let (dist, n) = surface::<D>(point, normal, jaw.as_ref(), x[k]);
            let overlap = radius[k] - dist;
            let v_rel = |lever: D::V| v[k] + D::ang_cross(w[k], lever) - v_wall;
            let lever = contact_lever(n, radius[k], overlap);
            if overlap <= 0.0 {
                // a contact that opened this step (most candidates have no spring left)
                if *sh != D::V::zero() {
                    let d = opening_dissipation::<D>(&self.law, n, *sh, v_rel(lever), dt);
                    sums.add([0.0, 0.0, 0.0, 0.0, d]);
                    *sh = D::V::zero();
                }
                continue;
            }
            let v_rel = v_rel(lever);
            let twist = 0.5 * D::ang_along(w[k], n);
            let r = frictional_contact::<D>(&self.law, n, overlap, radius[k], v_rel, twist, dt, sh);
            f[k] += r.f;
            t[k] += D::cross(lever, r.f);
            let [fx, fy, fz] = r.f.to3();
            sums.add([fx, fy, fz, r.energy, r.dissipated]);
        }
        sums
    }

    /// The force on the particles and the energies from the sums of `compute_forces`.
    pub fn finish(&mut self, sums: &ExactSums<5>) -> WallEnergy {
        let v = sums.values();
        self.force_on_particles = D::v_from(&v[..D::D]);
        WallEnergy {
            elastic: v[3],
            friction_dissipated: v[4],
        }
    }
}

/// Replaces a rigid body's contact list by `found` (increasing), each listed particle keeping
/// the tangential spring it had, a new one starting from none (walls and tools).
pub(crate) fn keep_springs<D: Dim>(contacts: &mut Vec<u32>, shear: &mut Vec<D::V>, found: &[u32]) {
    let old_c = std::mem::take(contacts);
    let old_s = std::mem::take(shear);
    let mut o = 0;
    for &k in found {
        while o < old_c.len() && old_c[o] < k {
            o += 1;
        }
        let sh = if o < old_c.len() && old_c[o] == k {
            old_s[o]
        } else {
            D::V::zero()
        };
        contacts.push(k);
        shear.push(sh);
    }
}

/// Keeps the contacts of a rigid body (walls and tools) whose particles map
/// (`new_of[k] != u32::MAX`, a map that keeps the order), renumbered, with their springs.
pub(crate) fn keep_mapped_contacts<D: Dim>(
    contacts: &mut Vec<u32>,
    shear: &mut Vec<D::V>,
    new_of: &[u32],
) {
    let mut w = 0;
    for k in 0..contacts.len() {
        let c = new_of[contacts[k] as usize];
        if c != u32::MAX {
            (contacts[w], shear[w]) = (c, shear[k]);
            w += 1;
        }
    }
    contacts.truncate(w);
    shear.truncate(w);
}

/// Renumbers a rigid body's contact list (`new_of[old]`) with its springs, kept in
/// increasing order (walls and tools).
pub(crate) fn renumber_contacts<D: Dim>(
    contacts: &mut Vec<u32>,
    shear: &mut Vec<D::V>,
    new_of: &[usize],
) {
    let mut rows: Vec<(u32, D::V)> = contacts
        .iter()
        .zip(shear.iter())
        .map(|(&c, &s)| (new_of[c as usize] as u32, s))
        .collect();
    rows.sort_unstable_by_key(|r| r.0);
    *contacts = rows.iter().map(|r| r.0).collect();
    *shear = rows.iter().map(|r| r.1).collect();
}

/// Distance and normal of `Wall::gap_normal`.
#[inline(always)]
fn surface<D: Dim>(point: D::V, normal: D::V, jaw: Option<&Jaw>, x: D::V) -> (f64, D::V) {
    let Some(jaw) = jaw else {
        return ((x - point).dot(normal), normal);
    };
    let mut d = (point + normal * jaw.radius - x).to3();
    if let Some(a) = jaw.axis {
        d[a] = 0.0;
    }
    let d = D::v_from(&d[..D::D]);
    let len = d.norm();
    if len == 0.0 || d.dot(normal) < len * jaw.half_angle.cos() {
        return (f64::INFINITY, normal);
    }
    (jaw.radius - len, d * (1.0 / len))
}

/// From a particle's centre to its contact point with a wall of normal `n`: midway through
/// the overlap, on the line through the centre.
#[inline(always)]
fn contact_lever<V: Vector>(n: V, radius: f64, overlap: f64) -> V {
    n * (-(radius - 0.5 * overlap))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};

    /// A jaw of radius 3 touching y = 1 from above (normal -y): a point on its arc is at
    /// distance 0 with the normal toward the centre (0, -2); beyond the half angle, no contact.
    #[test]
    fn jaw_distance_and_normal() {
        let law = ContactLaw::linear(1.0, 0.0, 0.0);
        let mut w = Wall::<D2>::new(
            "jaw",
            D2::v_from(&[0.0, 1.0]),
            D2::v_from(&[0.0, -1.0]),
            law,
        );
        w.jaw = Some(Jaw {
            radius: 3.0,
            half_angle: 0.5,
            axis: None,
        });
        let a: f64 = 0.3;
        let on_arc = D2::v_from(&[3.0 * a.sin(), -2.0 + 3.0 * a.cos()]);
        let (g, n) = w.gap_normal(on_arc);
        assert!(g.abs() < 1e-12, "{g}");
        assert!((n - D2::v_from(&[-a.sin(), -a.cos()])).norm() < 1e-12);
        // 0.5 inside the arc along the normal
        let (g, _) = w.gap_normal(D2::v_from(&[0.0, 0.5]));
        assert!((g - 0.5).abs() < 1e-12);
        let beyond = D2::v_from(&[3.0 * 0.6f64.sin(), -2.0 + 3.0 * 0.6f64.cos()]);
        assert_eq!(w.gap_normal(beyond).0, f64::INFINITY);
        // 3D: a cylinder along y; the y coordinate does not matter
        let mut w3 = Wall::<D3>::new(
            "jaw",
            D3::v_from(&[0.0, 0.0, 1.0]),
            D3::v_from(&[0.0, 0.0, -1.0]),
            law,
        );
        w3.jaw = Some(Jaw {
            radius: 3.0,
            half_angle: 0.5,
            axis: Some(1),
        });
        let p = D3::v_from(&[3.0 * a.sin(), 7.0, -2.0 + 3.0 * a.cos()]);
        let (g, n) = w3.gap_normal(p);
        assert!(g.abs() < 1e-12 && (n - D3::v_from(&[-a.sin(), 0.0, -a.cos()])).norm() < 1e-12);
    }
}
