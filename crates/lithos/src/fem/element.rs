//! Isoparametric elements: shape functions, their natural derivatives, and quadrature.
//!
//! Full integration by default (1 point for the constant-strain T3/T4, 2x2 for Q4, 2x2x2 for
//! H8): isoparametric elements so integrated pass the patch test on distorted meshes and need
//! no hourglass control; Q4 and H8 can take one point with hourglass control instead
//! (`hourglass.rs`). Node orders are Gmsh's (and VTK's).

/// The element types lithos knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ElementKind {
    /// 3-node triangle (2D).
    Tri3,
    /// 4-node quadrilateral (2D), nodes counter-clockwise.
    Quad4,
    /// 4-node tetrahedron (3D).
    Tet4,
    /// 8-node hexahedron (3D): bottom face counter-clockwise seen from above, then the top.
    Hex8,
}

/// One quadrature point: natural coordinates and weight.
#[derive(Clone, Copy, Debug)]
pub struct QuadPoint {
    pub xi: [f64; 3],
    pub weight: f64,
}

const G: f64 = 0.577_350_269_189_625_8; // 1/sqrt(3)
pub(super) const QUAD_NODES: [[f64; 3]; 4] = [
    [-1.0, -1.0, 0.0],
    [1.0, -1.0, 0.0],
    [1.0, 1.0, 0.0],
    [-1.0, 1.0, 0.0],
];
pub(super) const HEX_NODES: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

const TRI_CORNERS: [[f64; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
const TET_CORNERS: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
];

impl ElementKind {
    /// Natural coordinates of the nodes, in node order.
    pub fn corners(self) -> &'static [[f64; 3]] {
        match self {
            ElementKind::Tri3 => &TRI_CORNERS,
            ElementKind::Quad4 => &QUAD_NODES,
            ElementKind::Tet4 => &TET_CORNERS,
            ElementKind::Hex8 => &HEX_NODES,
        }
    }

    /// Every element type, for the readers that look one up by name or Gmsh code.
    pub const ALL: [ElementKind; 4] = [
        ElementKind::Tri3,
        ElementKind::Quad4,
        ElementKind::Tet4,
        ElementKind::Hex8,
    ];

    /// The case file's names of `ALL`, in order.
    pub const NAMES: [&'static str; 4] = ["T3", "Q4", "T4", "H8"];

    /// The element type of a case file's name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The Gmsh element type number (`$Elements`).
    pub fn gmsh_type(self) -> i32 {
        match self {
            ElementKind::Tri3 => 2,
            ElementKind::Quad4 => 3,
            ElementKind::Tet4 => 4,
            ElementKind::Hex8 => 5,
        }
    }

    /// Local node lists of the facets (edges in 2D, faces in 3D), outward oriented.
    pub fn facets(self) -> &'static [&'static [usize]] {
        match self {
            ElementKind::Tri3 => &[&[0, 1], &[1, 2], &[2, 0]],
            ElementKind::Quad4 => &[&[0, 1], &[1, 2], &[2, 3], &[3, 0]],
            ElementKind::Tet4 => &[&[0, 2, 1], &[0, 1, 3], &[1, 2, 3], &[0, 3, 2]],
            ElementKind::Hex8 => &[
                &[0, 3, 2, 1],
                &[4, 5, 6, 7],
                &[0, 1, 5, 4],
                &[1, 2, 6, 5],
                &[2, 3, 7, 6],
                &[3, 0, 4, 7],
            ],
        }
    }

    /// The ratio of the longest node-to-node distance to the longest edge of the undistorted
    /// element (its diagonal), by which the mesh check normalises an aspect ratio.
    pub fn diagonal_ratio(self) -> f64 {
        match self {
            ElementKind::Quad4 => 2f64.sqrt(),
            ElementKind::Hex8 => 3f64.sqrt(),
            ElementKind::Tri3 | ElementKind::Tet4 => 1.0,
        }
    }

    /// Whether the natural coordinates `xi` lie in the reference element (within `tol`).
    pub fn contains(self, xi: [f64; 3], tol: f64) -> bool {
        match self {
            ElementKind::Tri3 => xi[0] >= -tol && xi[1] >= -tol && xi[0] + xi[1] <= 1.0 + tol,
            ElementKind::Tet4 => {
                xi[0] >= -tol
                    && xi[1] >= -tol
                    && xi[2] >= -tol
                    && xi[0] + xi[1] + xi[2] <= 1.0 + tol
            }
            ElementKind::Quad4 => xi[0].abs() <= 1.0 + tol && xi[1].abs() <= 1.0 + tol,
            ElementKind::Hex8 => xi.iter().all(|x| x.abs() <= 1.0 + tol),
        }
    }

    /// The natural coordinates of the reference element's centre.
    pub fn centre(self) -> [f64; 3] {
        match self {
            ElementKind::Tri3 => [1.0 / 3.0, 1.0 / 3.0, 0.0],
            ElementKind::Tet4 => [0.25; 3],
            ElementKind::Quad4 | ElementKind::Hex8 => [0.0; 3],
        }
    }

    /// Whether the stable step needs the element-frequency bound rather than the
    /// characteristic-length estimate (`Solid::stable_time_step`): full integration stiffens
    /// the hexahedron's highest modes beyond `c / L_e`.
    pub fn needs_frequency_bound(self) -> bool {
        matches!(self, ElementKind::Hex8)
    }

    pub fn dimension(self) -> usize {
        match self {
            ElementKind::Tri3 | ElementKind::Quad4 => 2,
            ElementKind::Tet4 | ElementKind::Hex8 => 3,
        }
    }
    pub fn nodes(self) -> usize {
        match self {
            ElementKind::Tri3 => 3,
            ElementKind::Quad4 | ElementKind::Tet4 => 4,
            ElementKind::Hex8 => 8,
        }
    }
    /// VTK cell type.
    pub fn vtk_type(self) -> u8 {
        match self {
            ElementKind::Tri3 => 5,
            ElementKind::Quad4 => 9,
            ElementKind::Tet4 => 10,
            ElementKind::Hex8 => 12,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            ElementKind::Tri3 => "T3",
            ElementKind::Quad4 => "Q4",
            ElementKind::Tet4 => "T4",
            ElementKind::Hex8 => "H8",
        }
    }

    /// Quadrature points of full integration.
    pub fn quadrature(self) -> Vec<QuadPoint> {
        match self {
            ElementKind::Tri3 => vec![QuadPoint {
                xi: [1.0 / 3.0, 1.0 / 3.0, 0.0],
                weight: 0.5,
            }],
            ElementKind::Tet4 => vec![QuadPoint {
                xi: [0.25, 0.25, 0.25],
                weight: 1.0 / 6.0,
            }],
            ElementKind::Quad4 => QUAD_NODES
                .iter()
                .map(|n| QuadPoint {
                    xi: [n[0] * G, n[1] * G, 0.0],
                    weight: 1.0,
                })
                .collect(),
            ElementKind::Hex8 => HEX_NODES
                .iter()
                .map(|n| QuadPoint {
                    xi: [n[0] * G, n[1] * G, n[2] * G],
                    weight: 1.0,
                })
                .collect(),
        }
    }

    /// Shape functions N_a at natural coordinates `xi` into `n`.
    pub fn shape(self, xi: [f64; 3], n: &mut [f64]) {
        let [x, y, z] = xi;
        match self {
            ElementKind::Tri3 => {
                n[0] = 1.0 - x - y;
                n[1] = x;
                n[2] = y;
            }
            ElementKind::Tet4 => {
                n[0] = 1.0 - x - y - z;
                n[1] = x;
                n[2] = y;
                n[3] = z;
            }
            ElementKind::Quad4 => {
                for (a, c) in QUAD_NODES.iter().enumerate() {
                    n[a] = 0.25 * (1.0 + c[0] * x) * (1.0 + c[1] * y);
                }
            }
            ElementKind::Hex8 => {
                for (a, c) in HEX_NODES.iter().enumerate() {
                    n[a] = 0.125 * (1.0 + c[0] * x) * (1.0 + c[1] * y) * (1.0 + c[2] * z);
                }
            }
        }
    }

    /// Derivatives dN_a/dxi_k at `xi` into `dn[a][k]`.
    pub fn shape_derivatives(self, xi: [f64; 3], dn: &mut [[f64; 3]]) {
        let [x, y, z] = xi;
        match self {
            ElementKind::Tri3 => {
                dn[0] = [-1.0, -1.0, 0.0];
                dn[1] = [1.0, 0.0, 0.0];
                dn[2] = [0.0, 1.0, 0.0];
            }
            ElementKind::Tet4 => {
                dn[0] = [-1.0, -1.0, -1.0];
                dn[1] = [1.0, 0.0, 0.0];
                dn[2] = [0.0, 1.0, 0.0];
                dn[3] = [0.0, 0.0, 1.0];
            }
            ElementKind::Quad4 => {
                for (a, c) in QUAD_NODES.iter().enumerate() {
                    dn[a] = [
                        0.25 * c[0] * (1.0 + c[1] * y),
                        0.25 * c[1] * (1.0 + c[0] * x),
                        0.0,
                    ];
                }
            }
            ElementKind::Hex8 => {
                for (a, c) in HEX_NODES.iter().enumerate() {
                    dn[a] = [
                        0.125 * c[0] * (1.0 + c[1] * y) * (1.0 + c[2] * z),
                        0.125 * c[1] * (1.0 + c[0] * x) * (1.0 + c[2] * z),
                        0.125 * c[2] * (1.0 + c[0] * x) * (1.0 + c[1] * y),
                    ];
                }
            }
        }
    }
}

/// Gradients of the shape functions in physical coordinates at one quadrature point.
#[derive(Clone, Debug)]
pub struct PointGradients {
    /// dN_a/dx_k for the element's nodes (first `dimension` components used).
    pub grad: Vec<[f64; 3]>,
    /// Shape function values.
    pub n: Vec<f64>,
    /// det J times the quadrature weight (2D: per unit thickness).
    pub dvol: f64,
    pub det_j: f64,
}

/// Shape-function gradients of an element with nodal coordinates `x` at quadrature point `q`.
/// Returns `None` if the Jacobian is not positive (inverted or degenerate element).
pub fn point_gradients(kind: ElementKind, x: &[[f64; 3]], q: &QuadPoint) -> Option<PointGradients> {
    let nn = kind.nodes();
    let d = kind.dimension();
    let mut dn = vec![[0.0; 3]; nn];
    let mut n = vec![0.0; nn];
    kind.shape_derivatives(q.xi, &mut dn);
    kind.shape(q.xi, &mut n);
    // J_ik = sum_a x_a,i dN_a/dxi_k
    let mut j = [[0.0; 3]; 3];
    for a in 0..nn {
        for i in 0..d {
            for k in 0..d {
                j[i][k] += x[a][i] * dn[a][k];
            }
        }
    }
    let (det, inv) = crate::math::det_inverse(&j, d);
    if det.is_nan() || det <= 0.0 || !det.is_finite() {
        return None;
    }
    // dN/dx_i = sum_k dN/dxi_k (J^-1)_ki
    let grad = dn
        .iter()
        .map(|g| {
            let mut out = [0.0; 3];
            for (i, o) in out.iter_mut().enumerate().take(d) {
                for k in 0..d {
                    *o += g[k] * inv[k][i];
                }
            }
            out
        })
        .collect();
    Some(PointGradients {
        grad,
        n,
        dvol: det * q.weight,
        det_j: det,
    })
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

impl ElementKind {
    /// Characteristic length of one element of nodes `x` (`Solid::characteristic_lengths`):
    /// twice the area over the longest edge (T3), the area over the longer diagonal (Q4),
    /// three times the volume over the largest face (T4, H8).
    pub fn characteristic_length(self, x: &[[f64; 3]]) -> f64 {
        match self {
            ElementKind::Tri3 => {
                let area = 0.5 * norm(cross(sub(x[1], x[0]), sub(x[2], x[0])));
                let longest = (0..3)
                    .map(|a| norm(sub(x[(a + 1) % 3], x[a])))
                    .fold(0.0, f64::max);
                2.0 * area / longest
            }
            ElementKind::Quad4 => {
                let area = 0.5 * norm(cross(sub(x[2], x[0]), sub(x[3], x[1])));
                let diag = norm(sub(x[2], x[0])).max(norm(sub(x[3], x[1])));
                area / diag
            }
            ElementKind::Tet4 => {
                let vol = (cross(sub(x[1], x[0]), sub(x[2], x[0]))
                    .iter()
                    .zip(sub(x[3], x[0]))
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
                    / 6.0)
                    .abs();
                let faces = [[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]];
                let largest = faces
                    .iter()
                    .map(|f| 0.5 * norm(cross(sub(x[f[1]], x[f[0]]), sub(x[f[2]], x[f[0]]))))
                    .fold(0.0, f64::max);
                3.0 * vol / largest
            }
            ElementKind::Hex8 => {
                // volume by the divergence theorem over 12 triangles of the 6 (possibly warped)
                // faces, and the largest face area
                let faces = [
                    [0, 3, 2, 1],
                    [4, 5, 6, 7],
                    [0, 1, 5, 4],
                    [1, 2, 6, 5],
                    [2, 3, 7, 6],
                    [3, 0, 4, 7],
                ];
                let mut vol = 0.0;
                let mut largest: f64 = 0.0;
                for f in &faces {
                    let a = 0.5 * norm(cross(sub(x[f[2]], x[f[0]]), sub(x[f[3]], x[f[1]])));
                    largest = largest.max(a);
                    for t in [[f[0], f[1], f[2]], [f[0], f[2], f[3]]] {
                        let c = cross(x[t[1]], x[t[2]]);
                        vol -= (x[t[0]][0] * c[0] + x[t[0]][1] * c[1] + x[t[0]][2] * c[2]) / 6.0;
                    }
                }
                vol.abs() / largest
            }
        }
    }
}
