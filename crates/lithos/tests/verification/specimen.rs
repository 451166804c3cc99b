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
    w.model.domain = Domain {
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

/// Servo-controlled radius expansion. A porosity above jamming is reached within 0.005 with
/// a mean overlap below 1e-3 d, the same bits for the same seed; one below jamming is
/// reported with the jammed packing: at rest, mechanically connected (Z_mech near the
/// isostatic 4, under 10 % rattlers), isotropic, with its mean overlap at the servo's
/// 5e-4 d, and the larger overlap the target would need.
#[test]
fn radius_expansion_reaches_a_loose_porosity_and_jams_below_it() {
    use lithos::specimen::generate::{generate, SpecimenSpec};
    let spec = SpecimenSpec {
        target_porosity: 0.19,
        ..paper_sizes(0.015, 3)
    };
    let (w, rep) = generate::<D2>(&spec).unwrap();
    println!("loose: {rep:?}");
    assert!(rep.target_reached, "{}", rep.message);
    assert!((rep.porosity - 0.19).abs() < 0.005, "{}", rep.porosity);
    assert!(rep.mean_overlap < 1e-3);
    // the saved packing lists every particle, `x y z r`
    let path = std::env::temp_dir().join(format!("lithos-specimen-{}.xyzr", std::process::id()));
    lithos::io::write_xyzr(&w, &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::remove_file(&path).unwrap();
    assert_eq!(
        text.lines().filter(|l| !l.starts_with('#')).count(),
        rep.particles
    );
    let (w2, _) = generate::<D2>(&spec).unwrap();
    let bits = |w: &World<D2>| {
        w.particles
            .x
            .iter()
            .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&w), bits(&w2));
    let dense = SpecimenSpec {
        target_porosity: 0.13,
        ..spec
    };
    let (_, rep) = generate::<D2>(&dense).unwrap();
    println!("jammed: {rep:?}");
    assert!(!rep.target_reached && rep.jammed, "{rep:?}");
    assert!(
        rep.porosity > 0.14 && rep.porosity < 0.18,
        "{}",
        rep.porosity
    );
    assert!(
        (rep.mean_overlap - 5e-4).abs() < 2e-4,
        "{}",
        rep.mean_overlap
    );
    assert!(rep.overlap_for_target.unwrap() > 3e-3, "{rep:?}");
    // near the isostatic 4: Z counts contacts between particles only, and in this 449-disc
    // box the walls carry some 80 of the outer layer's contacts (about 0.2 of Z); measured
    // 3.69-3.78 with the front and random starts
    assert!(rep.z_mechanical > 3.6, "{}", rep.z_mechanical);
    assert!(
        (rep.rattlers as f64) < 0.1 * rep.particles as f64,
        "{}",
        rep.rattlers
    );
    // isotropic to sampling noise: n_c random directions give a mean anisotropy of
    // sqrt(pi / n_c) (0.063 here; 0.013 for the paper's 4979 discs)
    let contacts = 0.5 * rep.z_geometric * rep.particles as f64;
    let noise = (std::f64::consts::PI / contacts).sqrt();
    assert!(
        rep.fabric_anisotropy < 2.0 * noise,
        "{} vs {noise}",
        rep.fabric_anisotropy
    );
    assert!(rep.message.contains("jammed"), "{}", rep.message);
}

/// A disc cut from a jammed box packing: every centre inside the circle, its interior
/// porosity (2 r_max inside the surface) that of the box packing's interior within 0.01;
/// and `cut` of the box packing of the same seed is the disc's particle list, to the bit (the
/// calibration's disc and UCS specimen share one growth).
#[test]
fn circle_specimen_is_cut_from_the_box_packing() {
    use lithos::specimen::generate::{
        cut, generate, SizeDistribution, SpecimenShape, SpecimenSpec,
    };
    let spec = SpecimenSpec {
        shape: SpecimenShape::Circle,
        sizes: SizeDistribution::Uniform {
            min: 0.3e-3,
            max: 0.4e-3,
        },
        target_porosity: 0.1,
        ..paper_sizes(0.012, 5)
    };
    let (w, rep) = generate::<D2>(&spec).unwrap();
    let (box_world, boxed) = generate::<D2>(&SpecimenSpec {
        shape: SpecimenShape::Box,
        ..spec.clone()
    })
    .unwrap();
    println!("circle: {rep:?}\nbox: {boxed:?}");
    let c = cut(&spec, &box_world).unwrap();
    assert!(c.particles.len() < box_world.particles.len());
    let bits = |w: &World<D2>| -> Vec<[u64; 3]> {
        w.particles
            .in_id_order()
            .into_iter()
            .map(|k| {
                let (x, r) = (w.particles.x[k], w.particles.radius[k]);
                [x.x.to_bits(), x.y.to_bits(), r.to_bits()]
            })
            .collect()
    };
    assert_eq!(bits(&c), bits(&w));
    assert_eq!(c.particles.mass, w.particles.mass);
    for x in &w.particles.x {
        assert!(((x.x - 0.006).powi(2) + (x.y - 0.006).powi(2)).sqrt() <= 0.006);
    }
    assert!(rep.jammed && boxed.jammed);
    assert!(
        (rep.porosity_interior - boxed.porosity_interior).abs() < 0.01,
        "{} vs {}",
        rep.porosity_interior,
        boxed.porosity_interior
    );
}

/// The paper's size distribution in a square box of `side` m, aiming at its porosity 0.13.
fn paper_sizes(side: f64, seed: u64) -> lithos::specimen::generate::SpecimenSpec {
    use lithos::specimen::generate::{Placement, SizeDistribution, SpecimenShape, SpecimenSpec};
    SpecimenSpec {
        lo: vec![0.0, 0.0],
        hi: vec![side, side],
        shape: SpecimenShape::Box,
        sizes: SizeDistribution::PowerLaw {
            min: 0.262e-3,
            max: 0.653e-3,
            exponent: -3.5,
        },
        target_porosity: 0.13,
        density: 2600.0,
        seed,
        max_mean_overlap: 1e-3,
        sphere_2d: false,
        placement: Placement::Front,
        compaction: true,
    }
}

/// The two starts of the generator, an advancing front of touching discs and random centres,
/// lead to the same jammed packing in the statistical sense: interior porosity within 0.005,
/// Z_mech within 0.15, both isotropic, both at the servo's overlap.
#[test]
fn front_and_random_starts_jam_alike() {
    use lithos::specimen::generate::{generate, Placement, SpecimenSpec};
    let spec = paper_sizes(0.02, 8);
    let (_, front) = generate::<D2>(&spec).unwrap();
    let (_, random) = generate::<D2>(&SpecimenSpec {
        placement: Placement::Random,
        ..spec
    })
    .unwrap();
    println!("front: {front:?}\nrandom: {random:?}");
    for r in [&front, &random] {
        assert!(r.jammed, "{r:?}");
        assert!(r.mean_overlap < 1e-3, "{}", r.mean_overlap);
        assert!(r.fabric_anisotropy < 0.05, "{}", r.fabric_anisotropy);
        // the fixed step of the fictitious dynamics lies below the guaranteed bound of the
        // start's and the final networks
        assert!(
            r.time_step < r.critical_time_step,
            "{} vs {}",
            r.time_step,
            r.critical_time_step
        );
    }
    assert!(
        (front.porosity_interior - random.porosity_interior).abs() < 0.005,
        "{} vs {}",
        front.porosity_interior,
        random.porosity_interior
    );
    assert!(
        (front.z_mechanical - random.z_mechanical).abs() < 0.15,
        "{} vs {}",
        front.z_mechanical,
        random.z_mechanical
    );
}

/// Without compaction the advancing front's packing is kept as it is: no overlap at all,
/// every disc touching two others or a wall (Z_geometric 4 up to the wall contacts), no
/// force anywhere, isotropic, at the front's porosity (about 0.20, above the jammed 0.155),
/// which the report gives with the reason the target was not reached.
#[test]
fn the_front_alone_touches_without_overlap() {
    use lithos::specimen::generate::{generate, SpecimenSpec};
    let spec = SpecimenSpec {
        compaction: false,
        ..paper_sizes(0.03, 2)
    };
    let (w, rep) = generate::<D2>(&spec).unwrap();
    println!("front only: {rep:?}");
    assert_eq!(rep.steps, 0);
    assert!(rep.mean_overlap < 1e-12, "{}", rep.mean_overlap);
    assert!(rep.z_geometric > 3.9, "{}", rep.z_geometric);
    assert_eq!(rep.z_mechanical, 0.0);
    assert!(rep.fabric_anisotropy < 0.05, "{}", rep.fabric_anisotropy);
    assert!(
        rep.porosity_interior > 0.18 && rep.porosity_interior < 0.22,
        "{}",
        rep.porosity_interior
    );
    assert!(!rep.target_reached && rep.message.contains("advancing front filled the box"));
    // the same bits again
    let (w2, _) = generate::<D2>(&spec).unwrap();
    assert_eq!(w.particles.len(), w2.particles.len());
    assert!(w
        .particles
        .x
        .iter()
        .zip(&w2.particles.x)
        .all(|(a, b)| a.x.to_bits() == b.x.to_bits() && a.y.to_bits() == b.y.to_bits()));
}
