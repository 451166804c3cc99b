//! The Python module's tests (pytest, `crates/lithos-py/tests/test_*.py`), run by `cargo test`
//! so that the one test command covers them; here, beside the command-line program that they
//! compare the module with.
//!
//! The module is built as a user builds it (maturin, release) into a virtual environment under
//! `target/python`, with NumPy and pytest from PyPI. Set `LITHOS_SKIP_PYTHON=1` to leave them
//! out on a machine without Python or without access to PyPI (CI never does).

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(what: &str, cmd: &mut Command) {
    eprintln!("python tests: {what}");
    let status = cmd
        .status()
        .unwrap_or_else(|e| panic!("{what}: cannot start {:?}: {e}", cmd.get_program()));
    assert!(status.success(), "{what} failed ({status})");
}

#[test]
fn python_module_tests() {
    if std::env::var_os("LITHOS_SKIP_PYTHON").is_some_and(|v| v == "1") {
        eprintln!("python tests: left out (LITHOS_SKIP_PYTHON=1)");
        return;
    }
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("the workspace root");
    let crate_dir = repo.join("crates").join("lithos-py");
    // a target folder of its own: the release build does not wait on this test's lock
    let target = repo.join("target").join("python");
    let venv = target.join("venv");
    let python = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
    let py: PathBuf = venv.join("bin").join("python");
    if !py.exists() {
        run(
            "making the virtual environment",
            Command::new(&python).args(["-m", "venv"]).arg(&venv),
        );
    }
    run(
        "installing maturin, numpy and pytest",
        Command::new(&py).args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "maturin>=1.9,<2",
            "numpy",
            "pytest",
        ]),
    );
    run(
        "building the module (maturin develop --release)",
        Command::new(venv.join("bin").join("maturin"))
            .args(["develop", "--release", "--quiet", "--manifest-path"])
            .arg(crate_dir.join("Cargo.toml"))
            .env("VIRTUAL_ENV", &venv)
            .env("CARGO_TARGET_DIR", &target),
    );
    run(
        "pytest",
        Command::new(&py)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(crate_dir.join("tests"))
            .env("LITHOS_BIN", env!("CARGO_BIN_EXE_lithos"))
            .current_dir(repo),
    );
}
