//! Rigid tools from case files: a short cut of the reduced cutting example, its histories
//! and energy, the same bits on any number of threads, and bad input.

mod common;
use common::*;
use std::path::Path;

/// The reduced cutting example with its duration shortened and damping `alpha`.
fn short_cut(alpha: f64, duration: f64) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    std::fs::read_to_string(root.join("cutting_2d.toml"))
        .unwrap()
        .replace("duration = 0.026", &format!("duration = {duration}"))
        .replace("alpha_t = 0.0", &format!("alpha_t = {alpha}"))
        .replace("alpha_r = 0.0", &format!("alpha_r = {alpha}"))
        .replace(
            "specimens/cutting_block_2d.xyzr",
            root.join("specimens/cutting_block_2d.xyzr")
                .to_str()
                .unwrap(),
        )
        .replace("snapshots = 40", "snapshots = 4")
}

/// The pick's work on the particles from its history: minus the interval-mean force on it
/// along x times its speed, 1.134 m/s, over each row's interval.
fn work_from_history(rows: &[std::collections::HashMap<String, f64>]) -> f64 {
    (1..rows.len())
        .map(|k| -rows[k]["tool_pick_force_x"] * 1.134 * (rows[k]["time"] - rows[k - 1]["time"]))
        .sum()
}

/// The tool's work from its history (interval-mean force times the constant velocity over
/// each interval) equals the ledger's work within 0.5 %, and the ledger closes within 2 % of
/// it, with and without damping; the damping's share is reported by the ledger.
#[test]
fn a_cut_books_the_tools_work_with_and_without_damping() {
    let mut shares = vec![];
    for (alpha, duration) in [(0.0, 0.0075), (0.1, 0.004)] {
        let out = run_text_with(&format!("cut-{alpha}"), &short_cut(alpha, duration), &[]);
        let (s, work, rows) = books_its_work(&out);
        assert_eq!(work, s["energy_j"]["work_tools"].as_f64().unwrap());
        assert!(
            s["bonds_broken"].as_u64().unwrap() > 10,
            "{}",
            s["bonds_broken"]
        );
        // the cutting force is the x force against the motion
        let last = rows.last().unwrap();
        assert_eq!(last["tool_pick_cutting_force"], -last["tool_pick_force_x"]);
        assert!(out.join("tools.pvd").exists() && out.join("vtk/tools_000000.vtu").exists());
        shares.push(s["energy_j"]["dissipated_damping"].as_f64().unwrap() / work);
        if alpha == 0.0 {
            // the cutting measures over the window (2 depths in to the end of this cut): the
            // mean of the history and the work over the travel agree (a pure translation
            // along the cutting direction: the same integral)
            let mean = s["mean_cutting_force_n_per_m"].as_f64().unwrap();
            let from_work = s["mean_cutting_force_from_work_n_per_m"].as_f64().unwrap();
            assert!(
                mean > 0.0 && (from_work / mean - 1.0).abs() < 0.01,
                "{mean} {from_work}"
            );
            let d = 2.2e-3;
            assert_eq!(s["specific_energy_pa"].as_f64().unwrap(), mean / d);
            assert!(s["mean_cutting_force_ci95_n_per_m"].as_f64().unwrap() > 0.0);
            assert!(s["batches"].as_u64().unwrap() >= 8);
            // Evans at 10 degrees rake: theta = 40 degrees
            let th = 40f64.to_radians();
            let evans = 2.0 * 17.7e6 * d * th.sin() / (1.0 - th.sin());
            let got = s["evans_peak_force_n_per_m"].as_f64().unwrap();
            assert!((got / evans - 1.0).abs() < 1e-12, "{got} {evans}");
            assert!(out.join("cutting_force.png").exists());
        }
    }
    assert_eq!(shares[0], 0.0);
    assert!(
        shares[1] > 0.05,
        "damping took {} of the tool's work",
        shares[1]
    );
}

#[test]
fn a_cut_gives_the_same_bits_on_one_and_two_threads() {
    let text = short_cut(0.0, 0.0015);
    let a = run_text_with("cut-t1", &text, &["--threads", "1"]);
    let b = run_text_with("cut-t2", &text, &["--threads", "2"]);
    assert_eq!(summary_without_timing(&a), summary_without_timing(&b));
    for f in [
        "history.csv",
        "vtk/tools_000004.vtu",
        "vtk/particles_000004.vtu",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
}

fn refused(name: &str, text: &str, key: &str, says: &str) {
    let (code, err, _) = run_text(name, text);
    assert_eq!(code, 2, "{name}: {err}");
    assert!(err.contains(&format!("`{key}`")), "{name}: {err}");
    assert!(err.contains(says), "{name}: {err}");
}

#[test]
fn bad_tools_are_refused_with_their_key() {
    let base = short_cut(0.0, 0.001);
    refused(
        "tool-velocity",
        &base.replace("velocity = [1.134, 0.0]", "velocity = [\"1.134 * q\", 0.0]"),
        "tools[0].velocity",
        "unknown name",
    );
    refused(
        "tool-crossing",
        &base.replace(
            "[-0.001, 0.0098], [-0.00241, 0.0178]",
            "[-0.00241, 0.0178], [-0.001, 0.0098]",
        ),
        "tools[0]",
        "crosses itself",
    );
    refused(
        "tool-normal",
        &base.replace(
            "friction = 0.4",
            "friction = 0.4\nnormal_direction = [1.0, 0.0]",
        ),
        "tools[0].normal_direction",
        "perpendicular",
    );
    // 3D: an open mesh, and an outline
    let d = tmp("tool-stl");
    let stl = d.join("open.stl");
    let mut text = String::from("solid open\n");
    for t in [
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    ] {
        text.push_str("facet normal 0 0 0\nouter loop\n");
        for v in t {
            text.push_str(&format!("vertex {} {} {}\n", v[0], v[1], v[2]));
        }
        text.push_str("endloop\nendfacet\n");
    }
    text.push_str("endsolid open\n");
    std::fs::write(&stl, text).unwrap();
    let case3 = format!(
        "dimension = 3\n[time]\nsteps = 10\n[contact]\nkn = 1e6\nkt = 1e6\nfriction = 0.5\n\
         [[particles]]\nkind = \"lattice\"\nlattice = \"cubic\"\ndensity = 2600.0\nradius = 1e-3\n\
         min = [0.0, 0.0, 0.0]\nmax = [0.004, 0.004, 0.004]\n[[tools]]\nstl = \"{}\"\n",
        stl.display()
    );
    refused("tool-open-stl", &case3, "tools[0]", "not a closed surface");
    refused(
        "tool-3d-outline",
        &case3.replace(
            &format!("stl = \"{}\"", stl.display()),
            "vertices = [[0.0, 0.0, 0.0]]",
        ),
        "tools[0].vertices",
        "2D case",
    );
}

/// Eq. (59) at work: the UCS example's specimen scaled by 2 (positions and radii) with
/// `strength_reference_radius` at the original's mean radius (R_n, R_s doubled) gives the
/// original's UCS and modulus (to 1e-9: the scaled test is the same in scaled time), and
/// without it half the UCS.
#[test]
fn bond_strengths_scale_with_the_radius() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(root.join("specimens/ucs_10x20_2d.xyzr")).unwrap();
    let (mut scaled, mut radii) = (String::new(), vec![]);
    for line in text.lines() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        radii.push(v[3]);
        scaled.push_str(&format!(
            "{:e} {:e} {:e} {:e}\n",
            2.0 * v[0],
            2.0 * v[1],
            2.0 * v[2],
            2.0 * v[3]
        ));
    }
    let mean = radii.iter().sum::<f64>() / radii.len() as f64;
    let d = tmp("ucs-x2");
    std::fs::write(d.join("x2.xyzr"), scaled).unwrap();
    let case = std::fs::read_to_string(root.join("ucs_2d.toml"))
        .unwrap()
        .replace("snapshots = 20", "snapshots = 0");
    let original = case.replace("specimens/", &format!("{}/specimens/", root.display()));
    let x2 = case.replace(
        "specimens/ucs_10x20_2d.xyzr",
        d.join("x2.xyzr").to_str().unwrap(),
    );
    let with_scaling = x2.replace(
        "strength_tangential = 2.9e4",
        &format!("strength_tangential = 2.9e4\nstrength_reference_radius = {mean:e}"),
    );
    let ucs = |name: &str, text: &str| {
        let s = lab_run(name, text);
        (
            s["peak_stress_pa"].as_f64().unwrap(),
            s["youngs_modulus_pa"].as_f64().unwrap(),
        )
    };
    let (u0, e0) = ucs("ucs-orig", &original);
    let (u1, e1) = ucs("ucs-x2-scaled", &with_scaling);
    let (u2, _) = ucs("ucs-x2-unscaled", &x2);
    assert!(
        (u1 / u0 - 1.0).abs() < 1e-9 && (e1 / e0 - 1.0).abs() < 1e-9,
        "{u0} {u1} {e0} {e1}"
    );
    assert!((u2 / u0 - 0.5).abs() < 0.03, "unscaled: {u2} against {u0}");
}

/// The summary, the tool's booked work and the history rows of a cut in `out`, after
/// checking that the work from the history (interval-mean force times the speed) equals the
/// booked work within 0.5 % and that the ledger closes within 2 % of it.
fn books_its_work(
    out: &Path,
) -> (
    serde_json::Value,
    f64,
    Vec<std::collections::HashMap<String, f64>>,
) {
    let s = summary(out);
    let work = s["tools"][0]["work_j"].as_f64().unwrap();
    assert!(work > 0.0);
    let rows = csv_rows(&out.join("history.csv"));
    let from_history = work_from_history(&rows);
    assert!(
        (from_history / work - 1.0).abs() < 5e-3,
        "{from_history} {work}"
    );
    let residual = s["energy_balance_residual_j"].as_f64().unwrap();
    assert!(
        residual.abs() < 0.02 * work,
        "residual {residual} of {work}"
    );
    (s, work, rows)
}

/// The 3D example's conical pick over 2.5 ms: the work from the history (interval-mean force
/// times 1.134 m/s) equals the booked work within 0.5 %, the ledger closes within 2 % of it,
/// the side force is written, and the cone is in the VTU series.
#[test]
fn a_conical_pick_books_its_work_in_3d() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(root.join("cutting_3d.toml"))
        .unwrap()
        .replace("duration = 0.010", "duration = 0.0025")
        .replace("snapshots = 10", "snapshots = 2")
        .replace(
            "specimens/cutting_block_3d.xyzr",
            root.join("specimens/cutting_block_3d.xyzr")
                .to_str()
                .unwrap(),
        );
    let out = run_text_with("cut-3d", &text, &[]);
    let (s, _, rows) = books_its_work(&out);
    assert!(
        rows[1].contains_key("tool_pick_side_force") && rows[1].contains_key("tool_pick_moment_z")
    );
    assert!(out.join("vtk/tools_000000.vtu").exists());
    assert_eq!(s["tools"][0]["facets"].as_u64().unwrap(), 64);
}

/// The hybrid 3D cut (examples/cutting_hybrid_3d.toml, spheres over one-point H8 with
/// hourglass springs), shortened to 2.5 ms: the tool's work from its history equals the
/// ledger's within 0.5 %, the ledger closes within 2 % of it, the springs hold a small share,
/// and the elements are in the VTU series.
#[test]
fn a_hybrid_3d_cut_on_one_point_elements_books_its_work() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(root.join("cutting_hybrid_3d.toml"))
        .unwrap()
        .replace("duration = 0.010", "duration = 0.0025")
        .replace("snapshots = 10", "snapshots = 2")
        .replace("\"specimens/", &format!("\"{}/specimens/", root.display()));
    let out = run_text_with("cut-hybrid-3d", &text, &[]);
    let (s, work, _) = books_its_work(&out);
    assert_eq!(s["element_integration"], "reduced");
    assert!(s["coupling"]["constrained_particles"].as_u64().unwrap() > 100);
    let hourglass = s["hourglass_energy_j"].as_f64().unwrap();
    assert!(
        (0.0..0.01 * work).contains(&hourglass),
        "hourglass {hourglass} of {work}"
    );
    assert!(out.join("vtk/mesh_000000.vtu").exists());
}

/// `lithos compare-cuts` draws two runs' cutting forces on one PNG (the paper's Fig. 25) and
/// refuses a tool the histories do not have, naming the column, with exit code 2.
#[test]
fn compare_cuts_draws_two_runs_and_names_a_missing_column() {
    let out = run_text_with("compare-cut", &short_cut(0.0, 0.002), &[]);
    let png = tmp("compare-cuts").join("forces.png");
    std::fs::create_dir_all(png.parent().unwrap()).unwrap();
    let a = format!("a={}", out.display());
    let b = format!("b={}", out.display());
    let o = lithos()
        .args(["compare-cuts", &a, &b, "--out"])
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let o = lithos()
        .args(["compare-cuts", &a, "--tool", "knife", "--out"])
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("tool_knife_travel"), "{err}");
}
