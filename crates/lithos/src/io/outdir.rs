//! The output folder: a rerun into the same folder never mixes two runs' files.
//!
//! A run leaves a manifest, `.lithos-run`, listing the files the folder held before lithos
//! first wrote there (the user's own, kept). The next run into the folder removes everything
//! else (the earlier run's outputs) before it writes. The manifest is written before the
//! first output, so a run that was killed is cleaned up as well. A folder that holds files but
//! no manifest is taken as it is, unless it holds a `summary.json`: outputs of an unknown
//! run, which lithos refuses to mix with its own.

use std::collections::BTreeSet;
use std::io;
use std::path::{Path, PathBuf};

const MANIFEST: &str = ".lithos-run";

/// Every file under `dir`, as paths relative to it.
fn files_under(dir: &Path) -> io::Result<BTreeSet<PathBuf>> {
    let mut out = BTreeSet::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d)? {
            let p = entry?.path();
            if p.is_dir() {
                stack.push(p);
            } else if let Ok(rel) = p.strip_prefix(dir) {
                out.insert(rel.to_path_buf());
            }
        }
    }
    Ok(out)
}

/// Why a folder cannot take a run's outputs.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    #[error("cannot write outputs: {0}")]
    Io(#[from] io::Error),
    /// The folder holds files that no lithos run wrote: what they are and what to do.
    #[error("{0}")]
    Foreign(String),
}

/// Makes `dir` ready for a run's outputs: created if missing; an earlier run's files removed
/// (those its manifest does not list as the user's); the manifest written. Call once per run,
/// when the case has been read and built, so that a run refused before its first step leaves
/// no folder behind.
pub fn prepare(dir: &Path) -> Result<(), OutDirError> {
    if !super::writes_files() {
        return Ok(());
    }
    let manifest = dir.join(MANIFEST);
    let keep: BTreeSet<PathBuf> = if manifest.exists() {
        let text = std::fs::read_to_string(&manifest)?;
        let keep: BTreeSet<PathBuf> = text
            .lines()
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(PathBuf::from)
            .collect();
        for f in files_under(dir)? {
            if !keep.contains(&f) && f != Path::new(MANIFEST) {
                std::fs::remove_file(dir.join(&f))?;
            }
        }
        remove_empty_dirs(dir)?;
        keep
    } else if dir.exists() {
        let present = files_under(dir)?;
        if present.contains(Path::new("summary.json")) {
            return Err(OutDirError::Foreign(format!(
                "the output folder {} holds a summary.json that no lithos manifest ({MANIFEST}) \
                 accounts for (another run's outputs); give another --out folder or empty this one",
                dir.display()
            )));
        }
        present
    } else {
        std::fs::create_dir_all(dir)?;
        BTreeSet::new()
    };
    let mut text =
        String::from("# files kept when lithos reruns into this folder (not its outputs)\n");
    for f in &keep {
        text.push_str(&f.to_string_lossy());
        text.push('\n');
    }
    super::atomic_write(&manifest, text.as_bytes())?;
    Ok(())
}

/// Removes the folders under `dir` (not `dir` itself) that are left empty.
fn remove_empty_dirs(dir: &Path) -> io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let p = entry?.path();
        if p.is_dir() {
            remove_empty_dirs(&p)?;
            if std::fs::read_dir(&p)?.next().is_none() {
                std::fs::remove_dir(&p)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("lithos-outdir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_rerun_removes_the_earlier_runs_files_and_keeps_the_users() {
        let d = scratch("rerun");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("notes.txt"), "mine").unwrap();
        prepare(&d).unwrap();
        // a first run's outputs
        std::fs::create_dir_all(d.join("vtk")).unwrap();
        std::fs::write(d.join("vtk/particles_0.vtu"), "x").unwrap();
        std::fs::write(d.join("summary.json"), "{}").unwrap();
        std::fs::write(d.join("bond_breaks.csv"), "x").unwrap();
        prepare(&d).unwrap();
        let left = files_under(&d).unwrap();
        let want: BTreeSet<PathBuf> = ["notes.txt", MANIFEST].iter().map(PathBuf::from).collect();
        assert_eq!(left, want);
        assert!(!d.join("vtk").exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_folder_with_unaccounted_outputs_is_refused_and_a_new_one_created() {
        let d = scratch("foreign");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("summary.json"), "{}").unwrap();
        assert!(matches!(prepare(&d), Err(OutDirError::Foreign(_))));
        assert!(d.join("summary.json").exists());
        std::fs::remove_dir_all(&d).unwrap();
        let fresh = scratch("fresh").join("deeper");
        prepare(&fresh).unwrap();
        assert!(fresh.join(MANIFEST).exists());
        std::fs::remove_dir_all(fresh.parent().unwrap()).unwrap();
    }
}
