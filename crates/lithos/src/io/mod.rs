//! Input and output: case files, expressions, VTU/PVD, CSV, summary.json.

pub mod case;
pub mod checkpoint;
pub mod expr;
pub mod gmsh;
pub mod outdir;
pub mod plot;
pub mod vtu;

use std::io::{self, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether this process writes files (`set_writes_files`).
static WRITES_FILES: AtomicBool = AtomicBool::new(true);

/// Sets whether this process writes files, for all it runs: the processes of a split run
/// but the first compute every output alike and write none of them (the first writes them
/// once). Every writer of lithos' outputs asks `writes_files`.
pub fn set_writes_files(on: bool) {
    WRITES_FILES.store(on, Ordering::Relaxed);
}

/// Whether this process writes files (true unless `set_writes_files(false)`).
pub fn writes_files() -> bool {
    WRITES_FILES.load(Ordering::Relaxed)
}

/// Writes a file through a temporary in the same folder and a rename, so that a reader never
/// sees a half-written file and a crash leaves the previous version intact.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> io::Result<()> {
    if !writes_files() {
        return Ok(());
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp"));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_data().ok();
    }
    std::fs::rename(&tmp, path)
}

/// A CSV table: header and rows of numbers, written atomically.
pub fn write_csv(path: &Path, header: &[String], rows: &[Vec<f64>]) -> io::Result<()> {
    let mut lines = String::new();
    for r in rows {
        push_csv_row(&mut lines, r);
    }
    write_csv_text(path, header, &[lines])
}

/// Appends one row of `values` to `s` as `write_csv` writes it (`{:.10e}`, comma separated,
/// the newline included), formatted in place.
pub fn push_csv_row(s: &mut String, values: &[f64]) {
    use std::fmt::Write as _;
    for (k, v) in values.iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        // writing into a String cannot fail
        let _ = write!(s, "{v:.10e}");
    }
    s.push('\n');
}

/// A CSV file from its header and rows already formatted by `push_csv_row` (a run's
/// history keeps its rows formatted: it is rewritten at every snapshot).
pub fn write_csv_text(path: &Path, header: &[String], rows: &[String]) -> io::Result<()> {
    let mut s = header.join(",");
    s.push('\n');
    s.reserve(rows.iter().map(String::len).sum());
    for r in rows {
        s.push_str(r);
    }
    atomic_write(path, s.as_bytes())
}

/// The rows of an `x y z r [fixed]` particle file (the `kind = "file"` source; blank and `#`
/// lines skipped), each with its line's index: `[x, y, z, r, fixed]` (`fixed` 0 when
/// absent), or the line itself where it is not four or five numbers.
pub fn xyzr_rows(text: &str) -> impl Iterator<Item = (usize, Result<[f64; 5], &str>)> {
    text.lines()
        .enumerate()
        .map(|(ln, line)| (ln, line.trim()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'))
        .map(|(ln, line)| {
            let nums: Option<Vec<f64>> = line.split_whitespace().map(|s| s.parse().ok()).collect();
            let row = nums
                .filter(|v| v.len() >= 4)
                .map(|v| [v[0], v[1], v[2], v[3], v.get(4).copied().unwrap_or(0.0)]);
            (ln, row.ok_or(line))
        })
}

/// Writes a packing as `x y z r` lines (the `kind = "file"` particle source).
pub fn write_xyzr<D: crate::math::Dim>(w: &crate::world::World<D>, path: &Path) -> io::Result<()> {
    use crate::math::Vector;
    let mut s = String::from("# lithos specimen: x y z r (m)\n");
    for k in w.particles.in_id_order() {
        let x = w.particles.x[k].to3();
        s.push_str(&format!(
            "{:.12e} {:.12e} {:.12e} {:.12e}\n",
            x[0], x[1], x[2], w.particles.radius[k]
        ));
    }
    atomic_write(path, s.as_bytes())
}
