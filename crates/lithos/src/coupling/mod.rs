//! DEM/FEM coupling in an overlap zone, Sec. 5 of the paper (after Xiao and Belytschko).
//!
//! The virtual work is blended, eq. (62): finite element integrals carry alpha at their
//! integration points (eqs. 77-79, `Solid::ip_weight`), particle pairs carry 1 - alpha at
//! their contact point (per contact: action and reaction stay equal; the paper's eq. 80
//! weights per particle, available as an option). Particles whose centres lie in the overlap
//! (eq. 70) follow the finite element interpolation at their reference position (eqs.
//! 71-74), imposed by Lagrange multipliers in the condensed form of eq. (86): they are
//! eliminated, their weighted masses lumped into the nodes (the row sum of N^T M_DC N) and
//! their forces passed to the nodes as N^T F_DC. Their positions and velocities are then
//! assigned from the nodes, never integrated, so the constraint cannot drift. Their rotations
//! stay free (eq. 86 3) with weighted inertia, except where the weight is so small that they
//! are slaved to the finite element rotation.
//!
//! docs/theory.md ("Coupling") gives the equations as implemented and the choices made where
//! the paper is silent.

pub mod geometry;
pub mod reflection;

use crate::dem::particles::{Motion, Particles};
use crate::fem::FeBody;
use crate::math::{Dim, Vector};
use geometry::{Blend, Locator, ParticleRegion, P3};
use rayon::prelude::*;

/// Why the particles and the mesh cannot be coupled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CouplingError {
    #[error("coupling needs a finite element subdomain ([fem])")]
    NoMesh,
    #[error("the coupling must be set up before the world is initialized")]
    AfterInitialize,
    #[error("the particle region is {region}D, the mesh is {mesh}D")]
    Dimension { region: usize, mesh: usize },
    #[error(
        "the mesh and the particle region have no overlap zone: {mesh_facets} of the mesh's \
         boundary facets lie inside the particle region, {region_facets} of the region's \
         boundary facets inside the mesh (both must be some, eqs. 64-65), and no mesh facet \
         lies on the region's boundary (a tie)"
    )]
    NoOverlap {
        mesh_facets: usize,
        region_facets: usize,
    },
    #[error("particle {id} at {x:?} lies outside the particle region of the coupling")]
    OutsideRegion { id: u64, x: [f64; 3] },
    #[error(transparent)]
    Mesh(#[from] crate::fem::mesh::MeshError),
    #[error(
        "no particle centre lies in the overlap zone: nothing couples the particles to the \
         mesh (eq. 70)"
    )]
    NothingCoupled,
}

/// How particle forces are weighted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForceWeighting {
    /// Every bond or contact by 1 - alpha at its contact point (action = reaction).
    PerContact,
    /// The resultant on each constrained particle by 1 - alpha at its centre, eq. (80).
    PerParticle,
}

/// How particle masses and inertias are weighted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MassWeighting {
    /// 1 - abar, abar the finite element share of the mass at the particle (the nodal
    /// alpha-weighted mass over the particle mass the node carries, interpolated): the
    /// particle and finite element masses add up to the full mass (exactly on a matched mesh).
    Complement,
    /// 1 - alpha at the centre, eqs. (81)-(82).
    Local,
}

/// How the kinematic constraints (eq. 74) are imposed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Lagrange multipliers, condensed (eq. 86): constrained particles eliminated.
    Lagrange,
    /// Penalty springs between each constrained particle and its finite element point
    /// (eq. 89), of stiffness `stiffness` or `factor omega_Dmax^2 m_red`.
    Penalty { factor: f64, stiffness: Option<f64> },
}

impl Method {
    pub fn name(&self) -> &'static str {
        match self {
            Method::Lagrange => "lagrange",
            Method::Penalty { .. } => "penalty",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CouplingOptions {
    pub method: Method,
    pub force_weighting: ForceWeighting,
    pub mass_weighting: MassWeighting,
    /// Constrained particles whose mass weight is below this have their rotation slaved to
    /// the finite element rotation (their inertia would be too small to integrate).
    pub slave_threshold: f64,
    /// Nodal masses are kept at least this fraction of their unweighted value.
    pub mass_floor: f64,
}

impl Default for CouplingOptions {
    fn default() -> Self {
        Self {
            method: Method::Lagrange,
            force_weighting: ForceWeighting::PerContact,
            mass_weighting: MassWeighting::Complement,
            slave_threshold: 1e-3,
            mass_floor: 1e-3,
        }
    }
}

/// The coupling of a world's particles with its finite element body.
pub struct Coupling<D: Dim> {
    pub options: CouplingOptions,
    pub blend: Blend,
    pub locator: Locator,
    /// Constrained particles D_D-F (eq. 70), local indices.
    pub particle: Vec<u32>,
    /// Their element's nodes and shape values at the reference position, `npe` each.
    pub nodes: Vec<u32>,
    pub shape: Vec<f64>,
    /// Shape-function gradients there (for the slaved rotation).
    pub grad: Vec<[f64; 3]>,
    pub npe: usize,
    pub x_ref: Vec<D::V>,
    /// alpha at the reference position.
    pub alpha: Vec<f64>,
    /// Weight of the particle's mass and inertia.
    pub mass_weight: Vec<f64>,
    /// Weight of the resultant force (1 with per-contact weighting).
    pub force_weight: Vec<f64>,
    /// 1 - alpha at each bond's reference contact point (indexed like `World::bonds`).
    pub bond_weight: Vec<f64>,
    /// Coupling forces, the Lagrange multipliers lambda = F_DC - M_DC a_DC, per constrained
    /// particle (at the last step).
    pub lambda: Vec<D::V>,
    /// Penalty stiffness of each constrained particle's spring (0: eliminated, as with
    /// Lagrange multipliers; with the penalty method those whose mass weight is below the
    /// slave threshold).
    pub penalty: Vec<f64>,
    /// Energy of the penalty springs at the last exchange.
    pub spring_energy: f64,
    /// What the set-up found.
    pub report: CouplingReport,
    v_prev: Vec<D::V>,
    /// In a split run (`distributed`): each constrained particle's index in the whole run
    /// (its slot), while `particle` holds its local index here, `NOT_HELD` where this rank
    /// holds no copy of it; empty on one process.
    pub(crate) slot: Vec<u32>,
    /// In a split run: whether this rank owns each constrained particle (its forces and
    /// multiplier are this rank's to compute); empty on one process (all of them).
    pub(crate) mine: Vec<bool>,
    /// Scratch of the parallel exchange (`exchange`, `follow_nodes`).
    scratch: ExchangeScratch<D>,
}

/// `Coupling::particle` of a constrained particle this rank of a split run does not hold.
pub(crate) const NOT_HELD: u32 = u32::MAX;

/// The exchange's per-particle results, computed in parallel and then written to the
/// particles and nodes in a fixed order; and which constrained particles act on each node.
#[derive(Default)]
struct ExchangeScratch<D: Dim> {
    /// Per constrained particle: the force it passes to its nodes (times the shape value),
    /// its spring's energy, and its new contact force (penalty particles).
    to_nodes: Vec<D::V>,
    energy: Vec<f64>,
    force: Vec<D::V>,
    /// Per constrained particle: the motion it takes from the nodes, and its squared
    /// displacement since the neighbour list's build.
    follow: Vec<Follow<D>>,
    /// For node a, `node_refs[node_offsets[a]..node_offsets[a + 1]]` are the indices
    /// `c * npe + local` of its entries in `nodes`, in increasing c (the serial loop's order).
    node_offsets: Vec<u32>,
    node_refs: Vec<u32>,
}

#[derive(Clone, Copy)]
struct Follow<D: Dim> {
    x: D::V,
    v: D::V,
    w: D::A,
    rot: D::R,
    d2: f64,
}

/// What of a coupling evolves: the multipliers, the previous velocities of the constrained
/// particles, the penalty springs and their energy, and the particles' slots (they follow a
/// renumbering). The overlap's geometry, shape values and weights are its model.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct CouplingState<D: Dim> {
    pub particle: Vec<u32>,
    pub lambda: Vec<D::V>,
    pub v_prev: Vec<D::V>,
    pub penalty: Vec<f64>,
    pub spring_energy: f64,
}

impl<D: Dim> Coupling<D> {
    /// A copy of the evolving state.
    pub fn state(&self) -> CouplingState<D> {
        CouplingState {
            particle: self.particle.clone(),
            lambda: self.lambda.clone(),
            v_prev: self.v_prev.clone(),
            penalty: self.penalty.clone(),
            spring_energy: self.spring_energy,
        }
    }

    /// Puts a saved state into a coupling built from the same case; `Err((saved, built))`
    /// counts of constrained particles when it does not fit.
    pub fn restore(&mut self, s: CouplingState<D>) -> Result<(), (usize, usize)> {
        let n = self.particle.len();
        if [
            s.particle.len(),
            s.lambda.len(),
            s.v_prev.len(),
            s.penalty.len(),
        ] != [n; 4]
        {
            return Err((s.particle.len(), n));
        }
        self.particle = s.particle;
        self.lambda = s.lambda;
        self.v_prev = s.v_prev;
        self.penalty = s.penalty;
        self.spring_energy = s.spring_energy;
        Ok(())
    }
}

/// Everything `World::couple` reports.
#[derive(Clone, Debug, Default)]
pub struct CouplingReport {
    pub constrained_particles: usize,
    pub slaved_rotations: usize,
    pub guarded_nodes: usize,
    pub unbreakable_bonds: usize,
    /// Total mass: particles (weighted) + nodes (augmented), and the unweighted reference
    /// (particles + mesh).
    pub mass_coupled: f64,
    pub mass_particles_full: f64,
    pub mass_mesh_full: f64,
}

fn p3<V: Vector>(v: V) -> P3 {
    v.to3()
}

impl<D: Dim> Coupling<D> {
    /// alpha at a point (0 outside the mesh).
    pub fn alpha(&self, fe: &FeBody<D>, x: D::V) -> f64 {
        self.blend.alpha(&fe.solid.mesh, &self.locator, p3(x))
    }

    /// Pair weights 1 - alpha at the contact point, into `pairs.weight`: a bond's from its
    /// reference contact point, a contact's from its current one (kept until the next
    /// rebuild).
    pub fn fill_pair_weights(
        &self,
        fe: &FeBody<D>,
        pairs: &mut crate::dem::pairs::Pairs<D>,
        p: &Particles<D>,
        domain: &crate::dem::grid::Domain,
    ) {
        pairs.weight.clear();
        if self.options.force_weighting != ForceWeighting::PerContact {
            return;
        }
        pairs.weight.reserve(pairs.len());
        for k in 0..pairs.len() {
            let b = pairs.bond[k];
            let w = if b != crate::dem::pairs::NO_BOND {
                self.bond_weight[b as usize]
            } else {
                let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
                let g = crate::dem::contact::PairGeometry::<D>::new(
                    domain.delta::<D>(p.x[i], p.x[j]),
                    p.radius[i],
                    p.radius[j],
                );
                1.0 - self.alpha(fe, p.x[i] + g.n * g.s_i)
            };
            pairs.weight.push(w);
        }
    }

    /// The forces between the subdomains at level n, into the particles' `f` and the nodes'
    /// `f_coupling`: for an eliminated particle its (weighted) contact resultant passed to the
    /// nodes, N^T F_DC (eq. 86 1; gravity on its weighted mass is already in the nodes'
    /// external force, the body force on the augmented mass); for a penalty particle the
    /// spring k (x_F - x_p), x_F = X + N u (eq. 89), and its reaction N^T on the nodes.
    /// Returns the springs' energy.
    pub fn exchange(&mut self, p: &mut Particles<D>, u: &[D::V], f_coupling: &mut [D::V]) -> f64 {
        self.exchange_shared(p, u, f_coupling, |_, _, _| {})
    }

    /// `exchange` in a split run: every rank computes what its own constrained particles
    /// pass to the nodes (`mine`), `share` fills in the other ranks' (`mine`, the shares,
    /// the springs' energies), and every rank then sums each node's shares in the order of
    /// one process: the nodes' forces have its bits on every rank.
    pub(crate) fn exchange_shared(
        &mut self,
        p: &mut Particles<D>,
        u: &[D::V],
        f_coupling: &mut [D::V],
        share: impl FnOnce(&[bool], &mut [D::V], &mut [f64]),
    ) -> f64 {
        // per constrained particle in parallel: what it passes to its nodes, with the sign
        // of the serial sum (x - y and x + (-y) are the same bits)
        let nc = self.particle.len();
        let npe = self.npe;
        let sc = &mut self.scratch;
        sc.to_nodes.resize(nc, D::V::zero());
        sc.energy.resize(nc, 0.0);
        sc.force.resize(nc, D::V::zero());
        let (nodes, shape, x_ref) = (&self.nodes, &self.shape, &self.x_ref);
        let (particle, penalty, weight) = (&self.particle, &self.penalty, &self.force_weight);
        let mine = &self.mine;
        let pp: &Particles<D> = p;
        sc.to_nodes
            .par_iter_mut()
            .zip(sc.energy.par_iter_mut())
            .zip(sc.force.par_iter_mut())
            .zip(self.lambda.par_iter_mut())
            .enumerate()
            .for_each(|(c, (((to_nodes, energy), force), lambda))| {
                if !mine.is_empty() && !mine[c] {
                    return; // another rank's (`share`)
                }
                let k = particle[c] as usize;
                let kp = penalty[c];
                if kp == 0.0 {
                    *to_nodes = pp.f[k] * weight[c];
                    *energy = 0.0;
                    return;
                }
                let mut x_f = x_ref[c];
                for (&a, &n) in nodes[c * npe..(c + 1) * npe]
                    .iter()
                    .zip(&shape[c * npe..(c + 1) * npe])
                {
                    x_f += u[a as usize] * n;
                }
                let gap = x_f - pp.x[k];
                let f = gap * kp;
                *energy = 0.5 * kp * gap.norm2();
                // the contact resultant keeps its weight, the spring acts in full
                *force = pp.f[k] * weight[c] + f;
                *lambda = f;
                *to_nodes = -f;
            });
        share(&self.mine, &mut sc.to_nodes, &mut sc.energy);
        let mut energy = 0.0;
        for c in 0..nc {
            if self.penalty[c] != 0.0 {
                energy += sc.energy[c];
                if self.mine.is_empty() || self.mine[c] {
                    p.f[self.particle[c] as usize] = sc.force[c];
                }
            }
        }
        // per node in parallel, its particles' shares in increasing particle order (that of
        // the serial loop over the particles): the same bits on any number of threads
        if sc.node_offsets.len() != f_coupling.len() + 1 || sc.node_refs.len() != nodes.len() {
            (sc.node_offsets, sc.node_refs) =
                crate::math::positions_by_key(nodes, f_coupling.len());
        }
        let (offsets, refs, to_nodes) = (&sc.node_offsets, &sc.node_refs, &sc.to_nodes);
        f_coupling
            .par_chunks_mut(1024)
            .enumerate()
            .for_each(|(chunk, fs)| {
                for (q, f) in fs.iter_mut().enumerate() {
                    let a = chunk * 1024 + q;
                    let mut sum = D::V::zero();
                    for &r in &refs[offsets[a] as usize..offsets[a + 1] as usize] {
                        sum += to_nodes[r as usize / npe] * shape[r as usize];
                    }
                    *f = sum;
                }
            });
        self.spring_energy = energy;
        energy
    }

    /// Sets the penalty stiffnesses k_p = factor omega_D^2 m_red (m_red of the particle's
    /// weighted mass and its finite element point's mass sum_a N_a m_a), or the given one.
    pub fn set_penalty_stiffness(&mut self, p: &Particles<D>, node_mass: &[f64], omega_d2: f64) {
        let Method::Penalty { factor, stiffness } = self.options.method else {
            return;
        };
        let npe = self.npe;
        for (c, &k) in self.particle.iter().enumerate() {
            let k = k as usize;
            if p.motion[k] != Motion::Free {
                self.penalty[c] = 0.0;
                continue;
            }
            self.penalty[c] = match stiffness {
                Some(kp) => kp,
                None => {
                    let m_f: f64 = (0..npe)
                        .map(|a| {
                            self.shape[c * npe + a] * node_mass[self.nodes[c * npe + a] as usize]
                        })
                        .sum();
                    let m_p = p.mass[k];
                    factor * omega_d2 * m_p * m_f / (m_p + m_f)
                }
            };
        }
    }

    /// Upper bound on the largest eigenvalue of M^-1 K of the penalty springs alone (the
    /// Gershgorin row sums of M^-1/2 K M^-1/2 over particles and nodes). By Weyl's inequality
    /// the coupled system's omega_max^2 is at most max(omega_D^2, omega_F^2) plus this (the
    /// particle and finite element stiffnesses act on disjoint unknowns).
    pub fn spring_bound(&self, p: &Particles<D>, node_mass: &[f64]) -> f64 {
        let npe = self.npe;
        let mut node_row = vec![0.0; node_mass.len()];
        let mut lam: f64 = 0.0;
        for (c, &k) in self.particle.iter().enumerate() {
            let kp = self.penalty[c];
            if kp == 0.0 {
                continue;
            }
            let mp = p.mass[k as usize];
            let mut row = kp / mp;
            for a in 0..npe {
                let (na, ma) = (
                    self.shape[c * npe + a],
                    node_mass[self.nodes[c * npe + a] as usize],
                );
                row += kp * na.abs() / (mp * ma).sqrt();
                let r = &mut node_row[self.nodes[c * npe + a] as usize];
                *r += kp * na.abs() / (mp * ma).sqrt();
                for b in 0..npe {
                    let nb = self.shape[c * npe + b];
                    let mb = node_mass[self.nodes[c * npe + b] as usize];
                    *r += kp * (na * nb).abs() / (ma * mb).sqrt();
                }
            }
            lam = lam.max(row);
        }
        node_row.into_iter().fold(lam, f64::max)
    }

    /// Assigns the constrained particles' positions x^(n+1) = X + N u^(n+1) and velocities
    /// v^(n+1/2) = N v^(n+1/2) from the nodes (eqs. 72-74), the slaved rotations from the
    /// finite element rotation, and the multipliers lambda = F_DC - M_DC a_DC. Returns the
    /// largest squared displacement since `x_at_build`.
    pub fn follow_nodes(
        &mut self,
        p: &mut Particles<D>,
        u: &[D::V],
        v: &[D::V],
        gravity: D::V,
        dt: f64,
        x_at_build: &[D::V],
    ) -> f64 {
        // per constrained particle in parallel into the scratch, then written to the
        // particles in order
        let npe = self.npe;
        let sc = &mut self.scratch;
        let nc = self.particle.len();
        sc.follow.resize(
            nc,
            Follow {
                x: D::V::zero(),
                v: D::V::zero(),
                w: D::A::zero(),
                rot: D::rot_identity(),
                d2: 0.0,
            },
        );
        let (nodes, shape, grad, x_ref) = (&self.nodes, &self.shape, &self.grad, &self.x_ref);
        let (particle, weight) = (&self.particle, &self.force_weight);
        let pp: &Particles<D> = p;
        sc.follow
            .par_iter_mut()
            .zip(self.lambda.par_iter_mut())
            .zip(self.v_prev.par_iter_mut())
            .enumerate()
            .for_each(|(c, ((out, lambda), v_prev))| {
                let k = particle[c];
                if k == NOT_HELD {
                    return; // in a split run, held by other ranks only
                }
                let k = k as usize;
                if !pp.motion[k].is_constrained() {
                    return; // a penalty particle moves on its own
                }
                let mut uc = D::V::zero();
                let mut vc = D::V::zero();
                let mut curl = [0.0; 3];
                let all = pp.motion[k] == Motion::ConstrainedAll;
                for a in 0..npe {
                    let node = nodes[c * npe + a] as usize;
                    let n = shape[c * npe + a];
                    uc += u[node] * n;
                    vc += v[node] * n;
                    if all {
                        // curl v = grad N_a x v_a
                        let g = grad[c * npe + a];
                        let va = v[node].to3();
                        curl[0] += g[1] * va[2] - g[2] * va[1];
                        curl[1] += g[2] * va[0] - g[0] * va[2];
                        curl[2] += g[0] * va[1] - g[1] * va[0];
                    }
                }
                // multiplier from the half-step velocities on either side of level n
                let a_c = (vc - *v_prev) * (1.0 / dt);
                let f_dc = pp.f[k] * weight[c] + gravity * pp.mass[k];
                *lambda = f_dc - a_c * pp.mass[k];
                *v_prev = vc;
                out.x = x_ref[c] + uc;
                out.v = vc;
                if all {
                    out.w = if D::DR == 1 {
                        D::a_from(&[0.5 * curl[2]])
                    } else {
                        D::a_from(&[0.5 * curl[0], 0.5 * curl[1], 0.5 * curl[2]])
                    };
                    out.rot = D::rot_integrate(pp.rot[k], out.w * dt);
                }
                out.d2 = x_at_build.get(k).map_or(0.0, |xb| (out.x - *xb).norm2());
            });
        let mut d2max: f64 = 0.0;
        for (c, &k) in self.particle.iter().enumerate() {
            let k = k as usize;
            if k == NOT_HELD as usize || !p.motion[k].is_constrained() {
                continue;
            }
            let o = &sc.follow[c];
            p.x[k] = o.x;
            p.v[k] = o.v;
            if p.motion[k] == Motion::ConstrainedAll {
                p.w[k] = o.w;
                p.rot[k] = o.rot;
            }
            d2max = d2max.max(o.d2);
        }
        d2max
    }

    /// Sets the constrained particles' half-step velocities from the nodes at start-up.
    pub fn start(&mut self, p: &mut Particles<D>, v: &[D::V]) {
        for (c, &k) in self.particle.iter().enumerate() {
            if !p.motion[k as usize].is_constrained() {
                continue;
            }
            let mut vc = D::V::zero();
            for a in 0..self.npe {
                vc += v[self.nodes[c * self.npe + a] as usize] * self.shape[c * self.npe + a];
            }
            p.v[k as usize] = vc;
            self.v_prev[c] = vc;
        }
    }

    /// For every particle its slot among the constrained ones (none if free).
    pub fn particle_slots(&self, n: usize) -> Vec<Option<usize>> {
        let mut slots = vec![None; n];
        for (q, &k) in self.particle.iter().enumerate() {
            slots[k as usize] = Some(q);
        }
        slots
    }

    /// Follows a renumbering of the particles (`new_of[old]`).
    pub fn renumber(&mut self, new_of: &[usize]) {
        for k in self.particle.iter_mut() {
            *k = new_of[*k as usize] as u32;
        }
    }

    /// Follows a reordering of the bonds (new slot `k` takes old slot `order[k]`; a split
    /// run's rank keeps some of them).
    pub fn permute_bonds(&mut self, order: &[usize]) {
        if self.bond_weight.is_empty() {
            return;
        }
        crate::math::permute(&mut self.bond_weight, order);
    }

    /// The coupled bound: a guaranteed upper bound on omega_max^2 of the system of free
    /// particles, the constrained particles' rotations and the nodes, the constrained
    /// particles' translations eliminated through the shape functions (eq. 86): the particle
    /// network's bound (`dem::timestep`) extended by the nodes' masses, each constrained
    /// particle's translation mapped onto its element's nodes, and the elements' stiffness
    /// blocks.
    #[allow(clippy::too_many_arguments)]
    pub fn omega_max_squared(
        &self,
        fe: &FeBody<D>,
        particles: &Particles<D>,
        pairs: &crate::dem::pairs::Pairs<D>,
        bonds: &crate::dem::contact::Bonds<D>,
        contacts: &crate::dem::species::ContactTable,
        walls: &[crate::dem::walls::Wall<D>],
        tools: &[crate::dem::tool::Tool<D>],
        domain: &crate::dem::grid::Domain,
    ) -> f64 {
        use crate::dem::timestep::{BlockVisitor, ExtraDofs, Translation};
        let slots = self.particle_slots(particles.len());
        let npe = self.npe;
        let translation = |k: usize| match slots[k] {
            Some(q) if particles.motion[k].is_constrained() => Translation::Nodes(
                &self.nodes[q * npe..(q + 1) * npe],
                &self.shape[q * npe..(q + 1) * npe],
            ),
            _ => Translation::None,
        };
        let elements = |visit: &mut BlockVisitor| fe.solid.for_each_stiffness_block(visit);
        let dofs = ExtraDofs {
            node_mass: &fe.driver.mass,
            translation: &translation,
            elements: &elements,
        };
        crate::dem::timestep::omega_max_squared(
            particles,
            pairs,
            bonds,
            contacts,
            walls,
            tools,
            domain,
            Some(&dofs),
            &crate::dem::timestep::RowSelection::ALL,
        )
    }

    /// alpha at a bond's reference contact point (its weight is 1 - alpha), reached from its
    /// first particle. Computed once, at the set-up: after a renumbering has swapped a bond's
    /// ends the same point rounds differently, so the weights travel with the bonds (a split
    /// run's shares included) rather than being computed again.
    fn bond_alpha(
        &self,
        mesh: &crate::fem::mesh::Mesh,
        p: &Particles<D>,
        b: &crate::dem::contact::Bond<D>,
    ) -> f64 {
        let (i, j) = (b.i as usize, b.j as usize);
        let branch = p.x_ref[j] - p.x_ref[i];
        let g = crate::dem::contact::PairGeometry::<D>::with_norm2(
            branch,
            branch.norm2(),
            p.radius[i],
            p.radius[j],
        );
        let xc = p.x_ref[i] + g.n * (0.5 * (b.d0 + p.radius[i] - p.radius[j]));
        self.blend.alpha(mesh, &self.locator, p3(xc))
    }

    /// In a split run, after the rank's particles changed (split, ghosts found again): each
    /// constrained particle's local index among `slots` (the local particles' slots, in
    /// increasing order), `NOT_HELD` where it is not here, and whether `owned` says it is
    /// this rank's. The first call (on the whole world, whose indices are the slots) keeps
    /// the slots.
    pub(crate) fn hold(&mut self, slots: &[u32], owned: &[bool]) {
        if self.slot.is_empty() {
            self.slot = self.particle.clone();
        }
        for (k, s) in self.particle.iter_mut().zip(&self.slot) {
            *k = slots.binary_search(s).map_or(NOT_HELD, |k| k as u32);
        }
        self.mine = (self.particle.iter())
            .map(|&k| k != NOT_HELD && owned[k as usize])
            .collect();
    }

    /// A split run's coupling made whole again with the gathered state (`particle` by the
    /// whole run's indices) and bond weights.
    pub(crate) fn whole_again(&mut self, s: CouplingState<D>, bond_weight: Vec<f64>) {
        self.restore(s)
            .expect("the gathered coupling has every particle");
        self.bond_weight = bond_weight;
        self.slot.clear();
        self.mine.clear();
    }

    /// The multipliers and previous velocities of this rank's own constrained particles, by
    /// their index among the constrained ones (what a split run's gather collects).
    pub(crate) fn own_state(&self) -> Vec<(u32, D::V, D::V)> {
        (0..self.particle.len())
            .filter(|&c| self.mine.is_empty() || self.mine[c])
            .map(|c| (c as u32, self.lambda[c], self.v_prev[c]))
            .collect()
    }

    /// Sum of the coupling forces (Lagrange multipliers).
    pub fn total_coupling_force(&self) -> D::V {
        self.lambda.iter().fold(D::V::zero(), |s, l| s + *l)
    }
}

/// Builds the coupling and applies it to the world's particles, bonds and finite element
/// body (`World::couple`). Particles must be at their reference positions.
pub(crate) fn build<D: Dim>(
    p: &mut Particles<D>,
    bonds: &mut [crate::dem::contact::Bond<D>],
    fe: &mut FeBody<D>,
    region: ParticleRegion,
    options: CouplingOptions,
) -> Result<Coupling<D>, CouplingError> {
    let mesh = &fe.solid.mesh;
    let locator = Locator::new(mesh);
    let blend = Blend::new(region, mesh, &locator)?;
    let tol = blend.tol;
    // every particle must lie in the particle region (the code checks the case agrees with
    // eqs. 60-61)
    for k in 0..p.len() {
        if !blend
            .region
            .contains(p3(p.x_ref[k]), tol + 1e-9 * p.radius[k])
        {
            return Err(CouplingError::OutsideRegion {
                id: p.gid[k],
                x: p.x_ref[k].to3(),
            });
        }
    }
    // 1. finite element weights at the integration points, eqs. (77)-(79)
    let ip_x = fe.solid.ip_positions();
    let full_mass = fe.solid.lumped_mass();
    for (w, x) in fe.solid.ip_weight.iter_mut().zip(&ip_x) {
        *w = blend.alpha_in_mesh(*x);
    }
    let alpha_mass = fe.solid.lumped_mass();
    // 2. constrained particles, eq. (70): centres in the overlap (inside the mesh, with
    // alpha > 0 or on the alpha = 0 surface)
    let npe = mesh.kind.nodes();
    let mut c = Coupling::<D> {
        options,
        blend,
        locator,
        particle: vec![],
        nodes: vec![],
        shape: vec![],
        grad: vec![],
        npe,
        x_ref: vec![],
        alpha: vec![],
        mass_weight: vec![],
        force_weight: vec![],
        bond_weight: vec![],
        lambda: vec![],
        penalty: vec![],
        spring_energy: 0.0,
        report: CouplingReport::default(),
        v_prev: vec![],
        slot: vec![],
        mine: vec![],
        scratch: ExchangeScratch::default(),
    };
    for k in 0..p.len() {
        if p.motion[k] != Motion::Free {
            continue;
        }
        let x = p3(p.x_ref[k]);
        let Some(loc) = c.locator.locate(mesh, x) else {
            continue;
        };
        let en = mesh.element_nodes(loc.element);
        let xe = mesh.element_coords(loc.element);
        let g = crate::fem::element::point_gradients(
            mesh.kind,
            &xe,
            &crate::fem::element::QuadPoint {
                xi: loc.xi,
                weight: 1.0,
            },
        )
        .ok_or_else(|| mesh.degenerate(loc.element))?;
        c.particle.push(k as u32);
        c.nodes.extend_from_slice(en);
        c.shape.extend_from_slice(&loc.n);
        c.grad.extend_from_slice(&g.grad);
        c.x_ref.push(p.x_ref[k]);
        c.alpha.push(c.blend.alpha_in_mesh(x));
    }
    let nc = c.particle.len();
    let (mut slaved, mut guarded_nodes, mut unbreakable_bonds) = (0, 0, 0);
    if nc == 0 {
        return Err(CouplingError::NothingCoupled);
    }
    // 3. mass weights
    let mass_particles_full: f64 = p.mass.iter().sum();
    let nn = mesh.nodes.len();
    let mut carried = vec![0.0; nn]; // particle mass each node carries, sum_c N_a m_c
    for ci in 0..nc {
        let k = c.particle[ci] as usize;
        for a in 0..npe {
            carried[c.nodes[ci * npe + a] as usize] += c.shape[ci * npe + a] * p.mass[k];
        }
    }
    for ci in 0..nc {
        let k = c.particle[ci] as usize;
        let w = match options.mass_weighting {
            MassWeighting::Local => 1.0 - c.alpha[ci],
            MassWeighting::Complement => {
                let mut abar = 0.0;
                for a in 0..npe {
                    let node = c.nodes[ci * npe + a] as usize;
                    // each node's share clamped to 1 first: a node that carries a round-off
                    // sliver of this particle must not weigh in with its whole FE mass
                    if carried[node] > 0.0 {
                        abar += c.shape[ci * npe + a] * (alpha_mass[node] / carried[node]).min(1.0);
                    }
                }
                1.0 - abar.clamp(0.0, 1.0)
            }
        };
        c.mass_weight.push(w);
        c.force_weight.push(match options.force_weighting {
            ForceWeighting::PerContact => 1.0,
            ForceWeighting::PerParticle => 1.0 - c.alpha[ci],
        });
        p.mass[k] *= w;
        p.inertia[k] *= w;
        let penalty = matches!(options.method, Method::Penalty { .. });
        if w < options.slave_threshold {
            // too light to integrate (or to hold by a spring): eliminated, rotation slaved
            p.motion[k] = Motion::ConstrainedAll;
            p.inv_mass[k] = 0.0;
            p.inv_inertia[k] = 0.0;
            slaved += 1;
        } else {
            p.motion[k] = if penalty {
                Motion::Free
            } else {
                Motion::Constrained
            };
            p.inv_mass[k] = 1.0 / p.mass[k];
            p.inv_inertia[k] = 1.0 / p.inertia[k];
        }
    }
    // 4. augmented nodal mass M_F + N^T M_DC N, lumped by row sum (sum_b N_b = 1 leaves
    // sum_c N_a m_c): diagonal, so the step stays explicit; it costs one pass over the
    // constrained particles per step (forces in, motion out).
    let mut mass = alpha_mass.clone();
    for ci in 0..nc {
        let k = c.particle[ci] as usize;
        if !p.motion[k].is_constrained() {
            continue; // a penalty particle keeps its own mass
        }
        for a in 0..npe {
            mass[c.nodes[ci * npe + a] as usize] += c.shape[ci * npe + a] * p.mass[k];
        }
    }
    for (m, full) in mass.iter_mut().zip(&full_mass) {
        let floor = options.mass_floor * full;
        if *m < floor {
            *m = floor;
            guarded_nodes += 1;
        }
    }
    fe.driver.mass = mass;
    fe.driver.f_coupling = vec![D::V::zero(); nn];
    // 5. bonds: weights at their reference contact point; those in the overlap unbreakable
    for b in bonds.iter_mut() {
        let alpha = c.bond_alpha(mesh, p, b);
        c.bond_weight.push(1.0 - alpha);
        if alpha > 0.0 && !b.unbreakable {
            b.unbreakable = true;
            unbreakable_bonds += 1;
        }
    }
    c.lambda = vec![D::V::zero(); nc];
    c.penalty = vec![0.0; nc];
    c.v_prev = vec![D::V::zero(); nc];
    let free_mass: f64 = (0..p.len())
        .filter(|&k| !p.motion[k].is_constrained())
        .map(|k| p.mass[k])
        .sum();
    let report = CouplingReport {
        constrained_particles: nc,
        slaved_rotations: slaved,
        guarded_nodes,
        unbreakable_bonds,
        mass_coupled: free_mass + fe.driver.mass.iter().sum::<f64>(),
        mass_particles_full,
        mass_mesh_full: full_mass.iter().sum(),
    };
    c.report = report;
    Ok(c)
}
