//! Contact detection against brute force, and the same bits on any number of threads.

use super::common::*;
use lithos::dem::grid::{brute_force_pairs, CellList, Domain};
use lithos::dem::walls::Wall;
use lithos::{Dim, Vector, World, D2, D3};
use rand::{RngExt, SeedableRng};

fn random_state<D: Dim>(rng: &mut rand_pcg::Pcg64, n: usize) -> (Vec<D::V>, Vec<f64>, Domain) {
    let mut dom = Domain::default();
    let side = 0.01 * (1.0 + rng.random_range(0.0..3.0));
    for k in 0..D::D {
        dom.periodic[k] = rng.random_range(0.0..1.0) < 0.5;
        dom.lo[k] = -0.5 * side;
        dom.hi[k] = 0.5 * side;
    }
    let rmax = rng.random_range(2e-4..1.5e-3);
    let x = (0..n)
        .map(|_| {
            let c: Vec<f64> = (0..D::D)
                // particles may stray outside the box (they are wrapped along periodic axes)
                .map(|k| rng.random_range(dom.lo[k] - 0.1 * side..dom.hi[k] + 0.1 * side))
                .collect();
            D::v_from(&c)
        })
        .collect();
    let r = (0..n).map(|_| rng.random_range(0.2 * rmax..rmax)).collect();
    (x, r, dom)
}

fn compare<D: Dim>(states: usize, seed: u64) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut cells = CellList::default();
    let (mut ii, mut jj) = (vec![], vec![]);
    let mut total = 0;
    for _ in 0..states {
        let n = rng.random_range(2..80);
        let (x, r, dom) = random_state::<D>(&mut rng, n);
        let skin = rng.random_range(0.0..5e-4);
        let skip = vec![false; n];
        cells.build_pairs::<D>(&x, &r, &skip, &dom, skin, &mut ii, &mut jj);
        let got: Vec<(u32, u32)> = ii.iter().cloned().zip(jj.iter().cloned()).collect();
        let want = brute_force_pairs::<D>(&x, &r, &dom, skin);
        assert_eq!(got, want, "n = {n}, domain {dom:?}");
        total += want.len();
    }
    assert!(total > states, "the states must have contacts to find");
}

#[test]
fn cell_list_finds_the_brute_force_pairs_on_random_polydisperse_states() {
    compare::<D2>(5000, 1);
    compare::<D3>(5000, 2);
}

/// A granular box of a few thousand particles (more than one work chunk) with walls and
/// friction, run on 1 and on 2 threads.
fn final_state(threads: usize) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let law = contact_law(1e4, 3e3, 0.4);
        let mut w = World::<D3>::new(law);
        let pts = lithos::specimen::placement::random_placement(
            &[0.0, 0.0, 0.0],
            &[0.03, 0.03, 0.03],
            5e-4,
            8e-4,
            3000,
            3,
            5,
        )
        .unwrap();
        for (x, r) in pts {
            w.particles.push(D3::v_from(&x), r, 2500.0, false);
        }
        w.create_bonds(0.2, false, bond_law(1e4, 3e3, 0.05, 0.05));
        w.model.gravity = D3::v_from(&[0.0, 0.0, -9.81]);
        w.walls.push(Wall::new(
            "floor",
            D3::v_from(&[0.0, 0.0, 0.0]),
            D3::v_from(&[0.0, 0.0, 1.0]),
            law,
        ));
        w.model.damping = lithos::Damping {
            alpha_t: 0.1,
            alpha_r: 0.1,
        };
        w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
        for _ in 0..600 {
            w.step().unwrap();
        }
        let mut bits = vec![];
        for k in 0..w.particles.len() {
            bits.extend(w.particles.x[k].to3().map(f64::to_bits));
            bits.extend(w.particles.w[k].to3().map(f64::to_bits));
        }
        bits.push(w.energy.level.stored().to_bits());
        bits.push(w.breaks.len() as u64);
        bits
    })
}

#[test]
fn same_bits_on_one_and_two_threads() {
    let a = final_state(1);
    let b = final_state(2);
    assert!(a == b, "results differ between 1 and 2 threads");
    // three runs: other particles shared, other seams
    assert!(
        a == final_state(3),
        "results differ between 1 and 3 threads"
    );
}

/// Renumbering the particles in the middle of a run carries every history along: tangential
/// springs (whose sign flips when a pair's order flips), bonds and wall contacts. The run
/// goes on as without it, up to the round-off of a changed summation order.
#[test]
fn renumbering_mid_run_keeps_every_history() {
    let run = |reorder_at: Option<usize>| {
        let law = contact_law(1e4, 3e3, 0.4);
        let mut w = World::<D2>::new(law);
        let pts = lithos::specimen::placement::random_placement(
            &[0.0, 0.0],
            &[0.02, 0.02],
            4e-4,
            6e-4,
            300,
            2,
            11,
        )
        .unwrap();
        // reversed order, so that the spatial renumbering permutes a lot
        for (x, r) in pts.iter().rev() {
            w.particles.push(D2::v_from(&x[..2]), *r, 2500.0, false);
        }
        w.create_bonds(0.3, false, bond_law(1e4, 3e3, 1e30, 1e30));
        for (k, b) in w.bonds.iter_mut().enumerate() {
            b.intact = k % 2 == 0; // half the bonded pairs act as frictional contacts
        }
        w.model.gravity = D2::v_from(&[0.0, -9.81]);
        w.walls.push(Wall::new(
            "floor",
            D2::v_from(&[0.0, 0.0]),
            D2::v_from(&[0.0, 1.0]),
            law,
        ));
        w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
        for s in 0..1520 {
            if Some(s) == reorder_at {
                // reverse the current order first, then renumber spatially again
                let rev: Vec<usize> = (0..w.particles.len()).rev().collect();
                w.renumber(&rev);
                w.reorder_spatially();
            }
            w.step().unwrap();
        }
        let mut by_gid: Vec<(u64, [f64; 3])> = (0..w.particles.len())
            .map(|k| (w.particles.gid[k], w.particles.x[k].to3()))
            .collect();
        by_gid.sort_by_key(|e| e.0);
        (by_gid, w.energy.level.dissipated_friction)
    };
    let (a, fa) = run(None);
    let (b, fb) = run(Some(1500)); // 20 steps on: granular flow amplifies round-off
    assert!(fa > 0.0, "friction must act before the renumbering");
    let dmax = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (0..2).map(|k| (p.1[k] - q.1[k]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(dmax < 1e-12, "trajectories differ by {dmax} m");
    assert!((fa / fb - 1.0).abs() < 1e-9, "{fa} vs {fb}");
}
