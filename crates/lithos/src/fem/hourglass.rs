//! One-point integration of Q4 and H8 with the hourglass control of Flanagan & Belytschko
//! (1981), stiffness form.
//!
//! The element's strain is the uniform (mean) strain `eps = sym(sum_a u_a (x) g_a)`, with
//! `g_a = b_a / V`, `b_a = int dN_a/dx dV` (integrated exactly by the full Gauss rule, so
//! constant strain is reproduced and the forces of neighbouring elements cancel at interior
//! nodes: the patch test holds on distorted meshes). One point leaves the element's bilinear
//! modes (the hourglass modes, `h = xi eta` in Q4; `xi eta`, `eta zeta`, `zeta xi`,
//! `xi eta zeta` in H8) without stiffness. Their vectors made orthogonal to every linear
//! field, `gamma_a = h_a - g_a . X`, `X = sum_b h_b x_b`, measure the hourglass displacement
//! `q_i = sum_a gamma_a u_a,i`, and a spring `f_a,i = k q_i gamma_a` resists it, with
//! `k = kappa M V sum_a |g_a|^2 / d` (M = rho c^2, the P-wave modulus; `kappa` the case's
//! `hourglass`). The spring is elastic: its energy `k |q|^2 / 2` is part of the strain
//! energy, and it leaves rigid motions and constant strains untouched.
//!
//! The force pass never forms `gamma`: with the displacement gradient `H_ij = sum_a u_a,i
//! g_a,j` that the strain already needs, `q_i = sum_a h_a u_a,i - X . H_i`, and the springs'
//! forces are `f_a,i = sum_m h_a,m kq_m,i - sum_j P_ij g_a,j`, `P_ij = sum_m kq_m,i X_m,j`,
//! whose second term joins the stress's `sum_j (w dV sigma_ij) g_a,j` (`fem::lanes`). The
//! `h_a` are ±1, so the element keeps its X (3 numbers a mode) instead of 8 gammas a mode:
//! the table the pass streams shrinks from 56 to 36 numbers an H8, and the sums over the
//! nodes become additions.

use super::element::ElementKind;
use super::mesh::Mesh;

/// The hourglass base vectors `h_a,m` of an element of `NPE` nodes with `MODES` modes
/// (natural-corner products at the element's own corners), node-major.
const fn base<const NPE: usize, const MODES: usize>(corners: &[[f64; 3]]) -> [[f64; MODES]; NPE] {
    let mut h = [[0.0; MODES]; NPE];
    let mut a = 0;
    while a < NPE {
        let c = corners[a];
        let products = [c[0] * c[1], c[1] * c[2], c[2] * c[0], c[0] * c[1] * c[2]];
        let mut m = 0;
        while m < MODES {
            h[a][m] = products[m];
            m += 1;
        }
        a += 1;
    }
    h
}

/// `h_a,m` of the H8 (`xi eta`, `eta zeta`, `zeta xi`, `xi eta zeta`) and of the Q4 (`xi eta`).
pub const H8_BASE: [[f64; 4]; 8] = base::<8, 4>(&super::element::HEX_NODES);
pub const Q4_BASE: [[f64; 1]; 4] = base::<4, 1>(&super::element::QUAD_NODES);

/// `h_a,m` of a one-point element of `npe` nodes (8: H8, 4: Q4). T3 and T4 have no modes
/// (their `MODES` is 0), so it is never asked of them.
#[inline(always)]
pub fn base_vector(npe: usize, a: usize, m: usize) -> f64 {
    match npe {
        8 => H8_BASE[a][m],
        4 => Q4_BASE[a][m],
        _ => 0.0,
    }
}

/// The hourglass modes of every element of a mesh: `X_m = sum_b h_b,m x_b` and the spring
/// stiffness.
#[derive(Clone, Debug)]
pub struct Hourglass {
    /// Modes per element (1 for Q4, 4 for H8).
    modes: usize,
    /// `X_m` of element e at `e * modes + m`.
    x: Vec<[f64; 3]>,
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
        let npe = mesh.kind.nodes();
        let modes = match mesh.kind {
            ElementKind::Hex8 => 4,
            ElementKind::Quad4 => 1,
            ElementKind::Tri3 | ElementKind::Tet4 => 0,
        };
        let ne = mesh.elements();
        let mut x = Vec::with_capacity(ne * modes);
        let mut k = Vec::with_capacity(ne);
        for e in 0..ne {
            let xe = mesh.element_coords(e);
            for m in 0..modes {
                let mut hx = [0.0; 3];
                for (b, xb) in xe.iter().enumerate() {
                    for i in 0..d {
                        hx[i] += base_vector(npe, b, m) * xb[i];
                    }
                }
                x.push(hx);
            }
            let g2: f64 = g[e * npe..(e + 1) * npe]
                .iter()
                .map(|ga| (0..d).map(|i| ga[i] * ga[i]).sum::<f64>())
                .sum();
            k.push(kappa * p_modulus * v[e] * g2 / d as f64);
        }
        Self { modes, x, k }
    }

    /// Modes per element (1 for Q4, 4 for H8).
    pub fn modes(&self) -> usize {
        self.modes
    }

    /// `X_m` of element e.
    pub fn x(&self, e: usize, m: usize) -> [f64; 3] {
        self.x[e * self.modes + m]
    }

    /// The spring stiffness of every element (N/m; 2D per unit thickness).
    pub fn stiffness(&self) -> &[f64] {
        &self.k
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::material::{LinearElastic, Material};
    use crate::fem::solid::{Integration, Solid};
    use crate::math::{Dim, Vector, D3};

    #[test]
    fn the_base_tables_are_the_corner_products() {
        for (kind, modes) in [(ElementKind::Hex8, 4), (ElementKind::Quad4, 1)] {
            for (a, c) in kind.corners().iter().enumerate() {
                let p = [c[0] * c[1], c[1] * c[2], c[2] * c[0], c[0] * c[1] * c[2]];
                for (m, pm) in p.iter().enumerate().take(modes) {
                    assert_eq!(base_vector(kind.nodes(), a, m), *pm);
                }
            }
        }
    }

    /// On a distorted H8, through the element pass: a linear field makes no hourglass force
    /// and no energy; a pure hourglass field stores `k sum_m q_m^2 / 2` with `q_m = gamma_m .
    /// u` and `gamma_a = h_a - g_a . X` formed here independently (the pass never forms
    /// them), and the forces are the energy's gradient (`f . u = 2 E`).
    #[test]
    fn the_springs_are_flanagan_belytschko_s() {
        let kind = ElementKind::Hex8;
        let mut xe: Vec<[f64; 3]> = kind
            .corners()
            .iter()
            .map(|c| [0.5 * (c[0] + 1.0), 0.5 * (c[1] + 1.0), 0.5 * (c[2] + 1.0)])
            .collect();
        xe[6] = [1.2, 1.1, 0.9];
        xe[1] = [0.9, -0.1, 0.05];
        // the mean gradients and the volume by the full rule
        let mut g = [[0.0; 3]; 8];
        let mut v = 0.0;
        for q in &kind.quadrature() {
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
        let mat = LinearElastic::new(2e11, 0.25, 7800.0, None);
        let solid = |kappa: f64| {
            Solid::<D3, LinearElastic>::with_integration(
                mesh.clone(),
                mat,
                Integration::Reduced { hourglass: kappa },
            )
            .unwrap()
        };
        let kappa = 0.1;
        let p_modulus = mat.density * mat.wave_speed().powi(2);
        let k = kappa * p_modulus * v * g.iter().flatten().map(|c| c * c).sum::<f64>() / 3.0;
        let (mut s, mut s0) = (solid(kappa), solid(0.0));
        // a linear field u = c + A x: the springs add nothing
        let a = [[0.3, -0.2, 0.1], [0.05, 0.4, -0.3], [0.2, 0.1, -0.25]];
        for (u, x) in s.u.iter_mut().zip(&xe) {
            let mut c = [0.7e-3, -0.4e-3, 0.2e-3];
            for i in 0..3 {
                for j in 0..3 {
                    c[i] += 1e-3 * a[i][j] * x[j];
                }
            }
            *u = D3::v_from(&c);
        }
        s0.u = s.u.clone();
        let (e, e0) = (s.internal_forces(), s0.internal_forces());
        assert!(
            s.hourglass_energy().abs() < 1e-12 * e,
            "{}",
            s.hourglass_energy()
        );
        assert!((e - e0).abs() < 1e-12 * e);
        let scale = s0.f_int.iter().map(|f| f.norm()).fold(0.0, f64::max);
        for (f, f0) in s.f_int.iter().zip(&s0.f_int) {
            assert!((*f - *f0).norm() < 1e-12 * scale);
        }
        // a pure hourglass field u_x = h_1 (xi eta): on a distorted element the other
        // modes' vectors see it too
        let h = |a: usize, m: usize| base_vector(8, a, m);
        let u: Vec<f64> = (0..8).map(|a| 1e-3 * h(a, 0)).collect();
        for (ua, &c) in s.u.iter_mut().zip(&u) {
            *ua = D3::v_from(&[c, 0.0, 0.0]);
        }
        let e = s.internal_forces();
        let q2: f64 = (0..4)
            .map(|m| {
                let mut x = [0.0; 3];
                for (b, xb) in xe.iter().enumerate() {
                    for i in 0..3 {
                        x[i] += h(b, m) * xb[i];
                    }
                }
                let gamma = |a: usize| h(a, m) - (0..3).map(|j| g[a][j] * x[j]).sum::<f64>();
                (0..8).map(|a| gamma(a) * u[a]).sum::<f64>().powi(2)
            })
            .sum();
        let hg = s.hourglass_energy();
        assert!(
            hg > 0.0 && (hg - 0.5 * k * q2).abs() < 1e-12 * hg,
            "{hg} {}",
            0.5 * k * q2
        );
        // the force is the energy's gradient: f . u = 2 E (the mean strain's part included)
        let fu: f64 = s.f_int.iter().zip(&u).map(|(f, u)| f.to3()[0] * u).sum();
        assert!((fu - 2.0 * e).abs() < 1e-12 * e, "{fu} {e}");
    }
}
