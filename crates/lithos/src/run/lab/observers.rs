//! What a test measures: the platens' force and gap, the walls' stresses, the recorded
//! rows (platen and RVE stresses, internal strains, energies) and the peak.

use super::{presets::extent, LabTest, Row};
use crate::averaging::{particle_moments, rve_strain_2d, rve_stress_near, RveCells};
use crate::math::{Dim, Vector};
use crate::specimen::metrics::Region;
use crate::world::World;

/// The strongest state of the run, looked for at every step (the rows are sparser).
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub(super) struct Peak {
    pub(super) stress: f64,
    pub(super) strain: f64,
    pub(super) force: f64,
    /// Lateral extent of the particles on the top platen (the Brazilian contact width).
    pub(super) contact_width: f64,
}

/// Mean force of the two platens on the specimen, compression positive.
pub(super) fn axial_force<D: Dim>(w: &World<D>) -> f64 {
    0.5 * (w.walls[0].force_on_particles.dot(w.walls[0].normal)
        + w.walls[1].force_on_particles.dot(w.walls[1].normal))
}

/// Distance between the platens (walls 0 and 1).
pub(super) fn platen_gap<D: Dim>(w: &World<D>) -> f64 {
    (w.walls[1].point - w.walls[0].point).dot(w.walls[0].normal)
}

/// Spacing of the side walls `k`, `k + 1` (their normals face each other).
pub(super) fn wall_spacing<D: Dim>(w: &World<D>, k: usize) -> f64 {
    (w.walls[k + 1].point - w.walls[k].point).dot(w.walls[k].normal)
}

/// The face a side wall `k` (2, 3, and in 3D 4, 5) confines: the platen gap (2D, per unit
/// thickness), times the spacing of the other pair of side walls (3D).
pub(super) fn side_face<D: Dim>(w: &World<D>, k: usize) -> f64 {
    let gap = platen_gap(w);
    match (D::D, k) {
        (2, _) => gap,
        (_, 2 | 3) => gap * wall_spacing(w, 4),
        _ => gap * wall_spacing(w, 2),
    }
}

/// The face a wall `k` loads: the platens' (0, 1) the specimen's cross-section between the
/// side walls, the side walls' their own (`side_face`).
pub(super) fn face_area<D: Dim>(w: &World<D>, k: usize) -> f64 {
    match (D::D, k) {
        (2, 0 | 1) => wall_spacing(w, 2),
        (_, 0 | 1) => wall_spacing(w, 2) * wall_spacing(w, 4),
        _ => side_face(w, k),
    }
}

/// The stress wall `k` exerts on the specimen, compression positive.
pub(super) fn face_stress<D: Dim>(w: &World<D>, k: usize) -> f64 {
    w.walls[k].force_on_particles.dot(w.walls[k].normal) / face_area(w, k)
}

/// The side walls' mean stress on the specimen (0 without side walls).
pub(super) fn side_stress<D: Dim>(w: &World<D>) -> f64 {
    let sides = 2..w.walls.len();
    let n = sides.len();
    if n == 0 {
        return 0.0;
    }
    sides.map(|k| face_stress(w, k)).sum::<f64>() / n as f64
}

#[allow(clippy::too_many_arguments)]
pub(super) fn record<D: Dim>(
    w: &World<D>,
    test: LabTest,
    h0: f64,
    gap0: f64,
    centre: D::V,
    rve_radius: f64,
    window: f64,
    body: &Region,
) -> Row {
    let d = D::D;
    let ax = d - 1;
    let gap = platen_gap(w);
    let f_axial = axial_force(w);
    let (lo, hi) = extent(w);
    let width = hi[0] - lo[0];
    let area = match (d, test) {
        (2, _) => width,
        // the box between the side walls
        (_, LabTest::Triaxial) => wall_spacing(w, 2) * wall_spacing(w, 4),
        _ => std::f64::consts::PI * 0.25 * width * width,
    };
    let moments = particle_moments(w);
    let cells = RveCells::of(w);
    let rve = rve_stress_near(w, &moments, cells.as_ref(), centre, rve_radius, Some(body));
    let rve_paper = rve_stress_near(
        w,
        &moments,
        cells.as_ref(),
        centre,
        2.5 * w.particles.max_radius(),
        Some(body),
    );
    let virial: f64 = moments.iter().map(|m| m[ax][ax]).sum();
    let virial_deviation = ((virial + f_axial * gap) / (f_axial * gap)).abs();
    let (mut ea, mut el) = (0.0, 0.0);
    if d == 2 {
        if let Some(e) = rve_strain_2d(w, centre, window) {
            ea = -e[1][1];
            el = e[0][0];
        }
    } else if let Some(e) = crate::averaging::window_strain(w, centre, window) {
        // 3D: the least-squares affine fit over the central sphere; lateral = mean of x, y
        ea = -e[2][2];
        el = 0.5 * (e[0][0] + e[1][1]);
    }
    let lateral_stress = side_stress(w);
    let e = &w.energy.level;
    Row {
        time: w.time,
        strain: (gap0 - gap) / h0,
        stress: f_axial / area,
        force: f_axial,
        // compression positive; the RVE stress is the continuum stress (eq. 51)
        stress_rve: -rve[ax][ax],
        stress_rve_paper: -rve_paper[ax][ax],
        strain_internal_axial: ea,
        strain_internal_lateral: el,
        lateral_stress,
        area,
        kinetic: e.kinetic(),
        elastic: e.elastic(),
        virial_deviation,
    }
}

/// The lateral extent of the particles touching wall `k` (the contact width of a disc).
/// Collective in a split run (each rank's contacts are its own particles').
pub(super) fn platen_contact_width<D: Dim>(w: &World<D>, k: usize) -> f64 {
    let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in w.walls[k].contacts_in_overlap(&w.particles) {
        let x = w.particles.x[c].to3()[0];
        a = a.min(x);
        b = b.max(x);
    }
    let (a, b) = (-w.max_over_ranks(-a), w.max_over_ranks(b));
    if b >= a {
        b - a
    } else {
        0.0
    }
}
