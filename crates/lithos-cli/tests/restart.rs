//! Checkpoint and restart as a user meets them: a run killed part-way (SIGKILL, no warning)
//! and resumed with `--resume` leaves every output byte of the run that was never stopped,
//! on another thread count too; SIGTERM writes a final checkpoint; a checkpoint that does not
//! fit the case is refused with exit code 2.

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn example(name: &str) -> String {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    std::fs::read_to_string(root.join(name))
        .unwrap()
        .replace(
            "path = \"specimens/",
            &format!("path = \"{}/specimens/", root.display()),
        )
        .replace(
            "mesh = \"meshes/",
            &format!("mesh = \"{}/meshes/", root.display()),
        )
}

/// The case with `lines` added to its `[output]` section (made if missing).
fn with_output(text: &str, lines: &str) -> String {
    if text.contains("\n[output]\n") {
        text.replace("\n[output]\n", &format!("\n[output]\n{lines}\n"))
    } else {
        format!("{text}\n[output]\n{lines}\n")
    }
}

/// The newest checkpoint's step in a run's folder.
fn newest_checkpoint(out: &Path) -> Option<u64> {
    std::fs::read_dir(out.join("checkpoints"))
        .ok()?
        .filter_map(|e| {
            let n = e.ok()?.file_name().to_string_lossy().into_owned();
            n.strip_prefix("checkpoint_")?
                .strip_suffix(".lck")?
                .parse()
                .ok()
        })
        .max()
}

/// Kills the case with SIGKILL after its first checkpoint (2 threads), resumes it on 1
/// thread, and compares everything with the run that was never stopped (2 threads).
/// Returns (the uninterrupted run's folder, the step resumed from).
fn kill_and_resume(name: &str, text: &str) -> (PathBuf, u64) {
    let d = tmp(name);
    let case = d.join("case.toml");
    std::fs::write(&case, text).unwrap();
    let whole = d.join("whole");
    let o = run_case(&case, &whole, &["--threads", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let killed = d.join("killed");
    let st = interrupt(&case, &killed, &["--threads", "2"], "-KILL", |out| {
        newest_checkpoint(out).is_some()
    });
    assert!(!st.success(), "{name}: the killed run reported success");
    assert!(
        !killed.join("summary.json").exists(),
        "{name}: killed before its end, the run has no summary"
    );
    let from = newest_checkpoint(&killed).unwrap();
    resume(&case, &killed, &["--threads", "1"]);
    same_outputs(&whole, &killed, name);
    (whole, from)
}

/// A bonded block crushed until it cracks, killed before its first break: the breaks,
/// histories, VTU series and summary of the resumed run are those of the whole run.
#[test]
fn a_killed_dem_run_with_breaking_bonds_resumes_to_the_same_bytes() {
    let text = with_output(
        &example("block_compression_2d.toml"),
        "checkpoint_every_steps = 400",
    );
    let (whole, from) = kill_and_resume("restart-dem", &text);
    let breaks = csv_rows(&whole.join("bond_breaks.csv"));
    assert!(breaks.len() >= 200, "{}", breaks.len());
    // the run was resumed before its bonds broke: every break is the resumed run's
    assert!(
        breaks.iter().all(|r| r["step"] as u64 > from),
        "resumed from step {from}, first break at step {}",
        breaks[0]["step"]
    );
}

/// A pick cutting the reduced block, killed part-way: the tool's state (where it is, its
/// contacts' springs, its impulse and work) and the histories' interval means continue to the
/// same bytes.
#[test]
fn a_killed_cut_resumes_to_the_same_bytes() {
    let text = with_output(
        &example("cutting_2d.toml")
            .replace("duration = 0.026", "duration = 0.004")
            .replace("snapshots = 40", "snapshots = 4"),
        "checkpoint_every_steps = 10000",
    );
    let (whole, from) = kill_and_resume("restart-cut", &text);
    let s = summary(&whole);
    assert!(from < s["steps"].as_u64().unwrap());
    assert!(s["tools"][0]["work_j"].as_f64().unwrap() > 0.0);
}

/// The coupled particle / finite element wave (Lagrange multipliers, the all-particle
/// reference stepped beside it), killed part-way.
#[test]
fn a_killed_coupled_run_resumes_to_the_same_bytes() {
    let text = with_output(
        &example("wave_coupled_2d.toml"),
        "checkpoint_every_steps = 60",
    );
    let (whole, from) = kill_and_resume("restart-coupled", &text);
    let steps = summary(&whole)["steps"].as_u64().unwrap();
    assert!(from < steps, "{from} {steps}");
}

/// A UCS test killed before its peak: the stress-strain curve, its analysis (E, nu, the
/// peak) and the specimen pictures are those of the test that was never stopped.
#[test]
fn a_ucs_test_killed_before_its_peak_resumes_to_the_same_bytes() {
    let text = with_output(&lab_case("ucs_2d.toml", ""), "checkpoint_every_steps = 300");
    let (whole, from) = kill_and_resume("restart-ucs", &text);
    let s = summary(&whole);
    let dt = s["time_step_s"].as_f64().unwrap();
    let curve = csv_rows(&whole.join("lab_curve.csv"));
    let peak = curve
        .iter()
        .max_by(|a, b| a["stress_pa"].total_cmp(&b["stress_pa"]))
        .unwrap();
    assert!(
        (from as f64) * dt < peak["time_s"],
        "resumed at {} s, the peak is at {} s",
        from as f64 * dt,
        peak["time_s"]
    );
    assert!(s["peak_stress_pa"].as_f64().unwrap() > 0.0);
}

/// The same with parallel bonds in 3D (the bond models kept with the bonds, the cement's
/// in-plane references derived from the restored orientations): killed on 2 threads, resumed
/// on 1, every byte of the whole run's outputs.
#[test]
fn a_killed_3d_test_with_parallel_bonds_resumes_to_the_same_bytes() {
    let text = with_output(
        &lab_case("ucs_parallel_3d.toml", ""),
        "checkpoint_every_steps = 500",
    );
    let (whole, _) = kill_and_resume("restart-ucs-parallel-3d", &text);
    let s = summary(&whole);
    assert_eq!(s["bond_model"], "parallel");
    assert!(s["bonds_broken"].as_u64().unwrap() > 100);
}

/// SIGTERM (a batch scheduler's time limit) stops the run with its status and a final
/// checkpoint, from which `--resume` finishes it as if it had never stopped.
#[test]
fn sigterm_writes_a_final_checkpoint_that_resumes_to_the_same_bytes() {
    let d = tmp("restart-term");
    let case = d.join("case.toml");
    // no periodic checkpoints: the final one is the only one
    std::fs::write(&case, example("block_compression_2d.toml")).unwrap();
    let whole = d.join("whole");
    assert!(run_case(&case, &whole, &[]).status.success());
    let stopped = d.join("stopped");
    let st = interrupt(&case, &stopped, &[], "-TERM", |out| {
        out.join("history.csv").exists()
    });
    assert_eq!(st.code(), Some(143));
    assert_eq!(summary(&stopped)["status"], "terminated");
    let from = newest_checkpoint(&stopped).expect("a final checkpoint");
    assert_eq!(summary(&stopped)["steps"].as_u64(), Some(from));
    let o = lithos()
        .args(["run", case.to_str().unwrap(), "--out"])
        .arg(&stopped)
        .args(["--quiet", "--resume"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_outputs(&whole, &stopped, "sigterm");
}

/// A checkpoint of another dimension, no checkpoint at all, or another case's particles:
/// refused with a message that says so, exit code 2.
#[test]
fn a_checkpoint_that_does_not_fit_is_refused() {
    let d = tmp("restart-refuse");
    let case2 = d.join("two.toml");
    std::fs::write(
        &case2,
        with_output(&example("bond_pull_2d.toml"), "checkpoint_every_steps = 20"),
    )
    .unwrap();
    let out = d.join("out");
    assert!(run_case(&case2, &out, &[]).status.success());
    let resume = |case: &Path| {
        let o = lithos()
            .args(["run", case.to_str().unwrap(), "--out"])
            .arg(&out)
            .args(["--quiet", "--resume"])
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let case3 = d.join("three.toml");
    std::fs::write(&case3, example("settle_3d.toml")).unwrap();
    let (code, err) = resume(&case3);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("is a 2D checkpoint; the case is 3D"), "{err}");
    // the same dimension, other particles
    let other = d.join("other.toml");
    std::fs::write(&other, example("pulse_lattice_2d.toml")).unwrap();
    let (code, err) = resume(&other);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("the checkpoint does not fit the case"),
        "{err}"
    );
    // nothing to resume from
    let fresh = d.join("fresh");
    let o = lithos()
        .args(["run", case2.to_str().unwrap(), "--out"])
        .arg(&fresh)
        .args(["--quiet", "--resume"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no checkpoint to resume from"), "{err}");
}

/// A biaxial test (its isotropic stage first, then the axial loading under servo-held
/// sides), killed during its isotropic stage and, again, during the loading: the resumed
/// runs' confinement figures and curves are those of the test never stopped.
#[test]
fn a_killed_confined_test_resumes_to_the_same_bytes_from_either_stage() {
    for (every, in_stage) in [(500, true), (1500, false)] {
        let text = with_output(
            &lab_case("biaxial_2d.toml", ""),
            &format!("checkpoint_every_steps = {every}"),
        );
        let name = format!("restart-biaxial-{every}");
        let (whole, from) = kill_and_resume(&name, &text);
        let s = summary(&whole);
        let stage_steps =
            s["isotropic_stage_s"].as_f64().unwrap() / s["time_step_s"].as_f64().unwrap();
        assert!(stage_steps > 0.0);
        assert_eq!(
            (from as f64) < stage_steps,
            in_stage,
            "{name}: resumed from step {from}, the stage lasts {stage_steps:.0}"
        );
    }
}

/// Two species settling with contact dashpots (`restitution`, the damping part) killed
/// part-way: the dashpots keep no history, and their ledger halves close within the step, so
/// the resumed run is the whole run's to the byte.
#[test]
fn a_killed_damped_run_resumes_to_the_same_bytes() {
    let text = with_output(
        &example("species_settle_2d.toml")
            .replace("friction = 0.6\n", "friction = 0.6\nrestitution = 0.4\n"),
        "checkpoint_every_steps = 3000",
    );
    assert!(text.contains("restitution = 0.4"));
    let (whole, from) = kill_and_resume("restart-damped", &text);
    let s = summary(&whole);
    assert!(from < s["steps"].as_u64().unwrap());
    let damping = s["energy_j"]["dissipated_damping"].as_f64().unwrap();
    assert!(damping > 0.0, "{damping}");
}

/// A specimen generation killed during its compaction: the growth resumes from its state at
/// the checkpoint (the placement made again from the spec) and leaves the same packing, size
/// curve, pictures and summary as the generation that was never stopped.
#[test]
fn a_killed_specimen_generation_resumes_to_the_same_bytes() {
    let text = example("specimen_2d.toml")
        .replace("max = [0.02, 0.02]", "max = [0.03, 0.03]")
        .replace(
            "[specimen]",
            "[output]\ncheckpoint_every_steps = 200\n\n[specimen]",
        );
    assert!(text.contains("[0.03, 0.03]"));
    let (whole, from) = kill_and_resume("restart-specimen", &text);
    let s = summary(&whole);
    assert!(from < s["steps"].as_u64().unwrap());
    assert!(whole.join("specimen.xyzr").exists());
    // SIGTERM without periodic checkpoints: a final one, status terminated, exit 143
    let d = tmp("restart-specimen-term");
    let case = d.join("case.toml");
    std::fs::write(&case, text.replace("checkpoint_every_steps = 200\n", "")).unwrap();
    let out = d.join("out");
    let t0 = Instant::now();
    let st = interrupt(&case, &out, &[], "-TERM", |_| {
        t0.elapsed() > Duration::from_millis(300)
    });
    assert_eq!(st.code(), Some(143));
    assert_eq!(summary(&out)["status"], "terminated");
    assert!(newest_checkpoint(&out).is_some());
    let o = lithos()
        .args([
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--quiet", "--resume"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    same_outputs(&whole, &out, "specimen after SIGTERM");
}
