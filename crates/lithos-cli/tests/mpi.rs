//! `mpirun -np N lithos ...` (the `mpi` feature): a run split among processes gives the bits
//! of one process. Built and run by `.ci/run` with `--features mpi`, which installs Open MPI.
#![cfg(feature = "mpi")]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// `lithos --threads 1 ARGS` on `np` processes (none: without mpirun): its exit status,
/// standard output and standard error.
fn lithos(np: Option<usize>, args: &[&str]) -> (i32, String, String) {
    let exe = env!("CARGO_BIN_EXE_lithos");
    let mut c = match np {
        Some(n) => {
            let mut c = Command::new("mpirun");
            c.args(["--oversubscribe", "-np", &n.to_string(), exe]);
            c
        }
        None => Command::new(exe),
    };
    // root in containers: Open MPI asks for both to run as root
    c.env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .args(["--threads", "1"])
        .args(args);
    let o = c.output().expect("mpirun runs (Open MPI installed)");
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `lithos bench ARGS` on `np` processes: its exit status, JSON lines and standard error.
fn bench(np: Option<usize>, args: &[&str]) -> (i32, Vec<serde_json::Value>, String) {
    let all: Vec<&str> = ["bench"].iter().chain(args).copied().collect();
    let (code, out, err) = lithos(np, &all);
    let lines = out
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    (code, lines, err)
}

/// B1 (the granular box with its frozen shell) and B2 (a bonded specimen loaded between
/// platens) split among 2 and 4 processes: the final state's digest (every particle's
/// position, velocity and spin bits), the kinetic energy, the pairs, breaks and rebuilds are
/// those of one process, printed once.
#[test]
fn b1_and_b2_split_among_processes_have_the_bits_of_one() {
    let args = ["--workloads", "B1_s,B2", "--steps", "1000"];
    let (code, one, err) = bench(None, &args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(one.len(), 2);
    assert!(one[0]["neighbour_rebuilds"].as_u64().unwrap() >= 1);
    // B2's 1000 steps load its bonds without breaking them: the breaks of a split run are
    // tested in `lithos/tests/verification/distributed.rs`
    assert!(one[1]["bonds"].as_u64().unwrap() > 10_000, "{}", one[1]);
    for np in [2, 4] {
        let (code, split, err) = bench(Some(np), &args);
        assert_eq!(code, 0, "{np} processes: {err}");
        assert_eq!(
            split.len(),
            2,
            "{np} processes: one line a workload, from rank 0"
        );
        for (a, b) in one.iter().zip(&split) {
            assert_eq!(b["ranks"], np);
            // the load of each rank: its share of the particles, some ghosts, in balance
            let owned: Vec<u64> = serde_json::from_value(b["rank_particles"].clone()).unwrap();
            assert_eq!(owned.len(), np);
            assert_eq!(owned.iter().sum::<u64>(), a["particles"].as_u64().unwrap());
            let ghosts: Vec<u64> = serde_json::from_value(b["rank_ghosts"].clone()).unwrap();
            assert!(ghosts.iter().all(|&g| g > 0), "{ghosts:?}");
            let imbalance = b["particle_imbalance"].as_f64().unwrap();
            assert!((1.0..1.1).contains(&imbalance), "{imbalance}");
            for key in [
                "state_digest",
                "kinetic_energy_j",
                "particles",
                "mobile_particles",
                "listed_pairs",
                "contacts_per_mobile_particle",
                "neighbour_rebuilds",
                "critical_time_step_s",
                "bonds_broken",
                "bonds",
            ] {
                assert_eq!(a[key], b[key], "{np} processes, {}: {key}", a["workload"]);
            }
        }
    }
}

/// Every file under `dir` by its path there, with its bytes; summary.json without its
/// timing keys (those the determinism check leaves out).
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut files = vec![];
    walk(dir, dir, &mut files);
    files
        .into_iter()
        .map(|f| {
            let bytes = std::fs::read(dir.join(&f)).unwrap();
            let name = f.to_string_lossy().into_owned();
            if name != "summary.json" {
                return (name, bytes);
            }
            let mut s: serde_json::Map<String, serde_json::Value> =
                serde_json::from_slice(&bytes).unwrap();
            s.retain(|k, _| {
                !(["wall_time_s", "loop_time_s", "stage_time_s", "threads"].contains(&k.as_str())
                    || k.ends_with("_per_s"))
            });
            (name, serde_json::to_vec_pretty(&s).unwrap())
        })
        .collect()
}

/// `mpirun -np N lithos run CASE --out DIR` of a bonded UCS test that breaks its bonds, on
/// 2 and 4 processes: the folder holds the files of one process's run, once (written by
/// rank 0), byte for byte: history.csv, bond_breaks.csv, lab_curve.csv, every VTU frame and
/// .pvd, the pictures, summary.json but for its timings.
#[test]
fn a_split_run_writes_the_files_of_one_process() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let case = root.join("examples/ucs_2d.toml");
    let tmp = std::env::temp_dir().join(format!("lithos_mpi_run_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let run = |np: Option<usize>, name: &str| {
        let out = tmp.join(name);
        let args = [
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ];
        let (code, _, err) = lithos(np, &args);
        assert_eq!(code, 0, "{np:?} processes: {err}");
        (outputs(&out), err)
    };
    let (want, _) = run(None, "one");
    let summary: serde_json::Value = serde_json::from_slice(&want["summary.json"]).unwrap();
    assert!(summary["bonds_broken"].as_u64().unwrap() > 20, "{summary}");
    for f in ["history.csv", "bond_breaks.csv", "lab_curve.csv"] {
        assert!(want.contains_key(f), "{f}: {:?}", want.keys());
    }
    for np in [2, 4] {
        let (got, err) = run(Some(np), &format!("np{np}"));
        let raw = std::fs::read(tmp.join(format!("np{np}/summary.json"))).unwrap();
        let raw: serde_json::Value = serde_json::from_slice(&raw).unwrap();
        assert_eq!(raw["stage_time_s"]["ranks"], np, "{raw}");
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want.keys().collect::<Vec<_>>(),
            "{np} processes: the files"
        );
        for (name, bytes) in &got {
            assert!(bytes == &want[name], "{np} processes: {name} differs");
        }
        // (--quiet: nothing but what went wrong, and nothing did)
        assert!(err.trim().is_empty(), "{np} processes: {err}");
    }
    let _ = std::fs::remove_dir_all(&tmp);
}

/// What a split run does not hold yet is refused with exit code 2 and one message, before
/// any output folder is made.
#[test]
fn what_cannot_be_split_is_refused() {
    let (code, lines, err) = bench(Some(2), &["--workloads", "F1_H8", "--steps", "2"]);
    assert_eq!(code, 2);
    assert!(lines.is_empty());
    assert_eq!(
        err.matches("does not hold finite elements yet").count(),
        1,
        "{err}"
    );
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let tmp = std::env::temp_dir().join(format!("lithos_mpi_refused_{}", std::process::id()));
    for (case, says) in [
        ("cutting_2d.toml", "does not hold tools yet"),
        ("specimen_2d.toml", "does not run split among processes yet"),
    ] {
        let case = root.join("examples").join(case);
        let out = tmp.join("out");
        let args = [
            "run",
            case.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        let (code, _, err) = lithos(Some(2), &args);
        assert_eq!(code, 2, "{err}");
        assert_eq!(err.matches(says).count(), 1, "{err}");
        assert!(!out.exists(), "{}", out.display());
    }
}
