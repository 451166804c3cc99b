//! The Python module's tests (pytest, `crates/lithos-py/tests/test_*.py`), run by `cargo test`
//! so that the one test command covers them; here, beside the command-line program that they
//! compare the module with.
//!
//! The module is built by cargo with the other tests: it is this crate's dev-dependency, so
//! that one resolution of features gives one `lithos` library for all (built on its own, the
//! module resolved other features of the proc-macro crates and compiled `lithos` again: 3 of
//! CI's minutes with maturin's release build, 2 with cargo's). Linked as an extension module
//! without libpython (`.cargo/config.toml`), it is laid out here as the package that `pip
//! install ./crates/lithos-py` installs (`python/lithos` with the compiled `_lithos` beside
//! it) under `target/python/site`; NumPy and pytest come from PyPI into a virtual environment
//! under `target/python`. Another interpreter than `python3`: set both `PYTHON` (the
//! environment's) and `PYO3_PYTHON` (the module's). Set `LITHOS_SKIP_PYTHON=1` to leave the
//! run out on a machine without pip or without access to PyPI (CI never does; the build
//! itself needs a Python 3 interpreter, which PyO3 asks for its configuration).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The name cargo gives the compiled module (a `cdylib` named `_lithos`).
#[cfg(target_os = "windows")]
const COMPILED: &str = "_lithos.dll";
#[cfg(target_os = "macos")]
const COMPILED: &str = "lib_lithos.dylib";
#[cfg(not(any(target_os = "windows", target_os = "macos")))]
const COMPILED: &str = "lib_lithos.so";

fn run(what: &str, cmd: &mut Command) {
    eprintln!("python tests: {what}");
    let status = cmd
        .status()
        .unwrap_or_else(|e| panic!("{what}: cannot start {:?}: {e}", cmd.get_program()));
    assert!(status.success(), "{what} failed ({status})");
}

fn output(what: &str, cmd: &mut Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start {:?}: {e}", cmd.get_program()));
    assert!(out.status.success(), "{what} failed ({})", out.status);
    String::from_utf8(out.stdout)
        .expect("UTF-8")
        .trim()
        .to_string()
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
        "installing numpy and pytest",
        Command::new(&py).args([
            "-m",
            "pip",
            "install",
            "--quiet",
            "--disable-pip-version-check",
            "numpy>=1.21",
            "pytest",
        ]),
    );
    // the compiled module: built with this test as its dev-dependency, beside it in
    // target/<profile>/deps (for the `python3` on the path, or `PYO3_PYTHON`)
    let exe = std::env::current_exe().expect("the test's path");
    let deps = exe.parent().expect("target/<profile>/deps");
    // the package as pip lays it out: the Python sources, the compiled module beside them
    let site = target.join("site");
    let package = site.join("lithos");
    let _ = std::fs::remove_dir_all(&package);
    std::fs::create_dir_all(&package).expect("target/python/site/lithos");
    let sources = crate_dir.join("python").join("lithos");
    for entry in std::fs::read_dir(&sources).expect("python/lithos") {
        let path = entry.expect("a package file").path();
        let keep = matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("py" | "pyi" | "typed")
        );
        if keep {
            std::fs::copy(&path, package.join(path.file_name().expect("a name")))
                .expect("copying the package");
        }
    }
    let suffix = output(
        "asking Python for its module suffix",
        Command::new(&py).args([
            "-c",
            "import sysconfig; print(sysconfig.get_config_var('EXT_SUFFIX'))",
        ]),
    );
    std::fs::copy(
        deps.join(COMPILED),
        package.join(format!("_lithos{suffix}")),
    )
    .expect("the compiled module");
    run(
        "pytest",
        Command::new(&py)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(crate_dir.join("tests"))
            .env("PYTHONPATH", &site)
            .env("LITHOS_BIN", env!("CARGO_BIN_EXE_lithos"))
            .current_dir(repo),
    );
}
