//! The particle store: one array per quantity (structure of arrays), eqs. (1)-(9).
//!
//! A particle is addressed by its local index (its slot in these arrays, which a later
//! reordering or domain split may change) and carries a global id `gid` that never changes.

use crate::math::{Dim, Vector};

/// How a particle moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Motion {
    /// Integrated by eqs. (10)-(15).
    Free,
    /// Held in place; not integrated. Pairs of two fixed particles are never computed.
    Fixed,
    /// Translational and angular velocity prescribed (`presc_v`, `presc_w`, ramped).
    Prescribed,
    /// Constrained to the finite element interpolation (coupling, eqs. 70-74): position and
    /// velocity assigned from the nodes; rotation integrated (eq. 86 3).
    Coupled,
    /// As `Coupled`, with the rotation slaved to the finite element rotation too.
    CoupledSlaved,
}

impl Motion {
    pub fn is_coupled(self) -> bool {
        matches!(self, Motion::Coupled | Motion::CoupledSlaved)
    }
}

#[derive(Clone, Debug)]
pub struct Particles<D: Dim> {
    pub gid: Vec<u64>,
    /// Position x^n.
    pub x: Vec<D::V>,
    /// Reference (undisplaced) position, for displacement output.
    pub x_ref: Vec<D::V>,
    /// Half-step velocity: v^(n-1/2) before the velocity update of a step, v^(n+1/2) after.
    pub v: Vec<D::V>,
    /// Half-step angular velocity, like `v`.
    pub w: Vec<D::A>,
    /// Orientation, tracked in total (needed by the bond's total shear displacement).
    pub rot: Vec<D::R>,
    /// Resultant contact force F^cont at x^n.
    pub f: Vec<D::V>,
    /// Resultant contact torque T^cont at x^n.
    pub t: Vec<D::A>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    pub inv_mass: Vec<f64>,
    pub inv_inertia: Vec<f64>,
    pub motion: Vec<Motion>,
    /// Prescribed (target) velocity and angular velocity of `Motion::Prescribed` particles.
    pub presc_v: Vec<D::V>,
    pub presc_w: Vec<D::A>,
    /// Smooth start-up time of the prescribed motion (0: immediate).
    pub presc_ramp: Vec<f64>,
    /// Velocity components a free particle is held at zero in (bit k: component k), a
    /// roller: the component's reaction does no work.
    pub held: Vec<u8>,
}

impl<D: Dim> Default for Particles<D> {
    fn default() -> Self {
        Self {
            gid: vec![],
            x: vec![],
            x_ref: vec![],
            v: vec![],
            w: vec![],
            rot: vec![],
            f: vec![],
            t: vec![],
            radius: vec![],
            mass: vec![],
            inertia: vec![],
            inv_mass: vec![],
            inv_inertia: vec![],
            motion: vec![],
            presc_v: vec![],
            presc_w: vec![],
            presc_ramp: vec![],
            held: vec![],
        }
    }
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
        k
    }

    pub fn is_free(&self, k: usize) -> bool {
        self.motion[k] == Motion::Free
    }

    /// Reorders every per-particle array: new slot `k` takes old slot `order[k]`.
    pub fn permute(&mut self, order: &[usize]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            let old = std::mem::take(v);
            v.extend(order.iter().map(|&k| old[k]));
        }
        apply(&mut self.gid, order);
        apply(&mut self.x, order);
        apply(&mut self.x_ref, order);
        apply(&mut self.v, order);
        apply(&mut self.w, order);
        apply(&mut self.rot, order);
        apply(&mut self.f, order);
        apply(&mut self.t, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inertia, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.motion, order);
        apply(&mut self.presc_v, order);
        apply(&mut self.presc_w, order);
        apply(&mut self.presc_ramp, order);
        apply(&mut self.held, order);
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
