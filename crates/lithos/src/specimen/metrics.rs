//! Porosity, coordination numbers, fabric and overlap of a particle packing.

use crate::dem::pairs::NO_BOND;
use crate::math::{Dim, Vector};
use crate::world::World;

/// A region of space a porosity is measured over.
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    Box {
        lo: Vec<f64>,
        hi: Vec<f64>,
    },
    /// 2D.
    Circle {
        centre: [f64; 2],
        radius: f64,
    },
    /// 3D, its axis along coordinate `axis` (2: z, a UCS core; 1: y, a Brazilian disc);
    /// `centre` in the two other coordinates (in order), `z` the range along the axis.
    Cylinder {
        centre: [f64; 2],
        radius: f64,
        z: [f64; 2],
        axis: usize,
    },
}

/// The two coordinates across a cylinder's axis, in order.
fn across(axis: usize) -> (usize, usize) {
    match axis {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    }
}

impl Region {
    /// A signed distance: negative inside, exact inside, a lower bound of the distance
    /// outside (the largest of the distances to the bounding faces).
    pub fn signed_distance(&self, p: &[f64; 3]) -> f64 {
        match self {
            Region::Box { lo, hi } => (0..lo.len())
                .map(|k| (lo[k] - p[k]).max(p[k] - hi[k]))
                .fold(f64::NEG_INFINITY, f64::max),
            Region::Circle { centre, radius } => {
                ((p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2)).sqrt() - radius
            }
            Region::Cylinder {
                centre,
                radius,
                z,
                axis,
            } => {
                let (a, b) = across(*axis);
                let radial =
                    ((p[a] - centre[0]).powi(2) + (p[b] - centre[1]).powi(2)).sqrt() - radius;
                radial.max(z[0] - p[*axis]).max(p[*axis] - z[1])
            }
        }
    }

    pub fn contains(&self, p: &[f64; 3]) -> bool {
        self.signed_distance(p) <= 0.0
    }

    /// Area (2D) or volume (3D).
    pub fn measure(&self) -> f64 {
        match self {
            Region::Box { lo, hi } => (0..lo.len()).map(|k| hi[k] - lo[k]).product(),
            Region::Circle { radius, .. } => std::f64::consts::PI * radius * radius,
            Region::Cylinder { radius, z, .. } => {
                std::f64::consts::PI * radius * radius * (z[1] - z[0])
            }
        }
    }

    /// The region `by` inside this one's boundary.
    pub fn shrunk(&self, by: f64) -> Region {
        match self {
            Region::Box { lo, hi } => Region::Box {
                lo: lo.iter().map(|x| x + by).collect(),
                hi: hi.iter().map(|x| x - by).collect(),
            },
            Region::Circle { centre, radius } => Region::Circle {
                centre: *centre,
                radius: radius - by,
            },
            Region::Cylinder {
                centre,
                radius,
                z,
                axis,
            } => Region::Cylinder {
                centre: *centre,
                radius: radius - by,
                z: [z[0] + by, z[1] - by],
                axis: *axis,
            },
        }
    }
}

/// Porosity `n = 1 - (particle volume in the box) / (box volume)` over the box `[lo, hi]`.
pub fn porosity<D: Dim>(w: &World<D>, lo: &[f64], hi: &[f64]) -> f64 {
    porosity_in(
        w,
        &Region::Box {
            lo: lo.to_vec(),
            hi: hi.to_vec(),
        },
    )
}

/// Porosity `n = 1 - (particle volume in the region) / (region's volume)`.
/// Particles wholly inside count whole, particles cut by the boundary by the part inside
/// (a midpoint quadrature on a 64^D grid over the particle's bounding square or cube).
/// Overlapping volume between particles counts twice: at the mean overlaps of a specimen
/// (below 1e-3 of the diameter) this adds about Z x 1e-3 x (contact-lens area), far below the
/// porosity's tolerance; the mean overlap is reported beside it.
pub fn porosity_in<D: Dim>(w: &World<D>, region: &Region) -> f64 {
    let d = D::D;
    let mut solid = 0.0;
    let n = 64usize;
    let cells = if d == 2 { n * n } else { n * n * n };
    for (x, &r) in w.particles.x.iter().zip(&w.particles.radius) {
        let c = x.to3();
        let sd = region.signed_distance(&c);
        if sd <= -r {
            solid += D::particle_volume(r);
        } else if sd < r {
            let h = 2.0 * r / n as f64;
            let (mut count, mut full) = (0usize, 0usize);
            for q in 0..cells {
                let idx = [q % n, (q / n) % n, q / (n * n)];
                let mut p = [0.0; 3];
                let mut rr = 0.0;
                for k in 0..d {
                    p[k] = c[k] - r + (idx[k] as f64 + 0.5) * h;
                    rr += (p[k] - c[k]).powi(2);
                }
                if rr <= r * r {
                    // scale the count so that a whole particle gets exactly its volume
                    full += 1;
                    if region.contains(&p) {
                        count += 1;
                    }
                }
            }
            solid += D::particle_volume(r) * count as f64 / full as f64;
        }
    }
    1.0 - solid / region.measure()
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
    /// contacts, wall contacts included, found iteratively) excluded.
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
    // wall contacts hold particles too (they count for the stability test, not for Z)
    let mut on_walls = vec![0usize; n];
    for wall in &w.walls {
        for &c in &wall.contacts {
            let k = c as usize;
            if p.radius[k] - wall.distance(p.x[k]) > 0.0 {
                on_walls[k] += 1;
            }
        }
    }
    let mut alive = vec![true; n];
    loop {
        let mut count = on_walls.clone();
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
    let eig = crate::math::symmetric_eigenvalues(&f, dd);
    let (mx, mn) = eig
        .iter()
        .take(dd)
        .fold((f64::NEG_INFINITY, f64::INFINITY), |(a, b), &e| {
            (a.max(e), b.min(e))
        });
    (mx - mn) / (count as f64) / (1.0 / dd as f64)
}

/// Mean overlap of the touching unbonded-or-bonded pairs with positive overlap, relative to
/// the mean particle diameter (0 without overlaps).
pub fn mean_relative_overlap<D: Dim>(w: &World<D>) -> f64 {
    overlaps(w).mean_relative()
}

/// The overlaps of the listed pairs: their sum (m), how many pairs overlap, and the mean
/// particle diameter they are measured against.
#[derive(Clone, Copy, Debug)]
pub struct Overlaps {
    pub sum: f64,
    pub count: usize,
    pub mean_diameter: f64,
}

impl Overlaps {
    /// Mean overlap of the overlapping pairs over the mean diameter (0 without overlaps).
    pub fn mean_relative(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum / self.count as f64 / self.mean_diameter
        }
    }
}

pub fn overlaps<D: Dim>(w: &World<D>) -> Overlaps {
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
    Overlaps {
        sum,
        count,
        mean_diameter: 2.0 * p.radius.iter().sum::<f64>() / p.len().max(1) as f64,
    }
}
