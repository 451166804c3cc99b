//! Coulomb friction against a wall: slide-to-roll of a disc and a sphere, and a bonded block
//! sliding as one body (damping off).

use super::common::*;
use lithos::dem::walls::Wall;
use lithos::{Dim, Vector, World, D2, D3};

const G: f64 = 9.81;
const MU: f64 = 0.3;

/// Least-squares slope of y(t).
fn slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (mt, my) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let num: f64 = t.iter().zip(y).map(|(a, b)| (a - mt) * (b - my)).sum();
    let den: f64 = t.iter().map(|a| (a - mt).powi(2)).sum();
    num / den
}

fn slide_to_roll<D: Dim>(rolling_fraction: f64) {
    let (r, kn, v0) = (1e-3, 1e7, 0.1);
    let law = contact_law(kn, 0.8 * kn, MU);
    let mut w = World::<D>::new(law);
    let up = D::v_from(&[0.0, 1.0, 0.0][..D::D]);
    w.model.gravity = up * -G;
    let k = w
        .particles
        .push(D::v_from(&[0.0, r, 0.0][..D::D]), r, 2500.0, false);
    let m = w.particles.mass[k];
    // rest at the static overlap so that no normal oscillation starts
    w.particles.x[k] = up * (r - m * G / kn);
    w.particles.v[k] = D::v_from(&[v0, 0.0, 0.0][..D::D]);
    w.walls.push(Wall::new("floor", D::V::zero(), up, law));
    let jj = w.particles.inertia[k];
    let t_star = v0 / (MU * G * (1.0 + m * r * r / jj));
    let dt = t_star / 20_000.0;
    init(&mut w, dt, false);
    let (mut ts, mut vs, mut ws) = (vec![], vec![], vec![]);
    let mut t_stick = None;
    while w.time < 2.0 * t_star {
        w.step().unwrap();
        let t = w.time - 0.5 * dt; // velocities are at half steps
        let v = D::v_comp(w.particles.v[k], 0);
        let om = w.particles.w[k].to3()[2];
        if t > 0.1 * t_star && t < 0.9 * t_star {
            ts.push(t);
            vs.push(v);
            ws.push(om);
        }
        // slipping ends where the slip velocity v + w r first reaches zero
        if t_stick.is_none() && v + om * r <= 0.0 {
            t_stick = Some(t);
        }
    }
    let decel = -slope(&ts, &vs);
    assert!(
        (decel / (MU * G) - 1.0).abs() < 0.01,
        "deceleration {decel}"
    );
    // rolling forward along +x means spin about -z: w_z = -v/r
    let spin_up = -slope(&ts, &ws);
    let expected = MU * G * m * r / jj;
    assert!(
        (spin_up / expected - 1.0).abs() < 0.01,
        "spin-up {spin_up} vs {expected}"
    );
    let ts_ = t_stick.expect("never stopped slipping");
    assert!((ts_ / t_star - 1.0).abs() < 0.01, "t* {ts_} vs {t_star}");
    let v_end = D::v_comp(w.particles.v[k], 0);
    println!(
        "{}D slide-to-roll: deceleration/(mu g) {:.5}, spin-up/expected {:.5}, t*/expected {:.5}, rolling speed/expected {:.5}",
        D::D,
        decel / (MU * G),
        spin_up / expected,
        ts_ / t_star,
        v_end / (rolling_fraction * v0)
    );
    assert!(
        (v_end / (rolling_fraction * v0) - 1.0).abs() < 0.01,
        "rolls at {v_end}"
    );
}

#[test]
fn disc_and_sphere_slide_then_roll_at_two_thirds_and_five_sevenths() {
    slide_to_roll::<D2>(2.0 / 3.0);
    slide_to_roll::<D3>(5.0 / 7.0);
}

#[test]
fn bonded_block_slides_as_one_body_decelerating_at_mu_g() {
    let (r, kn, v0) = (1e-3, 1e8, 0.05);
    let law = contact_law(kn, 0.8 * kn, MU);
    let mut w = World::<D2>::new(law);
    let dy = r * 3f64.sqrt();
    for b in 0..3 {
        for a in 0..6 {
            let x = 2.0 * r * a as f64 + if b % 2 == 1 { r } else { 0.0 };
            w.particles
                .push(D2::v_from(&[x, r + dy * b as f64]), r, 2500.0, false);
        }
    }
    w.create_bonds(1e-6, false, bond_law(kn, 0.3 * kn, 1e30, 1e30));
    let up = D2::v_from(&[0.0, 1.0]);
    w.model.gravity = up * -G;
    w.walls
        .push(Wall::new("floor", D2::v_from(&[0.0, 0.0]), up, law));
    for v in w.particles.v.iter_mut() {
        *v = D2::v_from(&[v0, 0.0]);
    }
    let t_stop = v0 / (MU * G);
    let dt = t_stop / 20_000.0;
    init(&mut w, dt, false);
    let mtot: f64 = w.particles.mass.iter().sum();
    let (mut ts, mut vs) = (vec![], vec![]);
    while w.time < 0.8 * t_stop {
        w.step().unwrap();
        let p: f64 = (0..w.particles.len())
            .map(|k| w.particles.mass[k] * w.particles.v[k].x)
            .sum();
        if w.time > 0.2 * t_stop {
            ts.push(w.time - 0.5 * dt);
            vs.push(p / mtot);
        }
    }
    let decel = -slope(&ts, &vs);
    assert!(
        (decel / (MU * G) - 1.0).abs() < 0.01,
        "block deceleration {decel}"
    );
    assert!(w.breaks.is_empty());
}
