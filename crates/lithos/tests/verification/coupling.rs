//! DEM/FEM coupling (Sec. 5) and the paper's wave test (Sec. 7): a plane-strain steel strip
//! 10 mm wide, x from 0 to 299 mm, a lattice of discs r = 1 mm on the left, elements on the
//! right, the overlap centred at x = 150 mm; and its 3D version, a bar of 4 x 4 spheres.
//!
//! The particle parameters make the lattice the same medium for a laterally restrained strip,
//! where only the dilatational modulus M = E(1-nu)/((1+nu)(1-2nu)) and the density matter:
//! - square lattice (2D): a column of five bonds over the spacing 2r against M H / h of the
//!   elements gives kn = M; a disc carries its 2r x 2r cell: density 4 rho / pi;
//! - hexagonal lattice (2D): a disc carries its cell 2 sqrt(3) r^2: density 2 sqrt(3) rho /
//!   pi; five rows fill W = 5 sqrt(3) r = 8.66 mm, the width the mesh is given; kn from the
//!   strip's axial stiffness, which its two surface rows (with one diagonal layer fewer than
//!   the bulk's M = sqrt(3)(3 kn + kt)/4 counts) make 3.5 % lower than M W;
//! - simple cubic (3D): kn = 2r M (N/m), density 6 rho / pi.

use super::common::{bond_law, contact_law};
use lithos::coupling::geometry::ParticleRegion;
use lithos::coupling::{CouplingOptions, ForceWeighting, MassWeighting, Method};
use lithos::dem::particles::Motion;
use lithos::fem::element::ElementKind;
use lithos::fem::explicit::Explicit;
use lithos::fem::material::{Kinematics2D, LinearElastic};
use lithos::fem::mesh::{cuboid, rectangle};
use lithos::fem::solid::Solid;
use lithos::fem::FeBody;
use lithos::{Dim, TimeStepChoice, Vector, World, D2, D3};

const R: f64 = 1e-3;
const E: f64 = 2e11;
const NU: f64 = 0.3;
const RHO: f64 = 7800.0;
const A: f64 = 1e-5;
const L: f64 = 0.02;
/// kt / kn of the hexagonal lattice's bonds.
const KT_RATIO: f64 = 0.25;

/// kt / kn of the square and cubic lattices: the bulk's shear modulus is kt / 2 (a row with
/// two vertical neighbours relaxes its rotations to half the shear), so kt = 2G. The strip's
/// two surface rows, with one vertical neighbour, relax to a third (kt / 3): the five rows'
/// shear wave runs 7 % slower than the elements' and is not plane (measured; kt does not enter
/// the compression wave).
fn kt_ratio_square() -> f64 {
    2.0 * E / (2.0 * (1.0 + NU)) / modulus()
}

fn modulus() -> f64 {
    E * (1.0 - NU) / ((1.0 + NU) * (1.0 - 2.0 * NU))
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Lattice {
    Square,
    Hexagonal,
    Cubic,
}

impl Lattice {
    fn kt_ratio(self) -> f64 {
        match self {
            Lattice::Hexagonal => KT_RATIO,
            _ => kt_ratio_square(),
        }
    }

    /// (lattice name, transverse extent of the particles' box, kn, particle density,
    /// the mesh's transverse range)
    fn params(self) -> (&'static str, f64, f64, f64, [f64; 2]) {
        let m = modulus();
        let pi = std::f64::consts::PI;
        match self {
            Lattice::Square => ("square", 0.01, m, 4.0 * RHO / pi, [0.0, 0.01]),
            Lattice::Hexagonal => {
                // the strip of five rows as a whole: per row a horizontal bond (kn L eps
                // across a cut), per layer between rows one diagonal bond ((kn + 3 kt) L
                // eps / 8), against M W of the elements, W = 5 sqrt(3) r
                let (n, l, w) = (5.0, 2.0 * R, 5.0 * 3f64.sqrt() * R);
                let kn = m * w / (l * (n + (n - 1.0) * (1.0 + 3.0 * KT_RATIO) / 8.0));
                let half = 0.5 * 3f64.sqrt() * R;
                // rows at y = r + j sqrt(3) r, j = 0..4: the cells span [r - half, 9.66 r + half]
                let top = R + 4.0 * 3f64.sqrt() * R + half;
                (
                    "hexagonal",
                    0.01,
                    kn,
                    2.0 * 3f64.sqrt() * RHO / pi,
                    [R - half, top],
                )
            }
            Lattice::Cubic => ("cubic", 0.008, 2.0 * R * m, 6.0 * RHO / pi, [0.0, 0.008]),
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Strip {
    lattice: Lattice,
    /// Overlap width in metres (mesh from 150 mm - w/2, particles up to 150 mm + w/2; 0: a
    /// tie at the particle column x = 149 mm).
    width: f64,
    /// Element size in particle spacings (2r).
    h: f64,
    options: CouplingOptions,
    /// Right end fixed (else free: nothing but the rollers acts on the strip).
    fixed_end: bool,
    /// Centre of the overlap and the right end (the last particle column), m.
    centre: f64,
    end: f64,
    /// A shear pulse (u_y) with free-slip sides instead of the compression pulse.
    shear: bool,
}

impl Strip {
    fn square(width: f64) -> Self {
        Strip {
            lattice: Lattice::Square,
            width,
            h: 1.0,
            options: CouplingOptions::default(),
            fixed_end: true,
            centre: 0.150,
            end: 0.299,
            shear: false,
        }
    }
    fn x_interface(&self) -> (f64, f64) {
        if self.width == 0.0 {
            (self.centre - R, self.centre - R)
        } else {
            (
                self.centre - 0.5 * self.width,
                self.centre + 0.5 * self.width,
            )
        }
    }
}

/// Centre of the last row of a lattice in [0, width].
fn lattice_top(name: &str, width: f64) -> f64 {
    // the cubic lattice's rows are the square lattice's
    let name = if name == "cubic" { "square" } else { name };
    let p = lithos::specimen::placement::lattice_points(
        &[0.0; 3],
        &[4.0 * R, width, width],
        R,
        name,
        2,
    )
    .unwrap();
    p.iter().map(|q| q[1]).fold(0.0, f64::max)
}

/// The strip (or bar) of `spec`: coupled, or all particles (the reference) with its last
/// particle column (at `spec.end`) fixed.
fn strip<D: Dim>(spec: &Strip, coupled: bool) -> World<D> {
    let (lattice, end, shear) = (spec.lattice, spec.end, spec.shear);
    let coupled = coupled.then_some(spec);
    let (name, width, k, density, mesh_y) = lattice.params();
    let kt = lattice.kt_ratio() * k;
    let law = bond_law(k, kt, 1e30, 1e30);
    let mut w = World::<D>::new(contact_law(k, kt, 0.5));
    // the pulse's component, and the side constraint: rollers (held transversally) for the
    // compression wave, free slip (held axially, free transversally) for the shear wave
    let (pulse_c, side_c) = if shear { (1, 0) } else { (0, 1) };
    let x_max = coupled.map_or(f64::INFINITY, |s| s.x_interface().1 + 1e-9);
    let hi = [end + R, width, width];
    let pts = lithos::specimen::placement::lattice_points(&[0.0; 3], &hi, R, name, D::D).unwrap();
    // the outer rows, held on the long sides
    let (lo, top) = (R + 1e-9, lattice_top(name, width) - 1e-9);
    for (id, p) in pts.iter().enumerate() {
        if p[0] > x_max {
            continue;
        }
        let k = w.particles.push(D::v_from(&p[..D::D]), R, density, false);
        // the same ids as in the reference (runs are compared particle by particle)
        w.particles.gid[k] = id as u64;
        if p[0] > end - 1.5 * R {
            w.particles.motion[k] = Motion::Fixed;
        }
        // rollers (held transversally) or free slip (held axially) on the long sides
        for (c, &pc) in p.iter().enumerate().take(D::D).skip(1) {
            if pc < lo || pc > top {
                w.particles.held[k] |= 1 << if shear { 0 } else { c };
            }
        }
    }
    let mut bond = law;
    bond.unbreakable = true;
    w.create_bonds(1e-3, false, bond);
    if let Some(s) = coupled {
        let (x0, x1) = (s.x_interface().0, end);
        let h = 2.0 * R * s.h;
        let cells = ((x1 - x0) / h).round() as usize;
        let mat = LinearElastic::new(E, NU, RHO, (D::D == 2).then_some(Kinematics2D::PlaneStrain));
        let ny = ((mesh_y[1] - mesh_y[0]) / h).round().max(1.0) as usize;
        let mesh = if D::D == 2 {
            rectangle(
                [x0, mesh_y[0]],
                [x1, mesh_y[1]],
                cells,
                ny,
                ElementKind::Quad4,
            )
            .unwrap()
        } else {
            cuboid(
                [x0, mesh_y[0], mesh_y[0]],
                [x1, mesh_y[1], mesh_y[1]],
                [cells, ny, ny],
                ElementKind::Hex8,
            )
            .unwrap()
        };
        let solid = Solid::<D, _>::new(mesh, mat).unwrap();
        let mut driver = Explicit::new(&solid, 0.0);
        let sets = solid.mesh.node_sets.clone();
        let (lateral, end): (&[(&str, usize)], &str) = if D::D == 2 {
            if side_c == 0 {
                (&[("top", 0), ("bottom", 0)], "right")
            } else {
                (&[("top", 1), ("bottom", 1)], "right")
            }
        } else {
            (
                &[("ymin", 1), ("ymax", 1), ("zmin", 2), ("zmax", 2)],
                "xmax",
            )
        };
        for (set, c) in lateral {
            driver.constrain(&sets[*set], *c, 0.0);
        }
        if s.fixed_end {
            for c in 0..D::D {
                driver.constrain(&sets[end], c, 0.0);
            }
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
            hi: [s.x_interface().1, width, width],
            dimension: D::D,
        };
        w.couple(region, s.options).unwrap();
    }
    // the pulse, eq. (91), on the particles after bonding: it carries strain
    for k in 0..w.particles.len() {
        let x = w.particles.x_ref[k].to3()[0];
        if x <= 0.5 * L && w.particles.motion[k] == Motion::Free {
            let u = A * ((2.0 * std::f64::consts::PI * x / L).cos() + 1.0);
            w.particles.x[k] += D::v_with(D::V::zero(), pulse_c, u);
        }
    }
    w
}

struct WaveResult {
    reflected: f64,
    energy_error: f64,
    /// Time step over the uncoupled critical step.
    step_ratio: f64,
}

fn run_pair_in<D: Dim>(s: &Strip, t_end: f64) -> WaveResult {
    let mut reference = strip::<D>(s, false);
    let mut coupled = strip::<D>(s, true);
    // one step for both: the coupled run's
    coupled.initialize(TimeStepChoice::Factor(0.9)).unwrap();
    let dt = coupled.dt;
    reference.initialize(TimeStepChoice::Fixed(dt)).unwrap();
    let steps = (t_end / dt).round() as u64;
    for _ in 0..steps {
        reference.step().unwrap();
        coupled.step().unwrap();
    }
    let e0 = reference.energy.stored_initial.unwrap();
    let x_max = s.x_interface().0 - 0.5 * L;
    let e = lithos::coupling::reflection::difference_energy(
        &coupled,
        &reference,
        &[-1.0, -1.0, -1.0],
        &[x_max, 1.0, 1.0],
    );
    WaveResult {
        reflected: e / e0,
        energy_error: coupled.energy.balance_error(),
        step_ratio: coupled.dt / coupled.uncoupled_critical_time_step,
    }
}

fn run_pair(s: &Strip, t_end: f64) -> WaveResult {
    match s.lattice {
        Lattice::Cubic => run_pair_in::<D3>(s, t_end),
        _ => run_pair_in::<D2>(s, t_end),
    }
}

fn lagrange(width: f64) -> Strip {
    Strip::square(width)
}

#[test]
fn blending_masses_add_up_on_the_matched_mesh() {
    // particles and nodes carry the strip's full mass, whatever the overlap width
    for width in [2.0 * R, 6.0 * R, 10.0 * R] {
        let w = strip::<D2>(&lagrange(width), true);
        let fe = w.fem.as_ref().unwrap();
        let free: f64 = (0..w.particles.len())
            .filter(|&k| !w.particles.motion[k].is_constrained())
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
        options: CouplingOptions {
            force_weighting: ForceWeighting::PerParticle,
            mass_weighting: MassWeighting::Local,
            ..Default::default()
        },
        ..Strip::square(2.0 * R)
    };
    let r = run_pair(&s, 5e-5);
    eprintln!("per particle, w = 2r: reflected {:.3e}", r.reflected);
    // measured 0.21, against round-off with per-contact weighting and complement masses
    assert!(r.reflected > 0.1, "{}", r.reflected);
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
    let mut w = strip::<D2>(&s, true);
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
        options,
        ..Strip::square(10.0 * R)
    };
    let mut w = strip::<D2>(&s, true);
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
        options: CouplingOptions {
            method: Method::Penalty {
                factor,
                stiffness: None,
            },
            ..Default::default()
        },
        ..Strip::square(width)
    }
}

#[test]
fn penalty_coupling_passes_the_wave() {
    // the default stiffness, k_p = 0.5 omega_Dmax^2 m_red, over w = 10 r with h = 2r
    let s = penalty(10.0 * R, 0.5);
    let mut w = strip::<D2>(&s, true);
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
    eprintln!(
        "penalty factor 2: reflected {:.3e}, step {:.3} of the uncoupled",
        r2.reflected,
        r2.step_ratio / 0.9
    );
    assert!(
        r2.reflected < 0.5 * r.reflected,
        "{} vs {}",
        r2.reflected,
        r.reflected
    );
}

/// The wave's reflection over the study of docs/verification.md ("Coupling: the wave
/// test"), printed as a table (`--nocapture`), with the goals asserted: the matched square
/// lattice reflects nothing but round-off, a non-matching 5r overlap below 1 %, the
/// hexagonal lattice below 1 %, w = 10r at most 1.1 times the tie's reflection for h up to
/// two spacings, coarser elements reflect more, the energy balance holds.
#[test]
fn wave_reflection_study() {
    let per = |fw, mw| CouplingOptions {
        force_weighting: fw,
        mass_weighting: mw,
        ..Default::default()
    };
    let pen = CouplingOptions {
        method: Method::Penalty {
            factor: 0.5,
            stiffness: None,
        },
        ..Default::default()
    };
    let row_spacing = 0.5 * 3f64.sqrt(); // in units of 2r
    let mut cases: Vec<(&str, Strip)> = vec![];
    for (label, lattice, h) in [
        ("square", Lattice::Square, 1.0),
        ("square", Lattice::Square, 2.0),
        ("square", Lattice::Square, 4.0),
        ("hexagonal", Lattice::Hexagonal, row_spacing),
    ] {
        for w in [0.0, 2.0, 5.0, 6.0, 10.0] {
            if h > 1.0 && (w == 2.0 || w == 6.0) {
                continue;
            }
            cases.push((
                label,
                Strip {
                    lattice,
                    width: w * R,
                    h,
                    options: CouplingOptions::default(),
                    ..Strip::square(0.0)
                },
            ));
        }
    }
    for w in [2.0, 10.0] {
        for options in [
            per(ForceWeighting::PerContact, MassWeighting::Local),
            per(ForceWeighting::PerParticle, MassWeighting::Local),
            pen,
        ] {
            cases.push((
                "square",
                Strip {
                    options,
                    ..Strip::square(w * R)
                },
            ));
        }
    }
    let mut results = vec![];
    eprintln!("| lattice | h / spacing | w / r | method | forces | masses | reflected | / tie | energy error | dt / dt_uncoupled |");
    eprintln!("|---|---|---|---|---|---|---|---|---|---|");
    for (label, s) in &cases {
        let r = run_pair(s, 5e-5);
        let tie = results
            .iter()
            .find(|(l, t, _): &&(&str, Strip, WaveResult)| {
                *l == *label && t.h == s.h && t.width == 0.0 && t.options == s.options
            })
            .map(|(_, _, t)| t.reflected);
        let ratio = tie.filter(|t| *t > 1e-12).map(|t| r.reflected / t);
        eprintln!(
            "| {label} | {:.2} | {:.0} | {} | {:?} | {:?} | {:.2e} | {} | {:.1e} | {:.2} |",
            s.h,
            s.width / R,
            s.options.method.name(),
            s.options.force_weighting,
            s.options.mass_weighting,
            r.reflected,
            ratio.map_or("-".to_string(), |x| format!("{x:.3}")),
            r.energy_error,
            r.step_ratio
        );
        // eq. (80) breaks action = reaction: its energy is not conserved (reported)
        if s.options.force_weighting == ForceWeighting::PerContact {
            assert!(
                r.energy_error < 1e-3,
                "{label} {s:?}: energy error {}",
                r.energy_error
            );
        }
        results.push((*label, *s, r));
    }
    let find = |label: &str, h: f64, w: f64, options: CouplingOptions| {
        results
            .iter()
            .find(|(l, s, _)| *l == label && s.h == h && s.width == w * R && s.options == options)
            .map(|(_, _, r)| r.reflected)
            .unwrap()
    };
    let lag = CouplingOptions::default();
    for w in [0.0, 2.0, 6.0, 10.0] {
        assert!(
            find("square", 1.0, w, lag) < 1e-6,
            "square matched w = {w} r"
        );
    }
    assert!(find("square", 1.0, 5.0, lag) < 1e-2, "non-matching 5r");
    // measured 0.6 % (0.3 % with h = 2r): above the 0.1 % hoped for, see docs/verification.md
    assert!(
        find("hexagonal", row_spacing, 10.0, lag) < 1e-2,
        "hexagonal"
    );
    {
        let h = 2.0;
        let ratio = find("square", h, 10.0, lag) / find("square", h, 0.0, lag);
        assert!(
            ratio <= 1.1,
            "h = {h}: w = 10r reflects {ratio} times the tie"
        );
    }
    assert!(find("square", 4.0, 10.0, lag) > find("square", 2.0, 10.0, lag));
    assert!(find("square", 2.0, 10.0, lag) > find("square", 1.0, 5.0, lag));
    assert!(find("square", 1.0, 10.0, pen) < 1e-2, "penalty");
}

/// The 3D version: a bar of 4 x 4 spheres (simple cubic, r = 1 mm) coupled to hexahedra of
/// h = 2 mm with lateral rollers; matched like the square strip, so the chain again passes
/// the pulse without reflection, under Lagrange multipliers and under the penalty method.
#[test]
fn bar_of_spheres_couples_to_hexahedra() {
    let lag = Strip {
        lattice: Lattice::Cubic,
        width: 10.0 * R,
        ..Strip::square(0.0)
    };
    let r = run_pair(&lag, 5e-5);
    let p = run_pair(
        &Strip {
            options: penalty(0.0, 0.5).options,
            ..lag
        },
        5e-5,
    );
    eprintln!(
        "3D bar, w = 10 r: Lagrange reflected {:.3e} (energy {:.1e}), penalty {:.3e} (energy {:.1e}, step {:.2})",
        r.reflected, r.energy_error, p.reflected, p.energy_error, p.step_ratio
    );
    assert!(r.reflected < 1e-6, "{}", r.reflected);
    assert!(p.reflected < 1e-2, "{}", p.reflected);
    assert!(r.energy_error < 1e-3 && p.energy_error < 1e-3);
}

/// Static transfer: a short strip (particles from its fixed left end, elements to its right
/// end) pulled by a traction on the elements' end, relaxed by damping: the bonds carry the
/// traction uniformly, sigma H / rows each, within 1 %, and so does the overlap's blend.
#[test]
fn a_traction_on_the_elements_reaches_the_particles_uniformly() {
    let s = Strip {
        width: 10.0 * R,
        fixed_end: false,
        centre: 0.030,
        end: 0.059,
        ..Strip::square(0.0)
    };
    let mut w = strip::<D2>(&s, true);
    // undo the pulse; hold the left column
    for k in 0..w.particles.len() {
        w.particles.x[k] = w.particles.x_ref[k];
        if w.particles.x_ref[k].x < 1.5 * R {
            w.particles.motion[k] = Motion::Fixed;
        }
    }
    let sigma = 1e6;
    let fe = w.fem.as_mut().unwrap();
    let right = fe.solid.mesh.node_sets["right"].clone();
    let solid = &fe.solid;
    fe.driver
        .add_traction(solid, &right, D2::v_from(&[sigma, 0.0]));
    // damping near critical for the strip's first mode (quarter wave over its length)
    let c = (modulus() / RHO).sqrt();
    let omega1 = std::f64::consts::PI * c / (2.0 * s.end);
    fe.driver.damping = omega1;
    w.model.damping.alpha_t = 0.3;
    w.initialize(TimeStepChoice::Factor(0.9)).unwrap();
    let steps = (40.0 * 2.0 * std::f64::consts::PI / omega1 / w.dt) as u64;
    for _ in 0..steps {
        w.step().unwrap();
    }
    // x-bonds outside the overlap: force kn (d - d0)
    let expected = sigma * 0.01 / 5.0;
    let p = &w.particles;
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for b in &w.bonds {
        let (i, j) = (b.i as usize, b.j as usize);
        let dx = p.x_ref[j] - p.x_ref[i];
        if dx.y.abs() > 1e-9 || p.x_ref[i].x.max(p.x_ref[j].x) > s.x_interface().0 {
            continue;
        }
        let force =
            w.bonds.stiffness(b, p.radius[i], p.radius[j]).0 * ((p.x[j] - p.x[i]).norm() - b.d0);
        worst = worst.max((force / expected - 1.0).abs());
        n += 1;
    }
    eprintln!("static transfer: {n} bonds, worst deviation {worst:.3e}");
    assert!(n >= 5 * 11);
    assert!(worst < 1e-2, "worst {worst}");
}

/// A shear pulse (u_y, free-slip sides: held axially, free transversally) across the
/// Lagrange overlap: the square lattice with kt = 2G has the elements' bulk shear modulus but
/// softer surface rows; the hexagonal lattice cannot match (its shear modulus
/// sqrt(3)(kn + kt)/4 exceeds G once M is matched). Both mismatches reflect: the figures
/// docs/verification.md reports.
#[test]
fn shear_wave_crosses_the_overlap() {
    let square = run_pair(
        &Strip {
            shear: true,
            ..Strip::square(10.0 * R)
        },
        8e-5,
    );
    let hex = run_pair(
        &Strip {
            shear: true,
            lattice: Lattice::Hexagonal,
            h: 0.5 * 3f64.sqrt(),
            ..Strip::square(10.0 * R)
        },
        8e-5,
    );
    eprintln!(
        "shear wave, w = 10r: square reflected {:.3e} (energy {:.1e}), hexagonal {:.3e} (energy {:.1e})",
        square.reflected, square.energy_error, hex.reflected, hex.energy_error
    );
    assert!(square.energy_error < 1e-3 && hex.energy_error < 1e-3);
    // measured 3.0 % and 4.5 %: the lattices' shear media differ from the elements' (see
    // `kt_ratio_square`, docs/verification.md)
    assert!(square.reflected < 0.05, "square {}", square.reflected);
    assert!(hex.reflected > square.reflected && hex.reflected < 0.1);
}

/// The coupled step bound is a bound: the highest frequency of the coupled system (free
/// particles' translations and rotations, coupled particles' rotations, nodes), found by
/// power iteration on M^-1 K with K applied through the program's own force evaluation at a
/// tiny amplitude, stays below the frequency the bound allows, on the hexagonal strip with its
/// non-matching mesh (Lagrange) and under the penalty springs.
#[test]
fn coupled_step_bound_holds() {
    for s in [
        Strip {
            lattice: Lattice::Hexagonal,
            h: 0.5 * 3f64.sqrt(),
            fixed_end: false,
            centre: 0.012,
            end: 0.029,
            ..Strip::square(6.0 * R)
        },
        Strip {
            fixed_end: false,
            centre: 0.012,
            end: 0.029,
            options: penalty(0.0, 0.5).options,
            ..Strip::square(6.0 * R)
        },
    ] {
        let mut w = strip::<D2>(&s, true);
        for k in 0..w.particles.len() {
            w.particles.x[k] = w.particles.x_ref[k];
        }
        w.initialize(TimeStepChoice::Factor(0.9)).unwrap();
        let lam_bound = (2.0 / w.critical_time_step).powi(2);
        let n = w.particles.len();
        let nn = w.fem.as_ref().unwrap().solid.u.len();
        // unknowns: per particle (ux, uy, theta), per node (ux, uy); masks of the free ones
        let p = &w.particles;
        let free_t: Vec<[bool; 2]> = (0..n)
            .map(|k| {
                let f = p.motion[k] == Motion::Free;
                [f && p.held[k] & 1 == 0, f && p.held[k] & 2 == 0]
            })
            .collect();
        let free_r: Vec<bool> = (0..n)
            .map(|k| p.motion[k] == Motion::Free || p.motion[k] == Motion::Constrained)
            .collect();
        let fe = w.fem.as_ref().unwrap();
        let mut node_free = vec![[true; 2]; nn];
        for c in &fe.driver.constraints {
            node_free[c.node as usize][c.component as usize] = false;
        }
        let (m, jr, mn) = (p.mass.clone(), p.inertia.clone(), fe.driver.mass.clone());
        // x: M^1/2-scaled vector; K x through the forces at amplitude eps
        let eps = 1e-12;
        let mut xt = vec![[0.0; 2]; n];
        let mut xr = vec![0.0; n];
        let mut xn = vec![[0.0; 2]; nn];
        for k in 0..n {
            for c in 0..2 {
                xt[k][c] = if free_t[k][c] {
                    ((k * 7 + c) as f64).sin()
                } else {
                    0.0
                };
            }
            xr[k] = if free_r[k] {
                ((k * 3) as f64).cos()
            } else {
                0.0
            };
        }
        for a in 0..nn {
            for c in 0..2 {
                xn[a][c] = if node_free[a][c] {
                    ((a * 5 + c) as f64).sin()
                } else {
                    0.0
                };
            }
        }
        let mut lam = 0.0;
        for _ in 0..3000 {
            // displacements u = M^-1/2 x
            let c = w.coupling.as_ref().unwrap();
            let (nodes, shape, npe) = (c.nodes.clone(), c.shape.clone(), c.npe);
            let slots = c.particle_slots(n);
            let fe = w.fem.as_mut().unwrap();
            for a in 0..nn {
                fe.solid.u[a] =
                    D2::v_from(&[eps * xn[a][0] / mn[a].sqrt(), eps * xn[a][1] / mn[a].sqrt()]);
            }
            let p = &mut w.particles;
            for k in 0..n {
                let mut u =
                    D2::v_from(&[eps * xt[k][0] / m[k].sqrt(), eps * xt[k][1] / m[k].sqrt()]);
                if p.motion[k].is_constrained() {
                    let q = slots[k].unwrap();
                    u = D2::v_from(&[0.0, 0.0]);
                    for a in 0..npe {
                        u += fe.solid.u[nodes[q * npe + a] as usize] * shape[q * npe + a];
                    }
                }
                p.x[k] = p.x_ref[k] + u;
                p.rot[k] = lithos::math::Rot2::new(if free_r[k] {
                    eps * xr[k] / jr[k].sqrt()
                } else {
                    0.0
                });
            }
            w.forces_at_rest();
            let fe = w.fem.as_mut().unwrap();
            fe.solid.internal_forces();
            let mut fc = vec![D2::v_from(&[0.0, 0.0]); nn];
            w.coupling
                .as_mut()
                .unwrap()
                .exchange(&mut w.particles, &fe.solid.u, &mut fc);
            // y = M^-1/2 K M^-1/2 x (K u = -force)
            let p = &w.particles;
            let mut yt = vec![[0.0; 2]; n];
            let mut yr = vec![0.0; n];
            let mut yn = vec![[0.0; 2]; nn];
            let mut dot = 0.0;
            let mut norm2 = 0.0;
            for k in 0..n {
                for c in 0..2 {
                    if free_t[k][c] {
                        yt[k][c] = -p.f[k].to_array()[c] / eps / m[k].sqrt();
                    }
                }
                if free_r[k] {
                    yr[k] = -p.t[k] / eps / jr[k].sqrt();
                }
            }
            for a in 0..nn {
                for c in 0..2 {
                    if node_free[a][c] {
                        yn[a][c] = (fe.solid.f_int[a].to_array()[c] - fc[a].to_array()[c])
                            / eps
                            / mn[a].sqrt();
                    }
                }
            }
            for k in 0..n {
                for c in 0..2 {
                    dot += xt[k][c] * yt[k][c];
                    norm2 += xt[k][c] * xt[k][c];
                }
                dot += xr[k] * yr[k];
                norm2 += xr[k] * xr[k];
            }
            for a in 0..nn {
                for c in 0..2 {
                    dot += xn[a][c] * yn[a][c];
                    norm2 += xn[a][c] * xn[a][c];
                }
            }
            lam = dot / norm2;
            let ny: f64 = yt.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum::<f64>()
                + yr.iter().map(|v| v * v).sum::<f64>()
                + yn.iter().map(|v| v[0] * v[0] + v[1] * v[1]).sum::<f64>();
            let s = 1.0 / ny.sqrt();
            for k in 0..n {
                for c in 0..2 {
                    xt[k][c] = yt[k][c] * s;
                }
                xr[k] = yr[k] * s;
            }
            for a in 0..nn {
                for c in 0..2 {
                    xn[a][c] = yn[a][c] * s;
                }
            }
        }
        eprintln!(
            "{:?} {}: omega_max^2 {:.4e} by power iteration, bound {:.4e} (ratio {:.3})",
            s.lattice,
            s.options.method.name(),
            lam,
            lam_bound,
            lam / lam_bound
        );
        assert!(lam > 0.0 && lam <= lam_bound, "{lam} > {lam_bound}");
        assert!(
            lam > 0.3 * lam_bound,
            "bound far too loose: {lam} vs {lam_bound}"
        );
    }
}

/// Pulse speed in the all-particle strip or bar: cross-correlation of the axial velocities of
/// two particles near x = 50 and 100 mm on the middle row.
fn particle_wave_speed<D: Dim>(lattice: Lattice) -> f64 {
    let mut w = strip::<D>(
        &Strip {
            lattice,
            ..Strip::square(0.0)
        },
        false,
    );
    w.initialize(TimeStepChoice::Factor(0.9)).unwrap();
    let mid = 0.5 * lattice.params().1;
    let near = |x: f64| {
        lithos::run::wave::nearest_particle(&w, D::v_from(&[x, mid, mid][..D::D])).unwrap()
    };
    let (i, j) = (near(0.05), near(0.1));
    let dist = (w.particles.x_ref[j] - w.particles.x_ref[i]).norm();
    let (mut a, mut b) = (vec![], vec![]);
    while w.time < 4e-5 {
        w.step().unwrap();
        a.push(w.particles.v[i].to3()[0]);
        b.push(w.particles.v[j].to3()[0]);
    }
    dist / (lithos::run::wave::arrival_lag(&a, &b).unwrap() * w.dt)
}

#[test]
fn the_lattices_carry_the_pulse_at_the_long_wave_speed() {
    let c = (modulus() / RHO).sqrt();
    for (lattice, speed) in [
        (Lattice::Square, particle_wave_speed::<D2>(Lattice::Square)),
        (
            Lattice::Hexagonal,
            particle_wave_speed::<D2>(Lattice::Hexagonal),
        ),
        (Lattice::Cubic, particle_wave_speed::<D3>(Lattice::Cubic)),
    ] {
        eprintln!(
            "{lattice:?}: {speed:.1} m/s, {:+.2} % of sqrt(M / rho)",
            100.0 * (speed / c - 1.0)
        );
        assert!(
            (speed / c - 1.0).abs() < 0.02,
            "{lattice:?}: {speed} vs {c}"
        );
    }
}
