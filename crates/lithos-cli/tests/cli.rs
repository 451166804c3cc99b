//! The program as a user meets it: exit codes, error messages, outputs.

mod common;
use common::*;
use std::path::Path;

const PAIR: &str = r#"
dimension = 2
[time]
steps = 200
[contact]
kn = 1e7
kt = 2e6
friction = 0.5
[bonds]
gap = 1e-3
kn = 1e7
kt = 2e6
strength_normal = 1.0
strength_tangential = 1.0
[[particles]]
kind = "list"
density = 2500.0
radius = 1e-3
positions = [[0.0, 0.0], [2e-3, 0.0]]
"#;

#[test]
fn unknown_key_is_refused_with_its_line() {
    let text = PAIR.replace("friction = 0.5", "friction = 0.5\nfricton = 0.3");
    let (code, err, _) = run_text("unknown", &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(":9:") && err.contains("fricton"), "{err}");
}

#[test]
fn wrong_type_is_refused_with_its_line() {
    let text = PAIR.replace(
        "kn = 1e7\nkt = 2e6\nfriction",
        "kn = \"stiff\"\nkt = 2e6\nfriction",
    );
    let (code, err, _) = run_text("type", &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains(":6:"), "{err}");
}

#[test]
fn bad_values_name_the_key_the_value_and_what_is_allowed() {
    let (code, err, _) = run_text(
        "density",
        &PAIR.replace("density = 2500.0", "density = -1.0"),
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("particles[0].density") && err.contains("-1") && err.contains("> 0"),
        "{err}"
    );
    let (code, err, _) = run_text("dim", &PAIR.replace("dimension = 2", "dimension = 4"));
    assert_eq!(code, 2);
    assert!(
        err.contains("dimension") && err.contains("2 and 3"),
        "{err}"
    );
    let (code, err, _) = run_text("vec", &PAIR.replace("[2e-3, 0.0]]", "[2e-3, 0.0, 1.0]]"));
    assert_eq!(code, 2);
    assert!(
        err.contains("positions[1]") && err.contains("needs 2"),
        "{err}"
    );
    let (code, err, _) = run_text(
        "expr",
        &format!("{PAIR}[initial]\nvelocity = [\"A*x\", \"0\"]\n"),
    );
    assert_eq!(code, 2);
    assert!(err.contains("unknown name `A`"), "{err}");
    let (code, err, _) = run_text("missing", "dimension = 2\n");
    assert_eq!(code, 2);
    assert!(err.contains("contact"), "{err}");
    let (code, err, _) = run_text("no-time", &PAIR.replace("[time]\nsteps = 200\n", ""));
    assert_eq!(code, 2);
    assert!(err.contains("`time`") && err.contains("duration"), "{err}");
}

/// The bond models' keys: each model takes only its own, names what it lacks, and a
/// parallel bond or a flat joint runs from its own keys alone.
#[test]
fn the_bond_models_take_only_their_own_keys() {
    let parallel =
        "model = \"parallel\"\ncement_modulus = 1e9\ntensile_strength = 1e6\ncohesion = 1e6";
    let paper = "kn = 1e7\nkt = 2e6\nstrength_normal = 1.0\nstrength_tangential = 1.0";
    let flat =
        "model = \"flat_joint\"\ncement_modulus = 1e9\ntensile_strength = 1e6\ncohesion = 1e6";
    assert!(PAIR.contains(paper));
    for (name, bonds, key, says) in [
        (
            "paper-kn",
            paper.replace("kn = 1e7\n", ""),
            "bonds.kn",
            "required with model = \"paper\"",
        ),
        (
            "paper-cement",
            format!("{paper}\ncohesion = 1e6"),
            "bonds.cohesion",
            "belongs to model = \"parallel\"",
        ),
        (
            "parallel-rn",
            format!("{parallel}\nstrength_normal = 1.0"),
            "bonds.strength_normal",
            "tensile_strength and cohesion",
        ),
        (
            "parallel-ec",
            parallel.replace("cement_modulus = 1e9\n", ""),
            "bonds.cement_modulus",
            "required with model = \"parallel\"",
        ),
        (
            "flat-kn",
            format!("{flat}\nkn = 1e7"),
            "bonds.kn",
            "belongs to model = \"paper\" or \"parallel\"",
        ),
        (
            "parallel-elements",
            format!("{parallel}\nelements = 3"),
            "bonds.elements",
            "belongs to model = \"flat_joint\"",
        ),
        (
            "flat-around-2d",
            format!("{flat}\nelements_around = 3"),
            "bonds.elements_around",
            "3D joints",
        ),
        (
            "flat-none",
            format!("{flat}\nelements = 0"),
            "bonds.elements",
            "at least 1",
        ),
        (
            "flat-ec",
            flat.replace("cement_modulus = 1e9\n", ""),
            "bonds.cement_modulus",
            "required with model = \"flat_joint\"",
        ),
        (
            "model",
            paper.replace("kn = 1e7", "model = \"flat\"\nkn = 1e7"),
            "model",
            "paper",
        ),
    ] {
        let (code, err, _) = run_text(name, &PAIR.replace(paper, &bonds));
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(key) && err.contains(says), "{name}: {err}");
    }
    let (code, err, out) = run_text("parallel-ok", &PAIR.replace(paper, parallel));
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary(&out)["bond_model"], "parallel");
    let (code, err, out) = run_text("flat-ok", &PAIR.replace(paper, flat));
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary(&out)["bond_model"], "flat_joint");
}

#[test]
fn a_time_step_above_the_bound_is_refused_unless_forced() {
    let text = PAIR.replace("steps = 200", "steps = 200\ntime_step = 1e-3");
    let (code, err, _) = run_text("dt", &text);
    assert_eq!(code, 2);
    assert!(
        err.contains("time.time_step") && err.contains("critical"),
        "{err}"
    );
    // forced: the run goes unstable, stops with a diagnostic and keeps its outputs
    let text = PAIR.replace(
        "steps = 200",
        "steps = 2000\ntime_step = 1e-3\nforce_time_step = true",
    );
    let text = format!("{text}[initial]\nvelocity = [\"5*x\", \"0\"]\n");
    let text = text
        .replace("strength_normal = 1.0", "strength_normal = 1e30")
        .replace("strength_tangential = 1.0", "strength_tangential = 1e30");
    let (code, err, out) = run_text("unstable", &text);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("unstable"), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"], "unstable");
    assert!(out.join("particles.pvd").exists() && out.join("history.csv").exists());
}

#[test]
fn the_bond_pull_example_breaks_its_bond_and_reports_it() {
    let out = run_ok("examples/bond_pull_2d.toml", "pull");
    let s = summary(&out);
    for key in [
        "dimension",
        "particles",
        "steps",
        "time_step_s",
        "critical_time_step_s",
        "bonds_initial",
        "bonds_broken",
        "wall_time_s",
        "particle_steps_per_s",
        "energy_balance_error",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(s["bonds_initial"], 1);
    assert_eq!(s["bonds_broken"], 1);
    assert_eq!(s["status"], "stopped");
    assert!(s["energy_balance_error"].as_f64().unwrap() < 1e-8);
    // break at un = Rn / kn = 5e-8 m, reached after the 20 us ramp at 0.01 m/s:
    // x(t) = v (t - T/2) for t > T  ->  t = un / v + T / 2 = 15 us
    let t = s["first_break_time_s"].as_f64().unwrap();
    assert!(
        (t - 15e-6).abs() < 2.0 * s["time_step_s"].as_f64().unwrap(),
        "{t}"
    );
    let breaks = std::fs::read_to_string(out.join("bond_breaks.csv")).unwrap();
    assert!(breaks.lines().nth(1).unwrap().contains("tension"));
    // the energy plot is a PNG of the size drawn
    let png = std::fs::read(out.join("energy.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 900);
}

/// The dilatational wave speed of the strip example and the speed its pulse's first peak
/// takes between the probes at 50 and 150 mm.
fn strip_pulse_speed(out: &std::path::Path) -> (f64, f64) {
    let text = std::fs::read_to_string(out.join("history.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (ct, c50, c150) = (col("time"), col("probe_x50_ux"), col("probe_x150_ux"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // time of the first peak at each probe (before the reflection comes back)
    let peak = |c: usize, t_max: f64| {
        rows.iter()
            .filter(|r| r[ct] < t_max)
            .max_by(|a, b| a[c].total_cmp(&b[c]))
            .unwrap()[ct]
    };
    let c = (2e11 * 0.7 / (7800.0 * 1.3 * 0.4f64)).sqrt();
    let (t50, t150) = (peak(c50, 0.1 / c), peak(c150, 0.2 / c));
    (0.1 / (t150 - t50), c)
}

/// The finite element strip example: the pulse passes the probes at the dilatational wave
/// speed, the energy balance is exact, and the summary has the element keys; the same with
/// one-point Q4 and hourglass springs, whose energy stays at round-off in this 1D wave.
#[test]
fn the_fem_wave_example_carries_its_pulse_at_the_wave_speed() {
    let out = run_ok("examples/wave_strip_fem_2d.toml", "fem-wave");
    let s = summary(&out);
    for key in [
        "elements",
        "nodes",
        "time_step_s",
        "critical_time_step_s",
        "wall_time_s",
        "element_steps_per_s",
        "energy_balance_error",
    ] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    assert_eq!(s["elements"], 3000);
    assert_eq!(s["element_integration"], "full");
    assert!(s["energy_balance_error"].as_f64().unwrap() < 1e-12);
    let (speed, c) = strip_pulse_speed(&out);
    assert!((speed / c - 1.0).abs() < 0.02, "{speed} vs {c}");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = std::fs::read_to_string(root.join("examples/wave_strip_fem_2d.toml")).unwrap();
    let reduced = text.replace("[fem]\n", "[fem]\nintegration = \"reduced\"\n");
    assert_ne!(reduced, text);
    let (code, err, out) = run_text("fem-wave-reduced", &reduced);
    assert_eq!(code, 0, "{err}");
    let s = summary(&out);
    assert_eq!(s["element_integration"], "reduced");
    assert_eq!(s["hourglass_coefficient"], 0.02);
    assert!(s["energy_balance_error"].as_f64().unwrap() < 1e-12);
    // the pulse stores about 3e-3 J per m of thickness; laterally restrained, it is uniform
    // across the strip and makes no hourglass mode
    let hourglass = s["hourglass_energy_j"].as_f64().unwrap();
    assert!((0.0..1e-15).contains(&hourglass), "{hourglass}");
    let (speed, c) = strip_pulse_speed(&out);
    assert!((speed / c - 1.0).abs() < 0.02, "{speed} vs {c}");
    // where it does not apply, refused by its key
    for (name, case, key, want) in [
        (
            "t3",
            reduced.replace("element = \"Q4\"", "element = \"T3\""),
            "fem.integration",
            "Q4 and H8",
        ),
        (
            "full",
            text.replace("[fem]\n", "[fem]\nhourglass = 0.05\n"),
            "fem.hourglass",
            "integrated in full",
        ),
    ] {
        let (code, err, _) = run_text(&format!("fem-integration-{name}"), &case);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(key) && err.contains(want), "{name}: {err}");
    }
}

/// job = "specimen" runs through `lithos run` and leaves a reusable packing file; the
/// example's porosity 0.13 lies below jamming, which the summary reports.
#[test]
fn the_specimen_job_writes_a_packing_that_a_simulation_can_read() {
    let out = run_ok("examples/specimen_2d.toml", "specimen");
    let s = summary(&out);
    assert_eq!(s["job"], "specimen");
    let n_box = s["porosity"].as_f64().unwrap();
    assert!(n_box > 0.14 && n_box < 0.18, "{n_box}");
    assert_eq!(s["target_reached"], false);
    assert_eq!(s["jammed"], true);
    assert!(s["mean_overlap_for_target"].as_f64().unwrap() > 1e-3);
    assert!(out.join("size_curve.csv").exists() && out.join("size_curve.png").exists());
    let n = s["particles"].as_u64().unwrap();
    // the packing as the particle source of a simulation
    let case = out.join("use.toml");
    std::fs::write(
        &case,
        format!(
            "dimension = 2\n[time]\nsteps = 10\n[contact]\nkn = 1e8\nkt = 2e7\nfriction = 0.5\n[[particles]]\nkind = \"file\"\npath = \"{}\"\ndensity = 2600.0\n",
            out.join("specimen.xyzr").display()
        ),
    )
    .unwrap();
    let out2 = run_ok(case.to_str().unwrap(), "specimen-use");
    assert_eq!(summary(&out2)["particles"].as_u64().unwrap(), n);
    // cut to a box (`clip_min`, `clip_max`): exactly the particles whose centres lie in it,
    // counted here from the file itself
    let text = std::fs::read_to_string(out.join("specimen.xyzr")).unwrap();
    let inside = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            v[0] >= 0.002 && v[0] <= 0.006 && v[1] >= 0.001 && v[1] <= 0.004
        })
        .count() as u64;
    assert!(inside > 10 && inside < n);
    let base = std::fs::read_to_string(&case).unwrap();
    std::fs::write(
        &case,
        format!("{base}clip_min = [0.002, 0.001]\nclip_max = [0.006, 0.004]\n"),
    )
    .unwrap();
    let out3 = run_ok(case.to_str().unwrap(), "specimen-clip");
    assert_eq!(summary(&out3)["particles"].as_u64().unwrap(), inside);
    let (code, err, _) = run_text(
        "specimen-clip-bad",
        &format!("{base}clip_min = [0.002, 0.001]\nclip_max = [0.001, 0.004]\n"),
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("clip_max") && err.contains("must exceed clip_min"),
        "{err}"
    );
}

/// `lithos test NAME CASE` runs only a case whose job is NAME.
#[test]
fn the_test_subcommand_refuses_a_case_of_another_job() {
    let o = lithos()
        .args(["test", "ucs", "examples/specimen_2d.toml", "--quiet"])
        .current_dir(env!("CARGO_MANIFEST_DIR").to_string() + "/../..")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`job` is \"specimen\", not \"ucs\""), "{err}");
}

/// The UCS example's peak stress, Pa (the reference strength of the paper's parameters).
fn ucs_peak(name: &str) -> f64 {
    lab_run(name, &lab_case("ucs_2d.toml", ""))["peak_stress_pa"]
        .as_f64()
        .unwrap()
}

/// UCS: quasi-static at the default speed (the loading's kinetic/elastic energy ratio below
/// 1e-3 over 20-90 % of the peak, its bursts at pre-peak breaks below 5e-3; half the speed
/// gives E within 1 % and the peak within 3 %); the virial identity
/// sum V_p sigma_p,yy = -F h within 1 % at half the peak; stress-strain outputs written.
#[test]
fn ucs_is_quasi_static_at_its_default_speed() {
    let (code, err, fast_out) = run_text("ucs-v0", &lab_case("ucs_2d.toml", ""));
    assert_eq!(code, 0, "{err}");
    let fast = summary(&fast_out);
    let v0 = fast["platen_velocity_m_per_s"].as_f64().unwrap();
    let slow = lab_run(
        "ucs-v0-half",
        &lab_case("ucs_2d.toml", &format!("platen_velocity = {}", 0.5 * v0)),
    );
    let f = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap();
    println!("v0 {v0}: {fast}\nv0/2: {slow}");
    assert!(f(&fast, "kinetic_to_elastic_loading") < 1e-3);
    assert!(f(&fast, "kinetic_to_elastic_max") < 5e-3);
    let e_rel = f(&fast, "youngs_modulus_pa") / f(&slow, "youngs_modulus_pa") - 1.0;
    let p_rel = f(&fast, "peak_stress_pa") / f(&slow, "peak_stress_pa") - 1.0;
    assert!(e_rel.abs() < 0.01, "E differs by {e_rel}");
    assert!(p_rel.abs() < 0.03, "peak differs by {p_rel}");
    assert!(f(&fast, "virial_deviation_at_half_peak") < 0.01);
    let nu = f(&fast, "poisson_ratio");
    assert!(nu > 0.0 && nu < 0.5, "{nu}");
    assert!(f(&fast, "bonds_broken") > 10.0);
    // below the affine (Voigt) bound of its own network
    let (e, ev) = (
        f(&fast, "youngs_modulus_pa"),
        f(&fast, "youngs_modulus_voigt_pa"),
    );
    assert!(e < ev && e > 0.3 * ev, "E {e} vs Voigt {ev}");
    // axial splitting: the dominant micro-crack within 35 degrees of the loading axis
    assert!(f(&fast, "crack_angle_to_axis_deg") < 35.0);
    // every logged break met the strength criterion its mode names (eqs. 22-23: R_n = R_t =
    // 2.9e4 N/m, no Mohr-Coulomb term): a tension break at a normal force of R_n at least, a
    // shear break at a tangential force of R_t at least with the normal force below R_n
    let (rn, rt) = (2.9e4, 2.9e4);
    let breaks = csv_text_rows(&fast_out.join("bond_breaks.csv"));
    assert_eq!(breaks.len() as f64, f(&fast, "bonds_broken"));
    for b in &breaks {
        let (fnt, ft) = (
            b["normal_force"].parse::<f64>().unwrap(),
            b["tangential_force"].parse::<f64>().unwrap(),
        );
        match b["mode"].as_str() {
            "tension" => assert!(fnt >= rn * (1.0 - 1e-9), "tension break at {fnt}"),
            "shear" => assert!(
                ft >= rt * (1.0 - 1e-9) && fnt <= rn,
                "shear break at {ft}, {fnt}"
            ),
            m => panic!("mode {m}"),
        }
    }
    assert!(f(&fast, "tension_to_shear_break_ratio") > 0.0);
    let rose = std::fs::read_to_string(fast_out.join("crack_rose.csv")).unwrap();
    assert_eq!(rose.lines().count(), 19, "18 bins of 10 degrees");
    // [output] snapshots = 20 and the default 1000 history rows, spread over a run whose
    // length was not known beforehand: between the number asked and twice it, and a frame
    // within 5 % of the run's length after the peak
    let pvd = std::fs::read_to_string(fast_out.join("particles.pvd")).unwrap();
    let times: Vec<f64> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|t| t.split('"').next().unwrap().parse().unwrap())
        .collect();
    assert!((20..=41).contains(&times.len()), "{} frames", times.len());
    let rows = csv_rows(&fast_out.join("history.csv")).len();
    assert!((1000..=2001).contains(&rows), "{rows} history rows");
    let curve = csv_rows(&fast_out.join("lab_curve.csv"));
    let peak_row = curve
        .iter()
        .max_by(|a, b| a["stress_pa"].total_cmp(&b["stress_pa"]))
        .unwrap();
    let (t_peak, t_end) = (peak_row["time_s"], f(&fast, "simulated_time_s"));
    assert!(
        times
            .iter()
            .any(|&t| t >= t_peak && t <= t_peak + 0.05 * t_end),
        "no frame just past the peak at {t_peak}: {times:?}"
    );
}

/// The bonding gap sets the bonded network (docs/verification.md, "Sec. 6"): on the small UCS
/// specimen gaps of 0, 0.05 and 0.3 of r_i + r_j give more bonds a particle, a higher Voigt
/// bound, and a stiffer and stronger specimen, its E below its own network's bound each time.
#[test]
fn the_bonding_gap_sets_stiffness_and_strength() {
    let runs: Vec<serde_json::Value> = ["0.0", "0.05", "0.3"]
        .iter()
        .map(|g| {
            let text = lab_case("ucs_2d.toml", "").replace("gap = 0.05 ", &format!("gap = {g} "));
            assert!(text.contains(&format!("gap = {g} ")));
            lab_run(&format!("ucs-gap-{g}"), &text)
        })
        .collect();
    let f = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap();
    for s in &runs {
        println!(
            "Z_bond {} E {} E_V {} peak {}",
            f(s, "z_bond"),
            f(s, "youngs_modulus_pa"),
            f(s, "youngs_modulus_voigt_pa"),
            f(s, "peak_stress_pa")
        );
        assert!(f(s, "youngs_modulus_pa") < f(s, "youngs_modulus_voigt_pa"));
    }
    for w in runs.windows(2) {
        for k in [
            "z_bond",
            "youngs_modulus_voigt_pa",
            "youngs_modulus_pa",
            "peak_stress_pa",
        ] {
            assert!(
                f(&w[1], k) > f(&w[0], k),
                "{k}: {} then {}",
                f(&w[0], k),
                f(&w[1], k)
            );
        }
    }
}

/// UCS of a cylinder of spheres (3D capability): the curve has a peak, the test stops by
/// itself after it, bonds break, and E lies below the Voigt bound of the specimen's network.
#[test]
fn ucs_of_a_cylinder_of_spheres() {
    let s = lab_run("ucs-3d", &lab_case("ucs_3d.toml", ""));
    let f = |k: &str| s[k].as_f64().unwrap();
    assert_eq!(s["status"], "completed");
    assert_eq!(s["dimension"], 3);
    let (e, ev) = (f("youngs_modulus_pa"), f("youngs_modulus_voigt_pa"));
    assert!(e < ev && e > 0.3 * ev, "E {e} vs Voigt {ev}");
    assert!(f("peak_stress_pa") > 0.0 && f("strain_at_peak") > 0.0);
    assert!(f("bonds_broken") > 0.05 * f("bonds_initial"));
    assert!(f("z_bond") > 4.0);
    // nu from the central window's fitted strain
    let nu = f("poisson_ratio");
    assert!(nu > 0.0 && nu < 0.5, "{nu}");
    assert!(f("crack_angle_to_axis_deg") < 35.0);
}

/// Brazilian: a tensile strength well below the UCS strength of the same parameters, the
/// disc's centre stressed as the elastic solution says, and the breaks along the loaded
/// diameter (a splitting crack, far from breaks spread at random).
#[test]
fn brazilian_disc_splits_along_its_loaded_diameter() {
    let (code, err, out) = run_text("brazilian", &lab_case("brazilian_2d.toml", ""));
    assert_eq!(code, 0, "{err}");
    let s = summary(&out);
    let d = s["specimen_width_m"].as_f64().unwrap();
    let st = s["tensile_strength_pa"].as_f64().unwrap();
    let ucs = ucs_peak("brazilian-ucs");
    assert!(st > 1e6 && st < 0.5 * ucs, "{st} vs UCS {ucs}");
    // the summary keeps no uniaxial figures: they mean nothing for a disc
    assert!(s.get("youngs_modulus_pa").is_none() && s.get("peak_stress_pa").is_none());
    // independent of the summary's 2P/(pi D): the disc's centre RVE at half the peak force
    // carries the compression of the elastic disc under diametral load, 3 x 2P/(pi D)
    // (Hertz; the RVE's mean over 0.16 R and the platens' contact width add a few per cent)
    let curve = csv_rows(&out.join("lab_curve.csv"));
    let peak = curve.iter().map(|r| r["force"]).fold(0.0, f64::max);
    let half = curve.iter().find(|r| r["force"] >= 0.5 * peak).unwrap();
    let ratio = half["stress_rve_centre_pa"] / (2.0 * half["force"] / (std::f64::consts::PI * d));
    assert!(
        (2.8..3.5).contains(&ratio),
        "centre stress / (2P / pi D) = {ratio}"
    );
    splits_along_the_loaded_diameter(&s, &out, 0.01);
    for f in [
        "lab_curve.csv",
        "force_displacement.png",
        "specimen_final.png",
        "crack_rose.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
}

/// The splitting pattern of a Brazilian disc, against breaks spread at random over it: up to
/// 0.8 of the peak force after the peak, the breaks' mean distance from the loaded diameter is
/// below 0.3 R (uniform breaks: 4/(3 pi) R = 0.424 R, with a sampling error of 0.026 R for 100
/// breaks), and more than 40 % of them lie within D/10 of it (uniform: 25.3 %).
fn splits_along_the_loaded_diameter(s: &serde_json::Value, out: &Path, centre_x: f64) {
    let f = |k: &str| s[k].as_f64().unwrap();
    assert!(f("post_peak_time_s") > 0.0);
    let (offset, uniform) = (
        f("breaks_mean_offset_from_diameter"),
        f("breaks_mean_offset_uniform"),
    );
    assert!((uniform - 0.4244).abs() < 1e-4);
    assert!(offset < 0.3, "mean offset {offset} R (uniform {uniform} R)");
    assert!(f("breaks_near_loaded_diameter_fraction") > 0.4);
    // the same from the break log, over every break of the run
    let d = f("specimen_width_m");
    let xs: Vec<f64> = csv_rows(&out.join("bond_breaks.csv"))
        .iter()
        .map(|r| r["x"])
        .collect();
    assert!(xs.len() > 20, "{} breaks", xs.len());
    let mean = xs.iter().map(|x| (x - centre_x).abs()).sum::<f64>() / xs.len() as f64 / (0.5 * d);
    assert!(mean < 0.3, "all breaks: mean offset {mean} R");
}

/// Brazilian through curved (ISRM) jaws of 1.5 times the disc's radius: the jaws are set back
/// to touch the rough disc without overlap (no start-up force spike: the peak comes after the
/// ramp), the strength is of the flat platens' order, and a jaw below the disc's radius is
/// refused with the key named.
#[test]
fn brazilian_through_curved_jaws() {
    let flat = lab_run("brazilian-flat", &lab_case("brazilian_2d.toml", ""));
    let jaws = lab_run(
        "brazilian-jaws",
        &lab_case("brazilian_2d.toml", "jaw_radius = 0.015"),
    );
    let f = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap();
    assert_eq!(jaws["status"], "completed");
    let (st_f, st_j) = (
        f(&flat, "tensile_strength_pa"),
        f(&jaws, "tensile_strength_pa"),
    );
    assert!(
        st_j > 0.5 * st_f && st_j < 2.0 * st_f,
        "{st_j} vs flat {st_f}"
    );
    assert!(
        f(&jaws, "strain_at_peak") > 1e-4,
        "the peak must not be a start-up spike"
    );
    assert!(f(&jaws, "breaks_near_loaded_diameter_fraction") > 0.5);
    let (code, err, _) = run_text(
        "brazilian-jaw-small",
        &lab_case("brazilian_2d.toml", "jaw_radius = 0.005"),
    );
    assert_eq!(code, 2);
    assert!(
        err.contains("test.jaw_radius") && err.contains("above the disc's radius"),
        "{err}"
    );
}

/// Biaxial: the servo holds the side walls at the confining stress within 2 %, and the
/// confined specimen is stronger than the unconfined one.
#[test]
fn biaxial_servo_holds_the_confining_stress() {
    let (code, err, out) = run_text("biaxial", &lab_case("biaxial_2d.toml", ""));
    assert_eq!(code, 0, "{err}");
    let s = summary(&out);
    let held = s["confining_stress_held_pa"].as_f64().unwrap();
    assert!((held / 1e7 - 1.0).abs() < 0.02, "{held}");
    // the isotropic stage first: the axial loading starts with 10 MPa on every face
    assert_eq!(s["confinement"], "isotropic");
    assert!(s["isotropic_stage_s"].as_f64().unwrap() > s["ramp_time_s"].as_f64().unwrap());
    let first = &csv_rows(&out.join("lab_curve.csv"))[0];
    for k in ["stress_pa", "lateral_stress_pa"] {
        assert!(
            (first[k] / 1e7 - 1.0).abs() < 0.01,
            "{k} at the start of loading: {}",
            first[k]
        );
    }
    // the confinement ramped with the axial load instead, on request: it starts from nothing
    let (code, err, out) = run_text(
        "biaxial-ramped",
        &lab_case("biaxial_2d.toml", "confinement = \"ramped\""),
    );
    assert_eq!(code, 0, "{err}");
    assert_eq!(summary(&out)["confinement"], "ramped");
    assert!(csv_rows(&out.join("lab_curve.csv"))[0]["stress_pa"] < 1e5);
    let ucs = ucs_peak("biaxial-ucs");
    let peak = s["peak_stress_pa"].as_f64().unwrap();
    assert!(peak > 1.2 * ucs, "{peak} vs UCS {ucs}");
}

/// Triaxial (3D), after the isotropic stage: the servo holds the four side walls at the
/// confining stress within 2 %,
/// and the specimen's strength rises with the confinement (a failure envelope's slope:
/// the peak axial stress grows by more than the confinement's rise).
#[test]
fn triaxial_servo_holds_the_confining_stress_and_strength_rises_with_it() {
    let s = lab_run("triaxial", &lab_case("triaxial_3d.toml", ""));
    assert_eq!(s["status"], "completed");
    assert_eq!(s["dimension"], 3);
    let f = |s: &serde_json::Value, k: &str| s[k].as_f64().unwrap();
    let held = f(&s, "confining_stress_held_pa");
    assert!((held / 2e6 - 1.0).abs() < 0.02, "{held}");
    let low = lab_run(
        "triaxial-low",
        &lab_case("triaxial_3d.toml", "")
            .replace("confining_stress = 2.0e6", "confining_stress = 0.5e6"),
    );
    assert!((f(&low, "confining_stress_held_pa") / 0.5e6 - 1.0).abs() < 0.02);
    let (hi, lo) = (f(&s, "peak_stress_pa"), f(&low, "peak_stress_pa"));
    println!("peaks {lo} at 0.5 MPa, {hi} at 2 MPa");
    assert!(hi - lo > 1.5e6, "{lo} -> {hi}");
    let (e, ev) = (f(&s, "youngs_modulus_pa"), f(&s, "youngs_modulus_voigt_pa"));
    assert!(e < ev, "E {e} vs Voigt {ev}");
}

/// The coupled wave example (paper Sec. 7, recommended settings): nothing reflects at the
/// matched Lagrange overlap, the pulse runs at the long-wave speed in both subdomains, the
/// coupled energy balance holds, and the profiles and coupling keys are written.
#[test]
fn the_coupled_wave_example_crosses_the_overlap_without_reflection() {
    let out = run_ok("examples/wave_coupled_2d.toml", "coupled-wave");
    let s = summary(&out);
    assert_eq!(s["coupling_method"], "lagrange");
    let c = (2e11 * 0.7 / (7800.0 * 1.3 * 0.4f64)).sqrt();
    for key in ["wave_speed_dem_m_per_s", "wave_speed_fem_m_per_s"] {
        let v = s[key].as_f64().unwrap();
        assert!((v / c - 1.0).abs() < 0.02, "{key} = {v} vs {c}");
    }
    let refl = s["reflected_energy_fraction"].as_f64().unwrap();
    assert!(refl < 1e-6, "reflected {refl}");
    assert!(s["energy_balance_error"].as_f64().unwrap() < 1e-3);
    assert_eq!(s["coupling"]["constrained_particles"], 30);
    // particles and nodes carry the strip's mass once (the case gives 4 rho / pi to 8 digits)
    let m = s["coupling"]["mass_kg"].as_f64().unwrap();
    assert!((m / (7800.0 * 0.299 * 0.01) - 1.0).abs() < 1e-8, "{m}");
    let profiles = std::fs::read_to_string(out.join("displacement_profiles.csv")).unwrap();
    assert!(profiles.starts_with("time,subdomain,x,y,ux,uy"));
    // five times, each with 390 particles and 468 nodes
    assert_eq!(profiles.lines().count(), 1 + 5 * (390 + 468));
    assert!(out.join("displacement_profiles.png").exists());
}

#[test]
fn a_coupling_whose_region_misses_the_mesh_is_refused() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = std::fs::read_to_string(root.join("examples/wave_coupled_2d.toml"))
        .unwrap()
        .replace("max = [0.155, 0.01] }", "max = [0.14, 0.01] }");
    let (code, err, _) = run_text("coupling-misses", &text);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("coupling.particle_region"), "{err}");
    assert!(err.contains("no overlap zone"), "{err}");
    assert!(err.contains("a tie"), "{err}");
}

/// A 3D coupling whose particle region ends at a slanted plane (a convex polyhedron of
/// half-spaces): it runs, constrains the spheres in the overlap and keeps its energy.
#[test]
fn a_3d_coupling_with_a_slanted_interface_runs() {
    let text = r#"
dimension = 3
[constants]
A = 1.0e-6
[time]
duration = 1.0e-5
[output]
snapshots = 2
[contact]
kn = 5.4e8
kt = 1.2e8
friction = 0.5
[bonds]
gap = 1e-3
kn = 5.4e8
kt = 1.2e8
strength_normal = 1e30
strength_tangential = 1e30
unbreakable = true
[[particles]]
kind = "lattice"
lattice = "cubic"
density = 14896.9
radius = 1.0e-3
min = [0.0, 0.0, 0.0]
max = [0.04, 0.004, 0.004]
[initial]
displacement = ["A*(cos(2*PI*x/0.01) + 1)", "0", "0"]
support_max = [0.005, 1.0, 1.0]
[fem]
mesh = { kind = "box", element = "H8", min = [0.015, 0.0, 0.0], max = [0.039, 0.004, 0.004], cells = [12, 2, 2] }
material = { youngs_modulus = 2.0e11, poisson_ratio = 0.3, density = 7800.0 }
constraints = [{ set = "xmax", components = ["x", "y", "z"] }]
[coupling]
particle_region = { planes = [
    { point = [0.0, 0.0, 0.0], normal = [-1.0, 0.0, 0.0] },
    { point = [0.025, 0.0, 0.0], normal = [1.0, 0.25, 0.0] },
    { point = [0.0, 0.0, 0.0], normal = [0.0, -1.0, 0.0] },
    { point = [0.0, 0.004, 0.0], normal = [0.0, 1.0, 0.0] },
    { point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, -1.0] },
    { point = [0.0, 0.0, 0.004], normal = [0.0, 0.0, 1.0] },
] }
"#;
    let (code, err, out) = run_text("coupling-3d-planes", text);
    assert_eq!(code, 0, "{err}");
    let s = summary(&out);
    assert_eq!(s["coupling_method"], "lagrange");
    let constrained = s["coupling"]["constrained_particles"].as_u64().unwrap();
    // spheres with centres 15 mm <= x <= 25 mm - y/4 (columns 15..23 mm, 4 per column)
    assert!((20..=24).contains(&constrained), "{constrained}");
    assert!(
        s["energy_balance_error"].as_f64().unwrap() < 1e-3,
        "{}",
        s["energy_balance_error"]
    );
}

/// The 3D coupled wave example: the bar of spheres on hexahedra passes the pulse without
/// reflection, at the long-wave speed (within the lattice's 2 % dispersion) in both parts.
#[test]
fn the_3d_coupled_wave_example_crosses_the_overlap_without_reflection() {
    let out = run_ok("examples/wave_coupled_3d.toml", "coupled-wave-3d");
    let s = summary(&out);
    let c = (2e11 * 0.7 / (7800.0 * 1.3 * 0.4f64)).sqrt();
    for key in ["wave_speed_dem_m_per_s", "wave_speed_fem_m_per_s"] {
        let v = s[key].as_f64().unwrap();
        assert!((v / c - 1.0).abs() < 0.02, "{key} = {v} vs {c}");
    }
    assert!(s["reflected_energy_fraction"].as_f64().unwrap() < 1e-6);
    assert!(s["energy_balance_error"].as_f64().unwrap() < 1e-3);
    assert_eq!(s["coupling"]["constrained_particles"], 96);
}

/// Brazilian test of a disc of spheres (3D capability): a tensile strength well below the
/// 3D UCS strength of the same parameters, and a splitting crack along the loaded diametral
/// plane, far from breaks spread at random.
#[test]
fn brazilian_disc_of_spheres_splits() {
    let (code, err, out) = run_text("brazilian-3d", &lab_case("brazilian_3d.toml", ""));
    assert_eq!(code, 0, "{err}");
    let s = summary(&out);
    let ucs = lab_run("ucs-3d-for-brazilian", &lab_case("ucs_3d.toml", ""));
    let st = s["tensile_strength_pa"].as_f64().unwrap();
    let uc = ucs["peak_stress_pa"].as_f64().unwrap();
    assert!(st > 0.05 * uc && st < 0.6 * uc, "sigma_t {st} vs UCS {uc}");
    assert!(s["peak_force_n"].as_f64().unwrap() > 0.0);
    // the loaded diameter: the disc is cut from the box 0 <= x <= 10 mm
    splits_along_the_loaded_diameter(&s, &out, 0.005);
}

/// SIGTERM, what batch schedulers send, stops a run like Ctrl-C: outputs and summary.json
/// written, status "terminated", exit code 143.
#[test]
fn sigterm_stops_a_run_with_its_outputs_written() {
    let d = tmp("sigterm");
    let case = d.join("case.toml");
    // a bonded pair oscillating for far longer than the test waits
    let text = PAIR
        .replace("steps = 200", "steps = 2000000000")
        .replace("strength_normal = 1.0", "strength_normal = 1e30")
        .replace("strength_tangential = 1.0", "strength_tangential = 1e30");
    std::fs::write(
        &case,
        format!("{text}[initial]\nvelocity = [\"5*x\", \"0\"]\n"),
    )
    .unwrap();
    let out = d.join("out");
    let mut child = case_command(&case, &out, &[]).spawn().unwrap();
    // wait until the run has started (its first snapshot written)
    let start = std::time::Instant::now();
    while !out.join("particles.pvd").exists() && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143));
    let s = summary(&out);
    assert_eq!(s["status"], "terminated");
    assert!(s["steps"].as_u64().unwrap() > 0);
    assert!(out.join("history.csv").exists());
}

/// The output folder: a rerun into it removes the earlier run's files (a break log the new
/// run does not write is gone), keeps the user's own, refuses a folder holding another run's
/// summary.json, and a case refused before its first step leaves no folder.
#[test]
fn a_rerun_never_mixes_two_runs_files() {
    let d = tmp("rerun");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let run = |text: &str| {
        let case = d.join("case.toml");
        std::fs::write(&case, text).unwrap();
        run_case(&case, &out, &[])
    };
    // the pair's bond breaks: a break log is written
    let breaking = format!("{PAIR}[initial]\nvelocity = [\"5*x\", \"0\"]\n");
    assert!(run(&breaking).status.success());
    assert!(out.join("bond_breaks.csv").exists());
    let intact = breaking
        .replace("strength_normal = 1.0", "strength_normal = 1e30")
        .replace("strength_tangential = 1.0", "strength_tangential = 1e30");
    assert!(run(&intact).status.success());
    assert!(
        !out.join("bond_breaks.csv").exists(),
        "the earlier run's break log is left"
    );
    assert!(out.join("summary.json").exists() && out.join("notes.txt").exists());
    assert_eq!(summary(&out)["bonds_broken"], 0);
    // a folder with outputs no manifest accounts for
    let other = d.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("summary.json"), "{}").unwrap();
    let o = run_case(&d.join("case.toml"), &other, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("summary.json"));
    // refused before the first step: no folder
    let never = d.join("never");
    let bad = PAIR.replace(
        "kn = 1e7\nkt = 2e6\nfriction",
        "kn = -1e7\nkt = 2e6\nfriction",
    );
    std::fs::write(d.join("bad.toml"), bad).unwrap();
    let o = run_case(&d.join("bad.toml"), &never, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!never.exists(), "a refused run left a folder");
}

/// Inputs that cannot be built are refused up front, naming the key: a lattice or count that
/// would not fit in memory (estimated before anything is made), lists of different lengths,
/// two particles at one place.
#[test]
fn impossible_inputs_are_refused_before_anything_is_built() {
    let lattice = PAIR.replace(
        "kind = \"list\"\ndensity = 2500.0\nradius = 1e-3\npositions = [[0.0, 0.0], [2e-3, 0.0]]",
        "kind = \"lattice\"\ndensity = 2500.0\nradius = 1e-9\nmin = [0.0, 0.0]\nmax = [10.0, 10.0]",
    );
    let random = PAIR.replace(
        "kind = \"list\"\ndensity = 2500.0\nradius = 1e-3\npositions = [[0.0, 0.0], [2e-3, 0.0]]",
        "kind = \"random\"\ndensity = 2500.0\nradius = 1e-3\nmin = [0.0, 0.0]\nmax = [1.0, 1.0]\ncount = 100000000000000",
    );
    let radii = PAIR.replace("radius = 1e-3\n", "radii = [1e-3, 1e-3, 1e-3]\n");
    let same = PAIR.replace(
        "[[0.0, 0.0], [2e-3, 0.0]]",
        "[[0.0, 0.0], [2e-3, 0.0], [0.0, 0.0]]",
    );
    for (name, text, want) in [
        ("lattice", lattice, vec!["particles[0].radius", "2.887e19"]),
        ("random", random, vec!["particles[0].count", "1.000e14"]),
        (
            "radii",
            radii,
            vec!["particles[0].radii", "3 entries for 2 positions"],
        ),
        (
            "same",
            same,
            vec!["particles 0 and 2", "same place", "[0.0, 0.0]"],
        ),
    ] {
        assert_ne!(text, PAIR, "{name}: the case was not changed");
        let t0 = std::time::Instant::now();
        let (code, err, out) = run_text(name, &text);
        assert_eq!(code, 2, "{name}: {err}");
        for w in want {
            assert!(err.contains(w), "{name}: no \"{w}\" in {err}");
        }
        assert!(
            t0.elapsed().as_secs() < 10,
            "{name}: refused only after {:?}",
            t0.elapsed()
        );
        assert!(!out.exists(), "{name}: a refused run left its folder");
    }
}

/// Signs of wrong units are reported, not hidden: a run in which nothing ever touches
/// (status "no_contact"), a wall that never touches (a note), a lab test that reaches
/// max_strain at its peak (status "no_peak"), and a section the job ignores (a note).
#[test]
fn signs_of_wrong_units_are_reported() {
    // radii in mm written as m: 1e-6 m discs 2 mm apart never meet
    let apart = r#"
dimension = 2
[time]
steps = 200
time_step = 1e-6
[contact]
kn = 1e7
kt = 2e6
friction = 0.5
[[particles]]
kind = "list"
density = 2500.0
radius = 1e-6
positions = [[0.0, 0.0], [2e-3, 0.0], [0.0, 0.01]]
[[walls]]
name = "floor"
point = [0.0, -1.0]
normal = [0.0, 1.0]
[test]
max_strain = 0.1
"#;
    let (code, err, out) = run_text("apart", apart);
    assert_eq!(code, 0, "{err}");
    let s = summary(&out);
    assert_eq!(s["status"], "no_contact");
    assert!(s["message"].as_str().unwrap().contains("units"));
    let notes = s["notes"].to_string();
    assert!(
        notes.contains("wall \\\"floor\\\" never touched"),
        "{notes}"
    );
    assert!(notes.contains("[test] is ignored"), "{notes}");
    assert!(err.contains("note: wall \"floor\" never touched"), "{err}");
    // bond strengths a thousand times too high (Pa-like numbers for N/m)
    let strong = lab_case("ucs_2d.toml", "max_strain = 0.004")
        .replace("strength_normal = 2.9e4", "strength_normal = 2.9e9")
        .replace("strength_tangential = 2.9e4", "strength_tangential = 2.9e9")
        + "\n[averaging]\nrve_radius = 2e-3\nspacing = 2e-3\n";
    let s = lab_run("strong", &strong);
    assert_eq!(s["status"], "no_peak");
    assert!(s["message"].as_str().unwrap().contains("did not fail"));
    assert!(s["notes"].to_string().contains("[averaging] is ignored"));
}

/// The results the project exists for, pinned: the small laboratory examples' E, nu, peak
/// stress (or tensile strength), Z_bond and bonds broken. A run is the same bits for any
/// thread count (tests/ledger.rs), so the bands are narrow: 1e-9 relative for the elastic
/// figures and Z_bond (a last-bit difference stays one), 1e-6 for strengths (a last-bit
/// difference of the platform's libm, amplified by the breaks before the peak), bonds broken
/// within 1 %. A change that moves one of them changes results: it says so and updates the
/// table with the reason. Last moved by the exact sums of the walls' forces and the ledger's
/// chunks (`reduce::ExactSum`, the last bit of a platen's force against the plain sum in
/// contact order): the biaxial test, whose confining servo feeds its walls' forces back,
/// by 6e-4 in E, 0.8 % in its peak and its breaks from 136 to 149; the others by 1e-15 or
/// less. Before that by the orientations' integration (a step's turn by the increment's own
/// (cos, sin) and a Newton step to unit length): most figures by 1e-11, the biaxial test's
/// peak by 0.8 % and its breaks from 149 to 136, the 3D Brazilian strength by 5e-5 (how far
/// the breaks amplify round-off in those two).
#[test]
fn lab_results_are_pinned() {
    // (example, E Pa, nu, peak or tensile strength Pa, Z_bond, bonds broken)
    let pinned: [(&str, f64, f64, f64, f64, f64); 6] = [
        (
            "ucs_2d",
            10708335743.066717,
            0.31869517432832517,
            69038201.60339169,
            4.129198966408269,
            71.0,
        ),
        (
            "brazilian_2d",
            f64::NAN,
            f64::NAN,
            17653114.079020005,
            4.332258064516129,
            100.0,
        ),
        (
            "biaxial_2d",
            10987283564.622477,
            0.17780264785795238,
            100754399.13626657,
            4.129198966408269,
            149.0,
        ),
        (
            "ucs_3d",
            5779785572.828042,
            0.2812540665538395,
            10767699.87765763,
            6.149532710280374,
            282.0,
        ),
        (
            "brazilian_3d",
            f64::NAN,
            f64::NAN,
            3562695.6403239355,
            5.944162436548224,
            117.0,
        ),
        (
            "triaxial_3d",
            6318736925.268741,
            0.037797524290183175,
            17433216.641627703,
            6.134387351778656,
            653.0,
        ),
    ];
    let results: Vec<serde_json::Value> = std::thread::scope(|sc| {
        let hs: Vec<_> = pinned
            .iter()
            .map(|p| {
                sc.spawn(move || {
                    lab_run(
                        &format!("pin-{}", p.0),
                        &lab_case(&format!("{}.toml", p.0), ""),
                    )
                })
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let near = |got: f64, want: f64, tol: f64| (got - want).abs() <= tol * want.abs();
    for (p, s) in pinned.iter().zip(&results) {
        let (name, e, nu, strength, z, broken) = *p;
        let f = |k: &str| s[k].as_f64().unwrap_or(f64::NAN);
        assert_eq!(s["status"], "completed", "{name}");
        if e.is_finite() {
            assert!(
                near(f("youngs_modulus_pa"), e, 1e-9),
                "{name}: E {}",
                f("youngs_modulus_pa")
            );
            assert!(
                near(f("poisson_ratio"), nu, 1e-9),
                "{name}: nu {}",
                f("poisson_ratio")
            );
            assert!(
                near(f("peak_stress_pa"), strength, 1e-6),
                "{name}: peak {}",
                f("peak_stress_pa")
            );
        } else {
            assert!(
                near(f("tensile_strength_pa"), strength, 1e-6),
                "{name}: sigma_t {}",
                f("tensile_strength_pa")
            );
        }
        assert!(near(f("z_bond"), z, 1e-9), "{name}: Z_bond {}", f("z_bond"));
        assert!(
            near(f("bonds_broken"), broken, 0.01),
            "{name}: broken {}",
            f("bonds_broken")
        );
    }
}

/// `lithos --threads 1 bench ARGS --steps 2` in `dir`: its JSON lines, one a workload.
fn bench_lines(args: &[&str], dir: &Path) -> Vec<serde_json::Value> {
    let o = lithos()
        .args(["--threads", "1", "bench", "--steps", "2"])
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// `lithos bench` runs from a clone with no data folder: the default workloads' states ship
/// with the program (the same particles and bonds as the shared benchmark folder's).
#[test]
fn bench_runs_without_a_data_folder() {
    let lines = bench_lines(&["--workloads", "B1_s,B2,B3"], &std::env::temp_dir());
    let counts: Vec<(u64, u64)> = lines
        .iter()
        .map(|v| {
            (
                v["particles"].as_u64().unwrap(),
                v["bonds"].as_u64().unwrap(),
            )
        })
        .collect();
    // the shared README's counts: B1 small 12167 spheres; B2 10636 spheres, 29826 bonds
    assert_eq!(counts[0], (12167, 0));
    assert_eq!(counts[1], (10636, 29826));
    // B3: one disc a line of B3.xyzr (100465) and one bond a line of B3.bonds (200304)
    assert_eq!(counts[2], (100_465, 200_304));
}

/// `--data` reads a workload's state from DATA/gen (as bench/compare.py writes the tilings),
/// and the contacts per mobile particle count the touching pairs' mobile ends: here a chain
/// of three spheres (the last frozen) and a free one apart, 2 + 1 ends over 3 mobile spheres.
#[test]
fn bench_counts_contacts_per_mobile_particle_of_a_given_state() {
    let d = tmp("bench_data");
    std::fs::create_dir_all(d.join("gen")).unwrap();
    std::fs::write(
        d.join("gen").join("B1_t4.xyzr"),
        "# box -0.01 0.02 -0.01 0.01 -0.01 0.01\n0 0 0 1e-3 0\n1.9e-3 0 0 1e-3 0\n\
         3.8e-3 0 0 1e-3 1\n10e-3 0 0 1e-3 0\n",
    )
    .unwrap();
    let data = ["--workloads", "B1_t4", "--data", d.to_str().unwrap()];
    let v = &bench_lines(&data, &d)[0];
    assert_eq!(v["particles"], 4);
    assert_eq!(v["mobile_particles"], 3);
    assert_eq!(v["contacts_per_mobile_particle"].as_f64(), Some(1.0));
    // the same run's time over the mobile spheres only: 4/3 of the time per sphere
    let (all, mobile) = (
        v["us_per_particle_step"].as_f64().unwrap(),
        v["us_per_mobile_particle_step"].as_f64().unwrap(),
    );
    assert!((mobile / all - 4.0 / 3.0).abs() < 1e-12, "{mobile} {all}");
}

/// A particle or bond file with a bad line is refused with the file, the line and what a
/// line must hold.
#[test]
fn malformed_particle_and_bond_files_name_their_line() {
    let d = tmp("files");
    std::fs::write(
        d.join("p.xyzr"),
        "# x y z r\n0 0 0 1e-3\n2e-3 0 zero 1e-3\n",
    )
    .unwrap();
    std::fs::write(d.join("ok.xyzr"), "0 0 0 1e-3\n2e-3 0 0 1e-3\n").unwrap();
    std::fs::write(d.join("b.bonds"), "0 1 2e-3\n0 7 2e-3\n").unwrap();
    let case = |xyzr: &str, bonds: bool| {
        let mut t = format!(
            "dimension = 2\n[time]\nsteps = 5\n[contact]\nkn = 1e7\nkt = 2e6\nfriction = 0.5\n[[particles]]\nkind = \"file\"\npath = \"{}\"\ndensity = 2500.0\n",
            d.join(xyzr).display()
        );
        if bonds {
            t += &format!(
                "[bonds]\nfile = \"{}\"\nkn = 1e7\nkt = 2e6\nstrength_normal = 1.0\nstrength_tangential = 1.0\n",
                d.join("b.bonds").display()
            );
        }
        t
    };
    let (code, err, _) = run_text("bad-xyzr", &case("p.xyzr", false));
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("p.xyzr:3") && err.contains("x y z r"), "{err}");
    let (code, err, _) = run_text("bad-bonds", &case("ok.xyzr", true));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("b.bonds:2") && err.contains("0 <= i != j < 2"),
        "{err}"
    );
}

/// The contact model's keys: each model takes its own parameters, Hertz-Mindlin needs
/// spheres, and a model that does not exist is refused with its line.
#[test]
fn contact_model_keys_are_checked() {
    let hertz = "[contact]\nmodel = \"hertz_mindlin\"\nyoungs_modulus = 1e9\npoisson_ratio = 0.3\nfriction = 0.5";
    let linear = "[contact]\nkn = 1e7\nkt = 2e6\nfriction = 0.5";
    assert!(PAIR.contains(linear));
    for (name, contact, want) in [
        (
            "hertz-2d",
            hertz.to_string(),
            vec!["contact.model", "dimension = 3"],
        ),
        (
            "hertz-kn",
            format!("{hertz}\nkn = 1e7"),
            vec!["contact.kn", "model = \"linear\""],
        ),
        (
            "hertz-nu",
            hertz.replace("poisson_ratio = 0.3", "poisson_ratio = 0.7"),
            vec!["contact.poisson_ratio", "0.7", "< 0.5"],
        ),
        (
            "linear-e",
            format!("{linear}\nyoungs_modulus = 1e9"),
            vec!["contact.youngs_modulus", "hertz_mindlin"],
        ),
        (
            "unknown",
            linear.replace("[contact]\n", "[contact]\nmodel = \"hertz\"\n"),
            vec![":6:", "unknown variant `hertz`", "hertz_mindlin"],
        ),
    ] {
        let mut text = PAIR.replace(linear, &contact);
        if name != "hertz-2d" {
            text = text.replace("dimension = 2", "dimension = 3").replace(
                "[[0.0, 0.0], [2e-3, 0.0]]",
                "[[0.0, 0.0, 0.0], [2e-3, 0.0, 0.0]]",
            );
        }
        let (code, err, _) = run_text(name, &text);
        assert_eq!(code, 2, "{name}: {err}");
        for w in want {
            assert!(err.contains(w), "{name}: no \"{w}\" in {err}");
        }
    }
}

/// Species in a case file: the default one named by `[contact] name`, more in
/// `[[contact.species]]` (keys left out taken from `[contact]`), explicit pair laws in
/// `[[contact.pairs]]`, and each particle source's `species`. Wrong names are refused with
/// the key, its line and the species there are; a good case runs and writes each particle's
/// species.
#[test]
fn species_keys_are_checked_and_written() {
    let species =
        "friction = 0.5\nname = \"rock\"\n[[contact.species]]\nname = \"steel\"\nkn = 5e7\n\
                   [[contact.pairs]]\nspecies = [\"rock\", \"steel\"]\nfriction = 0.2";
    let base = PAIR.replace("friction = 0.5", species).replace(
        "positions = [[0.0, 0.0], [2e-3, 0.0]]",
        "positions = [[0.0, 0.0], [2e-3, 0.0]]\nspecies = \"steel\"",
    );
    for (name, text, want) in [
        (
            "species-unknown",
            base.replace("species = \"steel\"\n", "species = \"stel\"\n"),
            vec![
                "particles[0].species",
                "species = \"stel\"",
                "\"rock\", \"steel\"",
            ],
        ),
        (
            "species-pair",
            base.replace("[\"rock\", \"steel\"]", "[\"rock\", \"iron\"]"),
            vec![
                "contact.pairs[0].species",
                "[\"rock\", \"iron\"]",
                "\"iron\"",
            ],
        ),
        (
            "species-twice",
            base.replace("name = \"steel\"", "name = \"rock\""),
            vec![
                "contact.species[0].name",
                "name = \"rock\"\nkn",
                "already defined",
            ],
        ),
        (
            "species-negative",
            base.replace("kn = 5e7", "kn = -5e7"),
            vec!["contact.species[0].kn", "kn = -5e7", "-50000000"],
        ),
    ] {
        let (code, err, _) = run_text(name, &text);
        assert_eq!(code, 2, "{name}: {err}");
        // the second item is the offending line's text: the error names its number
        let at = text.find(want[1]).unwrap();
        let line = format!(":{}:", text[..at].matches('\n').count() + 1);
        assert!(err.contains(&line), "{name}: no \"{line}\" in {err}");
        for w in [want[0], want[2]].into_iter().chain(want.get(3).copied()) {
            assert!(err.contains(w), "{name}: no \"{w}\" in {err}");
        }
    }
    let out = run_text_with("species-ok", &base, &[]);
    let vtu = std::fs::read(out.join("vtk/particles_000000.vtu")).unwrap();
    let name = b"Name=\"species\"";
    assert!(
        vtu.windows(name.len()).any(|w| w == name),
        "no species array"
    );
}

/// Every choice is an enum of the case file: an unknown name is refused by the parser with
/// its key, its line and the names allowed; a name the dimension does not allow, by the
/// build with the same.
#[test]
fn choices_are_refused_with_key_line_and_names() {
    for (name, text, key, bad, allowed) in [
        (
            "motion",
            PAIR.replace("radius = 1e-3\n", "radius = 1e-3\nmotion = \"frozen\"\n"),
            "particles[0].motion",
            "frozen",
            "`free`, `fixed`, `prescribed`",
        ),
        (
            "job",
            PAIR.replace("dimension = 2", "dimension = 2\njob = \"ucss\""),
            "job",
            "ucss",
            "`ucs`, `brazilian`",
        ),
        (
            "roller",
            format!(
                "{PAIR}[[prescribed]]\nmin = [-1.0, -1.0]\nmax = [1.0, 1.0]\nmotion = \"roller\"\ncomponents = [\"z\"]\n"
            ),
            "prescribed[0].components",
            "z",
            "\"x\", \"y\"",
        ),
    ] {
        let (code, err, _) = run_text(&format!("choice-{name}"), &text);
        assert_eq!(code, 2, "{name}: {err}");
        let at = text.find(&format!("\"{bad}\"")).unwrap();
        let line = format!(":{}:", text[..at].matches('\n').count() + 1);
        for w in [line.as_str(), key, bad, allowed] {
            assert!(err.contains(w), "{name}: no {w:?} in {err}");
        }
    }
}

/// `[contact] restitution`: a value outside (0, 1] is refused with its key and line; two
/// discs colliding head-on leave with that restitution (the closed form of the linear
/// dashpot: kinetic energy e^2 of the start within 0.5 % at about 450 steps per contact,
/// 0.16 % measured), the dashpots' loss in the ledger's damping term (0.05 % measured).
#[test]
fn restitution_is_checked_and_gives_the_rebound() {
    let collide = r#"
dimension = 2
[time]
duration = 2e-4
time_step_factor = 0.005
[contact]
kn = 1e7
kt = 2e6
friction = 0.5
restitution = 0.5
[[particles]]
kind = "list"
density = 2500.0
radius = 1e-3
positions = [[0.0, 0.0]]
velocity = [0.05, 0.0]
[[particles]]
kind = "list"
density = 2500.0
radius = 1e-3
positions = [[2.0001e-3, 0.0]]
velocity = [-0.05, 0.0]
"#;
    let (code, err, _) = run_text(
        "restitution-bad",
        &collide.replace("= 0.5\n[[", "= 1.5\n[["),
    );
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains(":10:") && err.contains("contact.restitution") && err.contains("<= 1"),
        "{err}"
    );
    let out = run_text_with("restitution", collide, &[]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let e = &s["energy_j"];
    let kinetic = e["kinetic_translational"].as_f64().unwrap();
    // the pair starts with 2 x 1/2 m (0.05)^2 and keeps e^2 of it
    let m = 2500.0 * std::f64::consts::PI * 1e-6;
    let before = m * 0.05f64.powi(2);
    assert!(
        (kinetic / before / 0.25 - 1.0).abs() < 5e-3,
        "{kinetic} {before}"
    );
    let lost = e["dissipated_damping"].as_f64().unwrap();
    assert!((lost / (0.75 * before) - 1.0).abs() < 5e-3, "{lost}");
}

/// `[output] vtu = false` keeps the tables, pictures and summary and writes no VTU, the
/// averaged stress included (its table stays).
#[test]
fn output_without_vtu_writes_the_tables_only() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = std::fs::read_to_string(root.join("examples/block_compression_2d.toml"))
        .unwrap()
        .replace("[output]", "[output]\nvtu = false");
    assert!(text.contains("vtu = false") && text.contains("[averaging]"));
    let (code, err, out) = run_text("no-vtu", &text);
    assert_eq!(code, 0, "{err}");
    assert!(out.join("averaged_stress.csv").is_file() && out.join("history.csv").is_file());
    assert!(!out.join("vtk").exists() && !out.join("particles.pvd").exists());
}
