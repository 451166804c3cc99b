//! VTU (unstructured grid, appended raw binary) and PVD (time series) writers.
//!
//! Written by hand because vtkio cannot write appended binary data or .pvd collections;
//! the format is small: an XML header describing arrays by byte offset into one appended
//! block, each array preceded by its byte count as UInt64 (`header_type="UInt64"`).

use super::atomic_write;
use std::io;
use std::path::Path;

/// VTK cell types used by lithos.
pub const VTK_VERTEX: u8 = 1;
pub const VTK_LINE: u8 = 3;
pub const VTK_TRIANGLE: u8 = 5;
pub const VTK_POLYGON: u8 = 7;

/// One data array attached to points or cells.
pub struct DataArray<'a> {
    pub name: &'a str,
    pub components: usize,
    pub values: ArrayValues<'a>,
}

pub enum ArrayValues<'a> {
    F64(&'a [f64]),
    I64(&'a [i64]),
}

impl ArrayValues<'_> {
    fn bytes(&self) -> Vec<u8> {
        match self {
            ArrayValues::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            ArrayValues::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
        }
    }
    fn vtk_type(&self) -> &'static str {
        match self {
            ArrayValues::F64(_) => "Float64",
            ArrayValues::I64(_) => "Int64",
        }
    }
}

/// An unstructured grid: points (always 3 components), cells by connectivity.
pub struct Grid<'a> {
    pub points: &'a [f64],
    pub connectivity: &'a [i64],
    pub offsets: &'a [i64],
    pub types: &'a [u8],
    pub point_data: Vec<DataArray<'a>>,
    pub cell_data: Vec<DataArray<'a>>,
}

/// Writes `grid` to `path` (atomically).
pub fn write_vtu(path: &Path, grid: &Grid) -> io::Result<()> {
    let n_points = grid.points.len() / 3;
    let n_cells = grid.types.len();
    let mut xml = String::new();
    let mut blob: Vec<u8> = Vec::new();
    let mut push = |xml: &mut String, name: &str, ty: &str, comps: usize, bytes: Vec<u8>| {
        xml.push_str(&format!(
            "        <DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"appended\" offset=\"{}\"/>\n",
            blob.len()
        ));
        blob.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
        blob.extend_from_slice(&bytes);
    };
    xml.push_str("<?xml version=\"1.0\"?>\n");
    xml.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n");
    xml.push_str("  <UnstructuredGrid>\n");
    xml.push_str(&format!(
        "    <Piece NumberOfPoints=\"{n_points}\" NumberOfCells=\"{n_cells}\">\n"
    ));
    for (tag, arrays) in [
        ("PointData", &grid.point_data),
        ("CellData", &grid.cell_data),
    ] {
        xml.push_str(&format!("      <{tag}>\n"));
        for a in arrays {
            push(
                &mut xml,
                a.name,
                a.values.vtk_type(),
                a.components,
                a.values.bytes(),
            );
        }
        xml.push_str(&format!("      </{tag}>\n"));
    }
    xml.push_str("      <Points>\n");
    push(
        &mut xml,
        "Points",
        "Float64",
        3,
        ArrayValues::F64(grid.points).bytes(),
    );
    xml.push_str("      </Points>\n      <Cells>\n");
    push(
        &mut xml,
        "connectivity",
        "Int64",
        1,
        ArrayValues::I64(grid.connectivity).bytes(),
    );
    push(
        &mut xml,
        "offsets",
        "Int64",
        1,
        ArrayValues::I64(grid.offsets).bytes(),
    );
    push(&mut xml, "types", "UInt8", 1, grid.types.to_vec());
    xml.push_str("      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n");
    xml.push_str("  <AppendedData encoding=\"raw\">\n   _");
    let mut out = xml.into_bytes();
    out.extend_from_slice(&blob);
    out.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
    atomic_write(path, &out)
}

/// Writes a .pvd collection listing `(time, file name relative to the .pvd)` (atomically).
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> io::Result<()> {
    let parts: Vec<(f64, u32, String)> = entries.iter().map(|(t, f)| (*t, 0, f.clone())).collect();
    write_pvd_parts(path, &parts)
}

/// Writes a .pvd collection of several parts per time, `(time, part, file)`: ParaView opens
/// it as one multiblock series (particles, bonds and mesh together).
pub fn write_pvd_parts(path: &Path, entries: &[(f64, u32, String)]) -> io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, part, f) in entries {
        s.push_str(&format!(
            "    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"{part}\" file=\"{f}\"/>\n"
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    atomic_write(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reads back the appended block: every array's offset must point at a UInt64 byte count
    /// followed by exactly that many bytes, the next array starting right after.
    #[test]
    fn appended_arrays_are_where_the_header_says() {
        let dir = std::env::temp_dir().join(format!("lithos-vtu-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.vtu");
        let pts = [0.0, 0.0, 0.0, 1.0, 2.0, 3.0];
        let radius = [0.5, 0.25];
        let conn = [0i64, 1];
        let offs = [2i64];
        let types = [VTK_LINE];
        let grid = Grid {
            points: &pts,
            connectivity: &conn,
            offsets: &offs,
            types: &types,
            point_data: vec![DataArray {
                name: "radius",
                components: 1,
                values: ArrayValues::F64(&radius),
            }],
            cell_data: vec![],
        };
        write_vtu(&path, &grid).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        let start = bytes.windows(2).position(|w| w == b" _").unwrap() + 2;
        let mut offsets: Vec<usize> = text
            .match_indices("offset=\"")
            .map(|(k, _)| {
                let rest = &text[k + 8..];
                rest[..rest.find('"').unwrap()].parse().unwrap()
            })
            .collect();
        offsets.sort();
        let expect_sizes = [16usize, 48, 16, 8, 1]; // radius, points, connectivity, offsets, types
        let mut pos = 0;
        for (k, off) in offsets.iter().enumerate() {
            assert_eq!(
                *off, pos,
                "array {k} does not start where the previous ended"
            );
            let n = u64::from_le_bytes(bytes[start + off..start + off + 8].try_into().unwrap());
            assert_eq!(n as usize, expect_sizes[k]);
            pos = off + 8 + n as usize;
        }
        let first = f64::from_le_bytes(bytes[start + 8..start + 16].try_into().unwrap());
        assert_eq!(first, 0.5);
        assert!(text.contains("NumberOfPoints=\"2\" NumberOfCells=\"1\""));
        write_pvd(&dir.join("t.pvd"), &[(0.0, "t.vtu".into())]).unwrap();
        let pvd = std::fs::read_to_string(dir.join("t.pvd")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(pvd.contains("file=\"t.vtu\""));
    }
}
