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

    /// The fraction of the ball (disc) of radius `r` at `c` inside the region: a midpoint
    /// quadrature on an `n`^d grid of cells over its bounding cube, each cell weighted by the
    /// share of it on the inner side of the ball's surface and of the region's boundary,
    /// taken linearly in the signed distance of its centre, `clamp(1/2 - s / h)` (h the cell
    /// width). That is exact for a flat boundary through a row of cells, so the error falls as
    /// n^-2 rather than the n^-1 of counting whole cells. Exactly 1 (0) where the ball is wholly
    /// inside (outside).
    pub fn ball_fraction(&self, c: &[f64; 3], r: f64, d: usize, n: usize) -> f64 {
        // the signed distance is exact inside and a lower bound outside: both tests are safe
        let sd = self.signed_distance(c);
        if sd <= -r {
            return 1.0;
        }
        if sd >= r {
            return 0.0;
        }
        // a box face alone cuts the ball: the segment (cap) in closed form
        if let Region::Box { lo, hi } = self {
            let mut cut = None;
            let mut faces = 0;
            for k in 0..d {
                for h in [c[k] - lo[k], hi[k] - c[k]] {
                    if h < r {
                        faces += 1;
                        cut = Some(h);
                    }
                }
            }
            if let (1, Some(h)) = (faces, cut) {
                return ball_fraction_beyond_plane(r, h, d);
            }
        }
        self.ball_fraction_quadrature(c, r, d, n)
    }

    /// The quadrature of [`Region::ball_fraction`], for a ball that crosses the boundary.
    pub fn ball_fraction_quadrature(&self, c: &[f64; 3], r: f64, d: usize, n: usize) -> f64 {
        let cells = n.pow(d as u32);
        let h = 2.0 * r / n as f64;
        let share = |s: f64| (0.5 - s / h).clamp(0.0, 1.0);
        let (mut inside, mut ball) = (0.0, 0.0);
        for q in 0..cells {
            let idx = [q % n, (q / n) % n, q / (n * n)];
            let mut p = [0.0; 3];
            let mut rr = 0.0;
            for k in 0..d {
                p[k] = c[k] - r + (idx[k] as f64 + 0.5) * h;
                rr += (p[k] - c[k]).powi(2);
            }
            let in_ball = share(rr.sqrt() - r);
            if in_ball > 0.0 {
                // normalised by the ball's own quadrature, so that a whole ball gets exactly 1
                ball += in_ball;
                inside += in_ball * share(self.signed_distance(&p));
            }
        }
        inside / ball.max(f64::MIN_POSITIVE)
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

/// The fraction of a ball (disc) of radius r on the side of a plane at signed distance h
/// from its centre (h > 0: the centre inside): one minus the segment (2D) or cap (3D) beyond.
fn ball_fraction_beyond_plane(r: f64, h: f64, d: usize) -> f64 {
    let h = h.clamp(-r, r);
    let pi = std::f64::consts::PI;
    if d == 2 {
        let segment = r * r * (h / r).acos() - h * (r * r - h * h).sqrt();
        1.0 - segment / (pi * r * r)
    } else {
        let cap = pi * (r - h).powi(2) * (2.0 * r + h) / 3.0;
        1.0 - cap / (4.0 / 3.0 * pi * r * r * r)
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
/// (`Region::ball_fraction` on a 64^D grid over the particle's bounding square or cube).
/// Overlapping volume between particles counts twice: at the mean overlaps of a specimen
/// (below 1e-3 of the diameter) this adds about Z x 1e-3 x (contact-lens area), far below the
/// porosity's tolerance; the mean overlap is reported beside it.
pub fn porosity_in<D: Dim>(w: &World<D>, region: &Region) -> f64 {
    let d = D::D;
    // quadrature cells where a particle crosses a corner or a curved boundary: 64^2 in 2D,
    // 16^3 in 3D (a 3D cap within about 1e-3 of the particle)
    let n = if d == 2 { 64 } else { 16 };
    let mut solid = 0.0;
    for (x, &r) in w.particles.x.iter().zip(&w.particles.radius) {
        solid += D::particle_volume(r) * region.ball_fraction(&x.to3(), r, d, n);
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
        let gap = w.model.domain.delta::<D>(p.x[i], p.x[j]).norm() - sum;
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
        let b = w.model.domain.delta::<D>(p.x[i], p.x[j]);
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
        let ov = p.radius[i] + p.radius[j] - w.model.domain.delta::<D>(p.x[i], p.x[j]).norm();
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

#[cfg(test)]
mod tests {
    use super::Region;

    /// The part of a ball on one side of a plane a third of the radius from its centre:
    /// the circular segment (2D) and the spherical cap (3D) in closed form.
    #[test]
    fn ball_fraction_of_a_cut_ball() {
        let (r, h) = (1.0f64, 1.0 / 3.0);
        let c = [0.1234, -0.31, 0.27];
        let pi = std::f64::consts::PI;
        // the region x <= c_x + h: all of the ball but the part beyond the plane
        let b2 = Region::Box {
            lo: vec![-10.0, -10.0],
            hi: vec![c[0] + h, 10.0],
        };
        let segment = r * r * (h / r).acos() - h * (r * r - h * h).sqrt();
        let exact2 = 1.0 - segment / (pi * r * r);
        let b3 = Region::Box {
            lo: vec![-10.0, -10.0, -10.0],
            hi: vec![c[0] + h, 10.0, 10.0],
        };
        let cap = pi * (r - h).powi(2) * (2.0 * r + h) / 3.0;
        let exact3 = 1.0 - cap / (4.0 / 3.0 * pi * r * r * r);
        let f2 = b2.ball_fraction_quadrature(&c, r, 2, 64);
        let f3 = b3.ball_fraction_quadrature(&c, r, 3, 32);
        println!("2D {f2} vs {exact2}, 3D {f3} vs {exact3}");
        assert!((f2 - exact2).abs() < 1e-4, "{f2} vs {exact2}");
        assert!((f3 - exact3).abs() < 1e-3, "{f3} vs {exact3}");
        // a ball cut by one box face alone gets the closed form (the quadrature above is
        // its independent check); by two (a corner) the quadrature
        assert!((b2.ball_fraction(&c, r, 2, 64) - exact2).abs() < 1e-14);
        assert!((b3.ball_fraction(&c, r, 3, 32) - exact3).abs() < 1e-14);
        let corner = Region::Box {
            lo: vec![-10.0, -10.0],
            hi: vec![c[0], c[1]],
        };
        let q = corner.ball_fraction(&c, r, 2, 64);
        assert!((q - 0.25).abs() < 1e-4, "{q}");
        // a curved boundary: the lens of the disc with a circle, in closed form
        let circle = Region::Circle {
            centre: [c[0] + 1.6, c[1]],
            radius: 1.5,
        };
        let lens = crate::averaging::intersection_measure::<crate::math::D2>(r, 1.5, 1.6);
        let f = circle.ball_fraction(&c, r, 2, 64);
        println!("lens {f} vs {}", lens / (pi * r * r));
        assert!((f - lens / (pi * r * r)).abs() < 1e-4);
        // wholly inside: exactly one
        assert_eq!(b2.ball_fraction(&[0.0, 0.0, 0.0], 0.1, 2, 64), 1.0);
    }
}
