//! Porosity, coordination numbers, fabric and overlap of a particle packing.

use crate::dem::pairs::NO_BOND;
use crate::math::{Dim, Vector};
use crate::world::World;

/// Porosity `n = 1 - (particle volume in the box) / (box volume)` over the box `[lo, hi]`.
/// Particles wholly inside count whole, particles cut by the box's faces by the part inside
/// (a midpoint quadrature on a 64^D grid over the particle's bounding square or cube).
/// Overlapping volume between particles counts twice: at the mean overlaps of a specimen
/// (below 1e-3 of the diameter) this adds about Z x 1e-3 x (contact-lens area), far below the
/// porosity's tolerance; the mean overlap is reported beside it.
pub fn porosity<D: Dim>(w: &World<D>, lo: &[f64], hi: &[f64]) -> f64 {
    let d = D::D;
    let box_vol: f64 = (0..d).map(|k| hi[k] - lo[k]).product();
    let mut solid = 0.0;
    let n = 64usize;
    for (x, &r) in w.particles.x.iter().zip(&w.particles.radius) {
        let c = x.to3();
        let inside = (0..d).all(|k| c[k] - r >= lo[k] && c[k] + r <= hi[k]);
        let outside = (0..d).any(|k| c[k] + r <= lo[k] || c[k] - r >= hi[k]);
        if inside {
            solid += D::particle_volume(r);
        } else if !outside {
            let h = 2.0 * r / n as f64;
            let cells = if d == 2 { n * n } else { n * n * n };
            let mut count = 0usize;
            for q in 0..cells {
                let idx = [q % n, (q / n) % n, q / (n * n)];
                let mut p = [0.0; 3];
                let mut rr = 0.0;
                for k in 0..d {
                    p[k] = c[k] - r + (idx[k] as f64 + 0.5) * h;
                    rr += (p[k] - c[k]).powi(2);
                }
                if rr <= r * r && (0..d).all(|k| p[k] >= lo[k] && p[k] <= hi[k]) {
                    count += 1;
                }
            }
            // scale the count so that a whole particle gets exactly its volume
            let full = (0..cells)
                .filter(|&q| {
                    let idx = [q % n, (q / n) % n, q / (n * n)];
                    (0..d)
                        .map(|k| (-r + (idx[k] as f64 + 0.5) * h).powi(2))
                        .sum::<f64>()
                        <= r * r
                })
                .count();
            solid += D::particle_volume(r) * count as f64 / full as f64;
        }
    }
    1.0 - solid / box_vol
}

/// Coordination numbers of a packing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coordination {
    /// 2 x touching pairs (gap below 1e-9 of r_i + r_j, round-off of a lattice, or an intact
    /// bond) / particles.
    pub geometric: f64,
    /// 2 x intact bonds / particles.
    pub bond: f64,
    /// The same over force-carrying contacts, rattlers (particles with fewer than d + 1 such
    /// contacts, found iteratively) excluded.
    pub mechanical: f64,
    pub rattlers: usize,
}

/// Coordination numbers from the neighbour list at the current positions.
pub fn coordination<D: Dim>(w: &World<D>) -> Coordination {
    let p = &w.particles;
    let n = p.len();
    let mut touching = vec![];
    for k in 0..w.pairs.len() {
        let (i, j) = (w.pairs.i[k] as usize, w.pairs.j[k] as usize);
        let bonded = w.pairs.bond[k] != NO_BOND && w.bonds[w.pairs.bond[k] as usize].intact;
        let sum = p.radius[i] + p.radius[j];
        let gap = w.domain.delta::<D>(p.x[i], p.x[j]).norm() - sum;
        if bonded || gap <= 1e-9 * sum {
            touching.push((i, j));
        }
    }
    let bonds = w.bonds.iter().filter(|b| b.intact).count();
    // rattlers: remove particles with fewer than d + 1 contacts until none is left
    let mut alive = vec![true; n];
    loop {
        let mut count = vec![0usize; n];
        for &(i, j) in &touching {
            if alive[i] && alive[j] {
                count[i] += 1;
                count[j] += 1;
            }
        }
        let mut changed = false;
        for k in 0..n {
            if alive[k] && count[k] < D::D + 1 {
                alive[k] = false;
                changed = true;
            }
        }
        if !changed {
            let kept = alive.iter().filter(|&&a| a).count();
            let contacts = touching
                .iter()
                .filter(|&&(i, j)| alive[i] && alive[j])
                .count();
            return Coordination {
                geometric: 2.0 * touching.len() as f64 / n.max(1) as f64,
                bond: 2.0 * bonds as f64 / n.max(1) as f64,
                mechanical: if kept > 0 {
                    2.0 * contacts as f64 / kept as f64
                } else {
                    0.0
                },
                rattlers: n - kept,
            };
        }
    }
}

/// Fabric anisotropy of the touching pairs: with `F = (1/N_c) sum n (x) n` (trace 1),
/// `a = (lambda_max - lambda_min) / (tr F / d)`; 0 for an isotropic fabric.
pub fn fabric_anisotropy<D: Dim>(w: &World<D>) -> f64 {
    let p = &w.particles;
    let mut f = [[0.0; 3]; 3];
    let mut count = 0usize;
    for k in 0..w.pairs.len() {
        let (i, j) = (w.pairs.i[k] as usize, w.pairs.j[k] as usize);
        let b = w.domain.delta::<D>(p.x[i], p.x[j]);
        let d = b.norm();
        let bonded = w.pairs.bond[k] != NO_BOND && w.bonds[w.pairs.bond[k] as usize].intact;
        let sum = p.radius[i] + p.radius[j];
        if d == 0.0 || !(bonded || d - sum <= 1e-9 * sum) {
            continue;
        }
        let n = (b * (1.0 / d)).to3();
        for (fi, ni) in f.iter_mut().zip(n) {
            for (fij, nj) in fi.iter_mut().zip(n) {
                *fij += ni * nj;
            }
        }
        count += 1;
    }
    if count == 0 {
        return 0.0;
    }
    let dd = D::D;
    let eig = symmetric_eigenvalues(&f, dd);
    let (mx, mn) = eig
        .iter()
        .take(dd)
        .fold((f64::NEG_INFINITY, f64::INFINITY), |(a, b), &e| {
            (a.max(e), b.min(e))
        });
    (mx - mn) / (count as f64) / (1.0 / dd as f64)
}

/// Eigenvalues of the upper-left `d x d` block of a symmetric 3x3 matrix (closed form).
fn symmetric_eigenvalues(m: &[[f64; 3]; 3], d: usize) -> [f64; 3] {
    if d == 2 {
        let (a, b, c) = (m[0][0], m[0][1], m[1][1]);
        let mean = 0.5 * (a + c);
        let r = (0.25 * (a - c).powi(2) + b * b).sqrt();
        return [mean + r, mean - r, 0.0];
    }
    // trigonometric solution for a symmetric 3x3 matrix
    let p1 = m[0][1].powi(2) + m[0][2].powi(2) + m[1][2].powi(2);
    let q = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
    if p1 == 0.0 {
        return [m[0][0], m[1][1], m[2][2]];
    }
    let p2 = (m[0][0] - q).powi(2) + (m[1][1] - q).powi(2) + (m[2][2] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let bm = |i: usize, j: usize| (m[i][j] - if i == j { q } else { 0.0 }) / p;
    let det = bm(0, 0) * (bm(1, 1) * bm(2, 2) - bm(1, 2) * bm(2, 1))
        - bm(0, 1) * (bm(1, 0) * bm(2, 2) - bm(1, 2) * bm(2, 0))
        + bm(0, 2) * (bm(1, 0) * bm(2, 1) - bm(1, 1) * bm(2, 0));
    let phi = (0.5 * det).clamp(-1.0, 1.0).acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    [e1, 3.0 * q - e1 - e3, e3]
}

/// Mean overlap of the touching unbonded-or-bonded pairs with positive overlap, relative to
/// the mean particle diameter (0 without overlaps).
pub fn mean_relative_overlap<D: Dim>(w: &World<D>) -> f64 {
    let p = &w.particles;
    let (mut sum, mut count) = (0.0, 0usize);
    for k in 0..w.pairs.len() {
        let (i, j) = (w.pairs.i[k] as usize, w.pairs.j[k] as usize);
        let ov = p.radius[i] + p.radius[j] - w.domain.delta::<D>(p.x[i], p.x[j]).norm();
        if ov > 0.0 {
            sum += ov;
            count += 1;
        }
    }
    let mean_d = 2.0 * p.radius.iter().sum::<f64>() / p.len().max(1) as f64;
    if count == 0 {
        0.0
    } else {
        sum / count as f64 / mean_d
    }
}
