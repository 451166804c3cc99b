//! The plane-stress cantilever of Timoshenko & Goodier: parabolic end shear P at x = L, the
//! root x = 0 held on the elasticity solution. Tip deflection against
//! `u_y(L, 0) = P L (D^2 (4 + 5 nu) + 8 L^2) / (2 D^3 E)` (unit thickness), solved to a
//! residual below 1e-10 of the load by conjugate gradients on lithos' own internal forces
//! (the element stiffness is what is tested; CG is only the relaxation).

use lithos::fem::element::ElementKind;
use lithos::fem::material::{Kinematics2D, LinearElastic};
use lithos::fem::mesh::{cuboid, rectangle, Mesh};
use lithos::fem::solid::{Integration, Solid};
use lithos::{Dim, Vector, D2, D3};

const E: f64 = 2e11;
const P: f64 = 1e5;
const L: f64 = 1.0;
const DEPTH: f64 = 0.1;

fn exact_u(x: f64, y: f64, nu: f64) -> [f64; 2] {
    let i = DEPTH.powi(3) / 12.0;
    let ux = -P * y / (6.0 * E * i)
        * ((6.0 * L - 3.0 * x) * x + (2.0 + nu) * (y * y - DEPTH * DEPTH / 4.0));
    let uy = P / (6.0 * E * i)
        * (3.0 * nu * y * y * (L - x)
            + (4.0 + 5.0 * nu) * DEPTH * DEPTH * x / 4.0
            + (3.0 * L - x) * x * x);
    [ux, uy]
}

fn tip_exact(nu: f64) -> f64 {
    P * L * (DEPTH * DEPTH * (4.0 + 5.0 * nu) + 8.0 * L * L) / (2.0 * DEPTH.powi(3) * E)
}

/// Solves K u = f with the nodes in `held` prescribed, by conjugate gradients on the
/// internal-force operator; returns the tip deflection u_y(L, 0) (3D: mean over z).
fn solve<D: Dim>(mesh: Mesh, nu: f64) -> f64 {
    solve_with::<D>(mesh, nu, Integration::Full).0
}

/// `solve` with the given integration; also returns the strain energy and the hourglass
/// springs' share of it at the solution.
fn solve_with<D: Dim>(mesh: Mesh, nu: f64, integration: Integration) -> (f64, f64, f64) {
    let plane = (D::D == 2).then_some(Kinematics2D::PlaneStress);
    let mat = LinearElastic::new(E, nu, 7800.0, plane);
    let mut s = Solid::<D, _>::with_integration(mesh, mat, integration).unwrap();
    let n = s.u.len();
    let nodes = s.mesh.nodes.clone();
    let held: Vec<bool> = nodes.iter().map(|p| p[0].abs() < 1e-12).collect();
    // consistent end load: 2-point Gauss along the right edges, parabolic shear
    let tau = |y: f64| 3.0 * P * (DEPTH * DEPTH - 4.0 * y * y) / (2.0 * DEPTH.powi(3));
    let mut f = vec![D::V::zero(); n];
    for facet in s.mesh.boundary_facets() {
        if !facet
            .iter()
            .all(|&a| (nodes[a as usize][0] - L).abs() < 1e-12)
        {
            continue;
        }
        // the facet's extent in y (and z): load per unit width times its width share
        let ys: Vec<f64> = facet.iter().map(|&a| nodes[a as usize][1]).collect();
        let (y0, y1) = (
            ys.iter().cloned().fold(f64::INFINITY, f64::min),
            ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        );
        let area = s.mesh.facet_measure(&facet);
        let len = y1 - y0;
        let zshare = if D::D == 3 { area / len } else { 1.0 };
        for g in [-1.0 / 3f64.sqrt(), 1.0 / 3f64.sqrt()] {
            let y = 0.5 * (y0 + y1) + 0.5 * len * g;
            for &a in &facet {
                let ya = nodes[a as usize][1];
                let na = if (ya - y0).abs() < 1e-12 {
                    0.5 * (1.0 - g)
                } else {
                    0.5 * (1.0 + g)
                };
                // in 3D each of the facet's 4 nodes takes half of its edge's share
                let share = if D::D == 3 { 0.5 } else { 1.0 };
                f[a as usize] +=
                    D::v_with(D::V::zero(), 1, tau(y) * na * 0.5 * len * zshare * share);
            }
        }
    }
    // b = f - K u_p
    for a in 0..n {
        s.u[a] = if held[a] {
            let e = exact_u(nodes[a][0], nodes[a][1], nu);
            D::v_from(&[e[0], e[1], 0.0][..D::D])
        } else {
            D::V::zero()
        };
    }
    let up = s.u.clone();
    s.internal_forces();
    let mask = |v: &mut Vec<D::V>| {
        for a in 0..n {
            if held[a] {
                v[a] = D::V::zero();
            }
        }
    };
    let mut r: Vec<D::V> = (0..n).map(|a| f[a] - s.f_int[a]).collect();
    mask(&mut r);
    let dot = |a: &[D::V], b: &[D::V]| a.iter().zip(b).map(|(x, y)| x.dot(*y)).sum::<f64>();
    let b_norm = dot(&r, &r).sqrt();
    let mut x = vec![D::V::zero(); n];
    let mut p = r.clone();
    let mut rr = dot(&r, &r);
    for _ in 0..20 * n {
        s.u.clone_from(&p);
        s.internal_forces();
        let mut ap = s.f_int.clone();
        mask(&mut ap);
        let alpha = rr / dot(&p, &ap);
        for a in 0..n {
            x[a] += p[a] * alpha;
            r[a] -= ap[a] * alpha;
        }
        let rr_new = dot(&r, &r);
        if rr_new.sqrt() < 1e-10 * b_norm {
            break;
        }
        let beta = rr_new / rr;
        for a in 0..n {
            p[a] = r[a] + p[a] * beta;
        }
        rr = rr_new;
    }
    let tips: Vec<f64> = (0..n)
        .filter(|&a| (nodes[a][0] - L).abs() < 1e-12 && nodes[a][1].abs() < 1e-12)
        .map(|a| D::v_comp(x[a] + up[a], 1))
        .collect();
    for a in 0..n {
        s.u[a] = x[a] + up[a];
    }
    let energy = s.internal_forces();
    let tip = tips.iter().sum::<f64>() / tips.len() as f64;
    (tip, energy, s.hourglass_energy())
}

/// Relative tip-deflection errors of plane-stress meshes with `ny` elements through the depth
/// and 10 ny along the length (element aspect 1), nu = 0.3.
fn plane_errors(kind: ElementKind, nys: &[usize]) -> Vec<f64> {
    nys.iter()
        .map(|&ny| {
            let m = rectangle([0.0, -DEPTH / 2.0], [L, DEPTH / 2.0], 10 * ny, ny, kind).unwrap();
            (solve::<D2>(m, 0.3) / tip_exact(0.3) - 1.0).abs()
        })
        .collect()
}

#[test]
fn cantilever_tip_deflection_converges_at_second_order_with_q4() {
    let errs = plane_errors(ElementKind::Quad4, &[4, 8, 16]);
    let slopes = [(errs[0] / errs[1]).log2(), (errs[1] / errs[2]).log2()];
    println!("Q4 cantilever, tip deflection error with 4/8/16 elements through the depth: {:.3e} {:.3e} {:.3e}; orders {:.2} {:.2}", errs[0], errs[1], errs[2], slopes[0], slopes[1]);
    assert!(errs[1] < 0.02, "8 x 80: {}", errs[1]);
    for sl in slopes {
        assert!(sl > 1.8 && sl < 2.2, "order {sl}");
    }
}

#[test]
fn cantilever_with_t3_and_h8() {
    // T3: convergence order reported (1.79 between 4 and 8 elements through the depth)
    let e = plane_errors(ElementKind::Tri3, &[4, 8]);
    let order = (e[0] / e[1]).log2();
    println!(
        "T3 cantilever: errors {:.3e} {:.3e}, order {order:.2}",
        e[0], e[1]
    );
    assert!(order > 1.5 && order < 2.2, "T3 order {order}");
    // H8 with nu = 0 (then the 2D field is a 3D solution): 8 x 80 x 1
    let m = cuboid(
        [0.0, -DEPTH / 2.0, 0.0],
        [L, DEPTH / 2.0, 0.0125],
        [80, 8, 1],
        ElementKind::Hex8,
    )
    .unwrap();
    let tip = solve::<D3>(m, 0.0);
    let err = (tip / tip_exact(0.0) - 1.0).abs();
    println!("H8 cantilever (nu = 0), 8 x 80: tip deflection error {err:.3e}");
    assert!(err < 0.02, "{err}");
}

/// One-point Q4 (plane stress, nu = 0.3) and H8 (nu = 0, one element thick) with the
/// default hourglass coefficient: 8 elements through the depth within 2 % of the exact tip
/// deflection with the hourglass springs holding below 1 % of the strain energy, and the
/// error falling at second order to 16 elements.
#[test]
fn cantilever_with_one_point_q4_and_h8() {
    let reduced = Integration::Reduced {
        hourglass: lithos::fem::solid::DEFAULT_HOURGLASS,
    };
    for kind in [ElementKind::Quad4, ElementKind::Hex8] {
        let mut errs = vec![];
        for ny in [8usize, 16] {
            let (tip, energy, hourglass) = if kind == ElementKind::Quad4 {
                let m =
                    rectangle([0.0, -DEPTH / 2.0], [L, DEPTH / 2.0], 10 * ny, ny, kind).unwrap();
                let (t, e, h) = solve_with::<D2>(m, 0.3, reduced);
                (t / tip_exact(0.3), e, h)
            } else {
                let m = cuboid(
                    [0.0, -DEPTH / 2.0, 0.0],
                    [L, DEPTH / 2.0, 0.0125],
                    [10 * ny, ny, 1],
                    kind,
                )
                .unwrap();
                let (t, e, h) = solve_with::<D3>(m, 0.0, reduced);
                (t / tip_exact(0.0), e, h)
            };
            println!(
                "{} one-point, {ny} through the depth: tip deflection error {:+.3e}, hourglass energy / strain energy {:.3e}",
                kind.name(),
                tip - 1.0,
                hourglass / energy
            );
            assert!((tip - 1.0).abs() < 0.02, "{} {ny}: {tip}", kind.name());
            assert!(
                hourglass / energy < 0.01,
                "{} {ny}: {hourglass} of {energy}",
                kind.name()
            );
            errs.push((tip - 1.0).abs());
        }
        let order = (errs[0] / errs[1]).log2();
        assert!(order > 1.6 && order < 2.4, "{} order {order}", kind.name());
    }
}
