//! The calibration job (`job = "calibrate"`, docs/theory.md "Calibration"): a reduced
//! calibration that recovers known micro parameters, a target out of reach, bad input.

mod common;
use common::*;

fn specimen() -> String {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    format!("{}/specimens/ucs_10x20_2d.xyzr", root.display())
}

/// The chosen micro parameters: k_s/k_n = 0.35, R_s/R_n = 1, k_n and R_n off every sweep
/// point the calibration below runs.
const KN: f64 = 1.7e10;
const KS_KN: f64 = 0.35;
const RN: f64 = 3.1e4;

/// A UCS test of micro parameters `(k_n, k_s/k_n, R_n)` on a specimen file (gap 0.05): the
/// "rock" to calibrate to.
fn rock(
    name: &str,
    d: u8,
    (kn, ks_kn, rn): (f64, f64, f64),
    friction: f64,
    specimen: &str,
) -> serde_json::Value {
    let text = format!(
        "job = \"ucs\"\ndimension = {d}\n[output]\nsnapshots = 0\nvtu = false\n\
         [contact]\nkn = {kn:e}\nkt = {kt:e}\nfriction = {friction}\n\
         [bonds]\ngap = 0.05\nkn = {kn:e}\nkt = {kt:e}\nstrength_normal = {rn:e}\nstrength_tangential = {rn:e}\n\
         [damping]\nalpha_t = 0.1\nalpha_r = 0.1\n\
         [[particles]]\nkind = \"file\"\npath = \"{specimen}\"\ndensity = 2600.0\n[test]\n",
        kt = ks_kn * kn,
    );
    lab_run(name, &text)
}

/// A calibration case on the same specimen file, one seed, the reference point of the
/// paper's sweeps (k_n = 1.5e10 Pa, R_n = 2.5e4 N/m) and `targets` as TOML lines.
fn calibration_case(targets: &str, verification_seeds: u32) -> String {
    format!(
        "title = \"recovery\"\njob = \"calibrate\"\ndimension = 2\n\
         [calibration]\n{targets}\npoisson_reading = \"in_plane\"\nks_kn = [0.1, 1.0]\n\
         rs_rn = 1.0\nbond_gap = 0.05\npoints = 5\nseeds = 1\nverification_seeds = {verification_seeds}\n\
         [calibration.ucs_specimen]\nfile = \"{}\"\ndensity = 2600.0\n\
         [contact]\nfriction = 0.839\n\
         [bonds]\nkn = 1.5e10\nkt = 0.3e10\nstrength_normal = 2.5e4\nstrength_tangential = 2.5e4\n\
         [damping]\nalpha_t = 0.1\nalpha_r = 0.1\n",
        specimen()
    )
}

/// Macro properties made on one packing from chosen micro parameters, then calibrated back on
/// E, nu and UCS on the same packing: k_n within 2 %, k_s/k_n within 0.03, R_n within 8 %
/// (the bounds). The calibration's own elastic runs stop at a small strain with
/// unbreakable bonds, so E and nu are not read the same way as in the full test that made
/// the targets: what this recovers includes that shortcut's error. The same calibration on
/// one thread gives the same bits.
#[test]
fn a_reduced_calibration_recovers_known_parameters() {
    let r = rock("calibration-rock", 2, (KN, KS_KN, RN), 0.839, &specimen());
    let f = |k: &str| r[k].as_f64().unwrap();
    let (e, nu, ucs) = (
        f("youngs_modulus_pa"),
        f("poisson_ratio"),
        f("peak_stress_pa"),
    );
    let text = calibration_case(
        &format!("youngs_modulus = {e:e}\npoisson_ratio = {nu}\npeak_stress = {ucs:e}"),
        1,
    );
    let out = run_text_with("calibration-recover", &text, &[]);
    let s = summary(&out);
    let g = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("no {k} in {s}"));
    let (kn, ks, rn) = (g("kn_pa"), g("ks_pa"), g("rn_n_per_m"));
    println!(
        "rock E {e:.4e} nu {nu:.4} UCS {ucs:.4e}; found kn {kn:.4e} ({:+.2} %), ks/kn {:.4}, \
         Rn {rn:.4e} ({:+.2} %)",
        100.0 * (kn / KN - 1.0),
        ks / kn,
        100.0 * (rn / RN - 1.0)
    );
    assert!((kn / KN - 1.0).abs() < 0.02, "kn {kn:.4e}");
    assert!((ks / kn - KS_KN).abs() < 0.03, "ks/kn {}", ks / kn);
    assert!((rn / RN - 1.0).abs() < 0.08, "Rn {rn:.4e}");
    assert_eq!(s["status"], "completed");
    assert_eq!(g("rs_n_per_m"), rn, "R_s / R_n held at 1");
    for k in ["mu", "bond_gap"] {
        assert!(s[k].is_number(), "{k}");
    }
    // the verification run (the same packing) against the targets
    let a = |k: &str| s["achieved"][k].as_f64().unwrap();
    assert!((a("youngs_modulus_pa") / e - 1.0).abs() < 0.02);
    assert!((a("peak_stress_pa") / ucs - 1.0).abs() < 0.08);
    assert_eq!(s["target"]["poisson_ratio"].as_f64(), Some(nu));
    // what the user gets: the curves, the report, ready-to-run cases
    for f in [
        "curve_phi_e.csv",
        "curve_nu.png",
        "curve_strength.csv",
        "calibration_report.md",
        "calibration_report.json",
        "runs.csv",
        "calibrated_ucs.toml",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // each fit's residual at its points is within the seeds' spread (one seed: none)
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("calibration_report.json")).unwrap(),
    )
    .unwrap();
    let fits = report["fits"].as_array().unwrap();
    assert!(fits.len() >= 3);
    for f in fits {
        assert_eq!(f["residual_below_spread"], true, "{f}");
    }
    let cal = std::fs::read_to_string(out.join("calibrated_ucs.toml")).unwrap();
    assert!(cal.contains(&format!("kn = {kn:?}")), "{cal}");
    // ready to run: the calibrated case is the verification's test, to the bit
    let again = tmp("calibration-recover-case");
    let o = run_case(&out.join("calibrated_ucs.toml"), &again, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        summary(&again)["peak_stress_pa"],
        summary(&out.join("runs/verify_ucs_seed2"))["peak_stress_pa"]
    );
    // one thread: the same bits
    let one = run_text_with("calibration-recover-1", &text, &["--threads", "1"]);
    assert_eq!(
        std::fs::read(out.join("runs.csv")).unwrap(),
        std::fs::read(one.join("runs.csv")).unwrap()
    );
    assert_eq!(summary(&one)["kn_pa"], s["kn_pa"]);
}

/// The same recovery with parallel bonds (2D): the levers map onto the cement (k_n = E_c
/// lambda, the contacts' too; k_s/k_n its shear ratio; R_n its tensile strength, R_s/R_n its
/// cohesion over it). Targets made with E_c = 1.7e10 Pa, ratio 0.35, sigma_c = 4.3e7 Pa
/// (cohesion equal) are calibrated back from the reference point E_c = 1.5e10 Pa, sigma_c =
/// 3.5e7 Pa: E_c within 2 %, the ratio within 0.03, sigma_c within 8 %. And with flat joints
/// (each element's strengths; four elements and their friction held), refined once: the
/// verification's full test then lands on E, nu and UCS.
#[test]
fn a_reduced_calibration_recovers_known_parallel_bond_parameters() {
    cemented_recovery("parallel", "", 0);
}

#[test]
fn a_reduced_calibration_recovers_known_flat_joint_parameters() {
    cemented_recovery("flat_joint", "elements = 4\njoint_friction = 0.8\n", 1);
}

fn cemented_recovery(model: &str, held: &str, refine: u32) {
    let (e_c, ratio, sigma_c) = (1.7e10, 0.35, 4.3e7);
    let text = format!(
        "job = \"ucs\"\ndimension = 2\n[output]\nsnapshots = 0\nvtu = false\n\
         [contact]\nkn = {e_c:e}\nkt = {kt:e}\nfriction = 0.839\n\
         [bonds]\nmodel = \"{model}\"\ngap = 0.05\ncement_modulus = {e_c:e}\ncement_shear_ratio = {ratio}\n\
         tensile_strength = {sigma_c:e}\ncohesion = {sigma_c:e}\n{held}\
         [damping]\nalpha_t = 0.1\nalpha_r = 0.1\n\
         [[particles]]\nkind = \"file\"\npath = \"{}\"\ndensity = 2600.0\n[test]\n",
        specimen(),
        kt = ratio * e_c,
    );
    let r = lab_run(&format!("calibration-rock-{model}"), &text);
    let f = |k: &str| r[k].as_f64().unwrap();
    let (e, nu, ucs) = (
        f("youngs_modulus_pa"),
        f("poisson_ratio"),
        f("peak_stress_pa"),
    );
    let case = calibration_case(
        &format!("youngs_modulus = {e:e}\npoisson_ratio = {nu}\npeak_stress = {ucs:e}"),
        1,
    )
    .replace(
        "[bonds]\nkn = 1.5e10\nkt = 0.3e10\nstrength_normal = 2.5e4\nstrength_tangential = 2.5e4\n",
        &format!("[bonds]\nmodel = \"{model}\"\ncement_modulus = 1.5e10\ntensile_strength = 3.5e7\ncohesion = 3.5e7\n{held}"),
    )
    .replace(
        "verification_seeds = 1\n",
        &format!("verification_seeds = 1\nrefine = {refine}\n"),
    );
    assert!(case.contains(&format!("model = \"{model}\"")));
    let out = run_text_with(&format!("calibration-recover-{model}"), &case, &[]);
    let s = summary(&out);
    let g = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("no {k} in {s}"));
    let (ec, sc) = assert_cement_found(&s, model, (e, nu, ucs), (e_c, ratio, sigma_c));
    let dev = |k: &str| s["deviation"][k].as_f64().unwrap();
    println!(
        "{model} refine {refine}: deviations E {:+.3e} nu {:+.3e} UCS {:+.3e}",
        dev("youngs_modulus_pa"),
        dev("poisson_ratio"),
        dev("peak_stress_pa")
    );
    assert_eq!(
        s["refinement"].as_array().map(|a| a.len()),
        Some(refine as usize)
    );
    if refine > 0 {
        // the verification runs the refined parameters on the same packing the refinement
        // measured: the full test lands on the targets (without it the parallel bond's UCS
        // misses by 6 %, what the elastic shortcut and the strength pair's fit leave)
        assert!(dev("youngs_modulus_pa").abs() < 2e-3, "{s}");
        assert!(dev("poisson_ratio").abs() < 2e-3, "{s}");
        assert!(dev("peak_stress_pa").abs() < 1e-2, "{s}");
    }
    assert_eq!(s["status"], "completed");
    assert_eq!(s["bond_model"], model);
    assert_eq!(g("cohesion_pa"), sc, "c / sigma_c held at 1");
    assert!(s["rn_n_per_m"].is_null());
    let cal = std::fs::read_to_string(out.join("calibrated_ucs.toml")).unwrap();
    assert!(
        cal.contains(&format!("model = \"{model}\""))
            && cal.contains(&format!("cement_modulus = {ec:?}"))
            && cal.contains(held),
        "{cal}"
    );
    if model == "flat_joint" {
        assert_eq!(
            (s["elements"].as_f64(), s["joint_friction"].as_f64()),
            (Some(4.0), Some(0.8))
        );
    }
}

/// A Poisson's ratio that no k_s/k_n in the range gives stops the job with exit code 4 and a
/// message naming the target, the range reached and what to change.
#[test]
fn a_target_out_of_reach_stops_with_its_range() {
    let text = calibration_case("youngs_modulus = 1e10\npoisson_ratio = 0.45", 0);
    let (code, err, out) = run_text("calibration-reach", &text);
    assert_eq!(code, 4, "{err}");
    assert!(err.contains("nu = 0.45"), "{err}");
    assert!(
        err.contains("out of reach") && err.contains("ks_kn over [0.100, 1.000]"),
        "{err}"
    );
    let report = std::fs::read_to_string(out.join("calibration_report.md")).unwrap();
    assert!(report.contains("out_of_reach"), "{report}");
}

/// Bad input is refused before any run, naming the key (exit code 2).
#[test]
fn bad_calibration_input_names_the_key() {
    // (the message names the key in backticks; the file's path holds "calibration" too)
    for (targets, ks_kn, said) in [
        (
            "poisson_ratio = 0.2\npriority = [\"UCS\"]",
            "[0.1, 1.0]",
            "`calibration.priority[0]`: is \"UCS\", a property the case gives no target for",
        ),
        (
            "poisson_ratio = 0.2",
            "[1.0, 0.5]",
            "`calibration.ks_kn`: is [1.0, 0.5]; it must be",
        ),
        ("", "[0.1, 1.0]", "`calibration`: gives no target"),
    ] {
        let text =
            calibration_case(targets, 0).replace("ks_kn = [0.1, 1.0]", &format!("ks_kn = {ks_kn}"));
        let (code, err, _) = run_text("calibration-bad", &text);
        assert_eq!(code, 2, "{targets}: {err}");
        assert!(err.contains(said), "{targets}: {err}");
    }
    // a parallel bond's reference point; shape levers of models that have none
    let paper = "kn = 1.5e10\nkt = 0.3e10\nstrength_normal = 2.5e4\nstrength_tangential = 2.5e4\n";
    let parallel = "model = \"parallel\"\ncement_modulus = 1.5e10\ntensile_strength = 3.5e7\ncohesion = 3.5e7\n";
    let base = calibration_case("poisson_ratio = 0.2", 0);
    for (text, said) in [
        (
            base.replace(paper, &parallel.replace("tensile_strength = 3.5e7\n", "")),
            "`bonds.tensile_strength`: required",
        ),
        (
            base.replace("rs_rn = 1.0", "rs_rn = 1.0\nradius_multiplier = [1.0, 2.0]"),
            "`calibration.radius_multiplier`: is a lever of cemented (\"parallel\", \"flat_joint\") bonds; [bonds] model is \"paper\"",
        ),
        (
            base.replace(paper, parallel)
                .replace("rs_rn = 1.0", "rs_rn = 1.0\nelements = [2, 8]"),
            "`calibration.elements`: is a lever of flat-joint (\"flat_joint\") bonds; [bonds] model is \"parallel\"",
        ),
        (
            base.replace(paper, &parallel.replace("parallel", "flat_joint"))
                .replace("rs_rn = 1.0", "rs_rn = 1.0\nunbonded_fraction = [0.0, 1.0]"),
            "`calibration.unbonded_fraction`: reaches 1; the unbonded fraction must be < 1",
        ),
        (
            base.replace(paper, &parallel.replace("parallel", "flat_joint"))
                .replace("rs_rn = 1.0", "rs_rn = 1.0\nelements = [2.0, 2.2]"),
            "`calibration.elements`: is [2, 2.2]; a flat joint has 1 to 64 elements",
        ),
    ] {
        let (code, err, _) = run_text("calibration-bad-parallel", &text);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(said), "{err}");
    }
}

/// R_s / R_n above about 2: no bond breaks in shear, so sigma_t / UCS is the same to the bit
/// at 2, 3 and 4 (measured on these specimens). A case that asks for R_s/R_n there gets the
/// curve and "not identifiable to better than [2, 4]", not a number.
#[test]
fn rs_rn_on_its_plateau_is_not_identifiable() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    // the rock: the example tests with R_t = 3 R_n
    let rock = |example: &str, key: &str| {
        let edit = (
            "strength_tangential = 2.9e4",
            "strength_tangential = 8.7e4".into(),
        );
        example_rock("calibration-plateau", example, key, edit)
    };
    let ucs = rock("ucs_2d.toml", "peak_stress_pa");
    let sigma_t = rock("brazilian_2d.toml", "tensile_strength_pa");
    let text = format!(
        "title = \"plateau\"\njob = \"calibrate\"\ndimension = 2\n\
         [calibration]\nyoungs_modulus = 1.0e10\npeak_stress = {ucs:e}\ntensile_strength = {sigma_t:e}\n\
         ks_kn = {}\nrs_rn = [2.0, 4.0]\nbond_gap = 0.05\npoints = 3\nseeds = 1\nverification_seeds = 0\n\
         [calibration.ucs_specimen]\nfile = \"{r}/specimens/ucs_10x20_2d.xyzr\"\ndensity = 2600.0\n\
         [calibration.brazilian_specimen]\nfile = \"{r}/specimens/disc_20_2d.xyzr\"\ndensity = 2600.0\n\
         [contact]\nfriction = 0.839\n\
         [bonds]\nkn = 1.61129e10\nkt = 0.3222e10\nstrength_normal = 2.9e4\nstrength_tangential = 2.9e4\n\
         [damping]\nalpha_t = 0.1\nalpha_r = 0.1\n",
        0.3222e10 / 1.61129e10,
        r = root.display()
    );
    let out = run_text_with("calibration-plateau", &text, &[]);
    let s = summary(&out);
    let lever = &s["levers"][0];
    assert_eq!(lever["lever"], "rs_rn", "{s}");
    assert_eq!(lever["result"], "not_identifiable", "{s}");
    assert_eq!(lever["band"][0].as_f64(), Some(2.0));
    assert_eq!(lever["band"][1].as_f64(), Some(4.0));
    let report = std::fs::read_to_string(out.join("calibration_report.md")).unwrap();
    assert!(
        report.contains("not identifiable to better than [2.0000, 4.0000]"),
        "{report}"
    );
    let curve = csv_rows(&out.join("curve_ratio_rs_rn.csv"));
    assert_eq!(curve.len(), 3);
    assert!(
        curve.iter().all(|r| r["mean"] == curve[0]["mean"]),
        "{curve:?}"
    );
}

/// The same recovery in 3D on the 429-sphere cylinder (3D units: k_n in N/m, R_n in N):
/// k_n = 1.2e7 N/m, k_s/k_n = 0.35, R_n = 6 N made into E, nu, UCS by a full UCS test, then
/// calibrated back from the reference point 1e7 N/m, 5 N. The same bounds as in 2D.
#[test]
fn a_reduced_3d_calibration_recovers_known_parameters() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let specimen = format!("{}/specimens/ucs_cylinder_3d.xyzr", root.display());
    let (kn, ks_kn, rn) = (1.2e7, 0.35, 6.0);
    let rock = rock("calibration-rock-3d", 3, (kn, ks_kn, rn), 0.5, &specimen);
    let f = |k: &str| rock[k].as_f64().unwrap();
    let text = format!(
        "title = \"recovery 3D\"\njob = \"calibrate\"\ndimension = 3\n\
         [calibration]\nyoungs_modulus = {:e}\npoisson_ratio = {}\npeak_stress = {:e}\n\
         ks_kn = [0.1, 1.0]\nrs_rn = 1.0\nbond_gap = 0.05\npoints = 5\nseeds = 1\nverification_seeds = 0\n\
         [calibration.ucs_specimen]\nfile = \"{specimen}\"\ndensity = 2600.0\n\
         [contact]\nfriction = 0.5\n\
         [bonds]\nkn = 1.0e7\nkt = 2.0e6\nstrength_normal = 5.0\nstrength_tangential = 5.0\n\
         [damping]\nalpha_t = 0.1\nalpha_r = 0.1\n",
        f("youngs_modulus_pa"),
        f("poisson_ratio"),
        f("peak_stress_pa")
    );
    let s = summary(&run_text_with("calibration-recover-3d", &text, &[]));
    let g = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("no {k} in {s}"));
    println!(
        "3D rock E {:.4e} nu {:.4} UCS {:.4e}; found kn {:.4e} ({:+.2} %), ks/kn {:.4}, Rn {:.4} ({:+.2} %)",
        f("youngs_modulus_pa"),
        f("poisson_ratio"),
        f("peak_stress_pa"),
        g("kn_pa"),
        100.0 * (g("kn_pa") / kn - 1.0),
        g("ks_pa") / g("kn_pa"),
        g("rn_n_per_m"),
        100.0 * (g("rn_n_per_m") / rn - 1.0)
    );
    assert_eq!(s["poisson_reading"], "3D");
    assert!((g("kn_pa") / kn - 1.0).abs() < 0.02);
    assert!((g("ks_pa") / g("kn_pa") - ks_kn).abs() < 0.03);
    assert!((g("rn_n_per_m") / rn - 1.0).abs() < 0.08);
}

/// A cemented bond in 3D: parallel bonds on the 429-sphere cylinder, E_c = 1.5e10 Pa, ratio
/// 0.35, sigma_c = c = 8e6 Pa, the contacts at the section's stiffness on two spheres of the
/// mean radius (`E_c pi lambda^2 r / 2`, the mapping the calibration uses), calibrated back on
/// E, nu and UCS from the parallel-bond example's reference point: the 2D bounds.
#[test]
fn a_reduced_3d_calibration_recovers_known_parallel_bond_parameters() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let specimen = format!("{}/specimens/ucs_cylinder_3d.xyzr", root.display());
    let radii: Vec<f64> = std::fs::read_to_string(&specimen)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| l.split_whitespace().last().unwrap().parse().unwrap())
        .collect();
    let r = radii.iter().sum::<f64>() / radii.len() as f64;
    let (e_c, ratio, sigma_c) = (1.5e10, 0.35, 8e6);
    let kn = e_c * std::f64::consts::PI * r / 2.0;
    let bonds = |e: f64, s: f64| {
        format!(
            "[bonds]\nmodel = \"parallel\"\ngap = 0.05\ncement_modulus = {e:e}\n\
             tensile_strength = {s:e}\ncohesion = {s:e}\n"
        )
    };
    let rock = lab_run(
        "calibration-rock-parallel-3d",
        &format!(
            "job = \"ucs\"\ndimension = 3\n\
             [output]\nsnapshots = 0\nvtu = false\n\
             [contact]\nkn = {kn:e}\nkt = {kt:e}\nfriction = 0.5\n\
             {}cement_shear_ratio = {ratio}\n\
             [damping]\nalpha_t = 0.1\nalpha_r = 0.1\n\
             [[particles]]\nkind = \"file\"\npath = \"{specimen}\"\ndensity = 2600.0\n[test]\n",
            bonds(e_c, sigma_c),
            kt = ratio * kn,
        ),
    );
    let f = |k: &str| rock[k].as_f64().unwrap();
    let text = format!(
        "title = \"recovery 3D, parallel bonds\"\njob = \"calibrate\"\ndimension = 3\n\
         [calibration]\nyoungs_modulus = {:e}\npoisson_ratio = {}\npeak_stress = {:e}\n\
         ks_kn = [0.1, 1.0]\nrs_rn = 1.0\nbond_gap = 0.05\npoints = 5\nseeds = 1\nverification_seeds = 0\n\
         [calibration.ucs_specimen]\nfile = \"{specimen}\"\ndensity = 2600.0\n\
         [contact]\nfriction = 0.5\n{}\
         [damping]\nalpha_t = 0.1\nalpha_r = 0.1\n",
        f("youngs_modulus_pa"),
        f("poisson_ratio"),
        f("peak_stress_pa"),
        bonds(1.3153e10, 6.7941e6),
    );
    let out = run_text_with("calibration-recover-parallel-3d", &text, &[]);
    let s = summary(&out);
    let macro_ = (
        f("youngs_modulus_pa"),
        f("poisson_ratio"),
        f("peak_stress_pa"),
    );
    let (ec, _) = assert_cement_found(&s, "3D parallel", macro_, (e_c, ratio, sigma_c));
    assert_eq!(s["bond_model"], "parallel");
    // the contacts' stiffness is the section's at the mean radius the test reads itself
    let kn_found = s["kn_pa"].as_f64().unwrap();
    assert!((kn_found / (ec * std::f64::consts::PI * r / 2.0) - 1.0).abs() < 1e-12);
}

/// A calibration stopped by Ctrl-C in its elastic stage ends with status "interrupted" (exit
/// 130); `--resume` takes the runs that had finished as they are and runs the rest: the same
/// bits as a calibration never stopped.
#[test]
fn an_interrupted_calibration_resumes_to_the_same_result() {
    let text = calibration_case(
        "youngs_modulus = 1.3e10\npoisson_ratio = 0.25\npeak_stress = 6.9e7",
        0,
    );
    let whole = run_text_with("calibration-resume-whole", &text, &[]);
    let d = tmp("calibration-resume");
    let case = d.join("case.toml");
    std::fs::write(&case, &text).unwrap();
    let out = d.join("out");
    let ready = out.join("runs/elastic_ks_kn1_seed1/summary.json");
    let status = interrupt(&case, &out, &[], "-INT", |_| ready.is_file());
    assert_eq!(status.code(), Some(130));
    assert_eq!(summary(&out)["status"], "interrupted");
    resume(&case, &out, &[]);
    assert_eq!(
        std::fs::read(whole.join("runs.csv")).unwrap(),
        std::fs::read(out.join("runs.csv")).unwrap()
    );
    assert_eq!(summary(&whole)["kn_pa"], summary(&out)["kn_pa"]);
    assert_eq!(summary(&whole)["rn_n_per_m"], summary(&out)["rn_n_per_m"]);
}

/// A flat joint's sigma_t / UCS falls as its interface widens (broken grains interlock more:
/// docs/verification.md). The rock: the flat-joint examples' UCS and Brazilian tests at lambda
/// = 1.5 (their contacts at the section's stiffness, E_c lambda, as a calibration maps them).
/// A calibration of UCS and sigma_t over the radius multiplier in [1, 2] finds lambda back
/// from the ratio, with the other levers held at the rock's.
#[test]
fn a_flat_joint_calibration_finds_the_interface_width_from_the_ratio() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let (e_c, lambda) = (1.61129e10, 1.5);
    let rock = |example: &str, key: &str| {
        let contacts = format!("kn = {:e}\nkt = {:e}", e_c * lambda, 0.2 * e_c * lambda);
        let edit = ("kn = 1.61129e10            # Pa\nkt = 0.3222e10", contacts);
        example_rock("calibration-width", example, key, edit)
    };
    let ucs = rock("ucs_flat_joint_2d.toml", "peak_stress_pa");
    let sigma_t = rock("brazilian_flat_joint_2d.toml", "tensile_strength_pa");
    let text = format!(
        "title = \"width\"\njob = \"calibrate\"\ndimension = 2\n\
         [calibration]\npeak_stress = {ucs:e}\ntensile_strength = {sigma_t:e}\n\
         ks_kn = 0.2\nrs_rn = 3.0\nradius_multiplier = [1.0, 2.0]\nbond_gap = 0.05\n\
         points = 3\nseeds = 1\nverification_seeds = 0\n\
         [calibration.ucs_specimen]\nfile = \"{r}/specimens/ucs_10x20_2d.xyzr\"\ndensity = 2600.0\n\
         [calibration.brazilian_specimen]\nfile = \"{r}/specimens/disc_20_2d.xyzr\"\ndensity = 2600.0\n\
         [contact]\nfriction = 0.839\n\
         [bonds]\nmodel = \"flat_joint\"\ncement_modulus = {e_c:e}\nradius_multiplier = {lambda}\n\
         elements = 4\ntensile_strength = 4.1e7\ncohesion = 1.23e8\nshear_friction = 0.7\n\
         joint_friction = 0.8\n\
         [damping]\nalpha_t = 0.1\nalpha_r = 0.1\n",
        r = root.display()
    );
    let out = run_text_with("calibration-width", &text, &[]);
    let s = summary(&out);
    let lever = &s["levers"][0];
    assert_eq!(lever["lever"], "radius_multiplier", "{s}");
    assert_eq!(lever["result"], "value", "{s}");
    let found = lever["value"].as_f64().unwrap();
    println!("rock ratio {:.4}; lambda found {found:.4}", sigma_t / ucs);
    assert!((found - lambda).abs() < 0.1, "lambda {found}");
    assert_eq!(s["radius_multiplier"].as_f64(), Some(found));
    // the ratio falls with the width; its middle point is the rock's own tests
    let curve = csv_rows(&out.join("curve_ratio_radius_multiplier.csv"));
    let mean: Vec<f64> = curve.iter().map(|r| r["mean"]).collect();
    assert_eq!(curve.len(), 3);
    assert!(mean[0] > mean[1] && mean[1] > mean[2], "{mean:?}");
    assert!((mean[1] / (sigma_t / ucs) - 1.0).abs() < 0.02, "{mean:?}");
    let cal = std::fs::read_to_string(out.join("calibrated_ucs.toml")).unwrap();
    assert!(
        cal.contains(&format!("radius_multiplier = {found:?}"))
            && cal.contains(&format!("cement_modulus = {:?}", e_c * lambda / found)),
        "{cal}"
    );
}

/// `key` of an example's lab test with one edit `(old, new)` of its text (`old` must be there).
fn example_rock(name: &str, example: &str, key: &str, (old, new): (&str, String)) -> f64 {
    let text = lab_case(example, "");
    assert!(text.contains(old), "{example}: {old}");
    lab_run(&format!("{name}-{key}"), &text.replace(old, &new))[key]
        .as_f64()
        .unwrap()
}

/// The cement a calibration found (`s`, its summary) against the rock's `(E_c, k_s / k_n,
/// sigma_c)`, printed with the rock's `(E, nu, UCS)` and asserted within 2 %, 0.03 and 8 %;
/// returns the E_c and sigma_c found.
fn assert_cement_found(
    s: &serde_json::Value,
    label: &str,
    (e, nu, ucs): (f64, f64, f64),
    (e_c, ratio, sigma_c): (f64, f64, f64),
) -> (f64, f64) {
    let g = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("no {k} in {s}"));
    let (ec, ks, sc) = (
        g("cement_modulus_pa"),
        g("cement_shear_ratio"),
        g("tensile_strength_pa"),
    );
    println!(
        "{label} rock E {e:.4e} nu {nu:.4} UCS {ucs:.4e}; found E_c {ec:.4e} ({:+.2} %), \
         ratio {ks:.4}, sigma_c {sc:.4e} ({:+.2} %)",
        100.0 * (ec / e_c - 1.0),
        100.0 * (sc / sigma_c - 1.0)
    );
    assert!((ec / e_c - 1.0).abs() < 0.02, "E_c {ec:.4e}");
    assert!((ks - ratio).abs() < 0.03, "ratio {ks}");
    assert!((sc / sigma_c - 1.0).abs() < 0.08, "sigma_c {sc:.4e}");
    (ec, sc)
}
