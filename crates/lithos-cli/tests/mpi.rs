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

/// What a split run does not hold yet is refused with exit code 2 and a message, once.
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
