//! Two bonded particles: normal period of central difference, critical step, breakage.

use super::common::*;
use lithos::{Dim, Vector, D2, D3};

fn normal_period<D: Dim>(dt_frac: f64) -> (f64, f64, f64) {
    let (r, rho, kn) = (1e-3, 2500.0, 1e8);
    let law = bond_law(kn, kn / 4.0, 1e30, 1e30);
    let mut w = bonded_pair::<D>(r, rho, law, 1e-7);
    let m = w.particles.mass[0];
    let m_red = m * m / (2.0 * m);
    let omega = (kn / m_red).sqrt();
    let dt_crit = 2.0 / omega;
    let dt = dt_frac * dt_crit;
    init(&mut w, dt, true);
    let (mut ts, mut ys) = (vec![], vec![]);
    let n = (2000.0 * 2.0 * std::f64::consts::PI / omega / dt) as usize;
    for _ in 0..n {
        let d = (w.particles.x[1] - w.particles.x[0]).norm() - 2.0 * r;
        ts.push(w.time);
        ys.push(d);
        w.step().unwrap();
    }
    let (period, count) = mean_period(&ts, &ys);
    assert!(count >= 100);
    let expected = std::f64::consts::PI * dt / (omega * dt / 2.0).asin();
    (period, expected, 2.0 * std::f64::consts::PI / omega)
}

#[test]
fn bonded_pair_normal_period_matches_central_difference() {
    for frac in [0.5, 0.3] {
        let (p, e, _) = normal_period::<D2>(frac);
        assert!((p / e - 1.0).abs() < 1e-4, "2D dt={frac}: {p} vs {e}");
        let (p, e, _) = normal_period::<D3>(frac);
        assert!((p / e - 1.0).abs() < 1e-4, "3D dt={frac}: {p} vs {e}");
    }
    // and tends to the continuous period as dt -> 0
    let (p, _, exact) = normal_period::<D2>(0.01);
    assert!((p / exact - 1.0).abs() < 2e-4, "{p} vs {exact}");
}
