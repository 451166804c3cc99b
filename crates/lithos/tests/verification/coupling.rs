//! DEM/FEM coupling (Sec. 5) and the paper's wave test (Sec. 7): a plane-strain steel strip
//! 10 mm x 298 mm, a square lattice of discs r = 1 mm on the left, Q4 elements of h = 2r on
//! the right, the overlap centred at x = 150 mm. The particle parameters make the lattice the
//! same medium for a laterally restrained strip: kn = E(1-nu)/((1+nu)(1-2nu)) (the square
//! lattice's column of five bonds over 2r spacing against M H / h of the elements) and the
//! disc density 4 rho / pi (a disc carries the mass of its 2r x 2r cell).

use super::common::{bond_law, contact_law};
use lithos::coupling::geometry::ParticleRegion;
use lithos::coupling::{CouplingOptions, ForceWeighting, MassWeighting};
use lithos::dem::particles::Motion;
use lithos::fem::element::ElementKind;
use lithos::fem::explicit::Explicit;
use lithos::fem::material::{Kinematics2D, LinearElastic};
use lithos::fem::mesh::rectangle;
use lithos::fem::solid::Solid;
use lithos::fem::FeBody;
use lithos::{Dim, TimeStepChoice, Vector, World, D2};
use std::collections::HashMap;

const R: f64 = 1e-3;
const E: f64 = 2e11;
const NU: f64 = 0.3;
const RHO: f64 = 7800.0;
const A: f64 = 1e-5;
const L: f64 = 0.02;
const COLUMNS: usize = 150; // x = 1, 3, ..., 299 mm
const ROWS: usize = 5;

fn modulus() -> f64 {
    E * (1.0 - NU) / ((1.0 + NU) * (1.0 - 2.0 * NU))
}

struct Strip {
    /// Overlap width in metres (mesh from 150 mm - w/2, particles up to 150 mm + w/2).
    width: f64,
    options: CouplingOptions,
    /// Right end fixed (else free: nothing but the rollers acts on the strip).
    fixed_end: bool,
}

/// The strip: all particles (reference) or coupled.
fn strip(coupled: Option<&Strip>) -> World<D2> {
    let k = modulus();
    let law = bond_law(k, 0.25 * k, 1e30, 1e30);
    let mut w = World::<D2>::new(contact_law(k, 0.25 * k, 0.5));
    let x_max = coupled.map_or(f64::INFINITY, |s| 0.150 + 0.5 * s.width + 1e-9);
    for i in 0..COLUMNS {
        let x = (2 * i + 1) as f64 * R;
        if x > x_max {
            break;
        }
        for j in 0..ROWS {
            let y = (2 * j + 1) as f64 * R;
            let p = w.particles.push(
                D2::v_from(&[x, y]),
                R,
                4.0 * RHO / std::f64::consts::PI,
                false,
            );
            if i == COLUMNS - 1 {
                w.particles.motion[p] = Motion::Fixed;
            }
        }
    }
    let mut bond = law;
    bond.unbreakable = true;
    w.create_bonds(1e-3, false, bond);
    if let Some(s) = coupled {
        let x0 = 0.150 - 0.5 * s.width;
        let x1 = 0.299;
        let cells = ((x1 - x0) / (2.0 * R)).round() as usize;
        let mesh = rectangle([x0, 0.0], [x1, 0.01], cells, ROWS, ElementKind::Quad4).unwrap();
        let mat = LinearElastic {
            youngs_modulus: E,
            poisson_ratio: NU,
            density: RHO,
            plane: Some(Kinematics2D::PlaneStrain),
        };
        let solid = Solid::<D2, _>::new(mesh, mat).unwrap();
        let mut driver = Explicit::new(&solid, 0.0);
        let sets = solid.mesh.node_sets.clone();
        driver.constrain(&sets["top"], 1, 0.0);
        driver.constrain(&sets["bottom"], 1, 0.0);
        if s.fixed_end {
            driver.constrain(&sets["right"], 0, 0.0);
            driver.constrain(&sets["right"], 1, 0.0);
        }
        w.fem = Some(FeBody {
            solid,
            driver,
            probes: vec![],
            reaction_groups: vec![],
            safety: 0.9,
            body_force_applied: false,
        });
        let region = ParticleRegion::Box {
            lo: [0.0, 0.0, 0.0],
            hi: [0.150 + 0.5 * s.width, 0.01, 0.0],
            dimension: 2,
        };
        w.couple(region, s.options).unwrap();
    }
    // the pulse, eq. (91), on the particles after bonding: it carries strain
    for k in 0..w.particles.len() {
        let x = w.particles.x_ref[k].x;
        if x <= 0.5 * L {
            w.particles.x[k].x += A * ((2.0 * std::f64::consts::PI * x / L).cos() + 1.0);
        }
    }
    w
}

/// Energy of the difference between two runs over the particles left of `x_max` (kinetic
/// with the particles' masses, bond energy of the relative displacements).
fn difference_energy(a: &World<D2>, b: &World<D2>, x_max: f64) -> f64 {
    let k = modulus();
    let of = |w: &World<D2>| -> HashMap<u64, usize> {
        (0..w.particles.len())
            .map(|i| (w.particles.gid[i], i))
            .collect()
    };
    let (ia, ib) = (of(a), of(b));
    let pa = &a.particles;
    let pb = &b.particles;
    let du = |g: u64| {
        let (i, j) = (ia[&g], ib[&g]);
        (pa.x[i] - pa.x_ref[i]) - (pb.x[j] - pb.x_ref[j])
    };
    let mut e = 0.0;
    for (&g, &i) in &ia {
        if pa.x_ref[i].x < x_max {
            let j = ib[&g];
            e += 0.5 * pb.mass[j] * (pa.v[i] - pb.v[j]).norm2();
        }
    }
    for bd in &b.bonds {
        let (gi, gj) = (bd.gid_i, bd.gid_j);
        let (i, j) = (ib[&gi], ib[&gj]);
        if pb.x_ref[i].x < x_max && pb.x_ref[j].x < x_max && ia.contains_key(&gi) {
            let n = (pb.x_ref[j] - pb.x_ref[i]) * (1.0 / bd.d0);
            let d = du(gj) - du(gi);
            let dn = d.dot(n);
            let dt = d - n * dn;
            e += 0.5 * k * dn * dn + 0.5 * 0.25 * k * dt.norm2();
        }
    }
    e
}

struct WaveResult {
    reflected: f64,
    energy_error: f64,
    max_momentum_drift: f64,
}

fn run_pair(s: &Strip, t_end: f64) -> WaveResult {
    let mut reference = strip(None);
    let mut coupled = strip(Some(s));
    // one step for both (the smaller of the two bounds)
    let mut probe = strip(Some(s));
    probe.initialize(TimeStepChoice::Factor(0.9)).unwrap();
    let dt = probe.dt;
    reference.initialize(TimeStepChoice::Fixed(dt)).unwrap();
    coupled.initialize(TimeStepChoice::Fixed(dt)).unwrap();
    let steps = (t_end / dt).round() as u64;
    for _ in 0..steps {
        reference.step().unwrap();
        coupled.step().unwrap();
    }
    let e0 = reference.energy.stored_initial.unwrap();
    let x_max = 0.150 - 0.5 * s.width - 0.5 * L;
    WaveResult {
        reflected: difference_energy(&coupled, &reference, x_max) / e0,
        energy_error: coupled.energy.balance_error(),
        max_momentum_drift: 0.0,
    }
}

fn lagrange(width: f64) -> Strip {
    Strip {
        width,
        options: CouplingOptions::default(),
        fixed_end: true,
    }
}

#[test]
fn blending_masses_add_up_on_the_matched_mesh() {
    // particles and nodes carry the strip's full mass, whatever the overlap width
    for width in [2.0 * R, 6.0 * R, 10.0 * R] {
        let w = strip(Some(&lagrange(width)));
        let fe = w.fem.as_ref().unwrap();
        let free: f64 = (0..w.particles.len())
            .filter(|&k| !w.particles.motion[k].is_coupled())
            .map(|k| w.particles.mass[k])
            .sum();
        let total = free + fe.driver.mass.iter().sum::<f64>();
        // particles from x = 0, mesh to its last node column at 299 mm (half a cell there)
        let body = RHO * 0.299 * 0.01;
        assert!(
            (total - body).abs() < 1e-12 * body,
            "w = {width}: coupled mass {total} vs body {body}"
        );
    }
}

#[test]
fn wave_crosses_the_matched_lagrange_overlap_without_reflection() {
    // square lattice, matched mesh, Lagrange multipliers, per-contact weighting: the coupled
    // strip is the chain itself, so nothing reflects but round-off
    for width in [2.0 * R, 10.0 * R] {
        let r = run_pair(&lagrange(width), 5e-5);
        eprintln!(
            "w = {:.0} r: reflected energy {:.3e}, energy error {:.3e}",
            width / R,
            r.reflected,
            r.energy_error
        );
        assert!(r.reflected < 1e-6, "reflected {}", r.reflected);
        assert!(r.energy_error < 1e-3, "energy error {}", r.energy_error);
    }
}

#[test]
fn per_particle_weighting_reflects_more() {
    let s = Strip {
        width: 2.0 * R,
        options: CouplingOptions {
            force_weighting: ForceWeighting::PerParticle,
            mass_weighting: MassWeighting::Local,
            ..Default::default()
        },
        fixed_end: true,
    };
    let r = run_pair(&s, 5e-5);
    eprintln!("per particle, w = 2r: reflected {:.3e}", r.reflected);
    assert!(r.reflected > 1e-4);
    let _ = r.max_momentum_drift;
}

/// x-momentum of the coupled strip: free particles and nodes (whose augmented masses carry
/// the constrained particles), and the sum of |m v| as its scale.
fn momentum(w: &World<D2>) -> (f64, f64) {
    let p = &w.particles;
    let fe = w.fem.as_ref().unwrap();
    let mut s = 0.0;
    let mut scale = 0.0;
    for k in 0..p.len() {
        if p.motion[k] == Motion::Free {
            s += p.mass[k] * p.v[k].x;
            scale += (p.mass[k] * p.v[k].x).abs();
        }
    }
    for (m, v) in fe.driver.mass.iter().zip(&fe.solid.v) {
        s += m * v.x;
        scale += (m * v.x).abs();
    }
    (s, scale)
}

#[test]
fn coupled_momentum_is_conserved_to_round_off() {
    // free right end: only the rollers (y) act, so x-momentum stays zero
    let mut s = lagrange(10.0 * R);
    s.fixed_end = false;
    let mut w = strip(Some(&s));
    w.initialize(TimeStepChoice::Factor(0.9)).unwrap();
    let mut worst: f64 = 0.0;
    let mut scale_max: f64 = 0.0;
    for _ in 0..300 {
        w.step().unwrap();
        let (m, scale) = momentum(&w);
        worst = worst.max(m.abs());
        scale_max = scale_max.max(scale);
    }
    eprintln!("momentum drift {:.3e} of {:.3e}", worst, scale_max);
    assert!(scale_max > 0.0);
    assert!(worst < 1e-13 * scale_max, "momentum {worst} of {scale_max}");
}

/// Largest unbalanced x-force on a free particle or an unconstrained node under the affine
/// uniaxial strain `eps` (u_x = eps x), relative to one bond's force kn eps 2r... over the
/// band 100-200 mm (the ends carry the strip's end loads).
fn patch_residual(options: CouplingOptions, eps: f64) -> f64 {
    let s = Strip {
        width: 10.0 * R,
        options,
        fixed_end: true,
    };
    let mut w = strip(Some(&s));
    w.initialize(TimeStepChoice::Factor(0.9)).unwrap();
    for k in 0..w.particles.len() {
        let x0 = w.particles.x_ref[k];
        w.particles.x[k] = x0 + D2::v_from(&[eps * x0.x, 0.0]);
    }
    w.forces_at_rest();
    let bond_force = modulus() * eps * 2.0 * R;
    let mut worst: f64 = 0.0;
    let p = &w.particles;
    for k in 0..p.len() {
        let x = p.x_ref[k].x;
        if p.motion[k] == Motion::Free && (0.1..0.2).contains(&x) {
            worst = worst.max(p.f[k].x.abs());
        }
    }
    let fe = w.fem.as_mut().unwrap();
    for (u, x) in fe.solid.u.iter_mut().zip(&fe.solid.mesh.nodes) {
        *u = D2::v_from(&[eps * x[0], 0.0]);
    }
    fe.solid.internal_forces();
    let c = w.coupling.as_mut().unwrap();
    let mut fc = vec![D2::v_from(&[0.0, 0.0]); fe.solid.u.len()];
    c.exchange(&mut w.particles, &fe.solid.u, &mut fc);
    for (a, x) in fe.solid.mesh.nodes.iter().enumerate() {
        if (0.1..0.2).contains(&x[0]) {
            worst = worst.max((fc[a].x - fe.solid.f_int[a].x).abs());
        }
    }
    worst / bond_force
}

#[test]
fn patch_test_leaves_no_spurious_force_in_the_overlap() {
    let per_contact = patch_residual(CouplingOptions::default(), 1e-6);
    let per_particle = patch_residual(
        CouplingOptions {
            force_weighting: ForceWeighting::PerParticle,
            ..Default::default()
        },
        1e-6,
    );
    eprintln!("patch test: per contact {per_contact:.3e}, per particle {per_particle:.3e} of a bond force");
    assert!(per_contact < 1e-3, "per contact {per_contact}");
    // eq. (80) is not a patch-test-passing weighting: the spurious force is of the order
    // of a bond force times the change of alpha over a spacing
    assert!(per_particle > 1e-2, "per particle {per_particle}");
}

fn penalty(width: f64, factor: f64) -> Strip {
    Strip {
        width,
        options: CouplingOptions {
            method: lithos::coupling::Method::Penalty {
                factor,
                stiffness: None,
            },
            ..Default::default()
        },
        fixed_end: true,
    }
}

#[test]
fn penalty_coupling_passes_the_wave() {
    // the default stiffness, k_p = 0.5 omega_Dmax^2 m_red, over w = 10 r with h = 2r
    let s = penalty(10.0 * R, 0.5);
    let mut w = strip(Some(&s));
    w.initialize(TimeStepChoice::Factor(1.0)).unwrap();
    let ratio = w.dt / w.uncoupled_critical_time_step;
    let r = run_pair(&s, 5e-5);
    eprintln!(
        "penalty w = 10 r: reflected {:.3e}, energy error {:.3e}, step {:.3} of the uncoupled",
        r.reflected, r.energy_error, ratio
    );
    assert!(r.reflected < 1e-2, "reflected {}", r.reflected);
    assert!(r.energy_error < 1e-3);
    assert!((0.6..0.9).contains(&ratio), "step ratio {ratio}");
    // stiffer springs hold the constraint better and cost step
    let stiff = penalty(10.0 * R, 2.0);
    let r2 = run_pair(&stiff, 5e-5);
    assert!(
        r2.reflected < 0.5 * r.reflected,
        "{} vs {}",
        r2.reflected,
        r.reflected
    );
}
