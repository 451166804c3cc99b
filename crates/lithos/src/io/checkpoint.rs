//! Checkpoint files: `OUT/checkpoints/checkpoint_<step>.lck`.
//!
//! A checkpoint is a fixed header and a postcard body. The header names the format version,
//! the dimension, the program version and the job, so that a checkpoint of another kind is
//! refused before its body is read. postcard (serde's compact binary format: varints, no
//! field names) keeps a checkpoint near the size of the arrays it holds. Files are written
//! through a temporary and a rename; the newest two are kept, so that a crash while writing
//! one leaves the one before it whole.

use serde::{de::DeserializeOwned, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Bumped whenever the body's layout changes: an older checkpoint is then refused.
// 2: particles carry their species; 3: contact laws of parts (walls hold theirs); 4: bonds
// hold a registered bond part, contact laws a damping part; 6: particles carry their slot in
// the run's order (a split run's chunks).
pub const FORMAT_VERSION: u32 = 6;
const MAGIC: &[u8; 8] = b"LITHOSCK";
/// How many checkpoints a run keeps.
pub const KEEP: usize = 2;

/// The header, as read back.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Header {
    pub format_version: u32,
    pub dimension: u32,
    pub program_version: String,
    pub job: String,
    pub step: u64,
}

#[derive(Debug, Error)]
pub enum CheckpointError {
    #[error("cannot read or write checkpoint {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path} is not a lithos checkpoint (no header)")]
    NotACheckpoint { path: PathBuf },
    #[error(
        "{path} has checkpoint format version {found}; this lithos ({program}) reads version \
         {FORMAT_VERSION}: rerun the case from its start"
    )]
    Version {
        path: PathBuf,
        found: u32,
        program: String,
    },
    #[error("{path} is a {found}D checkpoint; the case is {expected}D")]
    Dimension {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    #[error("{path} is a checkpoint of job \"{found}\"; the case's job is \"{expected}\"")]
    Job {
        path: PathBuf,
        found: String,
        expected: String,
    },
    #[error("{path} is damaged: {what}")]
    Damaged { path: PathBuf, what: String },
    #[error("no checkpoint to resume from in {dir} (a run writes them with [output] checkpoint_every_steps or checkpoint_every_s, and on Ctrl-C or SIGTERM)")]
    None { dir: PathBuf },
}

/// The folder of a run's checkpoints.
pub fn dir_of(out_dir: &Path) -> PathBuf {
    out_dir.join("checkpoints")
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |source| CheckpointError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The checkpoints in `dir`, oldest first, by the step in their name.
fn list(dir: &Path) -> Vec<(u64, PathBuf)> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return vec![];
    };
    let mut found: Vec<(u64, PathBuf)> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let step = name
                .strip_prefix("checkpoint_")?
                .strip_suffix(".lck")?
                .parse()
                .ok()?;
            Some((step, e.path()))
        })
        .collect();
    found.sort();
    found
}

/// The step of the newest checkpoint in `dir`, if any.
pub fn newest_step(dir: &Path) -> Option<u64> {
    list(dir).pop().map(|(s, _)| s)
}

/// Writes a checkpoint of `body` at `header.step` into `dir` and removes all but the newest
/// [`KEEP`]. Returns the file's path and size in bytes.
pub fn write<T: Serialize>(
    dir: &Path,
    header: &Header,
    body: &T,
) -> Result<(PathBuf, usize), CheckpointError> {
    let path = dir.join(format!("checkpoint_{:012}.lck", header.step));
    let damaged = |e: postcard::Error| CheckpointError::Damaged {
        path: path.clone(),
        what: e.to_string(),
    };
    let mut bytes = MAGIC.to_vec();
    bytes.extend(postcard::to_stdvec(header).map_err(damaged)?);
    bytes.extend(postcard::to_stdvec(body).map_err(damaged)?);
    if !super::writes_files() {
        return Ok((path, bytes.len()));
    }
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    super::atomic_write(&path, &bytes).map_err(io_err(&path))?;
    let all = list(dir);
    for (_, old) in all.iter().take(all.len().saturating_sub(KEEP)) {
        std::fs::remove_file(old).map_err(io_err(old))?;
    }
    Ok((path, bytes.len()))
}

/// Reads the newest checkpoint in `dir`, checking its header against the case's dimension
/// and job before its body.
pub fn read_newest<T: DeserializeOwned>(
    dir: &Path,
    dimension: u32,
    job: &str,
) -> Result<(Header, T), CheckpointError> {
    let Some((_, path)) = list(dir).pop() else {
        return Err(CheckpointError::None {
            dir: dir.to_path_buf(),
        });
    };
    let bytes = std::fs::read(&path).map_err(io_err(&path))?;
    let Some(rest) = bytes.strip_prefix(MAGIC.as_slice()) else {
        return Err(CheckpointError::NotACheckpoint { path });
    };
    let damaged = |e: postcard::Error, path: &Path| CheckpointError::Damaged {
        path: path.to_path_buf(),
        what: e.to_string(),
    };
    // the version first, alone: a later format may lay out the rest of the header otherwise
    let (found, _) = postcard::take_from_bytes::<u32>(rest).map_err(|e| damaged(e, &path))?;
    if found != FORMAT_VERSION {
        return Err(CheckpointError::Version {
            path,
            found,
            program: env!("CARGO_PKG_VERSION").to_string(),
        });
    }
    let (header, body) =
        postcard::take_from_bytes::<Header>(rest).map_err(|e| damaged(e, &path))?;
    if header.dimension != dimension {
        return Err(CheckpointError::Dimension {
            path,
            found: header.dimension,
            expected: dimension,
        });
    }
    if header.job != job {
        return Err(CheckpointError::Job {
            path,
            found: header.job,
            expected: job.to_string(),
        });
    }
    let body = postcard::from_bytes(body).map_err(|e| damaged(e, &path))?;
    Ok((header, body))
}

/// A header for this program.
pub fn header(dimension: usize, job: &str, step: u64) -> Header {
    Header {
        format_version: FORMAT_VERSION,
        dimension: dimension as u32,
        program_version: env!("CARGO_PKG_VERSION").to_string(),
        job: job.to_string(),
        step,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("lithos-ckpt-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn keeps_the_newest_two_and_reads_the_newest_back() {
        let d = scratch("keep");
        for step in [10u64, 20, 30] {
            write(&d, &header(3, "simulation", step), &vec![step as f64; 4]).unwrap();
        }
        assert_eq!(list(&d).iter().map(|e| e.0).collect::<Vec<_>>(), [20, 30]);
        let (h, body): (Header, Vec<f64>) = read_newest(&d, 3, "simulation").unwrap();
        assert_eq!((h.step, body), (30, vec![30.0; 4]));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn refuses_another_dimension_version_or_job() {
        let d = scratch("refuse");
        write(&d, &header(2, "simulation", 5), &1u8).unwrap();
        let e = read_newest::<u8>(&d, 3, "simulation").unwrap_err();
        assert!(
            matches!(
                e,
                CheckpointError::Dimension {
                    found: 2,
                    expected: 3,
                    ..
                }
            ),
            "{e}"
        );
        let e = read_newest::<u8>(&d, 2, "ucs").unwrap_err();
        assert!(matches!(e, CheckpointError::Job { .. }), "{e}");
        let mut h = header(2, "simulation", 6);
        h.format_version = FORMAT_VERSION + 1;
        write(&d, &h, &1u8).unwrap();
        let e = read_newest::<u8>(&d, 2, "simulation").unwrap_err();
        assert!(matches!(e, CheckpointError::Version { .. }), "{e}");
        std::fs::write(d.join("checkpoint_000000000007.lck"), b"garbage").unwrap();
        let e = read_newest::<u8>(&d, 2, "simulation").unwrap_err();
        assert!(matches!(e, CheckpointError::NotACheckpoint { .. }), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
        let e = read_newest::<u8>(&d, 2, "simulation").unwrap_err();
        assert!(matches!(e, CheckpointError::None { .. }), "{e}");
    }
}
