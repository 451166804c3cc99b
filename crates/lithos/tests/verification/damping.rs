//! The contact dashpot (`dem::contact::damping`): the restitution of head-on impacts
//! against the damped oscillator's closed form (linear springs) and against an independent
//! Runge-Kutta solution of the Hertzian impact, its independence of the impact speed, the
//! contact duration, the energy ledger and momentum, the time-step bound, and the same bits
//! on any number of threads.

use lithos::dem::contact::ContactLaw;
use lithos::dem::particles::Motion;
use lithos::{Dim, TimeStepChoice, Vector, World, D2, D3};

const RHO: f64 = 2600.0;

struct Impact {
    restitution: f64,
    duration: f64,
    balance_error: f64,
    momentum_drift: f64,
}

/// Two particles of radius `r` approaching head-on along x at relative speed `v` (the first
/// fixed if `fixed`), stepped at `dt` until well apart.
fn impact<D: Dim>(law: ContactLaw, r: f64, v: f64, dt: f64, fixed: bool) -> Impact {
    let mut w = World::<D>::new(law);
    let at = |x: f64| {
        let mut e = [0.0; 3];
        e[0] = x;
        D::v_from(&e[..D::D])
    };
    let gap = 1e-3 * r;
    w.particles.push(at(0.0), r, RHO, false);
    w.particles.push(at(2.0 * r + gap), r, RHO, false);
    if fixed {
        w.particles.motion[0] = Motion::Fixed;
        w.particles.v[1] = at(-v);
    } else {
        w.particles.v[0] = at(0.5 * v);
        w.particles.v[1] = at(-0.5 * v);
    }
    w.initialize(TimeStepChoice::Fixed(dt)).unwrap();
    let momentum = |w: &World<D>| {
        w.particles.v[0] * w.particles.mass[0] + w.particles.v[1] * w.particles.mass[1]
    };
    let p0 = momentum(&w);
    let v_rel = |w: &World<D>| D::v_comp(w.particles.v[1] - w.particles.v[0], 0);
    let overlap = |w: &World<D>| 2.0 * r - (w.particles.x[1] - w.particles.x[0]).norm();
    let v_in = v_rel(&w);
    let (mut start, mut end) = (None, None);
    let (mut t_prev, mut o_prev) = (w.time, overlap(&w));
    let (mut max_error, mut drift) = (0.0f64, 0.0f64);
    while end.is_none() {
        w.step().unwrap();
        max_error = max_error.max(w.energy.balance_error());
        if !fixed {
            drift = drift.max((momentum(&w) - p0).norm() / (p0.norm() + w.particles.mass[0] * v));
        }
        let o = overlap(&w);
        let cross = t_prev + (w.time - t_prev) * o_prev / (o_prev - o);
        if o_prev <= 0.0 && o > 0.0 {
            start = Some(cross);
        } else if o_prev > 0.0 && o <= 0.0 {
            end = Some(cross);
        }
        (t_prev, o_prev) = (w.time, o);
        assert!(w.steps < 100_000, "no rebound");
    }
    for _ in 0..3 {
        w.step().unwrap();
    }
    Impact {
        restitution: -v_rel(&w) / v_in,
        duration: end.unwrap() - start.unwrap(),
        balance_error: max_error,
        momentum_drift: drift,
    }
}

/// Linear springs with a dashpot: m* delta'' = -k_n delta - c delta', a damped oscillator
/// whose restitution is exp(-zeta pi / sqrt(1 - zeta^2)) and whose contact lasts
/// pi / (omega_0 sqrt(1 - zeta^2)), omega_0 = sqrt(k_n / m*): within 0.5 % at a step of
/// 1/1000 of the contact (the dashpot acts on v^(n-1/2), half a step late: at 1/100 the
/// restitution is 2 % low, as in the velocity-Verlet codes), in 2D and 3D, with a free or a
/// fixed partner; the ledger's error is the undamped impact's, and the pair's momentum is
/// conserved to round-off.
fn linear_impacts<D: Dim>() {
    let (r, kn) = (1e-3, 1e7);
    for e in [0.3, 0.6, 0.9] {
        let law = ContactLaw::linear(kn, 0.25 * kn, 0.5).with_restitution(e);
        let zeta = law.damping.ratio();
        for fixed in [false, true] {
            let w = World::<D>::new(law);
            let mut p = w.particles.clone();
            p.push(D::v_from(&[0.0; 3][..D::D]), r, RHO, false);
            let m = p.mass[0];
            let m_star = if fixed { m } else { 0.5 * m };
            let omega0 = (kn / m_star).sqrt();
            let t_c = std::f64::consts::PI / (omega0 * (1.0 - zeta * zeta).sqrt());
            let c = impact::<D>(law, r, 0.1, t_c / 1000.0, fixed);
            let undamped = ContactLaw::linear(kn, 0.25 * kn, 0.5);
            let u = impact::<D>(undamped, r, 0.1, t_c / 1000.0, fixed);
            println!(
                "{}D e = {e} fixed = {fixed}: restitution {:.6} ({:+.2e}), duration {:+.2e}, \
                 balance error {:.1e} (undamped {:.1e}), momentum {:.1e}",
                D::D,
                c.restitution,
                c.restitution / e - 1.0,
                c.duration / t_c - 1.0,
                c.balance_error,
                u.balance_error,
                c.momentum_drift
            );
            assert!((c.restitution / e - 1.0).abs() < 5e-3, "{}", c.restitution);
            assert!((c.duration / t_c - 1.0).abs() < 5e-3, "{}", c.duration);
            // the ledger's only error is the contact onset's and end's (the trapezoidal rule
            // over a step the contact spans in part, docs/theory.md "Energy"): the same
            // without the dashpot, which books what it takes exactly
            assert!(
                c.balance_error <= 1.5 * u.balance_error + 1e-12,
                "{}",
                c.balance_error
            );
            assert!(c.momentum_drift < 1e-13, "{}", c.momentum_drift);
        }
    }
}

#[test]
fn linear_dashpot_impacts_match_the_damped_oscillator() {
    linear_impacts::<D2>();
    linear_impacts::<D3>();
}

/// Hertz's spring with a dashpot scaled by its tangent stiffness: the restitution does not
/// depend on the impact speed, and equals the one asked for (mapped through an independent
/// Runge-Kutta solution of the dimensionless impact) within 0.5 % at speeds a hundredfold
/// apart.
#[test]
fn hertz_dashpot_restitution_is_the_one_asked_for_at_any_speed() {
    let (e_mod, nu, r): (f64, f64, f64) = (5e10, 0.25, 1e-3);
    for e in [0.5, 0.8] {
        let law = ContactLaw::hertz_mindlin(e_mod, nu, 0.3, 0.01).with_restitution(e);
        for v in [0.01, 1.0] {
            // Hertz's duration for the undamped pair, 2.87 (m*^2 / (R* E*^2 v))^(1/5)
            let m_star = 0.5 * RHO * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
            let e_star = e_mod / (2.0 * (1.0 - nu * nu));
            let t_c = 2.87 * (m_star * m_star / (0.5 * r * e_star * e_star * v)).powf(0.2);
            let c = impact::<D3>(law, r, v, t_c / 400.0, false);
            let undamped = ContactLaw::hertz_mindlin(e_mod, nu, 0.3, 0.01);
            let u = impact::<D3>(undamped, r, v, t_c / 400.0, false);
            println!(
                "hertz e = {e}, v = {v}: restitution {:.6} ({:+.2e}), balance error {:.1e} \
                 (undamped {:.1e})",
                c.restitution,
                c.restitution / e - 1.0,
                c.balance_error,
                u.balance_error
            );
            assert!((c.restitution / e - 1.0).abs() < 5e-3, "{}", c.restitution);
            assert!(
                c.balance_error <= 1.5 * u.balance_error + 1e-12,
                "{}",
                c.balance_error
            );
        }
    }
}

/// The dashpot takes its factor sqrt(1 + zeta^2) - zeta off the critical step, and a law
/// without one leaves it as it was.
#[test]
fn the_dashpot_shortens_the_critical_step() {
    let law = ContactLaw::linear(1e7, 2.5e6, 0.5);
    let step = |law: ContactLaw| {
        let mut w = World::<D2>::new(law);
        w.particles.push(glam::DVec2::ZERO, 1e-3, RHO, false);
        w.particles
            .push(glam::DVec2::new(2e-3, 0.0), 1e-3, RHO, false);
        w.initialize(TimeStepChoice::Factor(1.0)).unwrap();
        w.critical_time_step
    };
    let damped = law.with_restitution(0.2);
    let zeta = damped.damping.ratio();
    let factor = (1.0 + zeta * zeta).sqrt() - zeta;
    assert!((step(damped) / step(law) / factor - 1.0).abs() < 1e-14);
    assert_eq!(
        step(law.with_restitution(1.0).mix(&law).unwrap()),
        step(law)
    );
}

/// A heap of discs dropped on a fixed row: the dashpots take most of the energy, the
/// ledger balances, and the outputs have the same bits on one thread and on two.
#[test]
fn a_damped_heap_balances_its_ledger_with_the_same_bits_on_any_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let r = 1e-3;
            let law = ContactLaw::linear(1e7, 2.5e6, 0.5).with_restitution(0.4);
            let mut w = World::<D2>::new(law);
            for k in 0..12 {
                let p = w
                    .particles
                    .push(glam::DVec2::new(2.0 * r * k as f64, 0.0), r, RHO, false);
                w.particles.motion[p] = Motion::Fixed;
            }
            for k in 0..30 {
                let (row, col) = (k / 10, k % 10);
                let x = 2.2 * r * col as f64 + 1.5 * r + 0.3 * r * (row % 2) as f64;
                w.particles.push(
                    glam::DVec2::new(x, 2.2 * r * (row + 1) as f64),
                    r,
                    RHO,
                    false,
                );
            }
            w.model.gravity = glam::DVec2::new(0.0, -9.81);
            // (apart at the start: no contact bounds the step; a fifth of a full contact's)
            w.initialize(TimeStepChoice::Fixed(1e-6)).unwrap();
            let mut worst = 0.0f64;
            for _ in 0..100_000 {
                w.step().unwrap();
                worst = worst.max(w.energy.balance_error());
            }
            let bits: Vec<u64> = w
                .particles
                .x
                .iter()
                .flat_map(|x| [x.x.to_bits(), x.y.to_bits()])
                .collect();
            (worst, w.energy.level, bits)
        })
    };
    let (worst, e, bits) = run(1);
    println!(
        "heap: balance error {worst:.1e}, dashpots {:.3e} J, friction {:.3e} J, gravity {:.3e} J, kinetic {:.3e} J",
        e.dissipated_damping,
        e.dissipated_friction,
        e.work_body_forces,
        e.kinetic()
    );
    // (the contact onsets' trapezoidal error, ~(v dt / delta)^2 of each impact's energy)
    assert!(worst < 1e-3, "{worst}");
    assert!(e.dissipated_damping > 0.3 * e.work_body_forces, "{e:?}");
    let (_, _, bits2) = run(2);
    assert_eq!(bits, bits2);
}
