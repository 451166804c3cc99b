//! The dimension, hidden behind one trait so that every algorithm is written once.
//!
//! `D2` works on the plane (discs per unit thickness, rotation about z as a scalar),
//! `D3` in space (spheres, rotation as a vector, orientation as a quaternion).
//! Linear vectors are glam's `DVec2`/`DVec3`; angular vectors are `f64` in 2D
//! (the z component) and `DVec3` in 3D.

use glam::{DQuat, DVec2, DVec3};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// The small vector algebra both linear and angular vectors share.
pub trait Vector:
    Copy
    + Default
    + Debug
    + PartialEq
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<f64, Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + serde::Serialize
    + serde::de::DeserializeOwned
    + 'static
{
    fn dot(self, o: Self) -> f64;
    fn norm2(self) -> f64 {
        self.dot(self)
    }
    fn norm(self) -> f64 {
        self.norm2().sqrt()
    }
    fn zero() -> Self {
        Self::default()
    }
    /// Components, padded to three with zeros (for output).
    fn to3(self) -> [f64; 3];
    /// Largest absolute component.
    fn max_abs(self) -> f64 {
        let a = self.to3();
        a[0].abs().max(a[1].abs()).max(a[2].abs())
    }
    fn is_finite_vec(self) -> bool {
        let a = self.to3();
        a[0].is_finite() && a[1].is_finite() && a[2].is_finite()
    }
}

impl Vector for f64 {
    fn dot(self, o: Self) -> f64 {
        self * o
    }
    fn to3(self) -> [f64; 3] {
        [0.0, 0.0, self]
    }
}
impl Vector for DVec2 {
    fn dot(self, o: Self) -> f64 {
        DVec2::dot(self, o)
    }
    fn to3(self) -> [f64; 3] {
        [self.x, self.y, 0.0]
    }
}
impl Vector for DVec3 {
    fn dot(self, o: Self) -> f64 {
        DVec3::dot(self, o)
    }
    fn to3(self) -> [f64; 3] {
        self.to_array()
    }
}

/// The dimension of a simulation: 2 (discs) or 3 (spheres).
pub trait Dim: Copy + Clone + Debug + Default + Send + Sync + 'static {
    /// Number of spatial dimensions.
    const D: usize;
    /// Rotational degrees of freedom per particle (1 in 2D, 3 in 3D).
    const DR: usize;
    /// Linear vector.
    type V: Vector;
    /// Angular vector (angular velocity, torque, rotation increment).
    type A: Vector;
    /// Orientation: total angle in 2D (with its cosine and sine), unit quaternion in 3D.
    type R: Copy + Debug + Send + Sync + serde::Serialize + serde::de::DeserializeOwned + 'static;

    /// `a x b` (in 2D the z component).
    fn cross(a: Self::V, b: Self::V) -> Self::A;
    /// `w x r` for an angular vector `w`.
    fn ang_cross(w: Self::A, r: Self::V) -> Self::V;
    /// Component of an angular vector along the unit vector `n` (2D: zero, no twist in the plane).
    fn ang_along(w: Self::A, n: Self::V) -> f64;
    /// Rotate `v`, perpendicular to the unit vector `n`, about `n` by `angle` (2D: identity,
    /// the plane has no such axis).
    fn twist_tangent(n: Self::V, angle: f64, v: Self::V) -> Self::V;
    /// A unit vector perpendicular to the unit vector `n`, a fixed function of `n` (2D: `n`
    /// turned by +90 degrees; 3D: `n` crossed with the axis it is least aligned with).
    fn perpendicular(n: Self::V) -> Self::V;
    /// The second direction `nu x t` of a plane of unit normal `nu` spanned with the unit
    /// vector `t` (3D); zero in 2D, where a bond's cross-section is a segment along `t`.
    fn second_tangent(nu: Self::V, t: Self::V) -> Self::V;

    fn rot_identity() -> Self::R;
    /// Orientation after the incremental rotation `dtheta` (eq. 15), applied in the spatial frame.
    fn rot_integrate(q: Self::R, dtheta: Self::A) -> Self::R;
    /// Whether the increment `dtheta` is small enough for `rot_integrate_series`, the one
    /// threshold both `rot_integrate` and `dem::orientation` read.
    fn rot_series_holds(dtheta: Self::A) -> bool;
    /// `rot_integrate` by the small-increment series (where `rot_series_holds`, the same
    /// bits): no branch, so that a loop of them runs in vector registers
    /// (`dem::orientation`).
    fn rot_integrate_series(q: Self::R, dtheta: Self::A) -> Self::R;
    /// Rotate a body-frame vector into the spatial frame.
    fn rot_apply(q: Self::R, v: Self::V) -> Self::V;
    /// Rotate a spatial vector into the body frame.
    fn rot_inv_apply(q: Self::R, v: Self::V) -> Self::V;
    /// Orientation for output: 2D angle in the z slot, 3D rotation vector.
    fn rot_to3(q: Self::R) -> [f64; 3];

    /// Vector from a slice of exactly `D` numbers (the caller checks the length).
    fn v_from(s: &[f64]) -> Self::V;
    /// Angular vector from a slice of `DR` numbers.
    fn a_from(s: &[f64]) -> Self::A;
    fn v_comp(v: Self::V, k: usize) -> f64 {
        v.to3()[k]
    }
    fn v_with(v: Self::V, k: usize, x: f64) -> Self::V {
        let mut a = v.to3();
        a[k] = x;
        Self::v_from(&a[..Self::D])
    }
    /// Mass and moment of inertia of a particle of radius `r` and density `rho`.
    /// 2D: per unit thickness (m = rho pi r^2, J = m r^2 / 2) unless `sphere_2d`,
    /// which gives discs the mass and inertia of spheres (LAMMPS' 2D convention).
    fn mass_inertia(rho: f64, r: f64, sphere_2d: bool) -> (f64, f64);
    /// Volume (2D: area per unit thickness) of a particle.
    fn particle_volume(r: f64) -> f64;
}

/// Reorders `v` so that new slot `k` holds old slot `order[k]` (particles, bonds and what
/// follows them when the particles are renumbered).
///
/// A reordering of all the slots is done in place: the array keeps its buffer, so that a view
/// of it handed out between steps (the Python module's NumPy arrays) still shows it after a
/// renumbering. A selection (`order` shorter than `v`) builds the array anew.
pub fn permute<T: Clone>(v: &mut Vec<T>, order: &[usize]) {
    if order.len() == v.len() {
        let old = v.clone();
        for (slot, &k) in v.iter_mut().zip(order) {
            *slot = old[k].clone();
        }
    } else {
        let old = std::mem::take(v);
        v.extend(order.iter().map(|&k| old[k].clone()));
    }
}

/// The inverse of a reordering: `new_of[old]` for `order[new] = old`.
pub fn inverse_permutation(order: &[usize]) -> Vec<usize> {
    let mut new_of = vec![0usize; order.len()];
    for (new, &old) in order.iter().enumerate() {
        new_of[old] = new;
    }
    new_of
}

#[derive(Clone, Copy, Debug, Default)]
pub struct D2;

/// A 2D orientation: the total angle and its (cos, sin). Bonds rotate their body-frame
/// vectors by it twice per bond and step; the cached pair spares those sin/cos. A step's
/// increment turns the pair by its own (cos, sin) (`D2::rot_integrate`), so that the pair
/// agrees with `from_angle(angle)` to round-off, not bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Rot2 {
    pub angle: f64,
    pub cos_sin: DVec2,
}

impl Rot2 {
    pub fn new(angle: f64) -> Self {
        Self {
            angle,
            cos_sin: DVec2::from_angle(angle),
        }
    }
}
#[derive(Clone, Copy, Debug, Default)]
pub struct D3;

/// `q` turned by the increment `dtheta` of sine `sd` and cosine `cd` (`D2::rot_integrate`).
#[inline(always)]
fn turn_2d(q: Rot2, dtheta: f64, sd: f64, cd: f64) -> Rot2 {
    let (c, s) = (q.cos_sin.x, q.cos_sin.y);
    let cos_sin = DVec2::new(c * cd - s * sd, s * cd + c * sd);
    // Both factors are unit to round-off; one Newton step towards unit length,
    // (3 - |q|^2) / 2, keeps the drift at round-off every step without a sqrt or a
    // division (a conditional renormalisation by sqrt was evaluated every step by the
    // compiler's branchless select, and cost more than the sin/cos it replaced).
    let n2 = cos_sin.length_squared();
    Rot2 {
        angle: q.angle + dtheta,
        cos_sin: cos_sin * (1.5 - 0.5 * n2),
    }
}

/// `q` turned by the increment `(w, s dtheta)` (`D3::rot_integrate`).
#[inline(always)]
fn turn_3d(q: DQuat, dtheta: DVec3, w: f64, s: f64) -> DQuat {
    let dq = DQuat::from_xyzw(s * dtheta.x, s * dtheta.y, s * dtheta.z, w);
    let q1 = dq * q;
    // both factors are unit to round-off: one Newton step towards unit length, as in 2D,
    // in place of a renormalisation by sqrt that the compiler's branchless select
    // evaluated every step
    q1 * (1.5 - 0.5 * q1.length_squared())
}

fn sphere_mass_inertia(rho: f64, r: f64) -> (f64, f64) {
    let m = 4.0 / 3.0 * std::f64::consts::PI * r * r * r * rho;
    (m, 0.4 * m * r * r)
}

impl Dim for D2 {
    const D: usize = 2;
    const DR: usize = 1;
    type V = DVec2;
    type A = f64;
    type R = Rot2;
    #[inline(always)]
    fn cross(a: DVec2, b: DVec2) -> f64 {
        a.x * b.y - a.y * b.x
    }
    #[inline(always)]
    fn ang_cross(w: f64, r: DVec2) -> DVec2 {
        DVec2::new(-w * r.y, w * r.x)
    }
    #[inline(always)]
    fn ang_along(_w: f64, _n: DVec2) -> f64 {
        0.0
    }
    #[inline(always)]
    fn twist_tangent(_n: DVec2, _angle: f64, v: DVec2) -> DVec2 {
        v
    }
    fn perpendicular(n: DVec2) -> DVec2 {
        DVec2::new(-n.y, n.x)
    }
    #[inline(always)]
    fn second_tangent(_nu: DVec2, _t: DVec2) -> DVec2 {
        DVec2::ZERO
    }
    fn rot_identity() -> Rot2 {
        Rot2::new(0.0)
    }
    #[inline(always)]
    fn rot_integrate(q: Rot2, dtheta: f64) -> Rot2 {
        // The pair is turned by the increment's (cos, sin), as the 3D quaternion is by its
        // increment: a sin/cos of the total angle per particle and step took 13 % of the
        // paper's UCS test. For the small increments of a time step the series is exact to
        // round-off (error a^6/720 in the cosine, a^7/5040 in the sine).
        if Self::rot_series_holds(dtheta) {
            Self::rot_integrate_series(q, dtheta)
        } else {
            let (sd, cd) = dtheta.sin_cos();
            turn_2d(q, dtheta, sd, cd)
        }
    }
    #[inline(always)]
    fn rot_series_holds(dtheta: f64) -> bool {
        dtheta * dtheta < 1e-6
    }
    #[inline(always)]
    fn rot_integrate_series(q: Rot2, dtheta: f64) -> Rot2 {
        let a2 = dtheta * dtheta;
        // products with the reciprocals, not divisions (a division is not turned into a
        // product by the compiler, and costs as much as the rest of the pass)
        let sd = dtheta * (1.0 - a2 * (1.0 / 6.0) + a2 * a2 * (1.0 / 120.0));
        let cd = 1.0 - 0.5 * a2 + a2 * a2 * (1.0 / 24.0);
        turn_2d(q, dtheta, sd, cd)
    }
    #[inline(always)]
    fn rot_apply(q: Rot2, v: DVec2) -> DVec2 {
        q.cos_sin.rotate(v)
    }
    #[inline(always)]
    fn rot_inv_apply(q: Rot2, v: DVec2) -> DVec2 {
        DVec2::new(q.cos_sin.x, -q.cos_sin.y).rotate(v)
    }
    fn rot_to3(q: Rot2) -> [f64; 3] {
        [0.0, 0.0, q.angle]
    }
    fn v_from(s: &[f64]) -> DVec2 {
        DVec2::new(s[0], s[1])
    }
    fn a_from(s: &[f64]) -> f64 {
        s[0]
    }
    fn mass_inertia(rho: f64, r: f64, sphere_2d: bool) -> (f64, f64) {
        if sphere_2d {
            sphere_mass_inertia(rho, r)
        } else {
            let m = std::f64::consts::PI * r * r * rho;
            (m, 0.5 * m * r * r)
        }
    }
    fn particle_volume(r: f64) -> f64 {
        std::f64::consts::PI * r * r
    }
}

impl Dim for D3 {
    const D: usize = 3;
    const DR: usize = 3;
    type V = DVec3;
    type A = DVec3;
    type R = DQuat;
    #[inline(always)]
    fn cross(a: DVec3, b: DVec3) -> DVec3 {
        a.cross(b)
    }
    #[inline(always)]
    fn ang_cross(w: DVec3, r: DVec3) -> DVec3 {
        w.cross(r)
    }
    #[inline(always)]
    fn ang_along(w: DVec3, n: DVec3) -> f64 {
        w.dot(n)
    }
    fn perpendicular(n: DVec3) -> DVec3 {
        let a = n.abs();
        let axis = if a.x <= a.y && a.x <= a.z {
            DVec3::X
        } else if a.y <= a.z {
            DVec3::Y
        } else {
            DVec3::Z
        };
        n.cross(axis).normalize()
    }
    #[inline(always)]
    fn second_tangent(nu: DVec3, t: DVec3) -> DVec3 {
        nu.cross(t)
    }
    #[inline(always)]
    fn twist_tangent(n: DVec3, angle: f64, v: DVec3) -> DVec3 {
        // Rodrigues' formula with n . v = 0: v cos a + (n x v) sin a. The twist of one time
        // step is tiny: the series (angle error a^3/6, length kept to a^4) spares sin/cos.
        let a2 = angle * angle;
        if a2 < 1e-8 {
            v * (1.0 - 0.5 * a2) + n.cross(v) * angle
        } else {
            let (s, c) = angle.sin_cos();
            v * c + n.cross(v) * s
        }
    }
    fn rot_identity() -> DQuat {
        DQuat::IDENTITY
    }
    #[inline(always)]
    fn rot_integrate(q: DQuat, dtheta: DVec3) -> DQuat {
        if Self::rot_series_holds(dtheta) {
            Self::rot_integrate_series(q, dtheta)
        } else {
            // rotation by |dtheta| about dtheta: (cos(a/2), sin(a/2)/a * dtheta)
            let a = dtheta.length_squared().sqrt();
            let (sn, cs) = (0.5 * a).sin_cos();
            turn_3d(q, dtheta, cs, sn / a)
        }
    }
    #[inline(always)]
    fn rot_series_holds(dtheta: DVec3) -> bool {
        dtheta.length_squared() < 1e-6
    }
    #[inline(always)]
    fn rot_integrate_series(q: DQuat, dtheta: DVec3) -> DQuat {
        // for the small increments of a time step the series of (cos(a/2), sin(a/2)/a) is
        // exact to round-off (error a^6/46080)
        let a2 = dtheta.length_squared();
        let w = 1.0 - a2 * 0.125 + a2 * a2 * (1.0 / 384.0);
        let s = 0.5 - a2 * (1.0 / 48.0) + a2 * a2 * (1.0 / 3840.0);
        turn_3d(q, dtheta, w, s)
    }
    #[inline(always)]
    fn rot_apply(q: DQuat, v: DVec3) -> DVec3 {
        q * v
    }
    #[inline(always)]
    fn rot_inv_apply(q: DQuat, v: DVec3) -> DVec3 {
        q.inverse() * v
    }
    fn rot_to3(q: DQuat) -> [f64; 3] {
        q.to_scaled_axis().to_array()
    }
    fn v_from(s: &[f64]) -> DVec3 {
        DVec3::new(s[0], s[1], s[2])
    }
    fn a_from(s: &[f64]) -> DVec3 {
        DVec3::new(s[0], s[1], s[2])
    }
    fn mass_inertia(rho: f64, r: f64, _sphere_2d: bool) -> (f64, f64) {
        sphere_mass_inertia(rho, r)
    }
    fn particle_volume(r: f64) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * r * r * r
    }
}

/// The positions of a list of keys grouped by key (a compressed-row index): for each key
/// `a < n`, `refs[offsets[a]..offsets[a + 1]]` are the positions q with `keys[q] == a`, in
/// increasing q. It lets a parallel loop over the keys (nodes) sum what the list's entries
/// (elements, coupled particles) give them in the list's own order.
pub fn positions_by_key(keys: &[u32], n: usize) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; n + 1];
    for &a in keys {
        offsets[a as usize + 1] += 1;
    }
    for a in 0..n {
        offsets[a + 1] += offsets[a];
    }
    let mut fill = offsets[..n].to_vec();
    let mut refs = vec![0u32; keys.len()];
    for (q, &a) in keys.iter().enumerate() {
        refs[fill[a as usize] as usize] = q as u32;
        fill[a as usize] += 1;
    }
    (offsets, refs)
}

/// SplitMix64 finaliser: a well-mixed, portable 64-bit hash (seeded choices that depend on
/// ids, not on order or threads).
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The (r, s) cofactor of a 3x3 matrix (cyclic form: the sign is in the index order).
#[inline]
fn cofactor(a: &[[f64; 3]; 3], r: usize, s: usize) -> f64 {
    let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
    let (s1, s2) = ((s + 1) % 3, (s + 2) % 3);
    a[r1][s1] * a[r2][s2] - a[r1][s2] * a[r2][s1]
}

/// Determinant and inverse of the leading `d` x `d` block (d = 2 or 3) of a 3x3 matrix, by
/// the adjugate (the rest of the inverse zero). The inverse is not finite for det = 0: callers
/// check the determinant.
pub fn det_inverse(a: &[[f64; 3]; 3], d: usize) -> (f64, [[f64; 3]; 3]) {
    if d == 2 {
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let inv = [
            [a[1][1] / det, -a[0][1] / det, 0.0],
            [-a[1][0] / det, a[0][0] / det, 0.0],
            [0.0; 3],
        ];
        return (det, inv);
    }
    let c = |r: usize, s: usize| cofactor(a, r, s);
    let det = a[0][0] * c(0, 0) + a[0][1] * c(0, 1) + a[0][2] * c(0, 2);
    let mut inv = [[0.0; 3]; 3];
    for (r, row) in inv.iter_mut().enumerate() {
        for (s, v) in row.iter_mut().enumerate() {
            *v = c(s, r) / det; // inverse = adjugate / det
        }
    }
    (det, inv)
}

/// Eigenvalues of the upper-left `d x d` block of a symmetric 3x3 matrix (closed form),
/// largest first.
pub fn symmetric_eigenvalues(m: &[[f64; 3]; 3], d: usize) -> [f64; 3] {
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
        let mut e = [m[0][0], m[1][1], m[2][2]];
        e.sort_by(|a, b| b.total_cmp(a));
        return e;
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

/// Unit eigenvector of the largest eigenvalue of the leading `d` x `d` block of a symmetric
/// matrix: the longest column of the adjugate of (M - lambda_max I), whose columns all lie
/// along that eigenvector when lambda_max is simple (any unit vector when M is isotropic).
pub fn principal_axis(m: &[[f64; 3]; 3], d: usize) -> [f64; 3] {
    let l = symmetric_eigenvalues(m, d)[0];
    let mut a = *m;
    for (k, row) in a.iter_mut().enumerate().take(d) {
        row[k] -= l;
    }
    let cols: Vec<[f64; 3]> = if d == 2 {
        vec![[a[1][1], -a[1][0], 0.0], [-a[0][1], a[0][0], 0.0]]
    } else {
        (0..3)
            .map(|s| [cofactor(&a, 0, s), cofactor(&a, 1, s), cofactor(&a, 2, s)])
            .collect()
    };
    let norm = |v: &[f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let best = cols
        .iter()
        .copied()
        .max_by(|u, v| norm(u).total_cmp(&norm(v)))
        .unwrap_or([1.0, 0.0, 0.0]);
    let n = norm(&best);
    if n > 0.0 {
        [best[0] / n, best[1] / n, best[2] / n]
    } else {
        [1.0, 0.0, 0.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 2D orientation turned by 10^6 increments of a step's size (spins of either sign,
    /// up to 1e-3 rad a step) and some large ones: its (cos, sin) stays the total angle's
    /// within 1e-11 and unit within 1e-14. The 3D quaternion turned likewise about one axis
    /// stays the turn by the increments' sum.
    #[test]
    fn orientations_follow_their_angle_over_a_million_steps() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mut q = D2::rot_identity();
        let mut worst = 0.0f64;
        for n in 0..1_000_000 {
            let d = if n % 100_000 == 0 {
                rng.random_range(-3.0..3.0)
            } else {
                rng.random_range(-1e-3..1e-3)
            };
            q = D2::rot_integrate(q, d);
            let exact = DVec2::from_angle(q.angle);
            worst = worst.max((q.cos_sin - exact).length());
            assert!((q.cos_sin.length_squared() - 1.0).abs() <= 1e-14);
        }
        assert!(worst < 1e-11, "{worst:e}");
        assert!(worst > 0.0, "the pair is integrated, not recomputed");
        // 3D: turns about one fixed, oblique axis add up to one turn by their sum
        let axis = DVec3::new(0.3, -0.5, 0.8).normalize();
        let (mut q, mut total, mut worst) = (D3::rot_identity(), 0.0f64, 0.0f64);
        for n in 0..1_000_000 {
            let a = if n % 100_000 == 0 {
                rng.random_range(-3.0..3.0)
            } else {
                rng.random_range(-1e-3..1e-3)
            };
            q = D3::rot_integrate(q, axis * a);
            total += a;
            let exact = DQuat::from_axis_angle(axis, total);
            // q and -q are the same turn
            let d = (q - exact).length().min((q + exact).length());
            worst = worst.max(d);
            assert!((q.length_squared() - 1.0).abs() <= 1e-14);
        }
        assert!(worst < 1e-11, "3D: {worst:e}");
    }

    /// Keys 2 0 2 1 0 over 4 keys: key 0 at positions 1, 4; key 1 at 3; key 2 at 0, 2;
    /// key 3 nowhere.
    #[test]
    fn positions_grouped_by_key_keep_the_list_order() {
        let (offsets, refs) = positions_by_key(&[2, 0, 2, 1, 0], 4);
        assert_eq!(offsets, vec![0, 2, 3, 5, 5]);
        assert_eq!(refs, vec![1, 4, 3, 0, 2]);
    }

    /// The principal axis of R diag(3, 2, 1) R^T is R e_1, for a general rotation R, and
    /// of a 2D matrix with its eigenvector at 30 degrees.
    #[test]
    fn principal_axis_of_a_rotated_diagonal_matrix() {
        let (a, b) = (0.7f64, -1.1f64);
        let rz = [
            [a.cos(), -a.sin(), 0.0],
            [a.sin(), a.cos(), 0.0],
            [0.0, 0.0, 1.0],
        ];
        let rx = [
            [1.0, 0.0, 0.0],
            [0.0, b.cos(), -b.sin()],
            [0.0, b.sin(), b.cos()],
        ];
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| rz[i][k] * rx[k][j]).sum();
            }
        }
        let l = [1.0, 3.0, 2.0]; // the largest along R e_2
        let mut m = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = (0..3).map(|k| r[i][k] * l[k] * r[j][k]).sum();
            }
        }
        let v = principal_axis(&m, 3);
        let dot: f64 = (0..3).map(|k| v[k] * r[k][1]).sum();
        assert!((dot.abs() - 1.0).abs() < 1e-12, "{v:?}");
        let e = symmetric_eigenvalues(&m, 3);
        assert!(
            (e[0] - 3.0).abs() < 1e-12 && (e[1] - 2.0).abs() < 1e-12 && (e[2] - 1.0).abs() < 1e-12
        );
        let t = std::f64::consts::PI / 6.0;
        let (c, s) = (t.cos(), t.sin());
        // 2 n n^T + 0.5 (I - n n^T), n at 30 degrees
        let m2 = [
            [0.5 + 1.5 * c * c, 1.5 * c * s, 0.0],
            [1.5 * c * s, 0.5 + 1.5 * s * s, 0.0],
            [0.0; 3],
        ];
        let v = principal_axis(&m2, 2);
        assert!(((v[0] * c + v[1] * s).abs() - 1.0).abs() < 1e-12, "{v:?}");
        // diagonal, largest last
        let v = principal_axis(&[[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 5.0]], 3);
        assert!((v[2].abs() - 1.0).abs() < 1e-12, "{v:?}");
    }
}
