//! Isoparametric elements: shape functions, their natural derivatives, and quadrature.
//!
//! Full integration throughout (1 point for the constant-strain T3/T4, 2x2 for Q4, 2x2x2 for
//! H8): isoparametric elements so integrated pass the patch test on distorted meshes and need
//! no hourglass control. Node orders are Gmsh's (and VTK's).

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
const QUAD_NODES: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
const HEX_NODES: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

impl ElementKind {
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
