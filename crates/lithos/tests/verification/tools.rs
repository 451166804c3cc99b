//! Rigid tools (`dem::tool`): the contact force against a face in any orientation, the
//! force and moment on the tool against the particles', the Coulomb limit of a drag, the
//! contacts found against a brute-force search, and the energy of a cut.

use lithos::dem::contact::ContactLaw;
use lithos::dem::particles::Motion;
use lithos::dem::tool::{box_mesh, cone_mesh, Tool, ToolMotion, ToolShape};
use lithos::{Dim, Vector, World, D2, D3};
use rand::{RngExt, SeedableRng};

/// A pick's outline in 2D (m): a wedge with its tip at the origin, rake face up and back.
fn pick_2d() -> ToolShape {
    ToolShape::polygon(&[
        [0.0, 0.0],
        [-0.004, 0.012],
        [-0.012, 0.012],
        [-0.010, 0.002],
    ])
    .unwrap()
}

/// A conical pick in 3D, its tip at the origin, opening along +y.
fn pick_3d() -> ToolShape {
    let (v, t) = cone_mesh([0.0; 3], [0.0, 1.0, 0.0], 0.6, 0.012, 24);
    ToolShape::mesh(&v, &t).unwrap()
}

fn rng(seed: u64) -> rand_pcg::Pcg64 {
    rand_pcg::Pcg64::seed_from_u64(seed)
}

/// A random unit axis (3D) or z (2D).
fn random_axis<D: Dim>(r: &mut rand_pcg::Pcg64) -> D::A {
    let a: [f64; 3] = if D::D == 2 {
        [1.0, 0.0, 0.0]
    } else {
        loop {
            let a = [
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0),
                r.random_range(-1.0..1.0f64),
            ];
            let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if n > 0.1 && n < 1.0 {
                break [a[0] / n, a[1] / n, a[2] / n];
            }
        }
    };
    D::a_from(&a[..D::DR])
}

fn still<D: Dim>() -> ToolMotion<D> {
    ToolMotion::constant(D::V::zero(), 0.0)
}

/// A disc or sphere pressed on a face of the tool at overlap delta, the tool turned to a
/// random orientation about a random axis: the force is k_n delta along the face's normal,
/// to 1e-12 relative.
fn pressed_on_face<D: Dim>(shape: ToolShape) {
    let (kn, r, delta) = (5e10, 1e-3, 5e-5);
    let mut g = rng(7);
    let faces: Vec<usize> = (0..shape.facets.len()).collect();
    for trial in 0..200 {
        let law = ContactLaw::linear(kn, 0.5 * kn, 0.4);
        let mut w = World::<D>::new(law);
        let centre = D::v_from(&[2e-3, -1e-3, 3e-3][..D::D]);
        let mut tool = Tool::new(
            "pick",
            shape.clone(),
            centre,
            random_axis::<D>(&mut g),
            law,
            still(),
        );
        tool.state.angle = g.random_range(0.0..std::f64::consts::TAU);
        // a point inside a random face, well away from its edges
        let f = faces[g.random_range(0..faces.len())];
        let c = shape.facets[f].map(|k| shape.vertices[k as usize]);
        let (a, b) = (g.random_range(0.2..0.4), g.random_range(0.2..0.4));
        let on = if D::D == 2 {
            c[0] + (c[1] - c[0]) * (a + b)
        } else {
            c[0] + (c[1] - c[0]) * a + (c[2] - c[0]) * b
        };
        let (d0, _) = shape.signed_distance_brute(on.to_array());
        assert!(d0.abs() < 1e-15, "{d0}");
        // the face's outward normal, from its corners (counter-clockwise seen from outside)
        let n_body = if D::D == 2 {
            let e = c[1] - c[0];
            glam::DVec3::new(e.y, -e.x, 0.0).normalize()
        } else {
            (c[1] - c[0]).cross(c[2] - c[0]).normalize()
        };
        let body = on + n_body * (r - delta);
        let q = tool.orientation();
        let x = centre + D::rot_apply(q, D::v_from(&body.to_array()[..D::D]));
        let n_world = D::rot_apply(q, D::v_from(&n_body.to_array()[..D::D]));
        w.particles.push(x, r, 2650.0, false);
        w.tools.push(tool);
        w.model.skin = 0.1 * r;
        w.rebuild_neighbours();
        assert_eq!(w.tools[0].state.contacts, vec![0], "trial {trial}");
        w.forces_at_rest();
        let f = w.particles.f[0];
        let expect = n_world * (kn * delta);
        assert!(
            (f - expect).norm() <= 1e-12 * kn * delta,
            "trial {trial}: force {f:?}, expected {expect:?}"
        );
    }
}

#[test]
fn a_disc_pressed_on_a_face_gives_kn_delta_in_any_orientation() {
    pressed_on_face::<D2>(pick_2d());
}

#[test]
fn a_sphere_pressed_on_a_face_gives_kn_delta_in_any_orientation() {
    pressed_on_face::<D3>(pick_3d());
}

/// Particles around a moving, turning tool, apart from each other: after every step the
/// tool's force and moment are minus the sum of the contact forces on the particles and of
/// their moments about the centre (the particles' torques included), to 1e-12.
fn force_and_moment_balance<D: Dim>(shape: ToolShape) {
    let (kn, r) = (5e10, 5e-4);
    let law = ContactLaw::linear(kn, 0.4 * kn, 0.4);
    let mut w = World::<D>::new(law);
    let mut g = rng(11);
    // on a ring around the tip, a third of them touching
    let mut placed = 0;
    while placed < 24 {
        let p: Vec<f64> = (0..D::D).map(|_| g.random_range(-0.014..0.014)).collect();
        let x = D::v_from(&p);
        let (d, _) = shape.signed_distance_brute(x.to3());
        if d < 0.95 * r || d > 1.05 * r {
            continue;
        }
        if w.particles.x.iter().any(|y| (*y - x).norm() < 2.05 * r) {
            continue;
        }
        let k = w.particles.push(x, r, 2650.0, false);
        // two in three held (their contacts last), the others free
        if !k.is_multiple_of(3) {
            w.particles.motion[k] = Motion::Prescribed;
        }
        placed += 1;
    }
    let v = D::v_from(&[0.02, -0.01, 0.005][..D::D]);
    let motion = ToolMotion::constant(v, 2.0);
    let tool = Tool::new(
        "pick",
        shape,
        D::V::zero(),
        random_axis::<D>(&mut g),
        law,
        motion,
    );
    w.tools.push(tool);
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    let mut touched = 0;
    for _ in 0..2000 {
        w.step().unwrap();
        // the forces at the positions now, histories kept: only the tool's act
        w.forces_at_rest();
        let t = &w.tools[0];
        let (mut f, mut m) = (D::V::zero(), D::A::zero());
        for k in 0..w.particles.len() {
            f += w.particles.f[k];
            m += D::cross(w.particles.x[k] - t.state.centre, w.particles.f[k]) + w.particles.t[k];
        }
        let (tool_force, tool_moment) = (-t.state.force_on_particles, -t.state.moment_on_particles);
        let fs = t.state.force_on_particles.norm();
        assert!(
            (tool_force + f).norm() <= 1e-12 * fs,
            "{tool_force:?} {f:?}"
        );
        assert!(
            (tool_moment + m).norm() <= 1e-12 * fs * 0.02,
            "{tool_moment:?} {m:?}"
        );
        if fs > 0.0 {
            touched += 1;
        }
    }
    assert!(touched > 100, "the tool touched in {touched} steps");
}

#[test]
fn tool_force_and_moment_are_minus_the_particles_2d() {
    force_and_moment_balance::<D2>(pick_2d());
}

#[test]
fn tool_force_and_moment_are_minus_the_particles_3d() {
    force_and_moment_balance::<D3>(pick_3d());
}

/// A block tool, its top face through the centre, turned by 0.5 rad: a particle held at
/// overlap delta on that face while the tool slides along it. The tangential force grows
/// as k_t V t until it reaches mu k_n delta, then stays there (to 1e-12); the tool's work
/// is the friction dissipated plus the contact's stored energy.
fn coulomb_drag<D: Dim>(shape: ToolShape) {
    let (kn, kt, mu, r, delta, speed) = (5e10, 2e10, 0.4, 1e-3, 2e-5, 0.1);
    let law = ContactLaw::linear(kn, kt, mu);
    let mut w = World::<D>::new(law);
    let angle: f64 = 0.5;
    let (c, s) = (angle.cos(), angle.sin());
    let along = D::v_from(&[c, s, 0.0][..D::D]);
    let up = D::v_from(&[-s, c, 0.0][..D::D]);
    let k = w.particles.push(up * (r - delta), r, 2650.0, false);
    w.particles.motion[k] = Motion::Prescribed;
    let axis = D::a_from(&[0.0, 0.0, 1.0][3 - D::DR..]);
    let mut tool = Tool::new(
        "block",
        shape,
        D::V::zero(),
        axis,
        law,
        ToolMotion::constant(along * speed, 0.0),
    );
    tool.state.angle = angle;
    w.tools.push(tool);
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    let t_slip = mu * kn * delta / (kt * speed);
    let mut checked = (0, 0);
    while w.time < 3.0 * t_slip {
        w.step().unwrap();
        let f = w.particles.f[k];
        let (fn_, ft) = (f.dot(up), f.dot(along));
        assert!((fn_ - kn * delta).abs() <= 1e-9 * kn * delta, "{fn_}");
        // the spring's stretch at level n: V dt per force evaluation, n + 1 of them
        let stick = kt * speed * w.time;
        if stick < 0.99 * mu * fn_ {
            assert!((ft - stick).abs() <= 1e-9 * mu * fn_, "{ft} {stick}");
            checked.0 += 1;
        } else if stick > 1.01 * mu * fn_ {
            assert!(
                (ft - mu * fn_).abs() <= 1e-12 * mu * fn_,
                "{ft} {}",
                mu * fn_
            );
            checked.1 += 1;
        }
    }
    assert!(checked.0 > 100 && checked.1 > 100, "{checked:?}");
    let e = w.energy.level;
    // what the contact stored since the first level (its normal spring, and the first
    // step's tangential stretch)
    let stored = e.contact_elastic - w.energy.stored_initial.unwrap();
    assert!((w.energy.stored_initial.unwrap() / (0.5 * kn * delta * delta) - 1.0).abs() < 1e-5);
    let work = w.tools[0].state.work;
    assert_eq!(work, e.work_tools);
    assert!(
        (work - e.dissipated_friction - stored).abs() <= 1e-9 * work,
        "{work} {} {stored}",
        e.dissipated_friction
    );
    // the dissipation of sliding: mu F_n times the slip
    let slip = speed * (w.time - t_slip);
    assert!((e.dissipated_friction / (mu * kn * delta * slip) - 1.0).abs() < 1e-3);
}

fn block_2d() -> ToolShape {
    ToolShape::polygon(&[[-0.01, -0.01], [0.01, -0.01], [0.01, 0.0], [-0.01, 0.0]]).unwrap()
}

/// A box with its top face at y = 0, as the 2D block.
fn block_3d() -> ToolShape {
    let (v, t) = box_mesh([-0.01, -0.01, -0.01], [0.01, 0.0, 0.01]);
    ToolShape::mesh(&v, &t).unwrap()
}

#[test]
fn a_disc_dragged_along_a_face_reaches_the_coulomb_limit() {
    coulomb_drag::<D2>(block_2d());
}

#[test]
fn a_sphere_dragged_along_a_face_reaches_the_coulomb_limit() {
    coulomb_drag::<D3>(block_3d());
}

/// The contacts the tool finds through the cell list and its facet index equal a
/// brute-force search over every particle and facet, at 1000 random placements of the
/// turned tool in a cloud of particles.
fn contacts_match_brute_force<D: Dim>(shape: ToolShape, n: usize) {
    let law = ContactLaw::linear(1e9, 1e9, 0.4);
    let mut w = World::<D>::new(law);
    let mut g = rng(5);
    for _ in 0..n {
        let p: Vec<f64> = (0..D::D).map(|_| g.random_range(-0.02..0.02)).collect();
        let k = w
            .particles
            .push(D::v_from(&p), g.random_range(5e-4..1.5e-3), 2650.0, false);
        if k.is_multiple_of(17) {
            w.particles.motion[k] = Motion::Fixed;
        }
    }
    w.model.skin = 2e-4;
    let axis = random_axis::<D>(&mut g);
    w.tools.push(Tool::new(
        "pick",
        shape.clone(),
        D::V::zero(),
        axis,
        law,
        still(),
    ));
    let mut total = 0;
    for trial in 0..1000 {
        let c: Vec<f64> = (0..D::D).map(|_| g.random_range(-0.02..0.02)).collect();
        w.tools[0].state.centre = D::v_from(&c);
        w.tools[0].state.angle = g.random_range(0.0..std::f64::consts::TAU);
        w.rebuild_neighbours();
        let tool = &w.tools[0];
        let q = tool.orientation();
        let reach = tool.index.reach;
        let p = &w.particles;
        let brute: Vec<u32> = (0..p.len())
            .filter(|&k| {
                let body = D::rot_inv_apply(q, p.x[k] - tool.state.centre);
                let (d, _) = shape.signed_distance_brute(body.to3());
                p.motion[k] != Motion::Fixed && d < p.radius[k] + w.model.skin && d >= -reach
            })
            .map(|k| k as u32)
            .collect();
        assert_eq!(tool.state.contacts, brute, "placement {trial}");
        total += brute.len();
    }
    assert!(total > 5000, "{total} contacts over the placements");
}

#[test]
fn contacts_found_equal_a_brute_force_search_2d() {
    contacts_match_brute_force::<D2>(pick_2d(), 3000);
}

#[test]
fn contacts_found_equal_a_brute_force_search_3d() {
    contacts_match_brute_force::<D3>(pick_3d(), 3000);
}

/// A pick cutting a bonded block at 2 m/s, with and without damping: the ledger closes within
/// 2 % of the tool's work; the tool's work equals the ledger's term, and the work from its
/// sampled force history (interval means of the impulse) equals it within 0.5 %.
fn cut_energy(alpha: f64) -> (f64, usize) {
    let r = 5e-4;
    let kn = 2e10;
    let law = ContactLaw::linear(kn, 0.3 * kn, 0.5);
    let mut w = World::<D2>::new(law);
    for p in
        lithos::specimen::placement::lattice_points(&[0.0, 0.0], &[0.03, 0.008], r, "hexagonal", 2)
            .unwrap()
    {
        let k = w.particles.push(D2::v_from(&p[..2]), r, 2650.0, false);
        if p[1] < 1.5 * r {
            w.particles.motion[k] = Motion::Fixed;
        }
    }
    let top = w.particles.x.iter().map(|x| x.y).fold(0.0, f64::max) + r;
    w.create_bonds(
        1e-3,
        false,
        lithos::dem::contact::BondLaw::brittle(kn, 0.3 * kn, 2e3, 2e3, 0.0),
    );
    let speed = 2.0;
    let tool_law = ContactLaw::linear(5e10, 1.5e10, 0.4);
    // the tip 1.5 mm below the top, 1 mm before the block
    let tip = D2::v_from(&[-1e-3, top - 1.5e-3]);
    let tool = Tool::new(
        "pick",
        pick_2d(),
        tip,
        1.0,
        tool_law,
        ToolMotion::constant(D2::v_from(&[speed, 0.0]), 0.0),
    );
    w.tools.push(tool);
    w.model.damping = lithos::Damping {
        alpha_t: alpha,
        alpha_r: alpha,
    };
    w.initialize(lithos::TimeStepChoice::Factor(0.8)).unwrap();
    let mut samples = vec![(0.0, w.tools[0].state.impulse)];
    let mut sampled_work = 0.0;
    while w.time < 6e-3 / speed {
        for _ in 0..40 {
            w.step().unwrap();
        }
        let (t0, i0) = *samples.last().unwrap();
        let (t1, i1) = (w.time, w.tools[0].state.impulse);
        // the mean force on the tool over the interval against its velocity: minus the work
        // done on the particles
        sampled_work -= ((i1 - i0) * (1.0 / (t1 - t0))).x * speed * (t1 - t0);
        samples.push((t1, i1));
    }
    let e = w.energy.level;
    let work = w.tools[0].state.work;
    assert_eq!(work, e.work_tools);
    assert!(work > 0.0);
    assert!(
        (sampled_work / work - 1.0).abs() < 5e-3,
        "{sampled_work} {work}"
    );
    let residual = w.energy.residual();
    assert!(
        residual.abs() < 0.02 * work,
        "residual {residual} of work {work}"
    );
    (e.dissipated_damping / work, w.breaks.len())
}

#[test]
fn a_cut_closes_the_energy_ledger_with_and_without_damping() {
    let (share0, broken0) = cut_energy(0.0);
    let (share1, broken1) = cut_energy(0.1);
    assert!(broken0 > 20 && broken1 > 20, "{broken0} {broken1}");
    assert_eq!(share0, 0.0);
    assert!(share1 > 0.05, "damping took {share1} of the work");
}
