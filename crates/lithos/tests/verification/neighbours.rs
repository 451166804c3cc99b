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
        let pts = lithos::run::build::random_placement(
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
        w.gravity = D3::v_from(&[0.0, 0.0, -9.81]);
        w.walls.push(Wall::new(
            "floor",
            D3::v_from(&[0.0, 0.0, 0.0]),
            D3::v_from(&[0.0, 0.0, 1.0]),
            law,
        ));
        w.damping = lithos::Damping {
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
}
