//! The orientations' update (eq. 15), a chunk of particles at a time.
//!
//! Each particle's orientation is turned by its increment `w dt`: for the increments of a
//! time step by a series (`Dim::rot_integrate_series`), else by a sine and cosine. The loop
//! takes the series for every particle with no branch, so that the compiler runs it in
//! vector registers, and keeps it where the increment is small and the particle moves; the
//! rare large increment is then redone by `Dim::rot_integrate`, from the orientation left
//! untouched. Every orientation is the bits `rot_integrate` gives
//! (`the_chunk_orientations_are_rot_integrate` below).

use super::particles::Motion;
use crate::math::Dim;
use crate::simd::{at_level, Level};

/// Turns the orientations `q` of a chunk's particles by `w dt`, those that move (all but
/// `Fixed` and `ConstrainedAll`), at `level`.
pub fn advance<D: Dim>(level: Level, q: &mut [D::R], w: &[D::A], motion: &[Motion], dt: f64) {
    let large = at_level!(
        level,
        series_lanes::<D: Dim>(q: &mut [D::R], w: &[D::A], motion: &[Motion], dt: f64) -> bool
    );
    if large {
        for ((q, &w), motion) in q.iter_mut().zip(w).zip(motion) {
            if moves(*motion) && !D::rot_series_holds(w * dt) {
                *q = D::rot_integrate(*q, w * dt);
            }
        }
    }
}

#[inline(always)]
fn moves(m: Motion) -> bool {
    !matches!(m, Motion::Fixed | Motion::ConstrainedAll)
}

/// The series for every particle, kept where it holds; returns whether some moving
/// particle's increment was too large for it.
#[inline(always)]
fn series_lanes<D: Dim>(q: &mut [D::R], w: &[D::A], motion: &[Motion], dt: f64) -> bool {
    let n = q.len();
    let (w, motion) = (&w[..n], &motion[..n]);
    let mut large = false;
    for k in 0..n {
        let dtheta = w[k] * dt;
        let (turned, small) = (
            D::rot_integrate_series(q[k], dtheta),
            D::rot_series_holds(dtheta),
        );
        let m = moves(motion[k]);
        large |= m & !small;
        q[k] = if m & small { turned } else { q[k] };
    }
    large
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{D2, D3};
    use rand::{RngExt, SeedableRng};

    /// At every level the CPU has, each orientation is the bits of `rot_integrate` (the
    /// moving particles) or untouched (the others), for increments small and large.
    fn chunk_orientations_are_rot_integrate<D: Dim>() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let n = 200;
        let dt = 1e-6;
        let mut q0: Vec<D::R> = vec![D::rot_identity(); n];
        let w: Vec<D::A> = (0..n)
            .map(|k| {
                // spins giving increments from 1e-9 to 0.3 rad, some past the series' 1e-3
                let mag = 10f64.powf(rng.random_range(-3.0..5.5));
                let c: [f64; 3] = std::array::from_fn(|_| mag * rng.random_range(-1.0..1.0));
                let a = if k % 17 == 0 { [0.0; 3] } else { c };
                D::a_from(&a[..D::DR])
            })
            .collect();
        // start from turned orientations, not the identity
        for (q, w) in q0.iter_mut().zip(&w) {
            *q = D::rot_integrate(*q, *w * 0.7e-6);
        }
        let all = [
            Motion::Free,
            Motion::Fixed,
            Motion::Prescribed,
            Motion::Constrained,
            Motion::ConstrainedAll,
        ];
        let motion: Vec<Motion> = (0..n).map(|k| all[k % 7 % 5]).collect();
        assert!(w.iter().any(|&w| !D::rot_series_holds(w * dt)));
        for level in Level::available() {
            let mut q = q0.clone();
            advance::<D>(level, &mut q, &w, &motion, dt);
            for k in 0..n {
                let want = if moves(motion[k]) {
                    D::rot_integrate(q0[k], w[k] * dt)
                } else {
                    q0[k]
                };
                // Debug prints each component's shortest round trip: equal text, equal bits
                assert_eq!(
                    format!("{:?}", q[k]),
                    format!("{want:?}"),
                    "{level:?} particle {k}"
                );
            }
        }
    }

    #[test]
    fn the_chunk_orientations_are_rot_integrate() {
        chunk_orientations_are_rot_integrate::<D2>();
        chunk_orientations_are_rot_integrate::<D3>();
    }
}
