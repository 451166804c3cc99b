//! Hertz-Mindlin contacts (the second contact model): the head-on elastic collision of two
//! spheres against Hertz's closed form (duration, largest overlap, restitution), the same
//! against a wall, the energy ledger, and the time-step bound.

use lithos::dem::contact::ContactLaw;
use lithos::dem::species::ContactTable;
use lithos::dem::walls::Wall;
use lithos::{TimeStepChoice, Vector, World, D3};

const E: f64 = 5.0e10;
const NU: f64 = 0.25;
const RHO: f64 = 2600.0;

/// `int_0^1 dx / sqrt(1 - x^(5/2))`, by Simpson's rule after `x = 1 - s^2` (which removes
/// the singularity at x = 1): the half duration of a Hertz collision in units of
/// `delta_max / v`.
fn hertz_integral() -> f64 {
    let f = |s: f64| {
        if s == 0.0 {
            2.0 / 2.5f64.sqrt()
        } else {
            2.0 * s / (1.0 - (1.0 - s * s).powf(2.5)).sqrt()
        }
    };
    let n = 20_000;
    let h = 1.0 / n as f64;
    let mut sum = f(0.0) + f(1.0);
    for k in 1..n {
        sum += f(k as f64 * h) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    sum * h / 3.0
}

struct Collision {
    duration: f64,
    max_overlap: f64,
    /// Relative normal speed after / before.
    restitution: f64,
    balance_error: f64,
    m_star: f64,
    r_star: f64,
    e_star: f64,
}

/// Two spheres (radii r1, r2) approaching head-on at relative speed `v` (or one sphere
/// against a wall, `r2 = None`), stepped at `dt_frac` of Hertz's duration.
fn collide(r1: f64, r2: Option<f64>, v: f64, dt_frac: f64) -> Collision {
    collide_materials(r1, r2, v, dt_frac, None)
}

/// The same, the second sphere of another material `(E, nu)` (its own species) where given.
fn collide_materials(
    r1: f64,
    r2: Option<f64>,
    v: f64,
    dt_frac: f64,
    second: Option<(f64, f64)>,
) -> Collision {
    let law = ContactLaw::hertz_mindlin(E, NU, 0.3, 0.01);
    let mut w = World::<D3>::new(law);
    // the effective modulus of the two bodies, 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2
    let (e2, nu2) = second.unwrap_or((E, NU));
    let e_star = 1.0 / ((1.0 - NU * NU) / E + (1.0 - nu2 * nu2) / e2);
    if second.is_some() {
        let other = ContactLaw::hertz_mindlin(e2, nu2, 0.3, 0.01);
        w.model.contacts =
            ContactTable::new(&[("rock".into(), law), ("steel".into(), other)], &[]).unwrap();
    }
    let gap = 1e-6;
    w.particles.push(glam::DVec3::ZERO, r1, RHO, false);
    let m1 = w.particles.mass[0];
    let (m_star, r_star) = match r2 {
        Some(r2) => {
            w.particles
                .push(glam::DVec3::new(r1 + r2 + gap, 0.0, 0.0), r2, RHO, false);
            w.particles.species[1] = second.is_some() as u8;
            let m2 = w.particles.mass[1];
            w.particles.v[0] = glam::DVec3::new(0.5 * v, 0.0, 0.0);
            w.particles.v[1] = glam::DVec3::new(-0.5 * v, 0.0, 0.0);
            (m1 * m2 / (m1 + m2), r1 * r2 / (r1 + r2))
        }
        None => {
            w.walls.push(Wall::new(
                "wall",
                glam::DVec3::new(r1 + gap, 0.0, 0.0),
                glam::DVec3::new(-1.0, 0.0, 0.0),
                law,
            ));
            w.particles.v[0] = glam::DVec3::new(v, 0.0, 0.0);
            (m1, r1)
        }
    };
    let t_c = 2.87 * (m_star * m_star / (r_star * e_star * e_star * v)).powf(0.2);
    w.initialize(TimeStepChoice::Fixed(dt_frac * t_c)).unwrap();
    let overlap = |w: &World<D3>| match r2 {
        Some(r2) => r1 + r2 - (w.particles.x[1] - w.particles.x[0]).norm(),
        None => r1 - (w.walls[0].point.x - w.particles.x[0].x),
    };
    let v_rel = |w: &World<D3>| match r2 {
        Some(_) => (w.particles.v[1] - w.particles.v[0]).x,
        None => -w.particles.v[0].x,
    };
    let v_in = v_rel(&w);
    let (mut start, mut end, mut max_overlap) = (None, None, 0.0f64);
    let (mut t_prev, mut o_prev) = (w.time, overlap(&w));
    let mut max_error = 0.0f64;
    while end.is_none() {
        w.step().unwrap();
        max_error = max_error.max(w.energy.balance_error());
        let o = overlap(&w);
        max_overlap = max_overlap.max(o);
        // the crossings of zero overlap, linearly interpolated between steps
        let cross = t_prev + (w.time - t_prev) * o_prev / (o_prev - o);
        if o_prev <= 0.0 && o > 0.0 {
            start = Some(cross);
        } else if o_prev > 0.0 && o <= 0.0 {
            end = Some(cross);
        }
        (t_prev, o_prev) = (w.time, o);
        assert!(w.time < 10.0 * t_c, "no rebound");
    }
    // a few steps apart, so that the half-step velocity is the free flight's
    for _ in 0..3 {
        w.step().unwrap();
    }
    Collision {
        duration: end.unwrap() - start.unwrap(),
        max_overlap,
        restitution: -v_rel(&w) / v_in,
        balance_error: max_error,
        m_star,
        r_star,
        e_star,
    }
}

fn check(c: &Collision, v: f64, what: &str) {
    // Hertz: m* delta'' = -4/3 E* sqrt(R*) delta^(3/2); the energy gives delta_max, the
    // duration is 2 delta_max / v int_0^1 dx / sqrt(1 - x^(5/2))
    let delta_max = (15.0 * c.m_star * v * v / (16.0 * c.e_star * c.r_star.sqrt())).powf(0.4);
    let t_exact = 2.0 * hertz_integral() * delta_max / v;
    let t_287 = 2.87 * (c.m_star * c.m_star / (c.r_star * c.e_star * c.e_star * v)).powf(0.2);
    println!(
        "{what}: duration {:.6e} s, closed form {:.6e} s ({:+.2e}), 2.87 (m*^2/(R* E*^2 v))^(1/5) \
         {:.6e} s ({:+.2e}); delta_max {:+.2e}; restitution {:.6}; balance error {:.1e}",
        c.duration,
        t_exact,
        c.duration / t_exact - 1.0,
        t_287,
        c.duration / t_287 - 1.0,
        c.max_overlap / delta_max - 1.0,
        c.restitution,
        c.balance_error
    );
    assert!((c.duration / t_287 - 1.0).abs() < 5e-3, "{what}");
    // at dt = t_c / 5000 the central difference is within 1e-7 of the closed form
    assert!((c.duration / t_exact - 1.0).abs() < 1e-5, "{what}");
    assert!((c.max_overlap / delta_max - 1.0).abs() < 1e-6, "{what}");
    // elastic: the spheres part at the speed they met
    assert!(
        (c.restitution - 1.0).abs() < 1e-4,
        "{what}: {}",
        c.restitution
    );
    // the ledger books the Hertz spring's energy, 2/5 F_n delta
    assert!(c.balance_error < 1e-4, "{what}: {}", c.balance_error);
}

#[test]
fn head_on_collision_lasts_hertz_duration() {
    let v = 0.8;
    check(&collide(0.01, Some(0.006), v, 2e-4), v, "two spheres");
    check(&collide(0.01, None, v, 2e-4), v, "sphere on a wall");
}

/// Spheres of two materials (two species, their law mixed by `dem::species`) collide with
/// the effective modulus of two elastic bodies: Hertz's duration and largest overlap with
/// that E*, which differs from either material's own.
#[test]
fn spheres_of_two_materials_collide_with_their_effective_modulus() {
    let v = 0.8;
    let steel = (2.1e11, 0.29);
    let c = collide_materials(0.01, Some(0.006), v, 2e-4, Some(steel));
    let own = E / (2.0 * (1.0 - NU * NU));
    assert!(c.e_star > 1.5 * own, "{} {own}", c.e_star);
    check(&c, v, "rock on steel");
    // the same spheres of one material last longer (softer contact)
    let one = collide(0.01, Some(0.006), v, 2e-4);
    assert!(one.duration > 1.2 * c.duration);
}

/// Hertz's duration falls as v^(-1/5): the model's stiffening with overlap, not a linear
/// spring's constant period.
#[test]
fn hertz_duration_scales_as_speed_to_the_minus_one_fifth() {
    let (slow, fast) = (
        collide(0.01, Some(0.01), 0.1, 2e-4),
        collide(0.01, Some(0.01), 3.2, 2e-4),
    );
    let ratio = slow.duration / fast.duration;
    let expected = 32f64.powf(0.2); // 2
    println!("duration ratio at v 0.1 / 3.2 m/s: {ratio:.5} (v^-1/5: {expected:.5})");
    assert!((ratio / expected - 1.0).abs() < 1e-3, "{ratio}");
}

/// The time-step bound comes from the model: Hertz's tangent stiffness 2 E* sqrt(R* delta)
/// at the bound overlap (1 % of R*), and it bounds the two-sphere system's highest
/// frequency there.
#[test]
fn hertz_time_step_bound_is_the_tangent_stiffness_at_the_bound_overlap() {
    let law = ContactLaw::hertz_mindlin(E, NU, 0.3, 0.01);
    let (r, gap) = (0.01, 1e-6);
    let mut w = World::<D3>::new(law);
    w.particles.push(glam::DVec3::ZERO, r, RHO, false);
    w.particles
        .push(glam::DVec3::new(2.0 * r + gap, 0.0, 0.0), r, RHO, false);
    w.initialize(TimeStepChoice::Factor(1.0)).unwrap();
    let (m, r_star) = (w.particles.mass[0], 0.5 * r);
    let e_star = E / (2.0 * (1.0 - NU * NU));
    let g_star = E / (4.0 * (2.0 - NU) * (1.0 + NU));
    let a = (r_star * 0.01 * r_star).sqrt();
    let (kn, kt) = (2.0 * e_star * a, 8.0 * g_star * a);
    assert_eq!(law.bound_stiffness(0.0, r_star), (kn, kt));
    // the exact highest frequency of the pair's normal mode at that stiffness (m* = m / 2)
    let exact = 2.0 / (kn / (0.5 * m)).sqrt();
    let bound = w.critical_time_step;
    println!("bound {bound:.4e} s, normal mode at the bound overlap {exact:.4e} s");
    assert!(
        bound <= exact * (1.0 + 1e-12) && bound > 0.3 * exact,
        "{bound} {exact}"
    );
}

/// An oblique impact with friction on a wall: the sphere slides, then sticks, and the Mindlin
/// spring carries the tangential load. The ledger books friction, the Hertz spring and the
/// Mindlin spring as it holds its energy. A tangential spring whose stiffness changes with
/// the overlap has no potential: it gains 1/2 dk_t u . u without work, and the ledger's
/// residual is exactly that (here about 1 % of the energy put in), computed independently
/// from the spring's history.
#[test]
fn oblique_frictional_impact_balances_to_the_mindlin_residual() {
    let law = ContactLaw::hertz_mindlin(E, NU, 0.3, 0.01);
    let r = 0.01;
    let mut w = World::<D3>::new(law);
    w.particles.push(glam::DVec3::ZERO, r, RHO, false);
    w.walls.push(Wall::new(
        "wall",
        glam::DVec3::new(r + 1e-6, 0.0, 0.0),
        glam::DVec3::new(-1.0, 0.0, 0.0),
        law,
    ));
    w.particles.v[0] = glam::DVec3::new(0.8, 0.5, 0.0);
    w.initialize(TimeStepChoice::Fixed(1e-8)).unwrap();
    // the energy a spring of changing stiffness gains without work over [n-1, n] under the
    // ledger's trapezoidal rule: 1/2 (k_t^n - k_t^(n-1)) u^(n-1) . u^n
    let kt_at = |w: &World<D3>| {
        let overlap = r - (w.walls[0].point.x - w.particles.x[0].x);
        if overlap > 0.0 {
            law.springs(overlap, r).kt
        } else {
            0.0
        }
    };
    let (mut stiffening, mut u_prev, mut k_prev) = (0.0, glam::DVec3::ZERO, 0.0);
    let mut max_error = 0.0f64;
    for _ in 0..20_000 {
        let k = kt_at(&w); // level n, before the step computes the forces at x^n
        w.step().unwrap();
        let u = w.walls[0].shear.first().copied().unwrap_or_default();
        if k > 0.0 && k_prev > 0.0 {
            stiffening += 0.5 * (k - k_prev) * u_prev.dot(u);
        }
        (u_prev, k_prev) = (u, k);
        max_error = max_error.max(w.energy.balance_error());
    }
    let e = w.energy.level;
    let gone = w.particles.x[0].x < 0.0;
    let residual = w.energy.residual();
    println!(
        "oblique impact: friction {:.4e} J of {:.4e} J, balance error {max_error:.2e}, residual \
         {residual:.4e} J, Mindlin stiffening term {stiffening:.4e} J",
        e.dissipated_friction,
        0.5 * w.particles.mass[0] * (0.8f64 * 0.8 + 0.5 * 0.5)
    );
    assert!(gone, "the sphere rebounds");
    assert!(e.dissipated_friction > 0.0);
    // the ledger's residual is that term and nothing else
    assert!(stiffening > 0.0);
    assert!(
        (residual - stiffening).abs() < 1e-3 * stiffening,
        "{residual} {stiffening}"
    );
}
