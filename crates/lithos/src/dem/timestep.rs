//! The critical time step, eqs. (16)-(18), as a guaranteed bound.
//!
//! Central difference is stable for `dt <= 2 / omega_max`, omega_max^2 the largest eigenvalue
//! of `M^-1/2 K M^-1/2` over all translational and rotational degrees of freedom. A
//! per-contact estimate is not a bound (on a hexagonal lattice it is about twice too large),
//! so lithos bounds the eigenvalue by the block Gershgorin theorem: with one block per
//! particle's translation and one per its rotation,
//! `lambda_max <= max_a sum_b ||A_ab||_2`, `A = M^-1/2 K M^-1/2`.
//!
//! A pair with normal `n`, stiffnesses `k_n, k_t` and contact-point distances `s_i, s_j`
//! contributes (docs/theory.md derives it):
//! - diagonal: translation `D = k_t I + (k_n - k_t) n n^T`, rotation `k_t s_i^2 (I - n n^T)`
//!   (2D: `k_t s_i^2`), translation-rotation coupling `k_t s_i [n]x` (summed over the pairs
//!   before taking norms: on a symmetric lattice they cancel);
//! - off-diagonal norms: `max(k_n, k_t)` (u-u), `k_t s_j` (u_i-theta_j), `k_t s_i` (theta_i-u_j),
//!   `k_t s_i s_j` (theta-theta).
//!
//! Every listed pair counts, touching or not (any of them may touch before the next rebuild),
//! intact bonds with the bond's stiffness, the rest with the contact law's; walls add diagonal
//! terms. Prescribed and fixed particles are not degrees of freedom: their off-diagonal blocks
//! drop out.

use super::contact::{Bond, ContactLaw};
use super::pairs::{Pairs, NO_BOND};
use super::particles::{Motion, Particles};
use super::walls::Wall;
use crate::math::{Dim, Vector};

/// Row sums of one particle's blocks.
#[derive(Clone, Copy, Default)]
struct Rows {
    /// Symmetric 3x3 translation diagonal block (xx, yy, zz, xy, xz, yz).
    dt: [f64; 6],
    /// Symmetric rotation diagonal block (3D), or its only entry in slot 0 (2D).
    dr: [f64; 6],
    /// Sum of k_t s n (translation-rotation coupling of the particle with itself).
    coupling: [f64; 3],
    off_t: f64,
    off_r: f64,
}

fn add_sym(m: &mut [f64; 6], a: f64, b: f64, n: [f64; 3]) {
    // a I + b n n^T
    m[0] += a + b * n[0] * n[0];
    m[1] += a + b * n[1] * n[1];
    m[2] += a + b * n[2] * n[2];
    m[3] += b * n[0] * n[1];
    m[4] += b * n[0] * n[2];
    m[5] += b * n[1] * n[2];
}

/// Upper bound on the spectral radius of a symmetric 3x3 block: its largest absolute row sum.
fn sym_norm_bound(m: &[f64; 6], d: usize) -> f64 {
    if d == 2 {
        let r0 = m[0].abs() + m[3].abs();
        let r1 = m[3].abs() + m[1].abs();
        return r0.max(r1);
    }
    let r0 = m[0].abs() + m[3].abs() + m[4].abs();
    let r1 = m[3].abs() + m[1].abs() + m[5].abs();
    let r2 = m[4].abs() + m[5].abs() + m[2].abs();
    r0.max(r1).max(r2)
}

/// Guaranteed upper bound on omega_max^2 of the particle network.
///
/// With no free particle the bound is taken as if all particles were free, so that a run of
/// driven particles only still gets a step that would resolve their contacts.
pub fn omega_max_squared<D: Dim>(
    p: &Particles<D>,
    pairs: &Pairs<D>,
    bonds: &[Bond<D>],
    law: &ContactLaw,
    walls: &[Wall<D>],
    domain: &super::grid::Domain,
) -> f64 {
    let lam = bound(p, pairs, bonds, law, walls, domain, false);
    if lam > 0.0 {
        lam
    } else {
        bound(p, pairs, bonds, law, walls, domain, true)
    }
}

fn bound<D: Dim>(
    p: &Particles<D>,
    pairs: &Pairs<D>,
    bonds: &[Bond<D>],
    law: &ContactLaw,
    walls: &[Wall<D>],
    domain: &super::grid::Domain,
    all_free: bool,
) -> f64 {
    let n = p.len();
    let mut rows = vec![Rows::default(); n];
    // degrees of freedom: translation of free particles, rotation of free and coupled ones
    // (a coupled particle's translation follows the finite elements, its rotation is its own)
    let trans = |k: usize| all_free || p.motion[k] == Motion::Free;
    let rot = |k: usize| trans(k) || p.motion[k] == Motion::Coupled;
    for k in 0..pairs.len() {
        let (i, j) = (pairs.i[k] as usize, pairs.j[k] as usize);
        let (kn, kt) = match pairs.bond[k] {
            b if b != NO_BOND && bonds[b as usize].intact => {
                (bonds[b as usize].law.kn, bonds[b as usize].law.kt)
            }
            _ => (law.kn, law.kt),
        };
        // a coupling's weighted pair is that much softer
        let wgt = pairs.weight.get(k).copied().unwrap_or(1.0);
        let (kn, kt) = (kn * wgt, kt * wgt);
        let branch = domain.delta::<D>(p.x[i], p.x[j]);
        let d = branch.norm();
        if d == 0.0 {
            continue;
        }
        let nv = (branch * (1.0 / d)).to3();
        let s_i = (0.5 * (d + p.radius[i] - p.radius[j])).max(p.radius[i]);
        let s_j = (d - 0.5 * (d + p.radius[i] - p.radius[j])).max(p.radius[j]);
        let kmax = kn.max(kt);
        for (a, b, sa, sb, sign) in [(i, j, s_i, s_j, 1.0), (j, i, s_j, s_i, -1.0)] {
            if !rot(a) {
                continue;
            }
            let r = &mut rows[a];
            add_sym(&mut r.dt, kt, kn - kt, nv);
            if D::DR == 1 {
                r.dr[0] += kt * sa * sa;
            } else {
                add_sym(&mut r.dr, kt * sa * sa, -kt * sa * sa, nv);
            }
            for (c, nq) in r.coupling.iter_mut().zip(nv) {
                *c += sign * kt * sa * nq;
            }
            if trans(b) {
                r.off_t += kmax / (p.mass[a] * p.mass[b]).sqrt();
                r.off_r += kt * sa / (p.inertia[a] * p.mass[b]).sqrt();
            }
            if rot(b) {
                r.off_t += kt * sb / (p.mass[a] * p.inertia[b]).sqrt();
                r.off_r += kt * sa * sb / (p.inertia[a] * p.inertia[b]).sqrt();
            }
        }
    }
    for w in walls {
        let nv = w.normal.to3();
        for &c in &w.contacts {
            let a = c as usize;
            if !rot(a) {
                continue;
            }
            let s = p.radius[a];
            let r = &mut rows[a];
            add_sym(&mut r.dt, w.law.kt, w.law.kn - w.law.kt, nv);
            if D::DR == 1 {
                r.dr[0] += w.law.kt * s * s;
            } else {
                add_sym(&mut r.dr, w.law.kt * s * s, -w.law.kt * s * s, nv);
            }
            // lever from the centre to the contact point is -s n (pairs: +s_i n for i)
            for (c, nq) in r.coupling.iter_mut().zip(nv) {
                *c -= w.law.kt * s * nq;
            }
        }
    }
    let mut lam: f64 = 0.0;
    for (a, r) in rows.iter().enumerate() {
        if !rot(a) {
            continue;
        }
        let (m, jj) = (p.mass[a], p.inertia[a]);
        let diag_r = if D::DR == 1 {
            r.dr[0].abs()
        } else {
            sym_norm_bound(&r.dr, 3)
        };
        if trans(a) {
            let c = (r.coupling[0].powi(2) + r.coupling[1].powi(2) + r.coupling[2].powi(2)).sqrt();
            let row_t = sym_norm_bound(&r.dt, D::D) / m + c / (m * jj).sqrt() + r.off_t;
            let row_r = diag_r / jj + c / (m * jj).sqrt() + r.off_r;
            lam = lam.max(row_t).max(row_r);
        } else {
            lam = lam.max(diag_r / jj + r.off_r);
        }
    }
    lam
}

/// Critical time step 2 / omega_max from the bound (infinite with nothing to integrate).
pub fn critical_time_step<D: Dim>(
    p: &Particles<D>,
    pairs: &Pairs<D>,
    bonds: &[Bond<D>],
    law: &ContactLaw,
    walls: &[Wall<D>],
    domain: &super::grid::Domain,
) -> f64 {
    let lam = omega_max_squared(p, pairs, bonds, law, walls, domain);
    if lam > 0.0 {
        2.0 / lam.sqrt()
    } else {
        f64::INFINITY
    }
}
