//! What the calibration writes: the curves (CSV, PNG), runs.csv, the report (Markdown, JSON)
//! and the calibrated cases, ready to run.

use super::*;

/// Where the targets stand after a stage: the lever found, or why not.
#[derive(Clone, Debug, serde::Serialize)]
pub(super) struct LeverReport {
    lever: &'static str,
    property: &'static str,
    /// "value", "not_identifiable", "out_of_reach" or "held".
    result: &'static str,
    value: f64,
    band: [f64; 2],
    reach: [f64; 2],
}

impl Calibration<'_> {
    /// `calibrated_ucs.toml` and `calibrated_brazilian.toml`: the tests of the parameters
    /// found, on the specimens of `seed`, at the default speed, ready to run.
    pub(super) fn write_cases(&self, micro: &Micro, seed: u64) -> Result<(), RunError> {
        for t in self.tests() {
            let Some((path, density)) = self.specimen(t, seed) else {
                continue;
            };
            // a specimen written here is named relative to the case, the user's own as given
            let spec = path
                .strip_prefix(&self.out)
                .map(|p| p.to_string_lossy().into_owned())
                .unwrap_or_else(|_| path.to_string_lossy().into_owned());
            let p = Point {
                name: format!("calibrated {}", t.job()),
                test: t,
                micro: *micro,
                seed,
                loading: Loading::Full,
            };
            let text = self.case_text(&p, &spec, density, true);
            crate::io::atomic_write(
                &self.out.join(format!("calibrated_{}.toml", t.job())),
                text.as_bytes(),
            )?;
        }
        Ok(())
    }

    /// The curves (CSV and PNG), runs.csv, and the report (Markdown and JSON).
    pub(super) fn write_report(
        &self,
        s: &Value,
        levers: &[LeverReport],
        curves: &[(String, &'static str, &'static str, Sweep)],
    ) -> Result<(), RunError> {
        use crate::io::plot::{line_plot, Curve};
        for (name, lever, property, sweep) in curves {
            let mut csv = format!("{lever},mean,sd,fit,seeds\n");
            let fit = sweep.fit().ok();
            for (x, sp) in sweep.x.iter().zip(sweep.spreads()) {
                csv.push_str(&format!(
                    "{x:.9e},{:.9e},{:.9e},{:.9e},{}\n",
                    sp.mean,
                    sp.sd,
                    fit.as_ref().map_or(f64::NAN, |f| f.eval(*x)),
                    sweep.per_seed[0].len()
                ));
            }
            crate::io::atomic_write(&self.out.join(format!("curve_{name}.csv")), csv.as_bytes())?;
            let spreads = sweep.spreads();
            let band = |k: f64| -> Vec<(f64, f64)> {
                sweep
                    .x
                    .iter()
                    .zip(&spreads)
                    .map(|(x, s)| (*x, s.mean + k * s.sd))
                    .collect()
            };
            let mut cs = vec![
                Curve {
                    label: "mean over the seeds",
                    points: band(0.0),
                },
                Curve {
                    label: "mean + sd",
                    points: band(1.0),
                },
                Curve {
                    label: "mean - sd",
                    points: band(-1.0),
                },
            ];
            if let Some(f) = &fit {
                let (x0, x1) = (sweep.x[0], sweep.x[sweep.x.len() - 1]);
                cs.push(Curve {
                    label: "monotone fit",
                    points: (0..=100)
                        .map(|i| {
                            let x = x0 + (x1 - x0) * i as f64 / 100.0;
                            (x, f.eval(x))
                        })
                        .collect(),
                });
            }
            if let Err(e) = line_plot(
                &self.out.join(format!("curve_{name}.png")),
                &format!("{property} against {lever}"),
                lever,
                property,
                &cs,
            ) {
                self.cf.note(format!("curve_{name}.png not drawn: {e}"));
            }
        }
        // (a cemented bond's shape after the measurements: the radius multiplier, a flat
        // joint's elements and unbonded fraction as each run had them)
        let cemented = self.base.cemented.as_ref();
        let mut csv = String::from("run,kn,ks_kn,rn,rs_rn,bond_gap,seed,youngs_modulus_pa,poisson_ratio_in_plane,peak_stress_pa,tensile_strength_pa");
        csv.push_str(if cemented.is_some() {
            ",radius_multiplier,elements,unbonded_fraction\n"
        } else {
            "\n"
        });
        for (name, m, seed, r) in self.runs.lock().unwrap_or_else(|e| e.into_inner()).iter() {
            csv.push_str(&format!(
                "{name},{:.9e},{:.6},{:.9e},{:.6},{:.6},{seed},{:.9e},{:.6},{:.9e},{:.9e}",
                m.kn, m.ks_kn, m.rn, m.rs_rn, m.gap, r.e, r.nu2, r.ucs, r.sigma_t
            ));
            if let Some(c) = cemented {
                let held = |k: &str| {
                    c.held
                        .iter()
                        .find(|h| h.0 == k)
                        .map_or(String::new(), |h| format!("{}", c.value(k, h.1, m)))
                };
                csv.push_str(&format!(
                    ",{},{},{}",
                    m.lambda,
                    held("elements"),
                    held("unbonded_fraction")
                ));
            }
            csv.push('\n');
        }
        crate::io::atomic_write(&self.out.join("runs.csv"), csv.as_bytes())?;
        // each fit's largest residual at its points against the smallest seed spread there
        let fits: Vec<Value> = curves
            .iter()
            .map(|(name, lever, property, sweep)| {
                let residual = sweep
                    .fit()
                    .map_or(0.0, |f| f.residual.iter().fold(0.0f64, |a, r| a.max(*r)));
                let spread = sweep
                    .spreads()
                    .iter()
                    .fold(f64::INFINITY, |a, s| a.min(s.sd));
                json!({
                    "curve": name, "lever": lever, "property": property,
                    "max_residual": residual, "min_seed_spread": spread,
                    "residual_below_spread": residual <= spread,
                })
            })
            .collect();
        let report = json!({ "summary": s, "levers": levers, "fits": fits });
        crate::io::atomic_write(
            &self.out.join("calibration_report.json"),
            serde_json::to_string_pretty(&report)
                .unwrap_or_default()
                .as_bytes(),
        )?;
        crate::io::atomic_write(
            &self.out.join("calibration_report.md"),
            markdown(s, levers).as_bytes(),
        )?;
        Ok(())
    }
}

pub(super) fn lever_report(
    lever: &'static str,
    property: &'static str,
    ans: &Answer,
    sweep: &Sweep,
) -> LeverReport {
    let (lo, hi) = sweep.reach();
    let (result, value, band) = match *ans {
        Answer::Value { x, lo, hi } => ("value", x, [lo, hi]),
        Answer::NotIdentifiable { lo, hi } => ("not_identifiable", f64::NAN, [lo, hi]),
        Answer::OutOfReach { .. } => ("out_of_reach", f64::NAN, [f64::NAN, f64::NAN]),
    };
    LeverReport {
        lever,
        property,
        result,
        value: if value.is_finite() { value } else { 0.0 },
        band: band.map(|v| if v.is_finite() { v } else { 0.0 }),
        reach: [lo, hi],
    }
}

/// The report for a reader: the parameters, target against achieved, the levers' answers.
pub(super) fn markdown(s: &Value, levers: &[LeverReport]) -> String {
    let f = |v: &Value| v.as_f64().map_or("-".into(), |x| format!("{x:.4e}"));
    let mut t = format!(
        "# Calibration: {}\n\nstatus: {}\n\n## Parameters found\n\n| parameter | value |\n|---|---|\n",
        s["title"].as_str().unwrap_or(""),
        s["status"].as_str().unwrap_or("")
    );
    for (k, what) in [
        ("kn_pa", "k_n"),
        ("ks_pa", "k_s"),
        ("ks_kn", "k_s / k_n"),
        ("rn_n_per_m", "R_n"),
        ("rs_n_per_m", "R_s"),
        ("rs_rn", "R_s / R_n"),
        ("mu", "friction"),
        ("bond_gap", "bonding gap (of r_i + r_j)"),
        ("cement_modulus_pa", "cemented bond: E_c (Pa)"),
        (
            "cement_shear_ratio",
            "cemented bond: k_s / k_n of the cement",
        ),
        ("tensile_strength_pa", "cemented bond: sigma_c (Pa)"),
        (
            "radius_multiplier",
            "cemented bond: radius multiplier lambda",
        ),
        ("elements", "flat joint: elements"),
        (
            "joint_friction",
            "flat joint: mu of unbonded elements (held)",
        ),
        ("unbonded_fraction", "flat joint: unbonded fraction"),
        ("installation_gap", "flat joint: installation gap, m (held)"),
        ("cohesion_pa", "cemented bond: c (Pa)"),
    ] {
        if s.get(k).is_some_and(|v| !v.is_null()) {
            t.push_str(&format!("| {what} | {} |\n", f(&s[k])));
        }
    }
    t.push_str(&format!(
        "\n## Target and achieved (verification seeds: mean +- sd)\n\nnu reading: {}; matched: {}\n\n| property | target | achieved | sd | deviation |\n|---|---|---|---|---|\n",
        s["poisson_reading"].as_str().unwrap_or(""),
        s["priority"]
    ));
    for k in [
        "youngs_modulus_pa",
        "poisson_ratio",
        "poisson_ratio_in_plane",
        "youngs_modulus_plane_strain_pa",
        "peak_stress_pa",
        "tensile_strength_pa",
    ] {
        if s["achieved"].get(k).is_none() && s["target"].get(k).is_none() {
            continue;
        }
        t.push_str(&format!(
            "| {k} | {} | {} | {} | {} |\n",
            f(&s["target"][k]),
            f(&s["achieved"][k]),
            f(&s["achieved_spread"][k]),
            f(&s["deviation"][k])
        ));
    }
    t.push_str(&format!(
        "\n## Reach on this packing\n\n- nu ({} reading): {} to {}\n- Phi_E = E / k_n at the lever found: {} +- {}\n- sigma_t / UCS: {} (target {})\n\n## Levers\n\n| lever | from | result | value | band (seed spread) | property's reach |\n|---|---|---|---|---|---|\n",
        s["poisson_reading"].as_str().unwrap_or(""),
        f(&s["nu_reach"][0]),
        f(&s["nu_reach"][1]),
        f(&s["phi_e"]),
        f(&s["phi_e_spread"]),
        s["tensile_to_ucs_reach"],
        f(&s["tensile_to_ucs_target"]),
    ));
    for l in levers {
        let text = match l.result {
            "not_identifiable" => format!(
                "not identifiable to better than [{:.4}, {:.4}]",
                l.band[0], l.band[1]
            ),
            r => r.to_string(),
        };
        t.push_str(&format!(
            "| {} | {} | {text} | {:.5e} | [{:.5e}, {:.5e}] | [{:.4e}, {:.4e}] |\n",
            l.lever, l.property, l.value, l.band[0], l.band[1], l.reach[0], l.reach[1]
        ));
    }
    if let Some(passes) = s["refinement"].as_array().filter(|p| !p.is_empty()) {
        t.push_str(
            "\n## Refinement (the full tests on the sweep seeds, mean, before each pass moved the levers)\n\n| pass | k_n | k_s / k_n | R_n | R_s / R_n | E | nu | UCS | sigma_t |\n|---|---|---|---|---|---|---|---|---|\n",
        );
        for p in passes {
            let m = &p["measured"];
            t.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                p["pass"],
                f(&p["kn_pa"]),
                f(&p["ks_kn"]),
                f(&p["rn"]),
                f(&p["rs_rn"]),
                f(&m["youngs_modulus_pa"]),
                f(&m["poisson_ratio"]),
                f(&m["peak_stress_pa"]),
                f(&m["tensile_strength_pa"])
            ));
        }
    }
    t.push_str(&format!(
        "\n## Wall time\n\n{}\n\nThe curves: curve_*.csv and curve_*.png; every run: runs.csv and runs/.\n",
        s["stage_wall_time_s"]
    ));
    t
}
