//! Species: particles of several kinds, each pair's law from the one table (`dem::species`).
//! The kernel, the time-step bound and the ledger use the law of the pair's two species.

use super::common::{contact_law, init};
use lithos::dem::contact::ContactLaw;
use lithos::dem::species::ContactTable;
use lithos::{Dim, TimeStepChoice, Vector, World, D2};

const R: f64 = 1e-3;

/// Two species of linear springs: a soft, frictional rock and a stiff, smoother one.
fn laws() -> (ContactLaw, ContactLaw) {
    (contact_law(1e6, 4e5, 0.6), contact_law(5e6, 1e6, 0.2))
}

fn table() -> ContactTable {
    let (a, b) = laws();
    ContactTable::new(&[("soft".into(), a), ("stiff".into(), b)], &[]).unwrap()
}

/// Two touching discs at overlap `delta`, of species `si` and `sj`, their forces at rest.
fn pressed(si: u8, sj: u8, delta: f64) -> World<D2> {
    let mut w = World::<D2>::new(laws().0);
    w.model.contacts = table();
    w.particles.push(D2::v_from(&[0.0, 0.0]), R, 2600.0, false);
    w.particles
        .push(D2::v_from(&[2.0 * R - delta, 0.0]), R, 2600.0, false);
    w.particles.species[0] = si;
    w.particles.species[1] = sj;
    init(&mut w, 1e-9, true);
    w.forces_at_rest();
    w
}

#[test]
fn a_contact_of_two_species_has_their_springs_in_series() {
    let delta = 1e-6;
    let (a, b) = laws();
    let (ka, kb) = (
        a.linear_stiffness().unwrap().0,
        b.linear_stiffness().unwrap().0,
    );
    let series = 2.0 * ka * kb / (ka + kb);
    for (si, sj, kn) in [(0, 0, ka), (1, 1, kb), (0, 1, series), (1, 0, series)] {
        let w = pressed(si, sj, delta);
        let f = w.particles.f[1].x;
        assert!(
            (f / (kn * delta) - 1.0).abs() < 1e-9,
            "species {si}-{sj}: {f} vs {}",
            kn * delta
        );
        assert_eq!(w.particles.f[0].x, -f);
    }
}

/// The bound sees each pair's own law: a two-species pair is bounded exactly as a pair of one
/// species whose law is the mixed one.
#[test]
fn the_time_step_bound_takes_the_pairs_mixed_law() {
    let mixed = *table().law(0, 1);
    let two = pressed(0, 1, 1e-6);
    let mut one = World::<D2>::new(mixed);
    one.particles
        .push(D2::v_from(&[0.0, 0.0]), R, 2600.0, false);
    one.particles
        .push(D2::v_from(&[2.0 * R - 1e-6, 0.0]), R, 2600.0, false);
    init(&mut one, 1e-9, true);
    assert_eq!(two.critical_time_step, one.critical_time_step);
    let stiff = pressed(1, 1, 1e-6);
    assert!(stiff.critical_time_step < two.critical_time_step);
}

/// A soft disc thrown obliquely against a stiff fixed one: the contact slides at the pair's
/// friction (the smaller of the two, 0.2: the force never leaves the cone, and reaches its
/// edge), and the ledger closes through the slide and the rebound.
#[test]
fn an_oblique_impact_of_two_species_slides_at_the_smaller_friction_and_balances() {
    let mut w = World::<D2>::new(laws().0);
    w.model.contacts = table();
    w.particles.push(D2::v_from(&[0.0, 0.0]), R, 2600.0, false);
    w.particles
        .push(D2::v_from(&[2.0 * R + 1e-7, 0.0]), R, 2600.0, false);
    w.particles.species[0] = 1;
    w.particles.motion[0] = lithos::dem::particles::Motion::Fixed;
    w.particles.v[1] = D2::v_from(&[-0.05, 0.2]);
    w.initialize(TimeStepChoice::Fixed(2e-8)).unwrap();
    let mut max_ratio = 0.0f64;
    let mut max_error = 0.0f64;
    for _ in 0..200_000 {
        // the step evaluates the force at x^n, then moves on
        let branch = w.particles.x[1] - w.particles.x[0];
        w.step().unwrap();
        max_error = max_error.max(w.energy.balance_error());
        let (f, n) = (w.particles.f[1], branch * (1.0 / branch.norm()));
        let f_n = f.dot(n);
        if f_n > 0.0 {
            max_ratio = max_ratio.max((f - n * f_n).norm() / f_n);
        }
        if w.particles.x[1].x > 2.0 * R + 2e-7 {
            break;
        }
    }
    let e = w.energy.level;
    println!(
        "largest |F_t|/F_n {max_ratio:.6}, friction {:.3e} J, balance error {max_error:.2e}",
        e.dissipated_friction
    );
    assert!(w.particles.x[1].x > 2.0 * R, "the disc rebounds");
    assert!(e.dissipated_friction > 0.0);
    // sliding at mu = min(0.6, 0.2), never above it
    assert!((max_ratio - 0.2).abs() < 1e-9, "{max_ratio}");
    assert!(max_error < 1e-6, "{max_error}");
}
