//! The energy ledger at the events where a pair's force law changes: a contact that opens,
//! a bond that breaks. What the ledger cannot close there is the integrator's error of the
//! normal spring, which these tests predict in closed form.

use super::common::{contact_law, init};
use lithos::dem::particles::Motion;
use lithos::{Dim, Vector, World, D2};

/// A disc driven away from a fixed one along an oblique path: the contact slides, then opens
/// within one step. Over that step the ledger gains exactly what the trapezoidal rule gets
/// wrong for the normal spring, `1/2 k_n delta (n . dx) - 1/2 k_n delta^2` (delta the last
/// overlap, dx the step's displacement); the tangential spring's energy is booked as
/// friction (docs/theory.md, "Energy"), so it adds nothing. Without that booking the jump
/// would be off by the spring's energy at the friction limit, 1/2 (mu F_n)^2 / k_t, more
/// than half the normal error here.
#[test]
fn a_sliding_contact_that_opens_leaves_only_the_normal_springs_integration_error() {
    let (r, kn, kt, mu) = (1e-3, 1e10, 2e9, 0.5);
    let mut w = World::<D2>::new(contact_law(kn, kt, mu));
    let delta0 = 2.0008e-6;
    w.particles.push(D2::v_from(&[0.0, 0.0]), r, 2600.0, false);
    w.particles
        .push(D2::v_from(&[2.0 * r - delta0, 0.0]), r, 2600.0, false);
    w.particles.motion[0] = Motion::Fixed;
    w.particles.motion[1] = Motion::Prescribed;
    let v = D2::v_from(&[0.01, 0.02]);
    w.particles.presc_v[1] = v;
    let dt = 1e-7;
    init(&mut w, dt, true);
    let mut checked = false;
    let mut slid = false;
    for _ in 0..4000 {
        // x^n: the step evaluates the forces here, books level n and moves on to x^(n+1)
        let x_level = w.particles.x[1];
        let res_prev = w.energy.residual();
        let friction_prev = w.energy.level.dissipated_friction;
        w.step().unwrap();
        slid |= w.energy.level.dissipated_friction > friction_prev;
        let x_before = x_level - v * dt; // x^(n-1)
        let branch = x_before - w.particles.x[0];
        let delta = 2.0 * r - branch.norm();
        // the interval [n-1, n] in which the contact opened: overlap at n-1, none at n
        if !checked && w.steps > 1 && delta > 0.0 && 2.0 * r <= (x_level - w.particles.x[0]).norm()
        {
            let n = branch * (1.0 / branch.norm());
            let predicted = 0.5 * kn * delta * n.dot(v * dt) - 0.5 * kn * delta * delta;
            let jump = w.energy.residual() - res_prev;
            assert!(
                (jump - predicted).abs() < 0.02 * predicted.abs(),
                "residual jump {jump:e}, predicted {predicted:e}"
            );
            // what the friction term took instead: the spring's energy at the limit
            let spring = 0.5 * (mu * kn * delta).powi(2) / kt;
            assert!(spring > 0.5 * predicted, "{spring:e} {predicted:e}");
            checked = true;
        }
    }
    assert!(slid && checked);
}
