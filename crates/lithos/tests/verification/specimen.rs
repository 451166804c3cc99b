//! Packing measures: porosity, coordination numbers, fabric anisotropy, overlap.

use super::common::*;
use lithos::dem::grid::Domain;
use lithos::specimen::metrics::{coordination, fabric_anisotropy, mean_relative_overlap, porosity};
use lithos::{Dim, World, D2, D3};

fn lattice2d(nx: usize, ny: usize, r: f64, dx: f64, dy: f64, shift: bool) -> World<D2> {
    let mut w = World::<D2>::new(contact_law(1e7, 3e6, 0.5));
    for b in 0..ny {
        for a in 0..nx {
            let x = dx * a as f64 + if shift && b % 2 == 1 { 0.5 * dx } else { 0.0 } + r;
            w.particles
                .push(D2::v_from(&[x, r + dy * b as f64]), r, 2500.0, false);
        }
    }
    w.domain = Domain {
        periodic: [true, true, false],
        lo: [0.0, 0.0, 0.0],
        hi: [dx * nx as f64, dy * ny as f64, 0.0],
    };
    w
}

#[test]
fn hexagonal_and_square_lattices_have_their_textbook_measures() {
    let r = 1e-3;
    // hexagonal, periodic: Z = 6, isotropic, porosity 1 - pi/(2 sqrt 3)
    let mut w = lattice2d(8, 8, r, 2.0 * r, 3f64.sqrt() * r, true);
    w.create_bonds(1e-6, false, bond_law(1e7, 3e6, 1.0, 1.0));
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    let z = coordination(&w);
    assert!(
        (z.geometric - 6.0).abs() < 1e-12
            && (z.bond - 6.0).abs() < 1e-12
            && (z.mechanical - 6.0).abs() < 1e-12,
        "{z:?}"
    );
    assert_eq!(z.rattlers, 0);
    assert!(fabric_anisotropy(&w) < 1e-12);
    // a window of whole unit cells (2r x 2 sqrt(3) r, two discs each) inside the lattice
    let lo = [2.3 * r, 0.7 * r];
    let hi = [lo[0] + 6.0 * r, lo[1] + 2.0 * 2.0 * 3f64.sqrt() * r];
    let n = porosity(&w, &lo, &hi);
    assert!(
        (n - (1.0 - std::f64::consts::PI / (2.0 * 3f64.sqrt()))).abs() < 1e-3,
        "{n}"
    );
    assert!(mean_relative_overlap(&w) < 1e-12);
    // square, periodic: Z = 4, isotropic fabric, porosity 1 - pi/4
    let mut w = lattice2d(6, 6, r, 2.0 * r, 2.0 * r, false);
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    let z = coordination(&w);
    assert!(
        (z.geometric - 4.0).abs() < 1e-12 && z.bond == 0.0 && z.rattlers == 0,
        "{z:?}"
    );
    assert!(fabric_anisotropy(&w) < 1e-12);
    let n = porosity(&w, &[1.3 * r, 2.1 * r], &[9.3 * r, 8.1 * r]);
    assert!((n - (1.0 - std::f64::consts::PI / 4.0)).abs() < 1e-3, "{n}");
    // chains along x only: Z = 2, every particle a rattler, anisotropy 2
    let mut w = lattice2d(6, 6, r, 2.0 * r, 3.0 * r, false);
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    let z = coordination(&w);
    assert!(
        (z.geometric - 2.0).abs() < 1e-12 && z.rattlers == 36,
        "{z:?}"
    );
    assert!((fabric_anisotropy(&w) - 2.0).abs() < 1e-12);
}

#[test]
fn cubic_block_fabric_is_isotropic_and_overlap_is_measured() {
    let r = 1e-3;
    let mut w = World::<D3>::new(contact_law(1e7, 3e6, 0.5));
    for c in 0..5 {
        for b in 0..5 {
            for a in 0..5 {
                // spacing 1.99 r: every neighbour pair overlaps by 0.01 r = 0.005 d
                let s = 1.99 * r;
                w.particles.push(
                    D3::v_from(&[s * a as f64, s * b as f64, s * c as f64]),
                    r,
                    2500.0,
                    false,
                );
            }
        }
    }
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    assert!(fabric_anisotropy(&w) < 1e-12, "{}", fabric_anisotropy(&w));
    assert!((mean_relative_overlap(&w) - 0.005).abs() < 1e-12);
    let z = coordination(&w);
    // 3 * 4 * 25 = 300 contacts among 125 spheres
    assert!((z.geometric - 600.0 / 125.0).abs() < 1e-12, "{z:?}");
}
