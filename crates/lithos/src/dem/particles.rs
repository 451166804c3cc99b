//! The particle store: one array per quantity (structure of arrays), eqs. (1)-(9).
//!
//! A particle is addressed by its local index (its slot in these arrays, which a later
//! reordering or domain split may change) and carries a global id `gid` that never changes.

use crate::math::{Dim, Vector};

/// How a particle moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Motion {
    /// Integrated by eqs. (10)-(15).
    Free,
    /// Held in place; not integrated. Pairs of two fixed particles are never computed.
    Fixed,
    /// Translational and angular velocity prescribed (`presc_v`, `presc_w`, ramped).
    Prescribed,
    /// Translation constrained from outside the discrete elements: position and velocity
    /// assigned each step by the constraint (the coupling's interpolation of the nodes, eqs.
    /// 70-74); rotation integrated (eq. 86 3).
    Constrained,
    /// As `Constrained`, the rotation assigned by the constraint too.
    ConstrainedAll,
}

impl Motion {
    /// Moved by a constraint from outside (`Constrained`, `ConstrainedAll`).
    pub fn is_constrained(self) -> bool {
        matches!(self, Motion::Constrained | Motion::ConstrainedAll)
    }
}

/// The particle store and everything that must visit each of its per-particle arrays
/// (`Default`, `permute`, the field list), from one declaration: a field added to the list
/// below cannot be forgotten by the renumbering (and later by checkpoints and migration).
macro_rules! particle_store {
    ($($(#[$doc:meta])* $name:ident: $ty:ty,)*) => {
        #[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
        #[serde(bound = "")]
        pub struct Particles<D: Dim> {
            $($(#[$doc])* pub $name: Vec<$ty>,)*
        }

        impl<D: Dim> Default for Particles<D> {
            fn default() -> Self {
                Self { $($name: vec![],)* }
            }
        }

        impl<D: Dim> Particles<D> {
            /// The names of the per-particle arrays, in declaration order.
            pub const FIELDS: &'static [&'static str] = &[$(stringify!($name)),*];

            /// The length of every per-particle array, in `FIELDS` order.
            pub fn field_lengths(&self) -> Vec<usize> {
                vec![$(self.$name.len()),*]
            }

            /// Appends particle `k` of `o`, every array's entry (a split run's copies).
            pub fn push_from(&mut self, o: &Self, k: usize) {
                $(self.$name.push(o.$name[k].clone());)*
            }

            /// Reorders every per-particle array: new slot `k` takes old slot `order[k]`.
            pub fn permute(&mut self, order: &[usize]) {
                $(crate::math::permute(&mut self.$name, order);)*
            }
        }
    };
}

particle_store! {
    gid: u64,
    /// The particle's index in the run's order (set by `World::initialize`: the order of
    /// the cells), which one process holding every particle gives its local index: it
    /// decides the particle's chunk (`slot / CHUNK`) and the order of its pairs.
    slot: u32,
    /// Position x^n.
    x: D::V,
    /// Reference (undisplaced) position, for displacement output.
    x_ref: D::V,
    /// Half-step velocity: v^(n-1/2) before the velocity update of a step, v^(n+1/2) after.
    v: D::V,
    /// Half-step angular velocity, like `v`.
    w: D::A,
    /// Orientation, tracked in total (needed by the bond's total shear displacement).
    rot: D::R,
    /// Resultant contact force F^cont at x^n.
    f: D::V,
    /// Resultant contact torque T^cont at x^n.
    t: D::A,
    radius: f64,
    mass: f64,
    inertia: f64,
    inv_mass: f64,
    inv_inertia: f64,
    motion: Motion,
    /// Prescribed (target) velocity and angular velocity of `Motion::Prescribed` particles.
    presc_v: D::V,
    presc_w: D::A,
    /// Smooth start-up time of the prescribed motion (0: immediate).
    presc_ramp: f64,
    /// Velocity components a free particle is held at zero in (bit k: component k), a
    /// roller: the component's reaction does no work.
    held: u8,
    /// The particle's species: its row of the contact table (`dem::species`).
    species: u8,
}

impl<D: Dim> Particles<D> {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Adds a particle at rest; returns its local index.
    pub fn push(&mut self, x: D::V, radius: f64, density: f64, sphere_2d: bool) -> usize {
        let (m, j) = D::mass_inertia(density, radius, sphere_2d);
        let k = self.len();
        self.gid.push(k as u64);
        self.slot.push(k as u32);
        self.x.push(x);
        self.x_ref.push(x);
        self.v.push(D::V::zero());
        self.w.push(D::A::zero());
        self.rot.push(D::rot_identity());
        self.f.push(D::V::zero());
        self.t.push(D::A::zero());
        self.radius.push(radius);
        self.mass.push(m);
        self.inertia.push(j);
        self.inv_mass.push(1.0 / m);
        self.inv_inertia.push(1.0 / j);
        self.motion.push(Motion::Free);
        self.presc_v.push(D::V::zero());
        self.presc_w.push(D::A::zero());
        self.presc_ramp.push(0.0);
        self.held.push(0);
        self.species.push(0);
        k
    }

    pub fn is_free(&self, k: usize) -> bool {
        self.motion[k] == Motion::Free
    }

    /// Keeps the particles with `keep[k]`, in order (global ids unchanged).
    pub fn retain(&mut self, keep: &[bool]) {
        let order: Vec<usize> = (0..self.len()).filter(|&k| keep[k]).collect();
        self.permute(&order);
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    /// The smallest radius (infinite without particles).
    pub fn min_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    /// Local indices in increasing global id: the order particles were made in, whatever
    /// reordering happened since (files are written, and copies made, in this order).
    pub fn in_id_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&k| self.gid[k]);
        order
    }
}

/// `v` with the components of the `held` mask set to zero.
#[inline(always)]
pub fn release_held<D: Dim>(v: D::V, held: u8) -> D::V {
    if held == 0 {
        return v;
    }
    let mut a = v.to3();
    for (k, c) in a.iter_mut().enumerate() {
        if held & (1 << k) != 0 {
            *c = 0.0;
        }
    }
    D::v_from(&a[..D::D])
}

/// Smooth ramp from 0 to 1 over `ramp` seconds: (1 - cos(pi t / ramp)) / 2.
pub fn ramp_factor(t: f64, ramp: f64) -> f64 {
    if ramp <= 0.0 || t >= ramp {
        1.0
    } else if t <= 0.0 {
        0.0
    } else {
        0.5 * (1.0 - (std::f64::consts::PI * t / ramp).cos())
    }
}

#[cfg(test)]
mod store_tests {
    use super::*;
    use crate::math::{D2, D3};

    /// `push` fills every per-particle array (a field added to the store but not to `push`
    /// fails here), and `permute` moves them all together.
    fn push_and_permute<D: Dim>() {
        let mut p = Particles::<D>::default();
        for k in 0..3 {
            p.push(
                D::v_from(&[k as f64, 0.0, 0.0][..D::D]),
                1.0 + k as f64,
                2500.0,
                false,
            );
        }
        assert_eq!(p.field_lengths().len(), Particles::<D>::FIELDS.len());
        assert!(
            p.field_lengths().iter().all(|&n| n == 3),
            "{:?}",
            p.field_lengths()
        );
        p.permute(&[2, 0, 1]);
        assert!(p.field_lengths().iter().all(|&n| n == 3));
        assert_eq!(p.gid, vec![2, 0, 1]);
        assert_eq!(p.radius, vec![3.0, 1.0, 2.0]);
        assert_eq!(p.x[0], D::v_from(&[2.0, 0.0, 0.0][..D::D]));
        assert!(p.mass[0] > p.mass[2] && p.mass[2] > p.mass[1]);
    }

    #[test]
    fn every_field_is_pushed_and_permuted() {
        push_and_permute::<D2>();
        push_and_permute::<D3>();
        assert_eq!(Particles::<D2>::FIELDS.len(), 20);
    }
}
