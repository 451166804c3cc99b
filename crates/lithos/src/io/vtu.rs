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
    xml.push_str("      <PointData>\n");
    for a in &grid.point_data {
        push(
            &mut xml,
            a.name,
            a.values.vtk_type(),
            a.components,
            a.values.bytes(),
        );
    }
    xml.push_str("      </PointData>\n      <CellData>\n");
    for a in &grid.cell_data {
        push(
            &mut xml,
            a.name,
            a.values.vtk_type(),
            a.components,
            a.values.bytes(),
        );
    }
    xml.push_str("      </CellData>\n      <Points>\n");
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
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, f) in entries {
        s.push_str(&format!(
            "    <DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{f}\"/>\n"
        ));
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    atomic_write(path, s.as_bytes())
}
