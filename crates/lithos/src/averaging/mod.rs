//! Micro-macro averaging (Sec. 4.2 of the paper): the stress of each particle, eq. (50).
//!
//! `sigma_p = (1/V_p) sum_c F^c (x) s^c`, `F^c` the force on p at contact c and `s^c` the
//! vector from p's centre to the contact point, on the branch line for particle pairs (the
//! point both partners share) and midway through the overlap for walls. This is the stress in
//! the solid: on a lattice it is 1/(solid fraction) times the continuum stress.

use crate::dem::grid::CellList;
use crate::dem::pairs::Kinematics;
use crate::math::{Dim, Vector};
use crate::specimen::metrics::Region;
use crate::world::World;

/// A 3x3 tensor, row-major: `t[i][j] = sum F_i s_j` (2D uses the upper-left 2x2 block).
pub type Tensor = [[f64; 3]; 3];

fn add_dyad(t: &mut Tensor, f: [f64; 3], s: [f64; 3], scale: f64) {
    for i in 0..3 {
        for j in 0..3 {
            t[i][j] += scale * f[i] * s[j];
        }
    }
}

/// `V_p sigma_p` of every particle (the sums of eq. 50 before the division by the volume),
/// at the current positions, contact forces evaluated as at rest.
pub fn particle_moments<D: Dim>(w: &World<D>) -> Vec<Tensor> {
    let p = &w.particles;
    let mut out = vec![[[0.0; 3]; 3]; p.len()];
    let kin = Kinematics::of(p);
    w.pairs.for_each_force(
        &kin,
        &w.bonds,
        &w.model.contacts,
        &w.model.domain,
        |i, j, f, xc| {
            // force on j is f, on i it is -f; both at the shared point xc
            let (si, sj) = (
                w.model.domain.delta::<D>(p.x[i], xc),
                w.model.domain.delta::<D>(p.x[j], xc),
            );
            add_dyad(&mut out[i], (-f).to3(), si.to3(), 1.0);
            add_dyad(&mut out[j], f.to3(), sj.to3(), 1.0);
        },
    );
    for wall in &w.walls {
        wall.for_each_force_at_rest(&p.x, &p.radius, |k, f, s| {
            add_dyad(&mut out[k], f.to3(), s.to3(), 1.0)
        });
    }
    out
}

/// Stress of every particle, eq. (50): `particle_moments / V_p`.
pub fn particle_stresses<D: Dim>(w: &World<D>) -> Vec<Tensor> {
    particle_moments(w)
        .into_iter()
        .zip(&w.particles.radius)
        .map(|(mut t, &r)| {
            let v = D::particle_volume(r);
            for row in t.iter_mut() {
                for x in row.iter_mut() {
                    *x /= v;
                }
            }
            t
        })
        .collect()
}

/// Plane elastic constants of a regular hexagonal lattice of bonded discs (spacing L, bond
/// stiffnesses k_n, k_t in Pa): an affine strain with the particles not rotating is in
/// equilibrium there (every particle is a centre of symmetry, the shear torques cancel), so
/// `sigma = (1/A) sum_bonds F (x) s` with the cell area `A = sqrt(3)/2 L^2` gives
/// `lambda = sqrt(3)(k_n - k_t)/4`, `mu = sqrt(3)(k_n + k_t)/4`, i.e.
/// `E = 2 sqrt(3) k_n (k_n + k_t)/(3 k_n + k_t)`, `nu = (k_n - k_t)/(3 k_n + k_t)`
/// (docs/theory.md). These are continuum (cell-averaged) values, not stresses in the solid.
pub fn hexagonal_lattice_constants(kn: f64, kt: f64) -> (f64, f64) {
    let s3 = 3f64.sqrt();
    (
        2.0 * s3 * kn * (kn + kt) / (3.0 * kn + kt),
        (kn - kt) / (3.0 * kn + kt),
    )
}

/// Area (2D) or volume (3D) of the intersection of a particle of radius `r` with a circular
/// (spherical) RVE of radius `big_r`, centres `d` apart, eq. (37).
pub fn intersection_measure<D: Dim>(r: f64, big_r: f64, d: f64) -> f64 {
    if d >= r + big_r {
        return 0.0;
    }
    let small = r.min(big_r);
    if d <= (big_r - r).abs() {
        return D::particle_volume(small);
    }
    if D::D == 2 {
        let a1 = ((d * d + r * r - big_r * big_r) / (2.0 * d * r))
            .clamp(-1.0, 1.0)
            .acos();
        let a2 = ((d * d + big_r * big_r - r * r) / (2.0 * d * big_r))
            .clamp(-1.0, 1.0)
            .acos();
        let k = (-d + r + big_r) * (d + r - big_r) * (d - r + big_r) * (d + r + big_r);
        r * r * a1 + big_r * big_r * a2 - 0.5 * k.max(0.0).sqrt()
    } else {
        std::f64::consts::PI
            * (big_r + r - d).powi(2)
            * (d * d + 2.0 * d * r - 3.0 * r * r + 2.0 * d * big_r + 6.0 * r * big_r
                - 3.0 * big_r * big_r)
            / (12.0 * d)
    }
}

/// Cells per side of the grid that measures the part of an RVE inside the body
/// (`Region::ball_fraction`: 1e-4 of the ball in 2D, 1e-3 in 3D against closed forms).
const BODY_GRID: [usize; 2] = [64, 32];

/// RVE average of the stress, eqs. (36) and (51): `(1/V) sum_p (V_p cap V) sigma_p` over a
/// circular (spherical) RVE of radius `radius` at `centre`, from the particles' moments
/// `V_p sigma_p`. With a `body`, an RVE that crosses the body's boundary is cut by it: `V`
/// is the part of the ball inside the body (eq. 36 averages over the material only), so
/// that the RVE at a free surface reads the stress there instead of a fraction of it.
pub fn rve_stress<D: Dim>(
    w: &World<D>,
    moments: &[Tensor],
    centre: D::V,
    radius: f64,
    body: Option<&Region>,
) -> Tensor {
    rve_stress_near(w, moments, None, centre, radius, body)
}

/// The particles of a world sorted into cells, for RVEs taken many times at one state (a
/// measurement's two RVEs, a picture's RVE at every particle, an averaging grid): an RVE then
/// visits the particles near it only.
pub struct RveCells {
    cells: CellList,
    r_max: f64,
}

impl RveCells {
    /// None in a periodic domain (the cells' search does not wrap: a full scan then).
    pub fn of<D: Dim>(w: &World<D>) -> Option<Self> {
        let p = &w.particles;
        if w.model.domain.any_periodic() || p.is_empty() {
            return None;
        }
        let r_max = p.max_radius();
        let mut cells = CellList::default();
        cells.bin::<D>(&p.x, 2.0 * r_max, &w.model.domain);
        Some(Self { cells, r_max })
    }
}

/// `rve_stress`, the particles near the RVE found through `cells` (built at the world's
/// current positions) where given. Every particle the ball touches has its centre within
/// `radius + r_max` of the centre, so in the cells visited; their terms are summed in
/// increasing index, as the full scan sums them: the same bits.
pub fn rve_stress_near<D: Dim>(
    w: &World<D>,
    moments: &[Tensor],
    cells: Option<&RveCells>,
    centre: D::V,
    radius: f64,
    body: Option<&Region>,
) -> Tensor {
    let p = &w.particles;
    let mut t = [[0.0; 3]; 3];
    let mut add = |k: usize| {
        let d = w.model.domain.delta::<D>(centre, p.x[k]).norm();
        let share = intersection_measure::<D>(p.radius[k], radius, d);
        if share == 0.0 {
            return;
        }
        let f = share / D::particle_volume(p.radius[k]);
        for (ti, mi) in t.iter_mut().zip(&moments[k]) {
            for (tij, mij) in ti.iter_mut().zip(mi) {
                *tij += f * mij;
            }
        }
    };
    match cells {
        Some(c) => {
            let (x, reach) = (centre.to3(), radius + c.r_max);
            let mut near = vec![];
            c.cells.visit_box(
                [x[0] - reach, x[1] - reach, x[2] - reach],
                [x[0] + reach, x[1] + reach, x[2] + reach],
                |k| near.push(k),
            );
            near.sort_unstable();
            for k in near {
                add(k);
            }
        }
        None => (0..moments.len()).for_each(add),
    }
    let inside = body.map_or(1.0, |b| {
        b.ball_fraction(&centre.to3(), radius, D::D, BODY_GRID[D::D - 2])
    });
    let v = D::particle_volume(radius) * inside;
    if v <= 0.0 {
        return [[0.0; 3]; 3];
    }
    for row in t.iter_mut() {
        for x in row.iter_mut() {
            *x /= v;
        }
    }
    t
}

/// Averaged strain of a circular RVE, eq. (54) (Bardet & Proubet), in 2D: the RVE boundary is
/// the polygon through the centres of its boundary particles (those whose disc the RVE circle
/// cuts), in angular order, in the reference configuration (small strain), and the
/// displacements `x - x_ref` are interpolated linearly along its edges:
/// `eps = sym((1/A) sum_edges (u_a + u_b)/2 (x) n_e L_e)`. By the divergence theorem this is
/// exact for any affine displacement field and zero for an infinitesimal rotation. Returns
/// `None` with fewer than three boundary particles.
pub fn rve_strain_2d<D: Dim>(w: &World<D>, centre: D::V, radius: f64) -> Option<[[f64; 2]; 2]> {
    let p = &w.particles;
    let c = centre.to3();
    let mut ring: Vec<(f64, [f64; 2], [f64; 2])> = vec![];
    for k in 0..p.len() {
        let x = p.x_ref[k].to3();
        let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
        let d = (dx * dx + dy * dy).sqrt();
        if (d - radius).abs() < p.radius[k] {
            let u = (p.x[k] - p.x_ref[k]).to3();
            ring.push((dy.atan2(dx), [x[0], x[1]], [u[0], u[1]]));
        }
    }
    if ring.len() < 3 {
        return None;
    }
    ring.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut area, mut m) = (0.0, [[0.0; 2]; 2]);
    for q in 0..ring.len() {
        let (a, b) = (&ring[q], &ring[(q + 1) % ring.len()]);
        let (xa, xb) = (a.1, b.1);
        area += 0.5 * (xa[0] * xb[1] - xb[0] * xa[1]);
        // outward normal times length for counter-clockwise order: (dy, -dx)
        let nl = [xb[1] - xa[1], -(xb[0] - xa[0])];
        let um = [0.5 * (a.2[0] + b.2[0]), 0.5 * (a.2[1] + b.2[1])];
        for i in 0..2 {
            for j in 0..2 {
                m[i][j] += um[i] * nl[j];
            }
        }
    }
    let mut eps = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            eps[i][j] = 0.5 * (m[i][j] + m[j][i]) / area;
        }
    }
    Some(eps)
}

/// Averaged strain of a spherical (2D: circular) window by the least-squares affine fit of the
/// particles' displacements `x - x_ref` over the reference centres inside it: `H = (sum u' (x)
/// x') (sum x' (x) x')^-1` (primes: deviations from the means), `eps = sym(H)`. Exact for any
/// affine displacement field and zero for an infinitesimal rotation, in 2D and 3D (the 3D
/// counterpart of eq. 54, whose boundary polygon has no simple 3D form). Returns `None` with
/// fewer than `D + 2` particles in the window.
pub fn window_strain<D: Dim>(w: &World<D>, centre: D::V, radius: f64) -> Option<[[f64; 3]; 3]> {
    let d = D::D;
    let p = &w.particles;
    let inside: Vec<usize> = (0..p.len())
        .filter(|&k| (p.x_ref[k] - centre).norm() <= radius)
        .collect();
    if inside.len() < d + 2 {
        return None;
    }
    let n = inside.len() as f64;
    let (mut xm, mut um) = ([0.0; 3], [0.0; 3]);
    for &k in &inside {
        let (x, u) = (p.x_ref[k].to3(), (p.x[k] - p.x_ref[k]).to3());
        for i in 0..3 {
            xm[i] += x[i] / n;
            um[i] += u[i] / n;
        }
    }
    let (mut a, mut b) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
    for &k in &inside {
        let (x, u) = (p.x_ref[k].to3(), (p.x[k] - p.x_ref[k]).to3());
        for i in 0..d {
            for j in 0..d {
                a[i][j] += (x[i] - xm[i]) * (x[j] - xm[j]);
                b[i][j] += (u[i] - um[i]) * (x[j] - xm[j]);
            }
        }
    }
    // H = B A^-1 (A symmetric, d x d)
    let (det, inv) = crate::math::det_inverse(&a, d);
    if det.abs() <= 1e-300 || !det.is_finite() {
        return None;
    }
    let mut h = [[0.0; 3]; 3];
    for i in 0..d {
        for j in 0..d {
            h[i][j] = (0..d).map(|k| b[i][k] * inv[k][j]).sum();
        }
    }
    let mut eps = [[0.0; 3]; 3];
    for i in 0..d {
        for j in 0..d {
            eps[i][j] = 0.5 * (h[i][j] + h[j][i]);
        }
    }
    Some(eps)
}

/// The affine (Voigt) upper bound on the Young's modulus along `axis` of the intact bond
/// network over `volume` (2D: area per unit thickness): every bond stretched and sheared by
/// the uniform strain with the particles not rotating, `W = 1/(2V) sum_c [k_n (L n.eps.n)^2 +
/// k_t L^2 |eps n - (n.eps.n) n|^2]`, a kinematically admissible field, so the network's true
/// stiffness lies below this one's: `E_V = 1 / (C_V^-1)_aa`, C_V the quadratic form of W on
/// the Voigt strains. Also returns Z_bond, the intact bonds per particle times 2.
pub fn voigt_modulus<D: Dim>(w: &World<D>, volume: f64, axis: usize) -> (f64, f64) {
    let d = D::D;
    // the symmetric basis strains of Voigt notation (engineering shears)
    let basis: Vec<[[f64; 3]; 3]> = if d == 2 {
        vec![
            [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0; 3]],
            [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0; 3]],
            [[0.0, 0.5, 0.0], [0.5, 0.0, 0.0], [0.0; 3]],
        ]
    } else {
        let mut b = vec![];
        for k in 0..3 {
            let mut e = [[0.0; 3]; 3];
            e[k][k] = 1.0;
            b.push(e);
        }
        for (i, j) in [(1, 2), (0, 2), (0, 1)] {
            let mut e = [[0.0; 3]; 3];
            e[i][j] = 0.5;
            e[j][i] = 0.5;
            b.push(e);
        }
        b
    };
    let m = basis.len();
    let mut c = vec![vec![0.0; m]; m];
    let p = &w.particles;
    let mut intact = 0usize;
    for b in w.bonds.iter().filter(|b| b.intact) {
        intact += 1;
        let (kn, kt) = w
            .bonds
            .stiffness(b, p.radius[b.i as usize], p.radius[b.j as usize]);
        let branch = w
            .model
            .domain
            .delta::<D>(p.x[b.i as usize], p.x[b.j as usize]);
        let l2 = branch.norm2();
        let n = (branch * (1.0 / l2.sqrt())).to3();
        // e n and n.e.n for every basis strain
        let en: Vec<([f64; 3], f64)> = basis
            .iter()
            .map(|e| {
                let v = [
                    e[0][0] * n[0] + e[0][1] * n[1] + e[0][2] * n[2],
                    e[1][0] * n[0] + e[1][1] * n[1] + e[1][2] * n[2],
                    e[2][0] * n[0] + e[2][1] * n[1] + e[2][2] * n[2],
                ];
                let nen = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
                (v, nen)
            })
            .collect();
        for a in 0..m {
            for q in 0..m {
                let (va, na) = en[a];
                let (vb, nb) = en[q];
                let dotv = va[0] * vb[0] + va[1] * vb[1] + va[2] * vb[2];
                c[a][q] += l2 * (kn * na * nb + kt * (dotv - na * nb)) / volume;
            }
        }
    }
    // (C^-1)_aa by Gauss-Jordan elimination (C is symmetric positive definite when the network
    // holds every strain)
    let mut aug: Vec<Vec<f64>> = (0..m)
        .map(|i| {
            let mut row = c[i].clone();
            row.extend((0..m).map(|j| if i == j { 1.0 } else { 0.0 }));
            row
        })
        .collect();
    for col in 0..m {
        let piv = (col..m)
            .max_by(|&x, &y| aug[x][col].abs().total_cmp(&aug[y][col].abs()))
            .unwrap_or(col);
        aug.swap(col, piv);
        let pv = aug[col][col];
        if pv.abs() <= 1e-300 {
            return (0.0, 2.0 * intact as f64 / p.len().max(1) as f64);
        }
        for v in aug[col].iter_mut() {
            *v /= pv;
        }
        let pivot_row = aug[col].clone();
        for (r, row) in aug.iter_mut().enumerate() {
            let f = row[col];
            if r != col && f != 0.0 {
                for (v, pv) in row.iter_mut().zip(&pivot_row) {
                    *v -= f * pv;
                }
            }
        }
    }
    let s_aa = aug[axis][m + axis];
    let z_bond = 2.0 * intact as f64 / p.len().max(1) as f64;
    (if s_aa > 0.0 { 1.0 / s_aa } else { 0.0 }, z_bond)
}
