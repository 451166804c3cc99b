//! Finite element meshes: nodes, connectivity of one element type, named node sets; and the
//! built-in structured meshers for rectangles (T3/Q4) and boxes (T4/H8).

use super::element::{point_gradients, ElementKind};
use std::collections::BTreeMap;

/// Why a mesh cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("element {element} ({kind}, nodes {nodes:?}) is inverted or degenerate")]
    Degenerate {
        element: usize,
        kind: &'static str,
        nodes: Vec<u32>,
    },
    #[error("{kind} elements are {element_dimension}D; this is a {dimension}D simulation")]
    Dimension {
        kind: &'static str,
        element_dimension: usize,
        dimension: usize,
    },
    #[error("a {shape} needs {allowed} and at least one cell each way, not {kind} with {cells}")]
    Structured {
        shape: &'static str,
        allowed: &'static str,
        kind: &'static str,
        cells: String,
    },
}

impl Mesh {
    /// The error of an inverted or degenerate element `e`.
    pub fn degenerate(&self, e: usize) -> MeshError {
        MeshError::Degenerate {
            element: e,
            kind: self.kind.name(),
            nodes: self.element_nodes(e).to_vec(),
        }
    }
}

#[derive(Clone, Debug)]
pub struct Mesh {
    pub kind: ElementKind,
    /// Node coordinates (z = 0 in 2D).
    pub nodes: Vec<[f64; 3]>,
    /// `kind.nodes()` node indices per element, flat.
    pub connectivity: Vec<u32>,
    /// Named node sets (boundaries, probes).
    pub node_sets: BTreeMap<String, Vec<u32>>,
}

/// Smallest Jacobian and worst aspect ratio of a mesh.
#[derive(Clone, Copy, Debug)]
pub struct Quality {
    /// Smallest det J over all integration points, relative to the element's mean det J.
    pub min_relative_jacobian: f64,
    /// Largest ratio of longest to shortest edge.
    pub worst_aspect_ratio: f64,
}

impl Mesh {
    pub fn elements(&self) -> usize {
        self.connectivity.len() / self.kind.nodes()
    }
    pub fn element_nodes(&self, e: usize) -> &[u32] {
        let n = self.kind.nodes();
        &self.connectivity[e * n..(e + 1) * n]
    }
    pub fn element_coords(&self, e: usize) -> Vec<[f64; 3]> {
        self.element_nodes(e)
            .iter()
            .map(|&a| self.nodes[a as usize])
            .collect()
    }

    /// Node lists of an element's facets (edges in 2D, faces in 3D), outward oriented.
    pub fn element_facets(&self, e: usize) -> Vec<Vec<u32>> {
        let n = self.element_nodes(e);
        self.kind
            .facets()
            .iter()
            .map(|f| f.iter().map(|&a| n[a]).collect())
            .collect()
    }

    /// Facets that belong to one element only, in element order.
    pub fn boundary_facets(&self) -> Vec<Vec<u32>> {
        let mut count: std::collections::HashMap<Vec<u32>, u32> = Default::default();
        let mut all = vec![];
        for e in 0..self.elements() {
            for f in self.element_facets(e) {
                let mut key = f.clone();
                key.sort_unstable();
                *count.entry(key).or_insert(0) += 1;
                all.push(f);
            }
        }
        all.into_iter()
            .filter(|f| {
                let mut key = f.clone();
                key.sort_unstable();
                count[&key] == 1
            })
            .collect()
    }

    /// Length (2D) or area (3D) of a facet.
    pub fn facet_measure(&self, facet: &[u32]) -> f64 {
        let p = |k: usize| self.nodes[facet[k] as usize];
        let d = |a: [f64; 3], b: [f64; 3]| [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let norm = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        match facet.len() {
            2 => norm(d(p(0), p(1))),
            3 => 0.5 * norm(cross(d(p(0), p(1)), d(p(0), p(2)))),
            _ => 0.5 * norm(cross(d(p(0), p(2)), d(p(1), p(3)))),
        }
    }

    /// Checks every element (positive Jacobian at every integration point) and reports the
    /// mesh quality; an inverted or degenerate element is an error naming it.
    pub fn check(&self) -> Result<Quality, MeshError> {
        let quad = self.kind.quadrature();
        let mut q = Quality {
            min_relative_jacobian: f64::INFINITY,
            worst_aspect_ratio: 1.0,
        };
        for e in 0..self.elements() {
            let x = self.element_coords(e);
            let mut dets = vec![];
            for p in &quad {
                match point_gradients(self.kind, &x, p) {
                    Some(g) => dets.push(g.det_j),
                    None => return Err(self.degenerate(e)),
                }
            }
            let mean = dets.iter().sum::<f64>() / dets.len() as f64;
            for d in dets {
                q.min_relative_jacobian = q.min_relative_jacobian.min(d / mean);
            }
            let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
            for a in 0..x.len() {
                for b in a + 1..x.len() {
                    let l = (0..3)
                        .map(|k| (x[a][k] - x[b][k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    lo = lo.min(l);
                    hi = hi.max(l);
                }
            }
            // all node pairs of a hexahedron include its diagonals: compare like with like
            let ratio = hi / lo / self.kind.diagonal_ratio();
            q.worst_aspect_ratio = q.worst_aspect_ratio.max(ratio);
        }
        Ok(q)
    }
}

/// A rectangle [lo, hi] meshed with nx x ny cells of Q4, or of two T3 each. Node sets
/// `left`, `right`, `bottom`, `top`, `all`.
pub fn rectangle(
    lo: [f64; 2],
    hi: [f64; 2],
    nx: usize,
    ny: usize,
    kind: ElementKind,
) -> Result<Mesh, MeshError> {
    if kind.dimension() != 2 || nx == 0 || ny == 0 {
        return Err(MeshError::Structured {
            shape: "rectangle",
            allowed: "T3 or Q4",
            kind: kind.name(),
            cells: format!("{nx} x {ny}"),
        });
    }
    let mut nodes = vec![];
    for j in 0..=ny {
        for i in 0..=nx {
            nodes.push([
                lo[0] + (hi[0] - lo[0]) * i as f64 / nx as f64,
                lo[1] + (hi[1] - lo[1]) * j as f64 / ny as f64,
                0.0,
            ]);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    let mut conn = vec![];
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            match kind {
                ElementKind::Quad4 => conn.extend([a, b, c, d]),
                ElementKind::Tri3 => conn.extend([a, b, c, a, c, d]),
                _ => unreachable!("checked above"),
            }
        }
    }
    let mut sets = BTreeMap::new();
    let pick = |f: &dyn Fn(usize, usize) -> bool| -> Vec<u32> {
        let mut v = vec![];
        for j in 0..=ny {
            for i in 0..=nx {
                if f(i, j) {
                    v.push(id(i, j));
                }
            }
        }
        v
    };
    sets.insert("left".into(), pick(&|i, _| i == 0));
    sets.insert("right".into(), pick(&|i, _| i == nx));
    sets.insert("bottom".into(), pick(&|_, j| j == 0));
    sets.insert("top".into(), pick(&|_, j| j == ny));
    sets.insert("all".into(), pick(&|_, _| true));
    Ok(Mesh {
        kind,
        nodes,
        connectivity: conn,
        node_sets: sets,
    })
}

/// A box [lo, hi] meshed with nx x ny x nz cells of H8, or of six T4 each (the Kuhn split
/// along the cell's main diagonal, conforming between cells). Node sets `xmin`, `xmax`,
/// `ymin`, `ymax`, `zmin`, `zmax`, `all`.
pub fn cuboid(
    lo: [f64; 3],
    hi: [f64; 3],
    n: [usize; 3],
    kind: ElementKind,
) -> Result<Mesh, MeshError> {
    if kind.dimension() != 3 || n.contains(&0) {
        return Err(MeshError::Structured {
            shape: "box",
            allowed: "T4 or H8",
            kind: kind.name(),
            cells: format!("{n:?}"),
        });
    }
    let mut nodes = vec![];
    for k in 0..=n[2] {
        for j in 0..=n[1] {
            for i in 0..=n[0] {
                let c = [i, j, k];
                let mut p = [0.0; 3];
                for q in 0..3 {
                    p[q] = lo[q] + (hi[q] - lo[q]) * c[q] as f64 / n[q] as f64;
                }
                nodes.push(p);
            }
        }
    }
    let id = |i: usize, j: usize, k: usize| ((k * (n[1] + 1) + j) * (n[0] + 1) + i) as u32;
    let mut conn = vec![];
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let corner = |b: [usize; 3]| id(i + b[0], j + b[1], k + b[2]);
                match kind {
                    ElementKind::Hex8 => conn.extend(
                        [
                            [0, 0, 0],
                            [1, 0, 0],
                            [1, 1, 0],
                            [0, 1, 0],
                            [0, 0, 1],
                            [1, 0, 1],
                            [1, 1, 1],
                            [0, 1, 1],
                        ]
                        .map(corner),
                    ),
                    ElementKind::Tet4 => {
                        for perm in [
                            [0, 1, 2],
                            [0, 2, 1],
                            [1, 0, 2],
                            [1, 2, 0],
                            [2, 0, 1],
                            [2, 1, 0],
                        ] {
                            let mut b = [0usize; 3];
                            let mut tet = [corner(b), 0, 0, 0];
                            for (s, &axis) in perm.iter().enumerate() {
                                b[axis] = 1;
                                tet[s + 1] = corner(b);
                            }
                            // orient positively
                            let v = signed_volume(&nodes, &tet);
                            if v < 0.0 {
                                tet.swap(1, 2);
                            }
                            conn.extend(tet);
                        }
                    }
                    _ => unreachable!("checked above"),
                }
            }
        }
    }
    let mut sets = BTreeMap::new();
    let names = [["xmin", "xmax"], ["ymin", "ymax"], ["zmin", "zmax"]];
    for (q, pair) in names.iter().enumerate() {
        for (side, name) in pair.iter().enumerate() {
            let want = if side == 0 { 0 } else { n[q] };
            let mut v = vec![];
            for k in 0..=n[2] {
                for j in 0..=n[1] {
                    for i in 0..=n[0] {
                        if [i, j, k][q] == want {
                            v.push(id(i, j, k));
                        }
                    }
                }
            }
            sets.insert(name.to_string(), v);
        }
    }
    sets.insert("all".into(), (0..nodes.len() as u32).collect());
    Ok(Mesh {
        kind,
        nodes,
        connectivity: conn,
        node_sets: sets,
    })
}

fn signed_volume(nodes: &[[f64; 3]], t: &[u32; 4]) -> f64 {
    let p = |a: usize| nodes[t[a] as usize];
    let d = |a: usize| [p(a)[0] - p(0)[0], p(a)[1] - p(0)[1], p(a)[2] - p(0)[2]];
    let (a, b, c) = (d(1), d(2), d(3));
    (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0]))
        / 6.0
}
