//! The dependency rules of the library, read from its source: the discrete and the finite
//! elements never import each other; the physics (dem, fem, coupling, averaging, specimen, the
//! world and its step, math) never imports io or the driver; the library never imports the
//! command-line program and never prints (outside its unit tests).

use std::path::{Path, PathBuf};

fn sources(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// A file's code without its unit tests (`#[cfg(test)]` to the end, as this crate writes them)
/// and without comments.
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.split("#[cfg(test)]").next().unwrap();
    text.lines()
        .map(|l| l.split("//").next().unwrap())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The crate-relative modules a file names (`crate::fem`, `super::super::io`...), as the first
/// path segment after `crate::`.
fn crate_paths(code: &str) -> Vec<String> {
    code.match_indices("crate::")
        .map(|(i, _)| {
            code[i + 7..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        })
        .collect()
}

#[test]
fn the_layers_import_only_what_they_may() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let folder = |f: &str| sources(&src.join(f));
    let files = |names: &[&str]| names.iter().map(|n| src.join(n)).collect::<Vec<_>>();
    let mut checked = 0;
    let mut check = |paths: Vec<PathBuf>, forbidden: &[&str]| {
        assert!(!paths.is_empty());
        for p in paths {
            let c = code(&p);
            for m in crate_paths(&c) {
                assert!(
                    !forbidden.contains(&m.as_str()),
                    "{} uses crate::{m}",
                    p.display()
                );
            }
            // a parent's module reached through `super` from a sub-folder
            for m in forbidden {
                assert!(
                    !c.contains(&format!("super::super::{m}")),
                    "{} reaches {m}",
                    p.display()
                );
            }
            checked += 1;
        }
    };
    check(folder("dem"), &["fem", "coupling", "io", "run", "bench"]);
    check(folder("fem"), &["dem", "coupling", "io", "run", "bench"]);
    for physics in ["coupling", "averaging", "specimen"] {
        check(folder(physics), &["io", "run", "bench"]);
    }
    check(
        files(&["world.rs", "step.rs", "math.rs"]),
        &["io", "run", "bench"],
    );
    // the instruction sets serve both cores and know neither
    check(
        files(&["simd.rs"]),
        &["dem", "fem", "coupling", "io", "run", "bench"],
    );
    assert!(checked >= 25, "{checked} files");
}

#[test]
fn the_library_never_prints_nor_imports_the_program() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    for p in sources(&src) {
        let c = code(&p);
        for bad in [
            "println!",
            "eprintln!",
            "print!(",
            "eprint!(",
            "lithos_cli",
            "dbg!(",
        ] {
            assert!(!c.contains(bad), "{} has {bad}", p.display());
        }
    }
}

/// Every fallible library function names its error type (one per layer, thiserror): no
/// `Result<_, String>`, whose messages a caller can neither match nor map to an exit code.
#[test]
fn the_library_returns_typed_errors() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut checked = 0;
    for p in sources(&src) {
        // signatures may span lines: look at the code with its whitespace folded
        let c: String = code(&p).split_whitespace().collect::<Vec<_>>().join(" ");
        let mut rest = c.as_str();
        while let Some(i) = rest.find("Result<") {
            rest = &rest[i + 7..];
            // the Result's own arguments, to its matching `>`
            let mut depth = 1;
            let end = rest
                .char_indices()
                .find(|&(_, ch)| {
                    depth += match ch {
                        '<' => 1,
                        '>' => -1,
                        _ => 0,
                    };
                    depth == 0
                })
                .map_or(rest.len(), |(k, _)| k);
            // (a signature rustfmt splits over lines ends its arguments with a comma)
            let args = rest[..end].trim_end().trim_end_matches(',').trim_end();
            assert!(
                !args.ends_with(", String"),
                "{} returns Result<{args}>",
                p.display()
            );
            checked += 1;
        }
    }
    assert!(checked >= 50, "{checked} results");
}
