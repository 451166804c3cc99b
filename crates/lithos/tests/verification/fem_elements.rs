//! Finite elements: patch tests on distorted meshes, lumped mass, critical time step.

use lithos::fem::element::ElementKind;
use lithos::fem::material::{Kinematics2D, LinearElastic, Material};
use lithos::fem::mesh::{cuboid, rectangle, Mesh};
use lithos::fem::solid::{Integration, Solid};
use lithos::{Dim, Vector, D2, D3};
use rand::{RngExt, SeedableRng};

/// Moves every interior node by up to `frac * h` (a random vector no longer than that;
/// deterministic).
pub fn distort(mesh: &mut Mesh, h: f64, frac: f64, seed: u64) {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let d = mesh.kind.dimension();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in &mesh.nodes {
        for k in 0..d {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    for p in mesh.nodes.iter_mut() {
        let interior = (0..d).all(|k| p[k] > lo[k] + 1e-12 && p[k] < hi[k] - 1e-12);
        if interior {
            let scale = frac * h / (d as f64).sqrt();
            for c in p.iter_mut().take(d) {
                *c += scale * rng.random_range(-1.0..1.0);
            }
        }
    }
}

pub fn boundary(mesh: &Mesh) -> Vec<bool> {
    let mut b = vec![false; mesh.nodes.len()];
    let names: &[&str] = if mesh.kind.dimension() == 2 {
        &["left", "right", "bottom", "top"]
    } else {
        &["xmin", "xmax", "ymin", "ymax", "zmin", "zmax"]
    };
    for n in names {
        for &a in &mesh.node_sets[*n] {
            b[a as usize] = true;
        }
    }
    b
}

pub const GRAD: [[f64; 3]; 3] = [
    [1.3e-4, -0.7e-4, 0.4e-4],
    [0.5e-4, -2.1e-4, 0.9e-4],
    [-0.6e-4, 0.3e-4, 1.7e-4],
];

/// All nodes on u = A x + b: interior forces vanish, every point's stress is C : sym(A).
fn patch<D: Dim>(mesh: Mesh, mat: LinearElastic) {
    patch_with::<D>(mesh, mat, Integration::Full)
}

fn patch_with<D: Dim>(mesh: Mesh, mat: LinearElastic, integration: Integration) {
    let kind = mesh.kind;
    let is_boundary = boundary(&mesh);
    let mut s = Solid::<D, LinearElastic>::with_integration(mesh, mat, integration).unwrap();
    let d = D::D;
    for (a, p) in s.mesh.nodes.clone().iter().enumerate() {
        let mut u = [0.0; 3];
        for i in 0..d {
            u[i] = 1e-6 + (0..d).map(|j| GRAD[i][j] * p[j]).sum::<f64>();
        }
        s.u[a] = D::v_from(&u[..d]);
    }
    s.internal_forces();
    let typical = (0..s.f_int.len())
        .filter(|&a| is_boundary[a])
        .map(|a| s.f_int[a].norm())
        .fold(0.0, f64::max);
    let interior = (0..s.f_int.len())
        .filter(|&a| !is_boundary[a])
        .map(|a| s.f_int[a].norm())
        .fold(0.0, f64::max);
    assert!(typical > 0.0);
    assert!(
        interior < 1e-12 * typical,
        "{}: interior force {interior:e} vs {typical:e}",
        kind.name()
    );
    // the exact stress of the linear field
    let mut eps = [0.0; 6];
    eps[0] = GRAD[0][0];
    eps[1] = GRAD[1][1];
    eps[5] = GRAD[0][1] + GRAD[1][0];
    if d == 3 {
        eps[2] = GRAD[2][2];
        eps[3] = GRAD[1][2] + GRAD[2][1];
        eps[4] = GRAD[0][2] + GRAD[2][0];
    }
    let exact = mat.stress(&mut eps, &mut ());
    let scale = exact.iter().map(|x| x.abs()).fold(0.0, f64::max);
    for sig in &s.stress {
        for c in 0..6 {
            assert!(
                (sig[c] - exact[c]).abs() < 1e-12 * scale,
                "{}: {sig:?} vs {exact:?}",
                kind.name()
            );
        }
    }
}

pub fn steel(plane: Option<Kinematics2D>) -> LinearElastic {
    LinearElastic::new(2e11, 0.3, 7800.0, plane)
}

#[test]
fn patch_test_on_distorted_meshes_for_every_element_type() {
    let h = 0.1;
    for kind in [ElementKind::Tri3, ElementKind::Quad4] {
        for plane in [Kinematics2D::PlaneStrain, Kinematics2D::PlaneStress] {
            let mut m = rectangle([0.0, 0.0], [0.5, 0.4], 5, 4, kind).unwrap();
            distort(&mut m, h, 0.2, 1);
            patch::<D2>(m, steel(Some(plane)));
        }
    }
    for kind in [ElementKind::Tet4, ElementKind::Hex8] {
        let mut m = cuboid([0.0; 3], [0.4, 0.3, 0.3], [4, 3, 3], kind).unwrap();
        distort(&mut m, h, 0.2, 2);
        patch::<D3>(m, steel(None));
    }
}

/// One-point Q4 and H8 with hourglass springs (`fem/hourglass.rs`): the patch test on the
/// distorted meshes of full integration (interior forces below 1e-12 of the boundary's, the
/// stress exact to 1e-12, no hourglass energy), a pure hourglass field resisted by the
/// springs alone, and a stable step between half and one exact critical step (hourglass
/// springs included; structured, distorted, a bar one element thick).
#[test]
fn reduced_integration_passes_the_patch_test_with_a_stable_step() {
    let reduced = Integration::Reduced { hourglass: 0.02 };
    for plane in [Kinematics2D::PlaneStrain, Kinematics2D::PlaneStress] {
        let mut m = rectangle([0.0, 0.0], [0.5, 0.4], 5, 4, ElementKind::Quad4).unwrap();
        distort(&mut m, 0.1, 0.2, 1);
        patch_with::<D2>(m, steel(Some(plane)), reduced);
    }
    let mut m = cuboid([0.0; 3], [0.4, 0.3, 0.3], [4, 3, 3], ElementKind::Hex8).unwrap();
    distort(&mut m, 0.1, 0.2, 2);
    patch_with::<D3>(m.clone(), steel(None), reduced);
    // a pure hourglass mode on one element: no strain, all the energy in the springs
    let one = rectangle([0.0, 0.0], [0.1, 0.1], 1, 1, ElementKind::Quad4).unwrap();
    let mut s =
        Solid::<D2, _>::with_integration(one, steel(Some(Kinematics2D::PlaneStrain)), reduced)
            .unwrap();
    for (a, p) in s.mesh.nodes.clone().iter().enumerate() {
        // u_x = xi eta (x, y the corners of the square)
        let (xi, eta) = (p[0] / 0.05 - 1.0, p[1] / 0.05 - 1.0);
        s.u[a] = D2::v_from(&[1e-6 * xi * eta, 0.0]);
    }
    let energy = s.internal_forces();
    assert!(
        s.stress[0].iter().all(|c| c.abs() < 1e-6),
        "{:?}",
        s.stress[0]
    );
    let hourglass = s.hourglass_energy();
    assert!(hourglass > 0.0 && (energy - hourglass).abs() < 1e-12 * energy);
    // k = kappa M V sum |g|^2 / 2 with |g_a|^2 = 2 / (4 h^2) on a square of side h, and
    // q = sum_a gamma_a u_a = 4e-6 (gamma = h on a square, h . h = 4)
    let mat = steel(Some(Kinematics2D::PlaneStrain));
    let m_p = mat.density * mat.wave_speed().powi(2);
    let k = 0.02 * m_p * 0.01 * 4.0 * (2.0 / (4.0 * 0.01)) / 2.0;
    assert!(
        (hourglass - 0.5 * k * 16e-12).abs() < 1e-12 * hourglass,
        "{hourglass} vs {}",
        0.5 * k * 16e-12
    );
    for distorted in [false, true] {
        let label = if distorted {
            "distorted, reduced"
        } else {
            "structured, reduced"
        };
        let mut q = rectangle([0.0, 0.0], [0.5, 0.4], 5, 4, ElementKind::Quad4).unwrap();
        let mut h = cuboid([0.0; 3], [0.4, 0.3, 0.3], [4, 3, 3], ElementKind::Hex8).unwrap();
        if distorted {
            distort(&mut q, 0.1, 0.2, 5);
            distort(&mut h, 0.1, 0.2, 6);
        }
        used_over_exact_with::<D2>(q, steel(Some(Kinematics2D::PlaneStrain)), label, reduced);
        used_over_exact_with::<D3>(h, steel(None), label, reduced);
    }
    let bar = cuboid([0.0; 3], [0.05, 1e-3, 1e-3], [50, 1, 1], ElementKind::Hex8).unwrap();
    used_over_exact_with::<D3>(bar, steel(None), "bar, reduced", reduced);
}

#[test]
fn plane_strain_reports_sigma_zz_and_plane_stress_epsilon_zz() {
    let mut eps = [1e-4, -2e-4, 0.0, 0.0, 0.0, 3e-4];
    let s = steel(Some(Kinematics2D::PlaneStrain)).stress(&mut eps, &mut ());
    assert!((s[2] - 0.3 * (s[0] + s[1])).abs() < 1e-9 * s[0].abs());
    let mut eps = [1e-4, -2e-4, 0.0, 0.0, 0.0, 3e-4];
    let s = steel(Some(Kinematics2D::PlaneStress)).stress(&mut eps, &mut ());
    assert_eq!(s[2], 0.0);
    assert!((eps[2] + 0.3 / 0.7 * (1e-4 - 2e-4)).abs() < 1e-18);
    // plane stress: sigma_xx = E/(1-nu^2) (eps_xx + nu eps_yy)
    assert!((s[0] / (2e11 / 0.91 * (1e-4 - 0.3 * 2e-4)) - 1.0).abs() < 1e-12);
}

#[test]
fn lumped_mass_adds_up_to_the_body_mass_and_is_positive() {
    let mut q = rectangle([0.0, 0.0], [0.5, 0.4], 5, 4, ElementKind::Quad4).unwrap();
    distort(&mut q, 0.1, 0.2, 3);
    let mut t = rectangle([0.0, 0.0], [0.5, 0.4], 5, 4, ElementKind::Tri3).unwrap();
    distort(&mut t, 0.1, 0.2, 3);
    for m in [q, t] {
        let s = Solid::<D2, _>::new(m, steel(Some(Kinematics2D::PlaneStrain))).unwrap();
        let mass = s.lumped_mass();
        assert!(mass.iter().all(|&x| x > 0.0));
        let total: f64 = mass.iter().sum();
        assert!(
            (total / (7800.0 * 0.5 * 0.4) - 1.0).abs() < 1e-12,
            "{total}"
        );
    }
    for kind in [ElementKind::Tet4, ElementKind::Hex8] {
        let mut m = cuboid([0.0; 3], [0.4, 0.3, 0.3], [4, 3, 3], kind).unwrap();
        distort(&mut m, 0.1, 0.2, 4);
        let s = Solid::<D3, _>::new(m, steel(None)).unwrap();
        let total: f64 = s.lumped_mass().iter().sum();
        assert!(
            (total / (7800.0 * 0.4 * 0.3 * 0.3) - 1.0).abs() < 1e-12,
            "{total}"
        );
    }
}

/// omega_max^2 of M^-1 K by power iteration, K applied through the internal forces.
fn omega_max_squared<D: Dim>(s: &mut Solid<D, LinearElastic>) -> f64 {
    let m = s.lumped_mass();
    let n = s.u.len();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let mut x: Vec<D::V> = (0..n)
        .map(|_| {
            let c: Vec<f64> = (0..D::D).map(|_| rng.random_range(-1.0..1.0)).collect();
            D::v_from(&c)
        })
        .collect();
    let mut lam = 0.0;
    for _ in 0..20000 {
        // y = M^-1 K x, normalised in the mass norm
        s.u.clone_from(&x);
        s.internal_forces();
        let y: Vec<D::V> = (0..n).map(|a| s.f_int[a] * (1.0 / m[a])).collect();
        // Rayleigh quotient x.Kx / x.Mx
        let xkx: f64 = (0..n).map(|a| x[a].dot(s.f_int[a])).sum();
        let xmx: f64 = (0..n).map(|a| m[a] * x[a].norm2()).sum();
        lam = xkx / xmx;
        let ymy: f64 = (0..n).map(|a| m[a] * y[a].norm2()).sum::<f64>().sqrt();
        x = y.iter().map(|v| *v * (1.0 / ymy)).collect();
    }
    lam
}

/// The step lithos uses (0.9 x its stable step) over the exact critical step of the mesh;
/// asserted to lie in (0.5, 1].
fn used_over_exact<D: Dim>(mesh: Mesh, mat: LinearElastic, label: &str) -> f64 {
    used_over_exact_with::<D>(mesh, mat, label, Integration::Full)
}

fn used_over_exact_with<D: Dim>(
    mesh: Mesh,
    mat: LinearElastic,
    label: &str,
    integration: Integration,
) -> f64 {
    let kind = mesh.kind;
    let mut s = Solid::<D, _>::with_integration(mesh, mat, integration).unwrap();
    let used = 0.9 * s.stable_time_step();
    let r = used / (2.0 / omega_max_squared(&mut s).sqrt());
    println!(
        "{} {label}: used step / exact critical step = {r:.3}",
        kind.name()
    );
    assert!(r > 0.5 && r <= 1.0, "{} {label}: {r}", kind.name());
    r
}

#[test]
fn element_time_step_lies_between_half_and_one_exact_critical_step() {
    for kind in [ElementKind::Quad4, ElementKind::Tri3] {
        for distorted in [false, true] {
            let mut m = rectangle([0.0, 0.0], [0.5, 0.4], 5, 4, kind).unwrap();
            if distorted {
                distort(&mut m, 0.1, 0.2, 5);
            }
            let label = if distorted { "distorted" } else { "structured" };
            used_over_exact::<D2>(m, steel(Some(Kinematics2D::PlaneStrain)), label);
        }
    }
    for kind in [ElementKind::Tet4, ElementKind::Hex8] {
        for distorted in [false, true] {
            let mut m = cuboid([0.0; 3], [0.4, 0.3, 0.3], [4, 3, 3], kind).unwrap();
            if distorted {
                distort(&mut m, 0.1, 0.2, 6);
            }
            let label = if distorted { "distorted" } else { "structured" };
            // the characteristic-length estimate L/c is not a bound for fully integrated H8
            let s0 = Solid::<D3, _>::new(m.clone(), steel(None)).unwrap();
            println!(
                "{} {label}: characteristic-length estimate / guaranteed bound = {:.3}",
                kind.name(),
                s0.time_step_estimate() / s0.critical_time_step()
            );
            used_over_exact::<D3>(m, steel(None), label);
        }
        // a bar one element thick
        let m = cuboid([0.0; 3], [0.05, 1e-3, 1e-3], [50, 1, 1], kind).unwrap();
        used_over_exact::<D3>(m, steel(None), "bar");
    }
}

#[test]
fn inverted_elements_are_refused_by_name() {
    let mut m = rectangle([0.0, 0.0], [0.2, 0.1], 2, 1, ElementKind::Quad4).unwrap();
    m.connectivity.swap(1, 3); // element 0 now runs clockwise
    let e = Solid::<D2, _>::new(m, steel(Some(Kinematics2D::PlaneStrain)))
        .err()
        .unwrap();
    assert!(
        matches!(
            e,
            lithos::fem::mesh::MeshError::Degenerate { element: 0, .. }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("element 0"), "{e}");
}

/// The elements' stress averaged over a ball (the finite element side of the overlap zone's
/// stress comparison): over a ball holding the whole of a distorted mesh under random nodal
/// displacements it equals `C : (1/A) sum_edges sym((u_a + u_b)/2 (x) n) L`, the mean strain
/// by the divergence theorem (exact: the strain of Q4 and T3 is integrated exactly by their
/// quadrature); a small ball inside a uniform-strain patch reads that patch's stress; a ball
/// off the mesh reads nothing.
#[test]
fn ball_mean_stress_is_the_divergence_theorem_mean() {
    let mat = steel(Some(Kinematics2D::PlaneStrain));
    for kind in [ElementKind::Quad4, ElementKind::Tri3] {
        let (lx, ly, nx, ny) = (0.3, 0.2, 6, 4);
        let mut mesh = rectangle([0.0, 0.0], [lx, ly], nx, ny, kind).unwrap();
        distort(&mut mesh, 0.05, 0.3, 7);
        let mut s = Solid::<D2, LinearElastic>::new(mesh, mat).unwrap();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for u in s.u.iter_mut() {
            *u = D2::v_from(&[
                1e-6 * rng.random_range(-1.0..1.0),
                1e-6 * rng.random_range(-1.0..1.0),
            ]);
        }
        s.internal_forces();
        // the boundary, counter-clockwise: bottom, right, top, left edges of the grid
        let id = |i: usize, j: usize| j * (nx + 1) + i;
        let mut ring: Vec<usize> = (0..nx).map(|i| id(i, 0)).collect();
        ring.extend((0..ny).map(|j| id(nx, j)));
        ring.extend((1..=nx).rev().map(|i| id(i, ny)));
        ring.extend((1..=ny).rev().map(|j| id(0, j)));
        let mut h = [[0.0; 2]; 2];
        for k in 0..ring.len() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            let (pa, pb) = (s.mesh.nodes[a], s.mesh.nodes[b]);
            // outward normal times length of a counter-clockwise edge: (dy, -dx)
            let nl = [pb[1] - pa[1], -(pb[0] - pa[0])];
            let um = [
                0.5 * (s.u[a].to3()[0] + s.u[b].to3()[0]),
                0.5 * (s.u[a].to3()[1] + s.u[b].to3()[1]),
            ];
            for i in 0..2 {
                for j in 0..2 {
                    h[i][j] += um[i] * nl[j] / (lx * ly);
                }
            }
        }
        let mut eps = [h[0][0], h[1][1], 0.0, 0.0, 0.0, h[0][1] + h[1][0]];
        let exact = mat.stress(&mut eps, &mut ());
        let got = s.ball_mean_stresses(&[[0.15, 0.1, 0.0]], 1.0)[0].unwrap();
        let scale = exact.iter().map(|x| x.abs()).fold(0.0, f64::max);
        for c in 0..6 {
            assert!(
                (got[c] - exact[c]).abs() < 1e-12 * scale,
                "{}: {got:?} vs {exact:?}",
                kind.name()
            );
        }
        assert!(s.ball_mean_stresses(&[[1.0, 1.0, 0.0]], 0.05)[0].is_none());
    }
    // a uniform strain: a small ball anywhere reads C : eps
    let mut mesh = rectangle([0.0, 0.0], [0.3, 0.2], 6, 4, ElementKind::Quad4).unwrap();
    distort(&mut mesh, 0.05, 0.3, 3);
    let mut s = Solid::<D2, LinearElastic>::new(mesh, mat).unwrap();
    for (a, p) in s.mesh.nodes.clone().iter().enumerate() {
        s.u[a] = D2::v_from(&[
            GRAD[0][0] * p[0] + GRAD[0][1] * p[1],
            GRAD[1][0] * p[0] + GRAD[1][1] * p[1],
        ]);
    }
    s.internal_forces();
    let mut eps = [
        GRAD[0][0],
        GRAD[1][1],
        0.0,
        0.0,
        0.0,
        GRAD[0][1] + GRAD[1][0],
    ];
    let exact = mat.stress(&mut eps, &mut ());
    let got = s.ball_mean_stresses(&[[0.1, 0.07, 0.0]], 0.04)[0].unwrap();
    for c in 0..6 {
        assert!((got[c] - exact[c]).abs() < 1e-12 * exact[0].abs().max(exact[1].abs()));
    }
}
