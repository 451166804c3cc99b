//! Helpers shared by the command-line tests: run the program as a user would.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub fn lithos() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lithos"))
}

/// A fresh folder for one test, inside the build's own folder for test data (cargo's
/// `CARGO_TARGET_TMPDIR`), so that the runs' outputs stay with the build and `cargo clean`
/// removes them, not in the system's temporary folder.
pub fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("lithos-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The command `lithos [GLOBAL] run CASE --out OUT --quiet`.
pub fn case_command(case: &Path, out: &Path, global: &[&str]) -> Command {
    let mut c = lithos();
    c.args(global).args([
        "run",
        case.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    c
}

/// The same, run and waited for.
pub fn run_case(case: &Path, out: &Path, global: &[&str]) -> std::process::Output {
    case_command(case, out, global).output().unwrap()
}

/// Runs a case text; returns (exit code, stderr, output folder).
pub fn run_text(name: &str, text: &str) -> (i32, String, PathBuf) {
    let d = tmp(name);
    let case = d.join("case.toml");
    std::fs::write(&case, text).unwrap();
    let out = d.join("out");
    let o = run_case(&case, &out, &[]);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        out,
    )
}

/// Runs `lithos run CASE --out <tmp>/<tag> --quiet` from the project's root (cases given
/// relative to it), requires success and returns the output folder.
pub fn run_ok(case: &str, tag: &str) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = tmp(tag);
    let o = lithos()
        .current_dir(&root)
        .args(["run", case, "--out", out.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{case}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

pub fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// An example case with its specimen path made absolute and `extra` lines appended to
/// its `[test]` section.
pub fn lab_case(example: &str, extra: &str) -> String {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let text = std::fs::read_to_string(root.join(example)).unwrap();
    let text = text.replace(
        "path = \"specimens/",
        &format!("path = \"{}/specimens/", root.display()),
    );
    text.replace("[test]\n", &format!("[test]\n{extra}\n"))
}

pub fn lab_run(name: &str, text: &str) -> serde_json::Value {
    let (code, err, out) = run_text(name, text);
    assert_eq!(code, 0, "{err}");
    summary(&out)
}

/// Runs a case text with options before the subcommand (`--threads 2`); requires success and
/// returns the output folder.
pub fn run_text_with(name: &str, text: &str, global: &[&str]) -> PathBuf {
    let d = tmp(name);
    let case = d.join("case.toml");
    std::fs::write(&case, text).unwrap();
    let out = d.join("out");
    let o = run_case(&case, &out, global);
    assert!(
        o.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// The rows of a CSV file as maps from column name to value (the numeric ones).
pub fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, f64>> {
    csv_text_rows(path)
        .into_iter()
        .map(|r| {
            r.into_iter()
                .filter_map(|(h, v)| v.parse::<f64>().ok().map(|x| (h, x)))
                .collect()
        })
        .collect()
}

/// summary.json without the keys that time the run or name its threads.
pub fn summary_without_timing(out: &Path) -> serde_json::Value {
    let mut s = summary(out);
    let m = s.as_object_mut().unwrap();
    m.retain(|k, _| {
        !(k == "wall_time_s"
            || k == "loop_time_s"
            || k == "stage_time_s"
            || k == "threads"
            || k.ends_with("_per_s"))
    });
    s
}

/// The rows of a CSV file as maps from column name to the text of its value.
pub fn csv_text_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.to_string())
        .collect();
    lines
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(|v| v.to_string()))
                .collect()
        })
        .collect()
}

/// Starts the case, waits until `ready(out)` holds, and sends `signal` while it still runs;
/// returns the exit status.
pub fn interrupt(
    case: &Path,
    out: &Path,
    global: &[&str],
    signal: &str,
    ready: impl Fn(&Path) -> bool,
) -> std::process::ExitStatus {
    let mut child = case_command(case, out, global).spawn().unwrap();
    let t0 = std::time::Instant::now();
    while !ready(out) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be interrupted"
        );
        assert!(
            t0.elapsed() < std::time::Duration::from_secs(120),
            "nothing to wait for"
        );
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before it could be interrupted"
    );
    let pid = child.id().to_string();
    let sent = std::process::Command::new("kill")
        .args([signal, &pid])
        .status()
        .unwrap();
    assert!(sent.success());
    child.wait().unwrap()
}

/// `lithos [GLOBAL] run CASE --out OUT --quiet --resume`, required to succeed.
pub fn resume(case: &Path, out: &Path, global: &[&str]) {
    let o = case_command(case, out, global)
        .arg("--resume")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Every file of a run's folder but its checkpoints, relative to it.
pub fn outputs(dir: &Path) -> std::collections::BTreeSet<PathBuf> {
    let mut out = std::collections::BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(dir).unwrap().to_path_buf();
            if rel.starts_with("checkpoints") {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(rel);
            }
        }
    }
    out
}

/// Both folders hold the same files with the same bytes; summary.json the same keys and
/// values but the timing ones.
pub fn same_outputs(a: &Path, b: &Path, what: &str) {
    let (fa, fb) = (outputs(a), outputs(b));
    assert_eq!(fa, fb, "{what}: the files differ");
    assert!(fa.len() > 5, "{what}: {fa:?}");
    for f in &fa {
        if f == Path::new("summary.json") {
            continue;
        }
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{what}: {} differs",
            f.display()
        );
    }
    assert_eq!(
        summary_without_timing(a),
        summary_without_timing(b),
        "{what}: summary.json"
    );
}
