//! A test's report: the curve (lab_curve.csv and its plot), the specimen's pictures, the
//! crack rose and summary.json's figures.

use super::analysis::analyse;
use super::presets::Setup;
use super::{LabLoop, LabTest, Row};
use crate::averaging::{particle_moments, rve_stress_near};
use crate::io::case::CaseFile;
use crate::io::plot::{line_plot, rose_plot, specimen_image, Curve};
use crate::math::{Dim, Vector};
use crate::run::cracks::{crack_fabric, rose_csv, splitting_pattern, ROSE_BIN_DEG};
use crate::run::RunError;
use crate::specimen::metrics::Region;
use crate::world::World;
use serde_json::{json, Value};

/// How the loading ended, and what it cost.
pub(super) struct Ending {
    pub(super) status: &'static str,
    pub(super) message: String,
    pub(super) bonds_initial: usize,
    pub(super) rve_radius: f64,
    pub(super) wall_time_s: f64,
    pub(super) loop_time_s: f64,
}

/// summary.json's figures of a finished test (and crack_rose.csv / .png where bonds broke).
pub(super) fn summary<D: Dim>(
    cf: &CaseFile,
    dir: &std::path::Path,
    test: LabTest,
    world: &World<D>,
    setup: &Setup,
    lab: &LabLoop,
    end: &Ending,
) -> Result<Value, RunError> {
    let d = D::D;
    let ax = d - 1;
    let Setup {
        ref ts,
        mass_scaling,
        lo,
        hi,
        h0,
        w0,
        centre,
        v,
        ramp,
        confining,
        isotropic,
        ..
    } = *setup;
    let (rows, peak, peak_row) = (&lab.rows, lab.peak, lab.peak_row);
    let (e_voigt, z_bond, t_load) = (lab.e_voigt, lab.z_bond, lab.t_load);
    let rve_radius = end.rve_radius;
    let fit = analyse(rows, peak_row);
    let mut s = json!({
        "title": cf.case.title.clone().unwrap_or_default(),
        "job": test.name(),
        "status": end.status,
        "message": end.message,
        "dimension": d,
        "particles": world.particles.len(),
        "steps": world.steps,
        "simulated_time_s": world.time,
        "time_step_s": world.dt,
        "critical_time_step_s": world.critical_time_step_min,
        "bonds_initial": end.bonds_initial,
        "bonds_broken": world.breaks.len(),
        "specimen_height_m": h0,
        "specimen_width_m": w0,
        "platen_velocity_m_per_s": v,
        "platen_velocity_default": ts.platen_velocity.is_none(),
        "ramp_time_s": ramp,
        "strain_rate_per_s": v / h0,
        "mass_scaling": mass_scaling,
        "rve_radius_m": rve_radius,
        "peak_stress_pa": peak.stress,
        "strain_at_peak": peak.strain,
        "peak_force": peak.force,
        "youngs_modulus_pa": fit.e_tangent,
        "youngs_modulus_secant_pa": fit.e_secant,
        "youngs_modulus_internal_pa": fit.e_internal,
        "poisson_ratio": fit.nu,
        "rve_to_platen_stress_deviation": fit.rve_deviation,
        "kinetic_to_elastic_max": fit.kinetic_ratio,
        "kinetic_to_elastic_loading": fit.kinetic_loading,
        // the identity holds with the platens as the only external contacts
        "virial_deviation_at_half_peak": if confining.is_none() { json!(fit.virial_deviation) } else { Value::Null },
        "energy_balance_error": world.energy.balance_error(),
        "wall_time_s": end.wall_time_s,
        "loop_time_s": end.loop_time_s,
        "particle_steps_per_s": world.particles.len() as f64 * world.steps as f64 / end.loop_time_s.max(1e-9),
        "threads": rayon::current_num_threads(),
        "neighbour_rebuilds": world.timers.rebuilds,
        "stage_time_s": crate::run::stage_times_json(&world.timers),
    });
    s["rve_paper_to_platen_stress_deviation"] = json!(fit.rve_paper_deviation);
    s["energy_balance_residual_j"] = json!(world.energy.residual());
    s["energy_j"] = crate::run::energy_json(&world.energy.level);
    s["youngs_modulus_voigt_pa"] = json!(e_voigt);
    s["z_bond"] = json!(z_bond);
    s["bond_model"] = json!(world.bond_model());
    if let Some(c) = confining {
        s["confining_stress_pa"] = json!(c);
        s["confinement"] = json!(if isotropic { "isotropic" } else { "ramped" });
        s["isotropic_stage_s"] = json!(t_load);
        // the side walls' mean stress from the end of the platens' ramp to the peak, against
        // the target (no row: a test stopped before its loading)
        let held: Vec<f64> = rows
            .iter()
            .take(peak_row + 1)
            .filter(|r| r.time - t_load > ramp)
            .map(|r| r.lateral_stress)
            .collect();
        s["confining_stress_held_pa"] = json!(held.iter().sum::<f64>() / held.len().max(1) as f64);
        let lateral = rows.get(peak_row).map_or(0.0, |r| r.lateral_stress);
        s["peak_deviatoric_stress_pa"] = json!(peak.stress - lateral);
    }
    if test == LabTest::Brazilian {
        let p = peak.force;
        let (diameter, length) = if d == 2 {
            (w0, 1.0)
        } else {
            (w0, hi[1] - lo[1])
        };
        s[if d == 2 {
            "peak_force_n_per_m"
        } else {
            "peak_force_n"
        }] = json!(p);
        s["tensile_strength_pa"] = json!(2.0 * p / (std::f64::consts::PI * diameter * length));
        s["contact_width_at_peak_m"] = json!(peak.contact_width);
        // a disc under diametral load has no uniaxial stress or strain: these would mean
        // nothing (the platen force over the width, moduli from its slope)
        if let Some(m) = s.as_object_mut() {
            for k in [
                "peak_stress_pa",
                "youngs_modulus_pa",
                "youngs_modulus_secant_pa",
                "youngs_modulus_internal_pa",
                "poisson_ratio",
                "rve_to_platen_stress_deviation",
                "rve_paper_to_platen_stress_deviation",
            ] {
                m.remove(k);
            }
        }
    }
    // the failure, from the broken bonds (run/cracks.rs)
    let cracks = crack_fabric(&world.breaks, ax);
    s["breaks_tension"] = json!(cracks.tension);
    s["breaks_shear"] = json!(cracks.shear);
    s["tension_to_shear_break_ratio"] = if cracks.shear > 0 {
        json!(cracks.tension as f64 / cracks.shear as f64)
    } else {
        Value::Null
    };
    s["crack_angle_to_axis_deg"] = json!(cracks.dominant_angle_deg);
    s["crack_fabric_anisotropy"] = json!(cracks.anisotropy);
    if !world.breaks.is_empty() {
        crate::io::atomic_write(&dir.join("crack_rose.csv"), rose_csv(&cracks).as_bytes())?;
        let counts: Vec<f64> = cracks.rose.iter().map(|c| (c[0] + c[1]) as f64).collect();
        let what = if d == 2 {
            "crack directions"
        } else {
            "crack-plane inclinations"
        };
        let title = format!(
            "{what} ({} tension, {} shear); dominant {:.0} deg from the axis",
            cracks.tension, cracks.shear, cracks.dominant_angle_deg
        );
        if let Err(e) = rose_plot(
            &dir.join("crack_rose.png"),
            &title,
            &counts,
            ROSE_BIN_DEG,
            d == 3,
        ) {
            cf.note(format!("crack_rose.png not written: {e}"));
        }
    }
    if test == LabTest::Brazilian {
        // the breaks up to the point after the peak where the force is down to 0.8 of it
        let post = rows
            .iter()
            .skip(peak_row)
            .find(|r| r.force < 0.8 * peak.force)
            .map(|r| r.time);
        let pattern =
            splitting_pattern(&world.breaks, centre, ax, w0, post.unwrap_or(f64::INFINITY));
        s["post_peak_time_s"] = json!(post);
        s["first_breaks_in_central_third_fraction"] = json!(pattern.first_in_central_third);
        s["breaks_near_loaded_diameter_fraction"] = json!(pattern.near_diameter);
        s["breaks_mean_offset_from_diameter"] = json!(pattern.mean_offset);
        s["breaks_mean_offset_uniform"] = json!(crate::run::cracks::MEAN_OFFSET_UNIFORM);
        s["breaks_to_post_peak"] = json!(pattern.breaks);
    }
    Ok(s)
}

/// Particles coloured by the averaged axial stress (eq. 51 at each particle), broken bonds
/// as marks where they broke (2D; a 3D specimen is drawn in its x-z projection).
pub(super) fn image<D: Dim>(
    cf: &CaseFile,
    w: &World<D>,
    path: &std::path::Path,
    rve_radius: f64,
    body: &Region,
    when: &str,
) -> Result<(), RunError> {
    let d = D::D;
    let ax = d - 1;
    let moments = particle_moments(w);
    let cells = crate::averaging::RveCells::of(w);
    let p = &w.particles;
    // MPa, compression positive
    let values: Vec<f64> = (0..p.len())
        .map(|k| {
            let s = rve_stress_near(w, &moments, cells.as_ref(), p.x[k], rve_radius, Some(body));
            -1e-6 * s[ax][ax]
        })
        .collect();
    let centres: Vec<[f64; 2]> =
        p.x.iter()
            .map(|x| {
                let x = x.to3();
                [x[0], x[ax]]
            })
            .collect();
    let breaks: Vec<[f64; 2]> = w
        .breaks
        .iter()
        .map(|b| {
            let x = b.position.to3();
            [x[0], x[ax]]
        })
        .collect();
    let title = format!(
        "{}: axial stress (compression +) {when}, t = {:.3} ms; x = broken bond",
        case_title(cf),
        1e3 * w.time
    );
    if let Err(e) = specimen_image(path, &title, &centres, &p.radius, &values, "MPa", &breaks) {
        cf.note(format!("{} not written: {e}", path.display()));
    }
    Ok(())
}

pub(super) fn write_curve(dir: &std::path::Path, rows: &[Row]) -> std::io::Result<()> {
    let mut s = String::from(
        "time_s,strain,stress_pa,force,stress_rve_centre_pa,strain_internal_axial,strain_internal_lateral,lateral_stress_pa,kinetic_j,elastic_j\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}\n",
            r.time,
            r.strain,
            r.stress,
            r.force,
            r.stress_rve,
            r.strain_internal_axial,
            r.strain_internal_lateral,
            r.lateral_stress,
            r.kinetic,
            r.elastic
        ));
    }
    crate::io::atomic_write(&dir.join("lab_curve.csv"), s.as_bytes())
}

/// The case's title for pictures (its file name when it has none).
pub(super) fn case_title(cf: &CaseFile) -> String {
    cf.case.title.clone().unwrap_or_else(|| {
        std::path::Path::new(&cf.path)
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    })
}

pub(super) fn plot_curves(
    cf: &CaseFile,
    dir: &std::path::Path,
    test: LabTest,
    rows: &[Row],
    h0: f64,
    dims: usize,
) {
    let pts = |f: &dyn Fn(&Row) -> (f64, f64)| rows.iter().map(f).collect::<Vec<_>>();
    let title = case_title(cf);
    let result = if test == LabTest::Brazilian {
        // the platens' closing, mm, from the strain of the first gap `h0`
        let force_unit = if dims == 2 { "kN/m" } else { "kN" };
        line_plot(
            &dir.join("force_displacement.png"),
            &format!("{title}: force-displacement"),
            "platen displacement (mm)",
            &format!("platen force ({force_unit})"),
            &[Curve {
                label: "platen force",
                points: pts(&|r| (1e3 * r.strain * h0, 1e-3 * r.force)),
            }],
        )
    } else {
        line_plot(
            &dir.join("stress_strain.png"),
            &format!("{title}: stress-strain"),
            "axial strain (%)",
            "axial stress (MPa)",
            &[
                Curve {
                    label: "platens (force / current width)",
                    points: pts(&|r| (100.0 * r.strain, 1e-6 * r.stress)),
                },
                Curve {
                    label: "centre RVE, eq. (51)",
                    points: pts(&|r| (100.0 * r.strain, 1e-6 * r.stress_rve)),
                },
            ],
        )
    };
    if let Err(e) = result {
        cf.note(format!("curve plot not written: {e}"));
    }
}
