//! A mutational fuzzer for the input parsers, on the stable toolchain (cargo-fuzz and its
//! libFuzzer need nightly). For each target it takes the seeds in `fuzz/corpus/TARGET/`,
//! mutates them (bit flips, byte insertions and deletions, splices of the seeds and of a
//! dictionary of tokens that break parsers: huge, negative and non-finite numbers, brackets,
//! quotes, keys), and feeds each result to the parser as a user's file would reach it. A
//! panic is a failure: the input is saved to `fuzz/crashes/TARGET/` and the run ends with
//! exit code 1. Inputs that give an error message not seen before join the corpus in memory
//! (a crude measure of new paths) and, with `--save`, on disk.
//!
//! Targets: `case` (a case file, read and built into a world in 2D and 3D), `gmsh` (a Gmsh
//! mesh read as 2D and 3D), `particles` (a `kind = "file"` particle list), `bonds` (a bond
//! file of `[bonds] file`).
//!
//! Usage: `cargo run --release --features lithos/fuzz --example fuzz_inputs -- TARGET SECONDS
//! [--save]`; `fuzz/run.sh`
//! runs every target for ten minutes.

use lithos::io::case::CaseFile;
use lithos::{D2, D3};
use rand::{RngExt, SeedableRng};
use std::collections::HashSet;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

const TOKENS: &[&str] = &[
    "=",
    "[",
    "]",
    "{",
    "}",
    "\"",
    ",",
    "\n",
    "#",
    ".",
    "-",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "0",
    "-1",
    "18446744073709551616",
    "4294967296",
    "1e20",
    "true",
    "false",
    "[[particles]]",
    "[bonds]",
    "[[walls]]",
    "[fem]",
    "[coupling]",
    "[test]",
    "[specimen]",
    "[averaging]",
    "[initial]",
    "kind = \"lattice\"",
    "kind = \"random\"",
    "count = ",
    "radius = ",
    "dimension = 3",
    "dimension = 2",
    "job = \"ucs\"",
    "$Nodes",
    "$EndNodes",
    "$Elements",
    "$EndElements",
    "$PhysicalNames",
    "$MeshFormat",
    "4.1 0 8",
    "x",
    "sin(",
    "1/0",
    "0/0",
];

fn mutate(rng: &mut rand_pcg::Pcg64, seeds: &[Vec<u8>], input: &[u8]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..rng.random_range(1..8) {
        let at = if v.is_empty() {
            0
        } else {
            rng.random_range(0..=v.len())
        };
        match rng.random_range(0..7) {
            0 if !v.is_empty() => {
                let k = rng.random_range(0..v.len());
                v[k] ^= 1 << rng.random_range(0..8);
            }
            1 => v.insert(at, rng.random::<u8>()),
            2 if !v.is_empty() => {
                let end = (at + rng.random_range(1..16)).min(v.len());
                v.drain(at.min(end)..end);
            }
            3 | 4 => {
                let t = TOKENS[rng.random_range(0..TOKENS.len())].as_bytes();
                v.splice(at..at, t.iter().copied());
            }
            5 => {
                // a slice of another seed
                let s = &seeds[rng.random_range(0..seeds.len())];
                if !s.is_empty() {
                    let a = rng.random_range(0..s.len());
                    let b = (a + rng.random_range(1..64)).min(s.len());
                    v.splice(at..at, s[a..b].iter().copied());
                }
            }
            _ => {
                // replace a number by a token
                if let Some(k) = (at..v.len()).find(|&k| v[k].is_ascii_digit()) {
                    let e = (k..v.len())
                        .find(|&e| {
                            !(v[e].is_ascii_digit() || v[e] == b'.' || v[e] == b'e' || v[e] == b'-')
                        })
                        .unwrap_or(v.len());
                    let t = TOKENS[rng.random_range(0..TOKENS.len())].as_bytes();
                    v.splice(k..e, t.iter().copied());
                }
            }
        }
    }
    v
}

/// A case file reading the fuzzed file as particles or bonds (written beside it).
const FILE_CASE: &str = r#"
dimension = 2
[time]
steps = 1
[contact]
kn = 1e7
kt = 2e6
friction = 0.5
[[particles]]
kind = "file"
path = "particles.xyzr"
density = 2500.0
"#;

fn examples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

/// Feeds one input to the target; the error message (none if accepted).
fn run_target(target: &str, input: &[u8], dir: &Path) -> Option<String> {
    let text = String::from_utf8_lossy(input);
    // the world of the case's dimension, as `lithos run` builds it (the other refuses it)
    let build = |cf: &CaseFile| -> Option<String> {
        let r2 = lithos::run::build::build_world::<D2>(cf)
            .err()
            .map(|e| e.to_string());
        let r3 = lithos::run::build::build_world::<D3>(cf)
            .err()
            .map(|e| e.to_string());
        match cf.case.dimension {
            2 => r2,
            3 => r3,
            _ => r2.or(r3),
        }
    };
    match target {
        // relative to the examples, so that the seeds' specimen and mesh paths resolve
        "case" => match CaseFile::parse(&text, "fuzz.toml", &examples_dir()) {
            Ok(cf) => build(&cf),
            Err(e) => Some(e.to_string()),
        },
        "gmsh" => {
            let p = dir.join("mesh.msh");
            std::fs::write(&p, input).ok()?;
            // accepted when it reads in either dimension
            let a = lithos::io::gmsh::read_msh(&p, 2).err();
            let b = lithos::io::gmsh::read_msh(&p, 3).err();
            a.and(b).map(|e| e.to_string())
        }
        "particles" => {
            std::fs::write(dir.join("particles.xyzr"), input).ok()?;
            let cf = CaseFile::parse(FILE_CASE, "fuzz.toml", dir).ok()?;
            build(&cf)
        }
        "bonds" => {
            std::fs::write(
                dir.join("particles.xyzr"),
                "0 0 0 1e-3\n2e-3 0 0 1e-3\n0 2e-3 0 1e-3\n",
            )
            .ok()?;
            std::fs::write(dir.join("pairs.bonds"), input).ok()?;
            let case = format!(
                "{FILE_CASE}[bonds]\nfile = \"pairs.bonds\"\nkn = 1e7\nkt = 2e6\nstrength_normal = 1.0\nstrength_tangential = 1.0\n"
            );
            let cf = CaseFile::parse(&case, "fuzz.toml", dir).ok()?;
            build(&cf)
        }
        _ => panic!("unknown target {target}"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(target), Some(secs)) = (args.get(1), args.get(2).and_then(|s| s.parse::<f64>().ok()))
    else {
        eprintln!(
            "usage: fuzz_inputs TARGET SECONDS [--save]   (targets: case, gmsh, particles, bonds)"
        );
        std::process::exit(2);
    };
    let save = args.iter().any(|a| a == "--save");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz");
    let corpus_dir = root.join("corpus").join(target);
    let mut seeds: Vec<Vec<u8>> = std::fs::read_dir(&corpus_dir)
        .map(|rd| {
            let mut paths: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
            paths.sort();
            paths.iter().filter_map(|p| std::fs::read(p).ok()).collect()
        })
        .unwrap_or_default();
    if seeds.is_empty() {
        eprintln!("no seeds in {}", corpus_dir.display());
        std::process::exit(2);
    }
    let work = std::env::temp_dir().join(format!("lithos-fuzz-{target}-{}", std::process::id()));
    std::fs::create_dir_all(&work).unwrap();
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = rand_pcg::Pcg64::seed_from_u64(0x11705);
    let mut seen: HashSet<String> = HashSet::new();
    let (t0, mut runs, mut accepted) = (Instant::now(), 0u64, 0u64);
    while t0.elapsed().as_secs_f64() < secs {
        let base = seeds[rng.random_range(0..seeds.len())].clone();
        let input = mutate(&mut rng, &seeds, &base);
        runs += 1;
        match catch_unwind(AssertUnwindSafe(|| run_target(target, &input, &work))) {
            Ok(None) => accepted += 1,
            Ok(Some(msg)) => {
                // the message's shape, numbers and paths aside
                let shape: String = msg
                    .chars()
                    .filter(|c| c.is_alphabetic() || *c == ' ')
                    .take(80)
                    .collect();
                if seen.insert(shape) && seeds.len() < 5000 {
                    if save {
                        let p = corpus_dir.join(format!("found-{:06}", seen.len()));
                        let _ = std::fs::write(p, &input);
                    }
                    seeds.push(input);
                }
            }
            Err(_) => {
                let dir = root.join("crashes").join(target);
                std::fs::create_dir_all(&dir).unwrap();
                let p = dir.join(format!("crash-{runs}"));
                std::fs::write(&p, &input).unwrap();
                eprintln!("{target}: PANIC on input {} (run {runs})", p.display());
                std::process::exit(1);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&work);
    println!(
        "{target}: {runs} inputs in {:.0} s, {accepted} accepted, {} distinct errors, no panic",
        t0.elapsed().as_secs_f64(),
        seen.len()
    );
}
