//! The non-viscous damping's norms (eqs. 25-26), a chunk of particles at a time.
//!
//! The damping force `-alpha_t ||F|| v / ||v||` and torque `-alpha_r ||T|| w / ||w||` need
//! four square roots and two divisions a particle. Inside the integration pass they stood
//! on each particle's critical path (about 60 cycles), and the pass ran no faster than the
//! divider allowed one particle at a time: the damping doubled the pass's cost on the
//! paper's UCS test. Here they are computed first, for a whole chunk, in a loop of nothing
//! else, which the compiler turns into vector square roots and divisions; the integration
//! then reads them. A square root and a division are correctly rounded in IEEE arithmetic,
//! in a vector lane as in a scalar register, and the sums of squares are added in
//! `Vector::norm2`'s order, so the values are the same bits as `Vector::norm` and
//! `1.0 / norm` (`the_chunk_norms_are_the_scalar_ones` below).

use super::pairs::CHUNK;
use crate::math::{Dim, Vector};
use crate::simd::{at_level, Level};

type Lanes = [f64; CHUNK];

/// The norms of one chunk's particles, by index in the chunk.
pub struct DampingNorms {
    /// `||v||` and `1 / ||v||` (infinite at rest: `direction` does not use it there).
    pub v: Lanes,
    pub inv_v: Lanes,
    /// `||F + m g||`, the unbalanced force the damping scales (eq. 25).
    pub force: Lanes,
    /// `||w||`, `1 / ||w||`, `||T||` (eq. 26).
    pub w: Lanes,
    pub inv_w: Lanes,
    pub torque: Lanes,
}

impl Default for DampingNorms {
    fn default() -> Self {
        let z = [0.0; CHUNK];
        Self {
            v: z,
            inv_v: z,
            force: z,
            w: z,
            inv_w: z,
            torque: z,
        }
    }
}

impl DampingNorms {
    /// Fills the norms of the particles of a chunk (at most `CHUNK`): velocities `v`, spins
    /// `w`, forces `f`, torques `t`, masses `m`, gravity `g`; at `level`.
    #[allow(clippy::too_many_arguments)]
    pub fn fill<D: Dim>(
        &mut self,
        level: Level,
        v: &[D::V],
        w: &[D::A],
        f: &[D::V],
        t: &[D::A],
        m: &[f64],
        g: D::V,
    ) {
        let o = self;
        at_level!(
            level,
            fill_lanes::<D: Dim>(
                o: &mut DampingNorms,
                v: &[D::V],
                w: &[D::A],
                f: &[D::V],
                t: &[D::A],
                m: &[f64],
                g: D::V,
            )
        )
    }
}

/// The loop itself: nothing in it depends on another particle, so that the compiler
/// vectorises it over the particles (for the level of the function it is inlined into).
#[inline(always)]
fn fill_lanes<D: Dim>(
    o: &mut DampingNorms,
    v: &[D::V],
    w: &[D::A],
    f: &[D::V],
    t: &[D::A],
    m: &[f64],
    g: D::V,
) {
    let n = v.len().min(CHUNK);
    let (v, w, f, t, m) = (&v[..n], &w[..n], &f[..n], &t[..n], &m[..n]);
    for k in 0..n {
        let nv = v[k].norm();
        o.v[k] = nv;
        o.inv_v[k] = 1.0 / nv;
        // the integration's `f_ext + f`, f_ext = g m
        o.force[k] = (g * m[k] + f[k]).norm();
        let nw = w[k].norm();
        o.w[k] = nw;
        o.inv_w[k] = 1.0 / nw;
        o.torque[k] = t[k].norm();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};
    use rand::{RngExt, SeedableRng};

    /// At every level the CPU has, each value is the bits of the scalar `norm` and
    /// `1.0 / norm`, for random vectors over many magnitudes, zeros and subnormals included.
    fn chunk_norms_are_scalar<D: Dim>() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut value = |k: usize| -> f64 {
            match k % 7 {
                0 => 0.0,
                1 => -0.0,
                2 => 1e-160 * rng.random_range(-1.0..1.0),
                3 => 5e-324 * rng.random_range(0..4) as f64,
                _ => rng.random_range(-1.0..1.0) * 10f64.powi(rng.random_range(-12..6)),
            }
        };
        let n = CHUNK - 3;
        let mut vec = |k: usize| D::v_from(&[value(k), value(k + 1), value(k + 2)][..D::D]);
        let v: Vec<D::V> = (0..n).map(&mut vec).collect();
        let f: Vec<D::V> = (0..n).map(|k| vec(k + 3)).collect();
        let ang = |x: D::V| {
            let a = x.to3();
            D::a_from(&a[..D::DR])
        };
        let w: Vec<D::A> = (0..n).map(|k| ang(vec(k + 5))).collect();
        let t: Vec<D::A> = (0..n).map(|k| ang(vec(k + 6))).collect();
        let m: Vec<f64> = (0..n).map(|k| 1e-6 * (1 + k % 5) as f64).collect();
        let g = D::v_from(&[0.3, -9.81, 0.0][..D::D]);
        for level in Level::available() {
            let mut o = DampingNorms::default();
            o.fill::<D>(level, &v, &w, &f, &t, &m, g);
            for k in 0..n {
                let same = |a: f64, b: f64| a.to_bits() == b.to_bits();
                let (nv, nw) = (v[k].norm(), w[k].norm());
                assert!(
                    same(o.v[k], nv) && same(o.inv_v[k], 1.0 / nv),
                    "{level:?} v {k}"
                );
                assert!(
                    same(o.w[k], nw) && same(o.inv_w[k], 1.0 / nw),
                    "{level:?} w {k}"
                );
                let nf = (g * m[k] + f[k]).norm();
                assert!(same(o.force[k], nf), "{level:?} f {k}");
                assert!(same(o.torque[k], t[k].norm()), "{level:?} t {k}");
            }
        }
    }

    #[test]
    fn the_chunk_norms_are_the_scalar_ones() {
        chunk_norms_are_scalar::<D2>();
        chunk_norms_are_scalar::<D3>();
    }
}
