//! One-point integration of Q4 and H8 with the hourglass control of Flanagan & Belytschko
//! (1981), stiffness form.
//!
//! The element's strain is the uniform (mean) strain `eps = sym(sum_a u_a (x) b_a) / V`, with
//! `b_a = int dN_a/dx dV` (integrated exactly by the full Gauss rule, so constant strain is
//! reproduced and the forces of neighbouring elements cancel at interior nodes: the patch
//! test holds on distorted meshes). One point leaves the element's bilinear modes (the
//! hourglass modes, `h = xi eta` in Q4; `xi eta`, `eta zeta`, `zeta xi`, `xi eta zeta` in H8)
//! without stiffness. Their vectors made orthogonal to every linear field,
//! `gamma_a = h_a - b_a . (sum_b h_b x_b) / V`, measure the hourglass displacement
//! `q_i = sum_a gamma_a u_a,i`, and a spring `f_a,i = k q_i gamma_a` resists it, with
//! `k = kappa M V sum_a |b_a / V|^2 / d` (M = rho c^2, the P-wave modulus; `kappa` the case's
//! `hourglass`). The spring is elastic: its energy `k |q|^2 / 2` is part of the strain
//! energy, and it leaves rigid motions and constant strains untouched.

use super::element::ElementKind;
use super::mesh::Mesh;

/// Hourglass base vectors over the element's nodes (natural-corner products).
fn base_vectors(kind: ElementKind) -> Vec<[f64; 8]> {
    let corners = kind.corners();
    let product = |f: &dyn Fn([f64; 3]) -> f64| {
        let mut h = [0.0; 8];
        for (ha, c) in h.iter_mut().zip(corners) {
            *ha = f(*c);
        }
        h
    };
    match kind {
        ElementKind::Quad4 => vec![product(&|c| c[0] * c[1])],
        ElementKind::Hex8 => vec![
            product(&|c| c[0] * c[1]),
            product(&|c| c[1] * c[2]),
            product(&|c| c[2] * c[0]),
            product(&|c| c[0] * c[1] * c[2]),
        ],
        ElementKind::Tri3 | ElementKind::Tet4 => vec![],
    }
}

/// The hourglass vectors and stiffness of every element of a mesh.
#[derive(Clone, Debug)]
pub struct Hourglass {
    /// Modes per element (1 for Q4, 4 for H8).
    modes: usize,
    /// Nodes per element.
    npe: usize,
    /// `gamma` of mode m at node a of element e at `(e * npe + a) * modes + m`: node-major,
    /// so that the force pass reads an element's vectors in one sweep over its nodes, all
    /// modes at once.
    gamma: Vec<f64>,
    /// Spring stiffness per element (N/m; 2D per unit thickness).
    k: Vec<f64>,
}

impl Hourglass {
    /// For every element of `mesh`, from its mean gradients `g` (`b_a / V`, element-major,
    /// `npe` per element) and volumes `v`; `p_modulus` = rho c^2, `kappa` the coefficient,
    /// `d` the dimension.
    pub fn new(
        mesh: &Mesh,
        g: &[[f64; 3]],
        v: &[f64],
        p_modulus: f64,
        kappa: f64,
        d: usize,
    ) -> Self {
        let base = base_vectors(mesh.kind);
        let npe = mesh.kind.nodes();
        let ne = mesh.elements();
        let modes = base.len();
        let mut gamma = vec![0.0; ne * npe * modes];
        let mut k = Vec::with_capacity(ne);
        for e in 0..ne {
            let xe = mesh.element_coords(e);
            let ge = &g[e * npe..(e + 1) * npe];
            for (m, h) in base.iter().enumerate() {
                // sum_b h_b x_b
                let mut hx = [0.0; 3];
                for (hb, xb) in h.iter().zip(&xe) {
                    for i in 0..d {
                        hx[i] += hb * xb[i];
                    }
                }
                for a in 0..npe {
                    let dot: f64 = (0..d).map(|i| ge[a][i] * hx[i]).sum();
                    gamma[(e * npe + a) * modes + m] = h[a] - dot;
                }
            }
            let g2: f64 = ge
                .iter()
                .map(|ga| (0..d).map(|i| ga[i] * ga[i]).sum::<f64>())
                .sum();
            k.push(kappa * p_modulus * v[e] * g2 / d as f64);
        }
        Self {
            modes,
            npe,
            gamma,
            k,
        }
    }

    /// Adds element e's hourglass forces `weight k q_i gamma_a` for the nodal displacements
    /// `ue` to `fe`; returns their energy `weight k |q|^2 / 2`.
    #[inline]
    pub fn add_forces(
        &self,
        e: usize,
        ue: &[[f64; 3]],
        d: usize,
        weight: f64,
        fe: &mut [[f64; 3]],
    ) -> f64 {
        // the dimension and the mode count as constants, so that the loops unroll (Q4 has
        // one mode, H8 four)
        debug_assert_eq!((self.modes, self.npe), if d == 2 { (1, 4) } else { (4, 8) });
        if d == 2 {
            self.add_forces_in::<2, 1>(e, ue, weight, fe)
        } else {
            self.add_forces_in::<3, 4>(e, ue, weight, fe)
        }
    }

    /// Each sum in the order of one mode at a time (`q_m` over the nodes in order; a node's
    /// force over the modes in order; the energy over the modes), written as one sweep over
    /// the nodes with the modes innermost.
    #[inline(always)]
    fn add_forces_in<const N: usize, const MODES: usize>(
        &self,
        e: usize,
        ue: &[[f64; 3]],
        weight: f64,
        fe: &mut [[f64; 3]],
    ) -> f64 {
        let k = weight * self.k[e];
        // (the node count left to the slices: as a constant too, the unrolled H8 loops
        // measured slower)
        let span = e * self.npe * MODES..(e + 1) * self.npe * MODES;
        let (g, _) = self.gamma[span].as_chunks::<MODES>();
        let mut q = [[0.0; N]; MODES];
        for (ua, ga) in ue.iter().zip(g) {
            for (qm, gam) in q.iter_mut().zip(ga) {
                for i in 0..N {
                    qm[i] += gam * ua[i];
                }
            }
        }
        // (loops, not `map`: its closures were not inlined, 6 % of the one-point H8 step)
        let mut kq = [[0.0; N]; MODES];
        for (kqm, qm) in kq.iter_mut().zip(&q) {
            for i in 0..N {
                kqm[i] = k * qm[i];
            }
        }
        for (fa, ga) in fe.iter_mut().zip(g) {
            for (kqm, gam) in kq.iter().zip(ga) {
                for i in 0..N {
                    fa[i] += kqm[i] * gam;
                }
            }
        }
        let mut energy = 0.0;
        for qm in &q {
            energy += 0.5 * k * qm.iter().map(|qi| qi * qi).sum::<f64>();
        }
        energy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vectors are orthogonal to constants and to the coordinates of the element's own
    /// nodes (so linear fields make no hourglass force), and the spring stores k |q|^2 / 2.
    #[test]
    fn hourglass_vectors_leave_linear_fields_alone() {
        // a distorted H8: the unit cube with its corners moved
        let kind = ElementKind::Hex8;
        let mut xe: Vec<[f64; 3]> = kind
            .corners()
            .iter()
            .map(|c| [0.5 * (c[0] + 1.0), 0.5 * (c[1] + 1.0), 0.5 * (c[2] + 1.0)])
            .collect();
        xe[6] = [1.2, 1.1, 0.9];
        xe[1] = [0.9, -0.1, 0.05];
        let quad = kind.quadrature();
        let mut g = vec![[0.0; 3]; 8];
        let mut v = 0.0;
        for q in &quad {
            let p = crate::fem::element::point_gradients(kind, &xe, q).unwrap();
            for (ga, pa) in g.iter_mut().zip(&p.grad) {
                for (gi, pi) in ga.iter_mut().zip(pa) {
                    *gi += pi * p.dvol;
                }
            }
            v += p.dvol;
        }
        for ga in g.iter_mut() {
            for c in ga.iter_mut() {
                *c /= v;
            }
        }
        let mesh = Mesh {
            kind,
            nodes: xe.clone(),
            connectivity: (0..8).collect(),
            node_sets: Default::default(),
        };
        let hg = Hourglass::new(&mesh, &g, &[v], 1e10, 0.1, 3);
        // a linear field u = c + A x: no force, no energy
        let a = [[0.3, -0.2, 0.1], [0.05, 0.4, -0.3], [0.2, 0.1, -0.25]];
        let u: Vec<[f64; 3]> = xe
            .iter()
            .map(|x| {
                let mut u = [0.7, -0.4, 0.2];
                for i in 0..3 {
                    for j in 0..3 {
                        u[i] += a[i][j] * x[j];
                    }
                }
                u
            })
            .collect();
        let mut f = [[0.0; 3]; 8];
        let en = hg.add_forces(0, &u, 3, 1.0, &mut f);
        let scale = 1e10 * 0.1;
        assert!(en.abs() < 1e-12 * scale, "{en}");
        for fa in f {
            for c in fa {
                assert!(c.abs() < 1e-12 * scale, "{c}");
            }
        }
        // a pure hourglass field u_x = h_1: energy = k sum_m q_m^2 / 2 with q_m = gamma_m . h
        // (on a distorted element the other modes' vectors see it too)
        let h = base_vectors(kind)[0];
        let u: Vec<[f64; 3]> = h.iter().map(|&ha| [ha, 0.0, 0.0]).collect();
        let mut f = [[0.0; 3]; 8];
        let en = hg.add_forces(0, &u, 3, 1.0, &mut f);
        let q2: f64 = (0..4)
            .map(|m| {
                hg.gamma[..32]
                    .chunks_exact(4)
                    .zip(&h)
                    .map(|(g, h)| g[m] * h)
                    .sum::<f64>()
                    .powi(2)
            })
            .sum();
        assert!(
            en > 0.0 && (en - 0.5 * hg.k[0] * q2).abs() < 1e-12 * en,
            "{en}"
        );
        // the force is the energy's gradient: f . u = 2 energy
        let fu: f64 = f.iter().zip(&u).map(|(f, u)| f[0] * u[0]).sum();
        assert!((fu - 2.0 * en).abs() < 1e-12 * en);
    }
}
