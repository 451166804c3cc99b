//! Explicit finite element dynamics: relaxation patch test, energy invariant, wave speed,
//! uniform traction.

use super::fem_elements::{boundary, distort, steel, GRAD};
use lithos::fem::element::ElementKind;
use lithos::fem::explicit::Explicit;
use lithos::fem::material::{Kinematics2D, LinearElastic, Material};
use lithos::fem::mesh::{cuboid, rectangle, Mesh};
use lithos::fem::solid::Solid;
use lithos::{Dim, Vector, D2, D3};
use rand::{RngExt, SeedableRng};
use std::path::Path;

fn linear_field(p: [f64; 3], d: usize) -> [f64; 3] {
    let mut u = [0.0; 3];
    for i in 0..d {
        u[i] = 1e-6 + (0..d).map(|j| GRAD[i][j] * p[j]).sum::<f64>();
    }
    u
}

/// Boundary nodes held on a linear field, interior free from zero: damped relaxation ends on
/// the linear field.
fn relaxation_patch<D: Dim>(mesh: Mesh, mat: LinearElastic, box_size: f64) {
    let kind = mesh.kind;
    let is_b = boundary(&mesh);
    let mut s = Solid::<D, _>::new(mesh, mat).unwrap();
    let d = D::D;
    let nodes = s.mesh.nodes.clone();
    let mut held = vec![];
    for (a, p) in nodes.iter().enumerate() {
        if is_b[a] {
            s.u[a] = D::v_from(&linear_field(*p, d)[..d]);
            held.push(a as u32);
        }
    }
    let dt = 0.9 * s.stable_time_step();
    let mut ex = Explicit::new(&s, dt);
    for k in 0..d {
        ex.constrain(&held, k, 0.0);
    }
    // about critical damping of the lowest mode
    ex.damping = 2.0 * std::f64::consts::PI * s.material.wave_speed() / (2.0 * box_size);
    ex.start(&mut s);
    for _ in 0..200_000 {
        ex.step(&mut s);
        let vmax = s.v.iter().map(|v| v.norm()).fold(0.0, f64::max);
        if vmax * dt < 1e-20 {
            break;
        }
    }
    let umax = s.u.iter().map(|u| u.norm()).fold(0.0, f64::max);
    let err = (0..nodes.len())
        .map(|a| (s.u[a] - D::v_from(&linear_field(nodes[a], d)[..d])).norm())
        .fold(0.0, f64::max);
    println!(
        "{} relaxation patch: max error / max displacement = {:.2e} after {} steps",
        kind.name(),
        err / umax,
        ex.steps
    );
    assert!(err < 1e-8 * umax, "{}: {err:e}", kind.name());
}

#[test]
fn damped_relaxation_with_the_boundary_held_reaches_the_linear_field() {
    for kind in [ElementKind::Tri3, ElementKind::Quad4] {
        let mut m = rectangle([0.0, 0.0], [0.5, 0.4], 5, 4, kind).unwrap();
        distort(&mut m, 0.1, 0.2, 1);
        relaxation_patch::<D2>(m, steel(Some(Kinematics2D::PlaneStrain)), 0.5);
    }
    for kind in [ElementKind::Tet4, ElementKind::Hex8] {
        let mut m = cuboid([0.0; 3], [0.4, 0.3, 0.3], [4, 3, 3], kind).unwrap();
        distort(&mut m, 0.1, 0.2, 2);
        relaxation_patch::<D3>(m, steel(None), 0.4);
    }
}

/// No damping, small amplitude, part of the boundary fixed: the time-centred energy is an
/// exact invariant of the linear system.
fn energy_invariant<D: Dim>(mesh: Mesh, mat: LinearElastic, fixed_set: &str) -> f64 {
    let mut s = Solid::<D, _>::new(mesh, mat).unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
    for u in s.u.iter_mut() {
        let c: Vec<f64> = (0..D::D)
            .map(|_| 1e-7 * rng.random_range(-1.0..1.0))
            .collect();
        *u = D::v_from(&c);
    }
    let fixed = s.mesh.node_sets[fixed_set].clone();
    for &a in &fixed {
        s.u[a as usize] = D::V::zero();
    }
    let mut ex = Explicit::new(&s, 0.9 * s.stable_time_step());
    for k in 0..D::D {
        ex.constrain(&fixed, k, 0.0);
    }
    ex.start(&mut s);
    let e0 = ex.step(&mut s).stored();
    let mut dev: f64 = 0.0;
    for _ in 0..100_000 {
        let e = ex.step(&mut s).stored();
        dev = dev.max((e / e0 - 1.0).abs());
    }
    dev
}

#[test]
fn time_centred_energy_is_invariant_without_damping() {
    let mut q = rectangle([0.0, 0.0], [0.1, 0.1], 8, 8, ElementKind::Quad4).unwrap();
    distort(&mut q, 0.0125, 0.2, 3);
    let dq = energy_invariant::<D2>(q, steel(Some(Kinematics2D::PlaneStrain)), "left");
    let t = rectangle([0.0, 0.0], [0.1, 0.1], 8, 8, ElementKind::Tri3).unwrap();
    let dt = energy_invariant::<D2>(t, steel(Some(Kinematics2D::PlaneStress)), "left");
    let h = cuboid([0.0; 3], [0.1, 0.1, 0.1], [4, 4, 4], ElementKind::Hex8).unwrap();
    let dh = energy_invariant::<D3>(h, steel(None), "xmin");
    let t4 = cuboid([0.0; 3], [0.1, 0.1, 0.1], [3, 3, 3], ElementKind::Tet4).unwrap();
    let dt4 = energy_invariant::<D3>(t4, steel(None), "xmin");
    println!(
        "energy deviation over 1e5 steps: Q4 {dq:.1e}, T3 {dt:.1e}, H8 {dh:.1e}, T4 {dt4:.1e}"
    );
    for dev in [dq, dt, dh, dt4] {
        assert!(dev < 1e-9, "{dev}");
    }
}

/// Lag (in samples, parabola-refined) that maximises the cross-correlation of a and b.
fn best_lag(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len();
    let corr = |k: usize| (0..n - k).map(|i| a[i] * b[i + k]).sum::<f64>();
    let c: Vec<f64> = (0..n - 1).map(corr).collect();
    let k = (1..c.len() - 1)
        .max_by(|&x, &y| c[x].total_cmp(&c[y]))
        .unwrap();
    let (l, m, r) = (c[k - 1], c[k], c[k + 1]);
    k as f64 + 0.5 * (l - r) / (l - 2.0 * m + r)
}

/// A smooth right-running pulse (support 20 h) along a laterally restrained strip or bar;
/// the speed from the lag between two probes 10 pulse lengths apart.
fn wave_speed<D: Dim>(
    mesh: Mesh,
    mat: LinearElastic,
    lateral: &[(&str, usize)],
    h: f64,
) -> (f64, f64) {
    let mut s = Solid::<D, _>::new(mesh, mat).unwrap();
    let c = mat.wave_speed();
    let l = 20.0 * h;
    let x0 = 2.0 * l;
    let pulse = |x: f64| {
        if (x - x0).abs() <= 0.5 * l {
            0.5 * (1.0 + (2.0 * std::f64::consts::PI * (x - x0) / l).cos())
        } else {
            0.0
        }
    };
    let dpulse = |x: f64| {
        if (x - x0).abs() <= 0.5 * l {
            -std::f64::consts::PI / l * (2.0 * std::f64::consts::PI * (x - x0) / l).sin()
        } else {
            0.0
        }
    };
    let amp = 1e-6;
    for (a, p) in s.mesh.nodes.clone().iter().enumerate() {
        s.u[a] = D::v_with(D::V::zero(), 0, amp * pulse(p[0]));
        // right-running: v = -c du/dx
        s.v[a] = D::v_with(D::V::zero(), 0, -c * amp * dpulse(p[0]));
    }
    let dt = 0.9 * s.stable_time_step();
    let mut ex = Explicit::new(&s, dt);
    for (set, comp) in lateral {
        let nodes = s.mesh.node_sets[*set].clone();
        ex.constrain(&nodes, *comp, 0.0);
    }
    ex.start(&mut s);
    let probe = |x: f64| {
        (0..s.mesh.nodes.len())
            .min_by(|&a, &b| {
                let da = (s.mesh.nodes[a][0] - x).abs()
                    + s.mesh.nodes[a][1].abs()
                    + s.mesh.nodes[a][2].abs();
                let db = (s.mesh.nodes[b][0] - x).abs()
                    + s.mesh.nodes[b][1].abs()
                    + s.mesh.nodes[b][2].abs();
                da.total_cmp(&db)
            })
            .unwrap()
    };
    let (p1, p2) = (probe(x0 + l), probe(x0 + 11.0 * l));
    let dist = s.mesh.nodes[p2][0] - s.mesh.nodes[p1][0];
    let steps = (1.3 * (dist + 3.0 * l) / c / dt) as usize;
    let (mut a, mut b) = (vec![], vec![]);
    for _ in 0..steps {
        a.push(D::v_comp(s.u[p1], 0));
        b.push(D::v_comp(s.u[p2], 0));
        ex.step(&mut s);
    }
    let speed = dist / (best_lag(&a, &b) * dt);
    (speed / c, dt)
}

#[test]
fn pulse_speed_matches_the_dilatational_wave_speed() {
    let h = 1e-3;
    let len = 0.3;
    let ps = steel(Some(Kinematics2D::PlaneStrain));
    for (kind, tol) in [(ElementKind::Quad4, 0.01), (ElementKind::Tri3, 0.02)] {
        let m = rectangle([0.0, 0.0], [len, 2.0 * h], 300, 2, kind).unwrap();
        let (r, dt) = wave_speed::<D2>(m, ps, &[("top", 1), ("bottom", 1)], h);
        println!("{} plane strain: wave speed / theory = {r:.5} (h = 1 mm, dt = {dt:.3e} s = 0.9 x stable step)", kind.name());
        assert!((r - 1.0).abs() < tol, "{}: {r}", kind.name());
    }
    for (kind, tol) in [(ElementKind::Hex8, 0.01), (ElementKind::Tet4, 0.02)] {
        let m = cuboid([0.0; 3], [len, h, h], [300, 1, 1], kind).unwrap();
        let lat = [("ymin", 1), ("ymax", 1), ("zmin", 2), ("zmax", 2)];
        let (r, dt) = wave_speed::<D3>(m, steel(None), &lat, h);
        println!(
            "{} 3D: wave speed / theory = {r:.5} (h = 1 mm, dt = {dt:.3e} s = 0.9 x stable step)",
            kind.name()
        );
        assert!((r - 1.0).abs() < tol, "{}: {r}", kind.name());
    }
}

/// A uniform traction on one side, the opposite side held normally: after damped
/// relaxation the stress is uniform and equal to the traction.
#[test]
fn uniform_traction_gives_a_uniform_stress() {
    let t = 1e6;
    let mut m = rectangle([0.0, 0.0], [0.5, 0.4], 5, 4, ElementKind::Quad4).unwrap();
    distort(&mut m, 0.1, 0.2, 8);
    let mut s = Solid::<D2, _>::new(m, steel(Some(Kinematics2D::PlaneStress))).unwrap();
    let mut ex = Explicit::new(&s, 0.9 * s.stable_time_step());
    let left = s.mesh.node_sets["left"].clone();
    let corner = s.mesh.node_sets["bottom"][0];
    ex.constrain(&left, 0, 0.0);
    ex.constrain(&[corner], 1, 0.0);
    let right = s.mesh.node_sets["right"].clone();
    ex.add_traction(&s, &right, D2::v_from(&[t, 0.0]));
    ex.damping = 2.0 * std::f64::consts::PI * s.material.wave_speed() / (4.0 * 0.5);
    ex.start(&mut s);
    for _ in 0..100_000 {
        ex.step(&mut s);
        let umax = s.u.iter().map(|u| u.norm()).fold(0.0, f64::max);
        if s.v.iter().map(|v| v.norm()).fold(0.0, f64::max) * ex.dt < 1e-15 * umax {
            break;
        }
    }
    s.internal_forces();
    let err = s
        .stress
        .iter()
        .map(|sg| (sg[0] - t).abs().max(sg[1].abs()).max(sg[5].abs()))
        .fold(0.0, f64::max);
    println!(
        "uniform traction: max stress error / traction = {:.1e} after {} steps",
        err / t,
        ex.steps
    );
    assert!(err < 1e-8 * t, "{err}");
    // the held side carries the load: reactions sum to -t * height
    let rsum: f64 = ex.reactions[..left.len()].iter().sum();
    assert!((rsum + t * 0.4).abs() < 1e-8 * t * 0.4, "{rsum}");
}

/// Internal forces in parallel (per-element slots gathered per node in element order) and on
/// one thread (straight into the nodes, in element order): the same bits.
#[test]
fn same_bits_on_one_and_two_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut m =
                cuboid([0.0; 3], [0.04, 0.04, 0.03], [12, 12, 9], ElementKind::Hex8).unwrap();
            distort(&mut m, 0.0033, 0.2, 9);
            let mut s = Solid::<D3, _>::new(m, steel(None)).unwrap();
            let mut rng = rand_pcg::Pcg64::seed_from_u64(12);
            for v in s.v.iter_mut() {
                *v = D3::v_from(&[
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                ]);
            }
            let mut ex = Explicit::new(&s, 0.9 * s.stable_time_step());
            let bottom = s.mesh.node_sets["zmin"].clone();
            for k in 0..3 {
                ex.constrain(&bottom, k, 0.0);
            }
            ex.start(&mut s);
            let mut e = 0.0;
            for _ in 0..200 {
                e = ex.step(&mut s).stored();
            }
            let mut bits: Vec<u64> = s.u.iter().flat_map(|u| u.to3().map(f64::to_bits)).collect();
            bits.push(e.to_bits());
            bits
        })
    };
    assert!(
        run(1) == run(2),
        "finite element results differ between 1 and 2 threads"
    );
}

/// Gravity on a finite element column (eq. 30 body force): after damped relaxation the fixed
/// base carries the column's weight, and sigma_yy at the base approaches -rho g H.
#[test]
fn a_column_under_gravity_rests_on_its_base() {
    let text = r#"
dimension = 2
gravity = [0.0, -9.81]
[time]
steps = 40000
[output]
snapshots = 0
[fem]
damping = 3000.0
mesh = { kind = "rectangle", element = "Q4", min = [0.0, 0.0], max = [0.1, 1.0], cells = [2, 20] }
material = { youngs_modulus = 2.0e11, poisson_ratio = 0.3, density = 7800.0, plane = "strain" }
constraints = [
    { set = "bottom", components = ["x", "y"] },
    { set = "left", components = ["x"] },
    { set = "right", components = ["x"] },
]
"#;
    let cf = lithos::io::case::CaseFile::parse(text, "column.toml", Path::new(".")).unwrap();
    let (mut w, choice) = lithos::run::build::build_world::<D2>(&cf).unwrap();
    w.initialize(choice).unwrap();
    for _ in 0..40_000 {
        w.step().unwrap();
    }
    let fe = w.fem.as_ref().unwrap();
    let weight = 7800.0 * 0.1 * 1.0 * 9.81;
    let base: f64 = fe
        .reactions()
        .iter()
        .filter(|r| r.0 == "bottom_y")
        .map(|r| r.1)
        .sum();
    println!("column: base reaction / weight = {:.9}", base / weight);
    assert!((base / weight - 1.0).abs() < 1e-6, "{base} vs {weight}");
    assert!(
        w.energy.balance_error() < 1e-9,
        "{}",
        w.energy.balance_error()
    );
}
