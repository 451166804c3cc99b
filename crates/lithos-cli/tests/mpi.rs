//! `mpirun -np N lithos ...` (the `mpi` feature): a run split among processes gives the bits
//! of one process. Built and run by `.ci/run` with `--features mpi`, which installs Open MPI.
#![cfg(feature = "mpi")]

use std::process::Command;

/// `lithos --threads 1 bench ARGS` on `np` processes (none: without mpirun), its exit status
/// and its JSON lines.
fn bench(np: Option<usize>, args: &[&str]) -> (i32, Vec<serde_json::Value>, String) {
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
        .args(["--threads", "1", "bench"])
        .args(args);
    let o = c.output().expect("mpirun runs (Open MPI installed)");
    let lines = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    (
        o.status.code().unwrap_or(-1),
        lines,
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// B1 (the granular box with its frozen shell) split among 2 and 4 processes: the final
/// state's digest (every particle's position, velocity and spin bits), the kinetic energy,
/// the pairs and rebuilds are those of one process, printed once.
#[test]
fn b1_split_among_processes_has_the_bits_of_one() {
    let args = ["--workloads", "B1_s", "--steps", "400"];
    let (code, one, err) = bench(None, &args);
    assert_eq!(code, 0, "{err}");
    assert_eq!(one.len(), 1);
    assert!(one[0]["neighbour_rebuilds"].as_u64().unwrap() >= 1);
    for np in [2, 4] {
        let (code, split, err) = bench(Some(np), &args);
        assert_eq!(code, 0, "{np} processes: {err}");
        assert_eq!(split.len(), 1, "{np} processes: one line, from rank 0");
        let (a, b) = (&one[0], &split[0]);
        assert_eq!(b["ranks"], np);
        for key in [
            "state_digest",
            "kinetic_energy_j",
            "particles",
            "mobile_particles",
            "listed_pairs",
            "contacts_per_mobile_particle",
            "neighbour_rebuilds",
            "critical_time_step_s",
        ] {
            assert_eq!(a[key], b[key], "{np} processes: {key}");
        }
    }
}

/// What a split run does not hold yet is refused with exit code 2 and a message, once.
#[test]
fn what_cannot_be_split_is_refused() {
    let (code, lines, err) = bench(Some(2), &["--workloads", "B2", "--steps", "2"]);
    assert_eq!(code, 2);
    assert!(lines.is_empty());
    assert_eq!(err.matches("does not hold bonds yet").count(), 1, "{err}");
    let exe = env!("CARGO_BIN_EXE_lithos");
    let o = Command::new("mpirun")
        .args([
            "--oversubscribe",
            "-np",
            "2",
            exe,
            "run",
            "no_such_case.toml",
        ])
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(
        err.matches("does not run split among processes yet")
            .count(),
        1,
        "{err}"
    );
}
