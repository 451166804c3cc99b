//! Micro-macro averaging: particle stress (eq. 50) on a lattice against its closed-form
//! constants, and the virial identity.

use super::common::*;
use lithos::averaging::{hexagonal_lattice_constants, particle_moments};
use lithos::dem::contact::BondLaw;
use lithos::dem::walls::Wall;
use lithos::{Dim, Vector, World, D2, D3};
use rand::{RngExt, SeedableRng};

fn hex(nx: usize, ny: usize, r: f64, kn: f64, kt: f64) -> World<D2> {
    hex_in(
        nx,
        ny,
        r,
        bond_law(kn, kt, 1e30, 1e30),
        lithos::dem::grid::Domain::default(),
    )
}

/// The lattice in a domain (periodic domains bond across their boundaries), bonded by `law`
/// (the contacts have the bonds' translational stiffnesses).
fn hex_in(
    nx: usize,
    ny: usize,
    r: f64,
    law: BondLaw,
    domain: lithos::dem::grid::Domain,
) -> World<D2> {
    let (kn, kt) = law.stiffness::<D2>(r, r);
    let mut w = World::<D2>::new(contact_law(kn, kt, 0.5));
    w.model.domain = domain;
    let dy = r * 3f64.sqrt();
    for b in 0..ny {
        for a in 0..nx {
            let x = 2.0 * r * a as f64 + if b % 2 == 1 { r } else { 0.0 };
            w.particles
                .push(D2::v_from(&[x, dy * b as f64]), r, 2500.0, false);
        }
    }
    w.create_bonds(1e-6, false, law);
    w
}

const EPS: [[f64; 2]; 2] = [[1.0e-6, 0.3e-6], [0.3e-6, -0.4e-6]];

/// A bonded hexagonal lattice (r = 1 mm, k_n = 1e10 Pa, k_t = 0.3 k_n) under the affine strain
/// `EPS`, its particle moments, and the closed-form continuum stress `C : EPS`.
fn strained_lattice(
    nx: usize,
    ny: usize,
) -> (World<D2>, Vec<lithos::averaging::Tensor>, [[f64; 2]; 2]) {
    let (r, kn, kt) = (1e-3, 1e10, 0.3e10);
    let mut w = hex(nx, ny, r, kn, kt);
    for x in w.particles.x.iter_mut() {
        let p = *x;
        *x = p + D2::v_from(&[
            EPS[0][0] * p.x + EPS[0][1] * p.y,
            EPS[1][0] * p.x + EPS[1][1] * p.y,
        ]);
    }
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    let m = particle_moments(&w);
    let (e, nu) = hexagonal_lattice_constants(kn, kt);
    // plane constants to Lame: mu = E/(2(1+nu)), lambda = E nu/(1 - nu^2)
    let mu = e / (2.0 * (1.0 + nu));
    let lambda = e * nu / (1.0 - nu * nu);
    let tr = EPS[0][0] + EPS[1][1];
    let mut want = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            want[i][j] = lambda * tr * if i == j { 1.0 } else { 0.0 } + 2.0 * mu * EPS[i][j];
        }
    }
    (w, m, want)
}

/// The disc nearest the middle of the 12 x 12 strained lattice: far from every edge.
fn interior_disc(w: &World<D2>, r: f64) -> usize {
    let c = D2::v_from(&[11.0 * r, 6.0 * 3f64.sqrt() * r]);
    (0..w.particles.len())
        .min_by(|&a, &b| {
            (w.particles.x[a] - c)
                .norm()
                .total_cmp(&(w.particles.x[b] - c).norm())
        })
        .unwrap()
}

/// An affine strain of 1e-6 on a bonded hexagonal lattice: the cell average of
/// sum_c F (x) s at an interior disc equals C : eps of the closed-form constants.
#[test]
fn lattice_cell_stress_matches_the_closed_form_constants() {
    let r = 1e-3;
    let (w, m, want) = strained_lattice(12, 12);
    let k = interior_disc(&w, r);
    let area = 3f64.sqrt() / 2.0 * (2.0 * r) * (2.0 * r);
    let scale = want[0][0].abs().max(want[1][1].abs());
    for i in 0..2 {
        for j in 0..2 {
            let got = m[k][i][j] / area;
            assert!(
                (got - want[i][j]).abs() < 1e-5 * scale,
                "sigma_{i}{j}: {got} vs {}",
                want[i][j]
            );
        }
    }
    let (e, nu) = hexagonal_lattice_constants(1e10, 0.3e10);
    println!("hexagonal lattice: E = {e:.4e} Pa, nu = {nu:.4} (k_t/k_n = 0.3); cell stress matches C:eps to 1e-5");
}

/// The closed-form constants of the hexagonal lattice are its linearised contact law's: the
/// cell average of the six bonds' linearised forces `F = k_n (n.eps.n) L n + k_t (eps n -
/// (n.eps.n) n) L` (particles not rotating, L = 2 r) times their levers `r n` equals C : eps
/// to 1e-10; the simulated (geometrically nonlinear) bonds of the strained lattice differ from
/// it by the nonlinearity, O(eps) = 1e-6 of the stress.
#[test]
fn lattice_constants_are_those_of_the_linearised_law() {
    let (r, kn, kt) = (1e-3, 1e10, 0.3e10);
    let area = 2.0 * 3f64.sqrt() * r * r;
    let mut lin = [[0.0; 2]; 2];
    for k in 0..6 {
        let a = k as f64 * std::f64::consts::PI / 3.0;
        let n = [a.cos(), a.sin()];
        let en = [
            EPS[0][0] * n[0] + EPS[0][1] * n[1],
            EPS[1][0] * n[0] + EPS[1][1] * n[1],
        ];
        let nen = n[0] * en[0] + n[1] * en[1];
        let l = 2.0 * r;
        for i in 0..2 {
            let f = kn * nen * l * n[i] + kt * (en[i] - nen * n[i]) * l;
            for j in 0..2 {
                lin[i][j] += f * r * n[j] / area;
            }
        }
    }
    let (w, m, want) = strained_lattice(12, 12);
    let scale = want[0][0].abs().max(want[1][1].abs());
    let k = interior_disc(&w, r);
    let mut nonlinear: f64 = 0.0;
    for i in 0..2 {
        for j in 0..2 {
            assert!(
                (lin[i][j] - want[i][j]).abs() < 1e-10 * scale,
                "sigma_{i}{j}: linearised {} vs C:eps {}",
                lin[i][j],
                want[i][j]
            );
            nonlinear = nonlinear.max((m[k][i][j] / area - lin[i][j]).abs() / scale);
        }
    }
    println!("simulated bonds against the linearised law: {nonlinear:.2e} of the stress");
    assert!(nonlinear > 1e-8 && nonlinear < 1e-5, "{nonlinear}");
}

/// sum_p V_p sigma_p + sum_p F_p (x) x_p = sum over wall contacts of F (x) x_c: the pair
/// terms cancel because both partners use the same contact point.
#[test]
fn virial_identity_holds_to_round_off() {
    let (r, kn, kt) = (1e-3, 1e10, 0.3e10);
    let mut w = hex(10, 8, r, kn, kt);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
    for (k, b) in w.bonds.iter_mut().enumerate() {
        b.intact = k % 4 != 0; // some pairs are frictional contacts
    }
    for x in w.particles.x.iter_mut() {
        *x += D2::v_from(&[
            1e-6 * rng.random_range(-1.0..1.0),
            1e-6 * rng.random_range(-1.0..1.0),
        ]);
    }
    let top = 7.0 * 3f64.sqrt() * r + r;
    w.walls.push(Wall::new(
        "bottom",
        D2::v_from(&[0.0, -r + 2e-6]),
        D2::v_from(&[0.0, 1.0]),
        contact_law(kn, kt, 0.5),
    ));
    w.walls.push(Wall::new(
        "top",
        D2::v_from(&[0.0, top - 2e-6]),
        D2::v_from(&[0.0, -1.0]),
        contact_law(kn, kt, 0.5),
    ));
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    for _ in 0..50 {
        w.step().unwrap();
    }
    w.forces_at_rest();
    let m = particle_moments(&w);
    let p = &w.particles;
    let mut lhs = [[0.0; 3]; 3];
    let mut scale = 0.0;
    for (k, mk) in m.iter().enumerate() {
        let (f, x) = (p.f[k].to3(), p.x[k].to3());
        for i in 0..3 {
            for j in 0..3 {
                lhs[i][j] += mk[i][j] + f[i] * x[j];
            }
        }
        scale += p.f[k].norm() * p.x[k].norm();
    }
    let mut rhs = [[0.0; 3]; 3];
    for wall in &w.walls {
        wall.for_each_force_at_rest(&p.x, &p.radius, |k, f, lever| {
            let xc = p.x[k] + lever;
            let (f3, x3) = (f.to3(), xc.to3());
            for i in 0..3 {
                for j in 0..3 {
                    rhs[i][j] += f3[i] * x3[j];
                }
            }
            scale += f.norm() * xc.norm();
        });
    }
    assert!(scale > 0.0);
    for i in 0..2 {
        for j in 0..2 {
            assert!(
                (lhs[i][j] - rhs[i][j]).abs() < 1e-10 * scale,
                "{i}{j}: {} vs {}",
                lhs[i][j],
                rhs[i][j]
            );
        }
    }
}

/// The dynamic virial identity, at a fast loading rate with gravity and damping:
/// `sum_p V_p sigma_p + sum_p m_p a_p (x) x_p - sum_p (F_p^damp + F_p^ext) (x) x_p` equals the
/// sum over the wall contacts of `F (x) x_c`, to 1e-10 of `sum |F| |x|`. The accelerations
/// come from the integrator's velocities, `a^n = (v^(n+1/2) - v^(n-1/2)) / dt`; the damping
/// force is computed here from eq. (25) (`-alpha_t |F_ext + F_cont| v / |v|`, v^(n-1/2)); the
/// particle moments (eq. 50) at x^n. The pair terms cancel only if both partners use the same
/// contact point, and the wall terms close only if the moments take the walls' forces.
#[test]
fn virial_identity_holds_in_dynamics() {
    let (r, kn, kt) = (1e-3, 1e10, 0.3e10);
    let mut w = hex(10, 8, r, kn, kt);
    for (k, b) in w.bonds.iter_mut().enumerate() {
        b.intact = k % 4 != 0; // some pairs are frictional contacts
    }
    let top = 7.0 * 3f64.sqrt() * r + r;
    let law = contact_law(kn, kt, 0.5);
    let mut bottom = Wall::new(
        "bottom",
        D2::v_from(&[0.0, -r]),
        D2::v_from(&[0.0, 1.0]),
        law,
    );
    bottom.velocity = D2::v_from(&[0.3, 2.0]); // sliding under the block as well
    let mut upper = Wall::new(
        "top",
        D2::v_from(&[0.0, top]),
        D2::v_from(&[0.0, -1.0]),
        law,
    );
    upper.velocity = D2::v_from(&[0.0, -2.0]);
    w.walls.push(bottom);
    w.walls.push(upper);
    w.model.gravity = D2::v_from(&[0.0, -9.81e3]);
    w.model.damping = lithos::Damping {
        alpha_t: 0.3,
        alpha_r: 0.3,
    };
    w.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    let alpha = w.model.damping.alpha_t;
    let mut checked = 0;
    // 4 m/s closing over 14 mm: a strain rate near 3e2 /s, 18 times the 2D UCS example's
    for step in 0..400 {
        let (x_n, v_old) = (w.particles.x.clone(), w.particles.v.clone());
        let rot_n = w.particles.rot.clone();
        let walls_n: Vec<_> = w.walls.iter().map(|wl| wl.point).collect();
        w.step().unwrap();
        if step % 25 != 24 {
            continue;
        }
        let dt = w.dt;
        // back to level n (positions, orientations for the bonds, walls) for the moments
        let x_next = std::mem::replace(&mut w.particles.x, x_n);
        let rot_next = std::mem::replace(&mut w.particles.rot, rot_n);
        let walls_next: Vec<_> = w.walls.iter().map(|wl| wl.point).collect();
        for (wl, pt) in w.walls.iter_mut().zip(&walls_n) {
            wl.point = *pt;
        }
        let m = particle_moments(&w);
        let p = &w.particles;
        let (mut lhs, mut rhs) = ([[0.0; 2]; 2], [[0.0; 2]; 2]);
        let mut scale = 0.0;
        for k in 0..p.len() {
            let a = (p.v[k] - v_old[k]) * (1.0 / dt);
            let f_ext = w.model.gravity * p.mass[k];
            let vn = v_old[k].norm();
            let f_damp = if vn > 0.0 {
                v_old[k] * (-alpha * (f_ext + p.f[k]).norm() / vn)
            } else {
                D2::v_from(&[0.0, 0.0])
            };
            let (ma, fo, x) = ((a * p.mass[k]).to3(), (f_damp + f_ext).to3(), p.x[k].to3());
            for i in 0..2 {
                for j in 0..2 {
                    lhs[i][j] += m[k][i][j] + (ma[i] - fo[i]) * x[j];
                }
            }
            scale += (a * p.mass[k]).norm() * p.x[k].norm() + m[k][0][0].abs() + m[k][1][1].abs();
        }
        for wall in &w.walls {
            wall.for_each_force_at_rest(&p.x, &p.radius, |k, f, lever| {
                let (f3, x3) = (f.to3(), (p.x[k] + lever).to3());
                for i in 0..2 {
                    for j in 0..2 {
                        rhs[i][j] += f3[i] * x3[j];
                    }
                }
                scale += f.norm() * (p.x[k] + lever).norm();
            });
        }
        let worst = (0..4)
            .map(|q| (lhs[q / 2][q % 2] - rhs[q / 2][q % 2]).abs())
            .fold(0.0, f64::max);
        println!(
            "step {step}: |lhs - rhs| / sum|F||x| = {:.2e} (wall yy {:.3e})",
            worst / scale,
            rhs[1][1]
        );
        assert!(rhs[1][1].abs() > 0.0, "the walls must load the block");
        assert!(worst < 1e-10 * scale, "step {step}: {lhs:?} vs {rhs:?}");
        checked += 1;
        w.particles.x = x_next;
        w.particles.rot = rot_next;
        for (wl, pt) in w.walls.iter_mut().zip(&walls_next) {
            wl.point = *pt;
        }
    }
    assert_eq!(checked, 16);
}

#[test]
fn intersection_measures_are_exact_at_their_limits_and_by_quadrature() {
    use lithos::averaging::intersection_measure;
    use lithos::D3;
    let pi = std::f64::consts::PI;
    assert_eq!(intersection_measure::<D2>(1.0, 3.0, 4.5), 0.0);
    assert!((intersection_measure::<D2>(1.0, 3.0, 1.0) - pi).abs() < 1e-15);
    assert!((intersection_measure::<D3>(1.0, 3.0, 1.0) - 4.0 / 3.0 * pi).abs() < 1e-15);
    // partial overlaps against a fine quadrature of the particle
    for (r, big, d) in [(1.0, 3.0, 3.2), (1.0, 2.5, 2.0), (0.5, 0.8, 0.9)] {
        let n = 2000;
        let (mut a2, mut a3) = (0.0, 0.0);
        let h = 2.0 * r / n as f64;
        for i in 0..n {
            let x = -r + (i as f64 + 0.5) * h;
            for j in 0..n {
                let y = -r + (j as f64 + 0.5) * h;
                if x * x + y * y <= r * r && (x + d) * (x + d) + y * y <= big * big {
                    a2 += h * h;
                }
            }
            // 3D by slices of constant x: disc of radius sqrt(r^2 - x^2) against the RVE's
            // slice of radius sqrt(big^2 - (x + d)^2), centred on the same axis
            let (rs, bs) = (
                (r * r - x * x).max(0.0).sqrt(),
                (big * big - (x + d) * (x + d)).max(0.0).sqrt(),
            );
            a3 += h * pi * rs.min(bs).powi(2);
        }
        assert!(
            (intersection_measure::<D2>(r, big, d) / a2 - 1.0).abs() < 1e-3,
            "2D {r} {big} {d}"
        );
        assert!(
            (intersection_measure::<D3>(r, big, d) / a3 - 1.0).abs() < 1e-5,
            "3D {r} {big} {d}"
        );
    }
}

/// RVE averages of eq. (51) on the strained lattice: within 0.5 % of C : eps for R >= 8 r at
/// any centre, within 1.5 % at the paper's 2.5 r.
#[test]
fn rve_average_of_the_strained_lattice() {
    use lithos::averaging::rve_stress;
    let r = 1e-3;
    let (w, m, want) = strained_lattice(40, 46);
    let norm = (0..2)
        .flat_map(|i| (0..2).map(move |j| (i, j)))
        .map(|(i, j)| want[i][j].powi(2))
        .sum::<f64>()
        .sqrt();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
    let centre = D2::v_from(&[40.0 * r, 23.0 * 3f64.sqrt() * r]);
    for (radius, tol) in [(8.0 * r, 0.005), (2.5 * r, 0.015)] {
        let mut worst: f64 = 0.0;
        for _ in 0..50 {
            let c = centre
                + D2::v_from(&[
                    rng.random_range(-4.0 * r..4.0 * r),
                    rng.random_range(-4.0 * r..4.0 * r),
                ]);
            let s = rve_stress(&w, &m, c, radius, None);
            let err = (0..2)
                .flat_map(|i| (0..2).map(move |j| (i, j)))
                .map(|(i, j)| (s[i][j] - want[i][j]).powi(2))
                .sum::<f64>()
                .sqrt();
            worst = worst.max(err / norm);
        }
        println!(
            "RVE radius {:.1} r: worst deviation from C:eps over 50 centres = {worst:.2e}",
            radius / r
        );
        assert!(worst < tol, "R = {radius}: {worst}");
    }
}

/// The RVE through the cells (the particles near it only) against the scan of them all: the
/// same bits, for centres inside, at the edges and corners and outside the lattice, for small
/// and large RVEs, in 2D and 3D.
#[test]
fn rve_search_through_cells_gives_the_full_scans_bits() {
    use lithos::averaging::{rve_stress, rve_stress_near, RveCells};
    let r = 1e-3;
    let (w, m, _) = strained_lattice(30, 34);
    let cells = RveCells::of(&w).expect("a non-periodic world has cells");
    let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
    let (lo, hi) = (-5.0 * r, 65.0 * r);
    let mut touched = 0;
    for k in 0..400 {
        let c = D2::v_from(&[rng.random_range(lo..hi), rng.random_range(lo..hi)]);
        let radius = [1.0, 2.5, 8.0, 40.0][k % 4] * r;
        let full = rve_stress(&w, &m, c, radius, None);
        let near = rve_stress_near(&w, &m, Some(&cells), c, radius, None);
        assert_eq!(full, near, "centre {c:?}, radius {radius}");
        touched += (full[0][0] != 0.0) as usize;
    }
    assert!(touched > 300, "{touched} of 400 RVEs touched the lattice");
    // 3D: a cubic block of spheres
    let mut w3 = World::<D3>::new(contact_law(1e10, 0.3e10, 0.5));
    for i in 0..8 {
        for j in 0..8 {
            for k in 0..8 {
                let x = D3::v_from(&[2.0 * r * i as f64, 2.0 * r * j as f64, 2.0 * r * k as f64]);
                w3.particles.push(x, r, 2600.0, false);
            }
        }
    }
    w3.create_bonds(1e-6, false, bond_law(1e10, 0.3e10, 1e30, 1e30));
    w3.initialize(lithos::TimeStepChoice::Factor(0.5)).unwrap();
    let m3 = particle_moments(&w3);
    let cells3 = RveCells::of(&w3).unwrap();
    for k in 0..100 {
        let c = D3::v_from(&[
            rng.random_range(-3.0 * r..17.0 * r),
            rng.random_range(-3.0 * r..17.0 * r),
            rng.random_range(-3.0 * r..17.0 * r),
        ]);
        let radius = [2.5, 6.0][k % 2] * r;
        let full = rve_stress(&w3, &m3, c, radius, None);
        assert_eq!(
            full,
            rve_stress_near(&w3, &m3, Some(&cells3), c, radius, None)
        );
    }
}

/// Eq. (54) on the polygon through the boundary particles' centres: exact for an affine
/// displacement, zero for a rigid rotation.
#[test]
fn rve_strain_is_exact_for_affine_fields_and_blind_to_rotation() {
    use lithos::averaging::rve_strain_2d;
    let r = 1e-3;
    let mut w = hex(30, 34, r, 1e10, 3e9);
    let grad = [[1.3e-4, -0.4e-4], [0.9e-4, -0.7e-4]];
    let centre = D2::v_from(&[30.0 * r, 17.0 * 3f64.sqrt() * r]);
    let mut rng = rand_pcg::Pcg64::seed_from_u64(8);
    for (radius, shift) in [(8.0 * r, 0.0), (5.0 * r, 1.3 * r), (2.5 * r, 0.4 * r)] {
        let c = centre + D2::v_from(&[shift, -0.5 * shift]);
        for k in 0..w.particles.len() {
            let x = w.particles.x_ref[k];
            w.particles.x[k] = x + D2::v_from(&[
                grad[0][0] * x.x + grad[0][1] * x.y + 1e-5,
                grad[1][0] * x.x + grad[1][1] * x.y,
            ]);
        }
        let e = rve_strain_2d(&w, c, radius).unwrap();
        let want = [
            [grad[0][0], 0.5 * (grad[0][1] + grad[1][0])],
            [0.5 * (grad[0][1] + grad[1][0]), grad[1][1]],
        ];
        for i in 0..2 {
            for j in 0..2 {
                assert!((e[i][j] - want[i][j]).abs() < 1e-12, "{e:?} vs {want:?}");
            }
        }
        // a rigid rotation by 1e-6 rad about a random point
        let theta: f64 = 1e-6;
        let o = c + D2::v_from(&[rng.random_range(-0.01..0.01), rng.random_range(-0.01..0.01)]);
        for k in 0..w.particles.len() {
            let x = w.particles.x_ref[k] - o;
            w.particles.x[k] = o + glam::DVec2::from_angle(theta).rotate(x);
        }
        let e = rve_strain_2d(&w, c, radius).unwrap();
        for row in e {
            for v in row {
                assert!(v.abs() < 1e-12, "rotation gives strain {e:?}");
            }
        }
    }
}

/// Uniaxial compression of a bonded lattice between two frictionless walls, sides free, relaxed
/// by damping: the RVE stress (eq. 51) and strain (eq. 54) at the centre give the lattice's
/// closed-form E and nu.
#[test]
fn uniaxial_lattice_test_gives_its_e_and_nu() {
    uniaxial_lattice(bond_law(1e10, 0.3e10, 1e30, 1e30), "paper");
}

/// The same with parallel bonds: the lattice's homogeneous strain turns no disc (the three
/// bond directions' torques cancel), so E and nu are the closed forms of the section's
/// translational stiffnesses, `kn A = E_c lambda` and `ks A`, whatever its bending stiffness.
#[test]
fn uniaxial_lattice_test_gives_its_e_and_nu_with_parallel_bonds() {
    let lambda = 0.7;
    let law = parallel_bond_law((0.0, 0.0), (1e10 / lambda, 0.3, lambda), (1e30, 1e30));
    let (kn, kt) = law.stiffness::<D2>(1e-3, 1e-3);
    assert!((kn / 1e10 - 1.0).abs() < 1e-12 && (kt / 0.3e10 - 1.0).abs() < 1e-12);
    uniaxial_lattice(law, "parallel");
}

/// The same with flat joints: fully bonded, a joint is the parallel bond's cement.
#[test]
fn uniaxial_lattice_test_gives_its_e_and_nu_with_flat_joints() {
    let lambda = 0.7;
    let law = flat_joint_law((4, 1), (1e10 / lambda, 0.3, lambda), (1e30, 1e30), 0.5, 0.0);
    let (kn, kt) = law.stiffness::<D2>(1e-3, 1e-3);
    assert!((kn / 1e10 - 1.0).abs() < 1e-12 && (kt / 0.3e10 - 1.0).abs() < 1e-12);
    uniaxial_lattice(law, "flat_joint");
}

fn uniaxial_lattice(law: BondLaw, name: &str) {
    use lithos::averaging::{rve_strain_2d, rve_stress};
    let r = 1e-3;
    let (kn, kt) = law.stiffness::<D2>(r, r);
    let (nx, ny) = (30, 34);
    let mut w = hex_in(nx, ny, r, law, lithos::dem::grid::Domain::default());
    let top = (ny - 1) as f64 * 3f64.sqrt() * r;
    let wall_law = contact_law(kn, kt, 0.0);
    w.walls.push(Wall::new(
        "bottom",
        D2::v_from(&[0.0, -r]),
        D2::v_from(&[0.0, 1.0]),
        wall_law,
    ));
    // the top wall starts pressed in by 2e-6 of the height
    let squeeze = 2e-6 * (top + 2.0 * r);
    w.walls.push(Wall::new(
        "top",
        D2::v_from(&[0.0, top + r - squeeze]),
        D2::v_from(&[0.0, -1.0]),
        wall_law,
    ));
    w.model.damping = lithos::Damping {
        alpha_t: 0.3,
        alpha_r: 0.3,
    };
    w.initialize(lithos::TimeStepChoice::Factor(0.8)).unwrap();
    for _ in 0..20_000 {
        w.step().unwrap();
    }
    let m = particle_moments(&w);
    let c = D2::v_from(&[nx as f64 * r, 0.5 * top]);
    let s = rve_stress(&w, &m, c, 8.0 * r, None);
    let e = rve_strain_2d(&w, c, 8.0 * r).unwrap();
    // an RVE centred on a free side, cut by the body (the particles' bounding box) reads the
    // side's axial stress; uncut, it averages over empty space as well and reads about half
    let (mut lo, mut hi) = (vec![f64::INFINITY; 2], vec![f64::NEG_INFINITY; 2]);
    for (x, rp) in w.particles.x.iter().zip(&w.particles.radius) {
        for k in 0..2 {
            lo[k] = lo[k].min(x[k] - rp);
            hi[k] = hi[k].max(x[k] + rp);
        }
    }
    let body = lithos::specimen::metrics::Region::Box { lo, hi: hi.clone() };
    let edge = D2::v_from(&[hi[0], 0.5 * top]);
    let cut = rve_stress(&w, &m, edge, 8.0 * r, Some(&body))[1][1];
    let uncut = rve_stress(&w, &m, edge, 8.0 * r, None)[1][1];
    println!(
        "free side: cut RVE syy {cut:.4e}, uncut {uncut:.4e}, interior {:.4e}",
        s[1][1]
    );
    // Measured 0.83 and 0.42. The rest of the deficit is the surface layer: the box through
    // the outermost discs' edges holds half-empty rows (alternate rows stand out by r), an
    // uncertainty of the body's boundary of about r, O(r / R) of the cut RVE.
    assert!(
        (cut / s[1][1] - 1.0).abs() < 0.2,
        "cut {cut} vs {}",
        s[1][1]
    );
    assert!(uncut / s[1][1] < 0.6, "uncut {uncut} vs {}", s[1][1]);
    let (e_exact, nu_exact) = hexagonal_lattice_constants(kn, kt);
    let e_meas = s[1][1] / e[1][1];
    let nu_meas = -e[0][0] / e[1][1];
    println!("uniaxial lattice, {name} bonds: E {e_meas:.4e} vs {e_exact:.4e} Pa, nu {nu_meas:.4} vs {nu_exact:.4}, sigma_xx/sigma_yy {:.1e}", s[0][0] / s[1][1]);
    assert!(
        (e_meas / e_exact - 1.0).abs() < 0.02,
        "E {e_meas} vs {e_exact}"
    );
    assert!(
        (nu_meas - nu_exact).abs() < 0.02 * nu_exact.max(0.1),
        "nu {nu_meas} vs {nu_exact}"
    );
}

/// The affine (Voigt) bound of a periodic hexagonal lattice is its exact modulus (the affine
/// field is its equilibrium): 2 sqrt(3) kn (kn + kt)/(3 kn + kt) along both axes, Z_bond = 6.
#[test]
fn voigt_bound_of_the_periodic_hexagonal_lattice_is_its_modulus() {
    let (r, kn, kt) = (1e-3, 1e10, 0.3e10);
    let (nx, ny) = (12, 12);
    let dy = r * 3f64.sqrt();
    let domain = lithos::dem::grid::Domain {
        periodic: [true, true, false],
        lo: [-r, -0.5 * dy, 0.0],
        hi: [2.0 * r * nx as f64 - r, dy * ny as f64 - 0.5 * dy, 0.0],
    };
    let w = hex_in(nx, ny, r, bond_law(kn, kt, 1e30, 1e30), domain);
    let area = (2.0 * r * nx as f64) * (dy * ny as f64);
    let (e, _) = hexagonal_lattice_constants(kn, kt);
    for axis in 0..2 {
        let (ev, z) = lithos::averaging::voigt_modulus(&w, area, axis);
        assert!((ev / e - 1.0).abs() < 1e-12, "axis {axis}: {ev} vs {e}");
        assert!((z - 6.0).abs() < 1e-12, "Z_bond {z}");
    }
}

/// The window strain (least-squares affine fit, the 2D and 3D internal strain of the lab
/// tests) is exact for an affine displacement field and zero for a small rigid rotation.
#[test]
fn window_strain_is_exact_for_affine_fields() {
    use lithos::D3;
    let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
    let mut w = World::<D3>::new(contact_law(1e7, 1e6, 0.5));
    for _ in 0..200 {
        let x = [
            rng.random_range(0.0..0.01),
            rng.random_range(0.0..0.01),
            rng.random_range(0.0..0.02),
        ];
        w.particles.push(D3::v_from(&x), 4e-4, 2600.0, false);
    }
    // strains of 1e-3: x - x_ref keeps 13 digits of them at these positions
    let g = [[1e-3, 2e-4, -3e-4], [4e-4, -5e-4, 1e-4], [0.0, 6e-4, -2e-3]];
    let centre = D3::v_from(&[0.005, 0.005, 0.01]);
    let apply = |w: &mut World<D3>, h: [[f64; 3]; 3]| {
        for k in 0..w.particles.len() {
            let x = w.particles.x_ref[k].to3();
            let u: Vec<f64> = (0..3)
                .map(|i| 3e-9 + (0..3).map(|j| h[i][j] * (x[j] - 0.004)).sum::<f64>())
                .collect();
            w.particles.x[k] = w.particles.x_ref[k] + D3::v_from(&u);
        }
    };
    apply(&mut w, g);
    let e = lithos::averaging::window_strain(&w, centre, 0.004).unwrap();
    for i in 0..3 {
        for j in 0..3 {
            let want = 0.5 * (g[i][j] + g[j][i]);
            assert!(
                (e[i][j] - want).abs() < 1e-12 * 2e-3,
                "eps_{i}{j} {} vs {want}",
                e[i][j]
            );
        }
    }
    // a rigid rotation (skew gradient): no strain
    let r = [[0.0, 1e-3, -2e-3], [-1e-3, 0.0, 3e-3], [2e-3, -3e-3, 0.0]];
    apply(&mut w, r);
    let e = lithos::averaging::window_strain(&w, centre, 0.004).unwrap();
    let worst = e.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(worst < 1e-12 * 3e-3, "rotation gives {worst}");
}

/// In a coupling's overlap zone every pair carries a weight `1 - alpha` of the virtual work;
/// the averaged stress is the particles' material stress, compared there with the elements'
/// full stress: the moments of the strained lattice with weights 0.3 on every pair equal
/// those without weights, bit for bit (and still C : eps on the lattice's cell).
#[test]
fn coupling_weights_do_not_scale_the_averaged_stress() {
    let r = 1e-3;
    let (mut w, m, want) = strained_lattice(12, 12);
    w.pairs.weight = vec![0.3; w.pairs.len()];
    let weighted = particle_moments(&w);
    assert_eq!(weighted, m);
    let k = interior_disc(&w, r);
    let area = 3f64.sqrt() / 2.0 * (2.0 * r) * (2.0 * r);
    assert!((weighted[k][1][1] / area - want[1][1]).abs() < 1e-5 * want[0][0].abs());
}
