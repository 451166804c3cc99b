//! Geometry of the overlap zone, eqs. (60)-(67): the particle region Omega_D, a point locator
//! for the mesh Omega_F, the two surfaces Gamma^(alpha=0) = Gamma_F cap Omega_D (eq. 64) and
//! Gamma^(alpha=1) = Gamma_D cap Omega_F (eq. 65), and the blending function alpha(x).
//!
//! alpha = d0 / (d0 + d1), d0 and d1 the distances to the alpha=0 and alpha=1 surfaces. For
//! parallel surfaces it is the paper's g/L (eq. 63, with g of eq. 66); unlike g/L with L
//! measured along one direction it stays continuous at corners of the overlap.
//!
//! Everything works on three-component coordinates (z = 0 in 2D): the same code serves both
//! dimensions.

use crate::fem::mesh::Mesh;

pub type P3 = [f64; 3];

fn sub(a: P3, b: P3) -> P3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: P3, b: P3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn axpy(a: P3, s: f64, b: P3) -> P3 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}
fn dist(a: P3, b: P3) -> f64 {
    let d = sub(a, b);
    dot(d, d).sqrt()
}

/// A flat boundary piece: a segment (2D) or a triangle (3D).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facet {
    pub v: [P3; 3],
    /// 2 (segment) or 3 (triangle).
    pub n: usize,
}

impl Facet {
    pub fn segment(a: P3, b: P3) -> Self {
        Self { v: [a, b, b], n: 2 }
    }
    pub fn triangle(a: P3, b: P3, c: P3) -> Self {
        Self { v: [a, b, c], n: 3 }
    }
    pub fn centroid(&self) -> P3 {
        let s = 1.0 / self.n as f64;
        let mut c = [0.0; 3];
        for v in &self.v[..self.n] {
            c = axpy(c, s, *v);
        }
        c
    }
    /// Distance from `p` to the facet.
    pub fn distance(&self, p: P3) -> f64 {
        dist(p, self.closest_point(p))
    }
    fn closest_point(&self, p: P3) -> P3 {
        let [a, b, c] = self.v;
        let ab = sub(b, a);
        if self.n == 2 {
            let l2 = dot(ab, ab);
            let t = if l2 > 0.0 {
                (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            return axpy(a, t, ab);
        }
        // closest point on a triangle by its Voronoi regions (Ericson, Real-Time Collision
        // Detection, 5.1.5)
        let ac = sub(c, a);
        let ap = sub(p, a);
        let (d1, d2) = (dot(ab, ap), dot(ac, ap));
        if d1 <= 0.0 && d2 <= 0.0 {
            return a;
        }
        let bp = sub(p, b);
        let (d3, d4) = (dot(ab, bp), dot(ac, bp));
        if d3 >= 0.0 && d4 <= d3 {
            return b;
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            return axpy(a, d1 / (d1 - d3), ab);
        }
        let cp = sub(p, c);
        let (d5, d6) = (dot(ab, cp), dot(ac, cp));
        if d6 >= 0.0 && d5 <= d6 {
            return c;
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            return axpy(a, d2 / (d2 - d6), ac);
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return axpy(b, w, sub(c, b));
        }
        let denom = 1.0 / (va + vb + vc);
        let (v, w) = (vb * denom, vc * denom);
        axpy(axpy(a, v, ab), w, ac)
    }
}

fn distance_to(facets: &[Facet], p: P3) -> f64 {
    facets
        .iter()
        .map(|f| f.distance(p))
        .fold(f64::INFINITY, f64::min)
}

/// The region the particles model, Omega_D.
#[derive(Clone, Debug, PartialEq)]
pub enum ParticleRegion {
    /// An axis-aligned box (`lo`, `hi` with `dimension` components used).
    Box { lo: P3, hi: P3, dimension: usize },
    /// A simple polygon in the plane (2D), vertices in order (either orientation).
    Polygon { vertices: Vec<[f64; 2]> },
    /// A convex polyhedron (3D): the intersection of the half-spaces `n . (x - p) <= 0`, each
    /// given as (point p, outward normal n).
    Polyhedron { planes: Vec<(P3, P3)> },
}

/// The faces of the convex polyhedron of `planes`, each a convex polygon in order: a large
/// square in each plane clipped by every other half-space (Sutherland-Hodgman).
fn polyhedron_faces(planes: &[(P3, P3)]) -> Vec<Vec<P3>> {
    let unit = |n: P3| {
        let l = dot(n, n).sqrt();
        [n[0] / l, n[1] / l, n[2] / l]
    };
    let cross = |a: P3, b: P3| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let size = planes
        .iter()
        .map(|(p, _)| p.iter().map(|x| x.abs()).fold(0.0, f64::max))
        .fold(1.0, f64::max)
        * 1e3;
    let mut faces = vec![];
    for (k, &(p, n)) in planes.iter().enumerate() {
        let n = unit(n);
        let helper = if n[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let e1 = unit(cross(n, helper));
        let e2 = cross(n, e1);
        let mut poly: Vec<P3> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|&(a, b)| axpy(axpy(p, a * size, e1), b * size, e2))
            .collect();
        for (q, &(pq, nq)) in planes.iter().enumerate() {
            if q == k || poly.is_empty() {
                continue;
            }
            let nq = unit(nq);
            let side = |x: P3| dot(nq, sub(x, pq));
            let mut out = vec![];
            for i in 0..poly.len() {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let (sa, sb) = (side(a), side(b));
                if sa <= 0.0 {
                    out.push(a);
                }
                if (sa < 0.0) != (sb < 0.0) && sa != sb {
                    out.push(axpy(a, sa / (sa - sb), sub(b, a)));
                }
            }
            poly = out;
        }
        if poly.len() >= 3 {
            faces.push(poly);
        }
    }
    faces
}

impl ParticleRegion {
    pub fn dimension(&self) -> usize {
        match self {
            ParticleRegion::Box { dimension, .. } => *dimension,
            ParticleRegion::Polygon { .. } => 2,
            ParticleRegion::Polyhedron { .. } => 3,
        }
    }

    /// Whether `p` lies inside or on the boundary (within `tol`).
    pub fn contains(&self, p: P3, tol: f64) -> bool {
        match self {
            ParticleRegion::Box { lo, hi, dimension } => {
                (0..*dimension).all(|k| p[k] >= lo[k] - tol && p[k] <= hi[k] + tol)
            }
            ParticleRegion::Polygon { vertices } => {
                if distance_to(&self.boundary(), p) <= tol {
                    return true;
                }
                // crossing number
                let mut inside = false;
                let n = vertices.len();
                for k in 0..n {
                    let (a, b) = (vertices[k], vertices[(k + 1) % n]);
                    if (a[1] > p[1]) != (b[1] > p[1]) {
                        let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                        if p[0] < x {
                            inside = !inside;
                        }
                    }
                }
                inside
            }
            ParticleRegion::Polyhedron { planes } => planes.iter().all(|(q, n)| {
                let l = dot(*n, *n).sqrt();
                dot(*n, sub(p, *q)) / l <= tol
            }),
        }
    }

    /// The boundary Gamma_D as facets (a box face as two triangles in 3D).
    pub fn boundary(&self) -> Vec<Facet> {
        match self {
            ParticleRegion::Box { lo, hi, dimension } => {
                let c = |i: usize, j: usize, k: usize| {
                    [
                        if i == 0 { lo[0] } else { hi[0] },
                        if j == 0 { lo[1] } else { hi[1] },
                        if k == 0 { lo[2] } else { hi[2] },
                    ]
                };
                if *dimension == 2 {
                    let z = |p: P3| [p[0], p[1], 0.0];
                    let (a, b, cc, d) =
                        (z(c(0, 0, 0)), z(c(1, 0, 0)), z(c(1, 1, 0)), z(c(0, 1, 0)));
                    vec![
                        Facet::segment(a, b),
                        Facet::segment(b, cc),
                        Facet::segment(cc, d),
                        Facet::segment(d, a),
                    ]
                } else {
                    let quads = [
                        [c(0, 0, 0), c(0, 1, 0), c(0, 1, 1), c(0, 0, 1)],
                        [c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)],
                        [c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)],
                        [c(0, 1, 0), c(1, 1, 0), c(1, 1, 1), c(0, 1, 1)],
                        [c(0, 0, 0), c(1, 0, 0), c(1, 1, 0), c(0, 1, 0)],
                        [c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)],
                    ];
                    quads
                        .iter()
                        .flat_map(|q| {
                            [
                                Facet::triangle(q[0], q[1], q[2]),
                                Facet::triangle(q[0], q[2], q[3]),
                            ]
                        })
                        .collect()
                }
            }
            ParticleRegion::Polygon { vertices } => {
                let n = vertices.len();
                (0..n)
                    .map(|k| {
                        let (a, b) = (vertices[k], vertices[(k + 1) % n]);
                        Facet::segment([a[0], a[1], 0.0], [b[0], b[1], 0.0])
                    })
                    .collect()
            }
            // each convex face as a fan of triangles
            ParticleRegion::Polyhedron { planes } => polyhedron_faces(planes)
                .iter()
                .flat_map(|f| (1..f.len() - 1).map(move |i| Facet::triangle(f[0], f[i], f[i + 1])))
                .collect(),
        }
    }

    /// A length of the region (its largest extent), for tolerances.
    pub fn size(&self) -> f64 {
        match self {
            ParticleRegion::Box { lo, hi, dimension } => {
                (0..*dimension).map(|k| hi[k] - lo[k]).fold(0.0, f64::max)
            }
            ParticleRegion::Polygon { vertices } => {
                let mut s: f64 = 0.0;
                for a in vertices {
                    for b in vertices {
                        s = s.max(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt());
                    }
                }
                s
            }
            ParticleRegion::Polyhedron { planes } => {
                let pts: Vec<P3> = polyhedron_faces(planes).into_iter().flatten().collect();
                let mut s: f64 = 0.0;
                for a in &pts {
                    for b in &pts {
                        s = s.max(dist(*a, *b));
                    }
                }
                s
            }
        }
    }
}

/// Where a point lies in the mesh: its element and the shape-function values there.
#[derive(Clone, Debug)]
pub struct Location {
    pub element: usize,
    pub xi: P3,
    pub n: Vec<f64>,
}

/// Finds the element that contains a point: a uniform grid of element bounding boxes (each
/// query looks at one cell's elements only), then the element's natural coordinates by
/// Newton's method on the isoparametric map (exact in one step for T3 and T4).
#[derive(Clone, Debug)]
pub struct Locator {
    lo: P3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
    bbox: Vec<(P3, P3)>,
    /// Tolerance on the natural coordinates for "inside" (points on an element's facet
    /// belong to it).
    pub tol: f64,
}

impl Locator {
    pub fn new(mesh: &Mesh) -> Self {
        let d = mesh.kind.dimension();
        let ne = mesh.elements();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        let mut bbox = Vec::with_capacity(ne);
        let mut mean_size = 0.0;
        for e in 0..ne {
            let x = mesh.element_coords(e);
            let mut a = [f64::INFINITY; 3];
            let mut b = [f64::NEG_INFINITY; 3];
            for p in &x {
                for k in 0..3 {
                    a[k] = a[k].min(p[k]);
                    b[k] = b[k].max(p[k]);
                }
            }
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
            mean_size += (0..d).map(|k| b[k] - a[k]).fold(0.0, f64::max);
            bbox.push((a, b));
        }
        let cell = if ne > 0 {
            (mean_size / ne as f64).max(1e-300)
        } else {
            1.0
        };
        let mut dims = [1usize; 3];
        for k in 0..d {
            dims[k] = (((hi[k] - lo[k]) / cell).floor() as usize + 1).min(1 << 20);
        }
        let ncell = dims[0] * dims[1] * dims[2];
        let range = |a: f64, b: f64, k: usize, lo: &P3| -> (usize, usize) {
            let q = |x: f64| (((x - lo[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1);
            (q(a), q(b))
        };
        let mut count = vec![0u32; ncell + 1];
        let cells_of = |e: usize, visit: &mut dyn FnMut(usize)| {
            let (a, b) = bbox[e];
            let (i0, i1) = range(a[0], b[0], 0, &lo);
            let (j0, j1) = if d > 1 {
                range(a[1], b[1], 1, &lo)
            } else {
                (0, 0)
            };
            let (k0, k1) = if d > 2 {
                range(a[2], b[2], 2, &lo)
            } else {
                (0, 0)
            };
            for k in k0..=k1 {
                for j in j0..=j1 {
                    for i in i0..=i1 {
                        visit((k * dims[1] + j) * dims[0] + i);
                    }
                }
            }
        };
        for e in 0..ne {
            cells_of(e, &mut |c| count[c + 1] += 1);
        }
        for c in 0..ncell {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[ncell] as usize];
        for e in 0..ne {
            cells_of(e, &mut |c| {
                items[fill[c] as usize] = e as u32;
                fill[c] += 1;
            });
        }
        Self {
            lo,
            cell,
            dims,
            start: count,
            items,
            bbox,
            tol: 1e-9,
        }
    }

    /// The element containing `p` (the lowest-numbered one if `p` is on a shared facet) and
    /// the shape functions there; `None` outside the mesh.
    pub fn locate(&self, mesh: &Mesh, p: P3) -> Option<Location> {
        let d = mesh.kind.dimension();
        let mut c = [0usize; 3];
        for k in 0..d {
            let q = (p[k] - self.lo[k]) / self.cell;
            let slack = self.tol * 10.0;
            if q < -slack || q > self.dims[k] as f64 + slack {
                return None;
            }
            c[k] = (q.floor().max(0.0) as usize).min(self.dims[k] - 1);
        }
        let cell = (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0];
        let mut best: Option<Location> = None;
        for &e in &self.items[self.start[cell] as usize..self.start[cell + 1] as usize] {
            let e = e as usize;
            let (a, b) = self.bbox[e];
            let h = (0..d).map(|k| b[k] - a[k]).fold(0.0, f64::max) * self.tol;
            if (0..d).any(|k| p[k] < a[k] - h || p[k] > b[k] + h) {
                continue;
            }
            if let Some(xi) = natural_coordinates(mesh, e, p) {
                if mesh.kind.contains(xi, self.tol) && best.as_ref().is_none_or(|l| e < l.element) {
                    let mut n = vec![0.0; mesh.kind.nodes()];
                    mesh.kind.shape(xi, &mut n);
                    best = Some(Location { element: e, xi, n });
                }
            }
        }
        best
    }
}

/// Natural coordinates of `p` in element `e` (Newton on x(xi) = p; `None` if it does not
/// converge, which happens only far outside a distorted element).
pub fn natural_coordinates(mesh: &Mesh, e: usize, p: P3) -> Option<P3> {
    let kind = mesh.kind;
    let d = kind.dimension();
    let x = mesh.element_coords(e);
    let nn = kind.nodes();
    let mut n = vec![0.0; nn];
    let mut dn = vec![[0.0; 3]; nn];
    let mut xi = kind.centre();
    let scale = (0..d)
        .map(|k| {
            let (a, b) = x
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                    (a.min(q[k]), b.max(q[k]))
                });
            b - a
        })
        .fold(0.0, f64::max);
    for _ in 0..30 {
        kind.shape(xi, &mut n);
        kind.shape_derivatives(xi, &mut dn);
        let mut r = [0.0; 3];
        let mut j = [[0.0; 3]; 3];
        for a in 0..nn {
            for i in 0..d {
                r[i] += n[a] * x[a][i];
                for k in 0..d {
                    j[i][k] += x[a][i] * dn[a][k];
                }
            }
        }
        for i in 0..d {
            r[i] = p[i] - r[i];
        }
        let dxi = solve(&j, r, d)?;
        for k in 0..d {
            xi[k] += dxi[k];
        }
        if (0..d).map(|i| r[i].abs()).fold(0.0, f64::max) <= 1e-14 * scale {
            return Some(xi);
        }
        if xi.iter().any(|v| !v.is_finite() || v.abs() > 1e3) {
            return None;
        }
    }
    Some(xi)
}

fn solve(j: &[[f64; 3]; 3], r: P3, d: usize) -> Option<P3> {
    let (det, inv) = crate::math::det_inverse(j, d);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let mut out = [0.0; 3];
    for (o, row) in out.iter_mut().zip(&inv).take(d) {
        *o = row.iter().zip(&r).map(|(a, b)| a * b).sum();
    }
    Some(out)
}

/// The mesh's boundary Gamma_F as flat facets (a quadrilateral face as two triangles).
pub fn mesh_boundary(mesh: &Mesh) -> Vec<Facet> {
    mesh.boundary_facets()
        .iter()
        .flat_map(|f| {
            let p = |k: usize| mesh.nodes[f[k] as usize];
            match f.len() {
                2 => vec![Facet::segment(p(0), p(1))],
                3 => vec![Facet::triangle(p(0), p(1), p(2))],
                _ => vec![
                    Facet::triangle(p(0), p(1), p(2)),
                    Facet::triangle(p(0), p(2), p(3)),
                ],
            }
        })
        .collect()
}

/// The blending function alpha(x) of eqs. (62)-(67) for a mesh and a particle region.
#[derive(Clone, Debug)]
pub struct Blend {
    pub region: ParticleRegion,
    /// Gamma^(alpha=0) = Gamma_F cap Omega_D (eq. 64): the mesh's boundary facets inside the
    /// particle region (those on the region's own boundary, the body's outer surface, left
    /// out).
    pub alpha0: Vec<Facet>,
    /// Gamma^(alpha=1) = Gamma_D cap Omega_F (eq. 65): the particle region's boundary facets
    /// inside the mesh (off the mesh's boundary).
    pub alpha1: Vec<Facet>,
    /// Tolerance of the geometric tests (a 1e-9 of the model's size).
    pub tol: f64,
    /// A tie: the mesh and the region touch along a surface without overlapping (w = 0).
    /// alpha is then 0 in the region's closure (the particles on the common surface are
    /// constrained) and 1 elsewhere in the mesh.
    pub tie: bool,
}

impl Blend {
    /// Builds alpha for `region` and `mesh`; an error says why they do not overlap.
    ///
    /// A facet belongs to a surface if its centroid does (a facet half inside the other
    /// subdomain is kept whole: mesh and region boundaries that cross each other inside a
    /// facet are not split).
    pub fn new(
        region: ParticleRegion,
        mesh: &Mesh,
        locator: &Locator,
    ) -> Result<Self, super::CouplingError> {
        if region.dimension() != mesh.kind.dimension() {
            return Err(super::CouplingError::Dimension {
                region: region.dimension(),
                mesh: mesh.kind.dimension(),
            });
        }
        let gamma_f = mesh_boundary(mesh);
        let gamma_d = region.boundary();
        let size = region.size().max(
            gamma_f
                .iter()
                .map(|f| f.v[0].iter().map(|x| x.abs()).fold(0.0, f64::max))
                .fold(0.0, f64::max),
        );
        let tol = 1e-9 * size.max(1e-300);
        let alpha0: Vec<Facet> = gamma_f
            .iter()
            .filter(|f| {
                let c = f.centroid();
                region.contains(c, -tol) && distance_to(&gamma_d, c) > tol
            })
            .copied()
            .collect();
        let alpha1: Vec<Facet> = gamma_d
            .iter()
            .filter(|f| {
                let c = f.centroid();
                locator.locate(mesh, c).is_some() && distance_to(&gamma_f, c) > tol
            })
            .copied()
            .collect();
        if alpha0.is_empty() || alpha1.is_empty() {
            // a tie: mesh facets on the region's boundary, inside its closure
            let common: Vec<Facet> = gamma_f
                .iter()
                .filter(|f| {
                    let c = f.centroid();
                    region.contains(c, tol) && distance_to(&gamma_d, c) <= tol
                })
                .copied()
                .collect();
            if alpha0.is_empty() && !common.is_empty() {
                return Ok(Self {
                    region,
                    alpha0: common.clone(),
                    alpha1: common,
                    tol,
                    tie: true,
                });
            }
            return Err(super::CouplingError::NoOverlap {
                mesh_facets: alpha0.len(),
                region_facets: alpha1.len(),
            });
        }
        Ok(Self {
            region,
            alpha0,
            alpha1,
            tol,
            tie: false,
        })
    }

    /// alpha at a point known to lie in the mesh: 1 outside the particle region, else
    /// d0 / (d0 + d1).
    pub fn alpha_in_mesh(&self, p: P3) -> f64 {
        if !self.region.contains(p, self.tol) {
            return 1.0;
        }
        if self.tie {
            return 0.0;
        }
        let d0 = distance_to(&self.alpha0, p);
        let d1 = distance_to(&self.alpha1, p);
        if d0 + d1 > 0.0 {
            (d0 / (d0 + d1)).clamp(0.0, 1.0)
        } else {
            0.5
        }
    }

    /// alpha anywhere: 0 outside the mesh.
    pub fn alpha(&self, mesh: &Mesh, locator: &Locator, p: P3) -> f64 {
        if locator.locate(mesh, p).is_none() {
            0.0
        } else {
            self.alpha_in_mesh(p)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::element::ElementKind;
    use crate::fem::mesh::rectangle;

    #[test]
    fn triangle_distance_matches_brute_force() {
        let f = Facet::triangle([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.2, 0.9, 0.0]);
        for p in [
            [0.3, 0.3, 0.5],
            [2.0, -1.0, 0.1],
            [-1.0, 2.0, -0.3],
            [0.6, 0.6, 0.0],
        ] {
            let mut best = f64::INFINITY;
            let n = 400;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                    let q = axpy(axpy(f.v[0], u, sub(f.v[1], f.v[0])), v, sub(f.v[2], f.v[0]));
                    best = best.min(dist(p, q));
                }
            }
            assert!((f.distance(p) - best).abs() < 5e-3, "{p:?}");
            assert!(f.distance(p) <= best + 1e-12);
        }
    }

    #[test]
    fn alpha_is_linear_across_a_band() {
        // mesh on [4, 10] x [0, 2], particles on [0, 6] x [0, 2]: overlap [4, 6]
        let mesh = rectangle([4.0, 0.0], [10.0, 2.0], 6, 2, ElementKind::Quad4).unwrap();
        let loc = Locator::new(&mesh);
        let region = ParticleRegion::Box {
            lo: [0.0, 0.0, 0.0],
            hi: [6.0, 2.0, 0.0],
            dimension: 2,
        };
        let b = Blend::new(region, &mesh, &loc).unwrap();
        for (x, y, a) in [
            (3.0, 1.0, 0.0),
            (4.0, 0.0, 0.0),
            (4.5, 1.7, 0.25),
            (5.0, 0.0, 0.5),
            (6.0, 2.0, 1.0),
            (8.0, 1.0, 1.0),
        ] {
            let got = b.alpha(&mesh, &loc, [x, y, 0.0]);
            assert!(
                (got - a).abs() < 1e-12,
                "alpha({x}, {y}) = {got}, expected {a}"
            );
        }
        // a region that ends where the mesh starts is a tie: alpha jumps there
        let touching = ParticleRegion::Box {
            lo: [0.0, 0.0, 0.0],
            hi: [4.0, 2.0, 0.0],
            dimension: 2,
        };
        let tie = Blend::new(touching, &mesh, &loc).unwrap();
        assert!(tie.tie);
        assert_eq!(tie.alpha(&mesh, &loc, [4.0, 1.0, 0.0]), 0.0);
        assert_eq!(tie.alpha(&mesh, &loc, [4.0 + 1e-6, 1.0, 0.0]), 1.0);
        // a region that does not reach the mesh is refused
        let apart = ParticleRegion::Box {
            lo: [0.0, 0.0, 0.0],
            hi: [3.0, 2.0, 0.0],
            dimension: 2,
        };
        assert!(Blend::new(apart, &mesh, &loc).is_err());
    }

    #[test]
    fn alpha_with_a_slanted_polygon_boundary() {
        // mesh on [4, 10] x [0, 2]; particles in the polygon whose right edge runs from
        // (6, 0) to (7, 2): the overlap is the trapezoid between x = 4 and that edge
        let mesh = rectangle([4.0, 0.0], [10.0, 2.0], 12, 4, ElementKind::Quad4).unwrap();
        let loc = Locator::new(&mesh);
        let region = ParticleRegion::Polygon {
            vertices: vec![[0.0, 0.0], [6.0, 0.0], [7.0, 2.0], [0.0, 2.0]],
        };
        let b = Blend::new(region, &mesh, &loc).unwrap();
        // alpha = 0 surface: the mesh's left edge; alpha = 1 surface: the slanted edge
        let (ex, ey) = (1.0 / 5f64.sqrt(), 2.0 / 5f64.sqrt()); // unit vector along the edge
        for p in [[4.5, 1.0], [5.0, 0.5], [6.0, 1.5], [5.5, 1.9]] {
            let d0 = p[0] - 4.0;
            // distance to the segment (6,0)-(7,2): projection clamped to it
            let t = ((p[0] - 6.0) * ex + p[1] * ey).clamp(0.0, 5f64.sqrt());
            let d1 = ((p[0] - 6.0 - t * ex).powi(2) + (p[1] - t * ey).powi(2)).sqrt();
            let got = b.alpha(&mesh, &loc, [p[0], p[1], 0.0]);
            assert!((got - d0 / (d0 + d1)).abs() < 1e-12, "{p:?}: {got}");
        }
        // beyond the slanted edge, inside the mesh: elements only
        assert_eq!(b.alpha(&mesh, &loc, [6.9, 0.5, 0.0]), 1.0);
        // left of the mesh: particles only
        assert_eq!(b.alpha(&mesh, &loc, [3.0, 1.0, 0.0]), 0.0);
    }

    #[test]
    fn alpha_with_a_slanted_plane_in_3d() {
        use crate::fem::mesh::cuboid;
        // mesh on [4, 10] x [0, 2] x [0, 2]; particles in the box [0, 7] x [0, 2]^2 cut by the
        // slanted plane x + 0.5 y <= 7 (outward normal (1, 0.5, 0))
        let mesh = cuboid(
            [4.0, 0.0, 0.0],
            [10.0, 2.0, 2.0],
            [6, 2, 2],
            ElementKind::Hex8,
        )
        .unwrap();
        let loc = Locator::new(&mesh);
        let planes = vec![
            ([0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]),
            ([7.0, 0.0, 0.0], [1.0, 0.5, 0.0]),
            ([0.0, 0.0, 0.0], [0.0, -1.0, 0.0]),
            ([0.0, 2.0, 0.0], [0.0, 1.0, 0.0]),
            ([0.0, 0.0, 0.0], [0.0, 0.0, -1.0]),
            ([0.0, 0.0, 2.0], [0.0, 0.0, 1.0]),
        ];
        let region = ParticleRegion::Polyhedron { planes };
        assert!(region.contains([6.9, 0.1, 1.0], 0.0) && !region.contains([6.9, 1.0, 1.0], 0.0));
        let b = Blend::new(region, &mesh, &loc).unwrap();
        let nl = (1.25f64).sqrt();
        for p in [[4.5, 1.0, 1.0], [5.5, 0.5, 0.3], [6.0, 1.5, 1.7]] {
            let d0 = p[0] - 4.0;
            let d1 = (7.0 - p[0] - 0.5 * p[1]) / nl; // to the plane (its face spans the mesh)
            let got = b.alpha(&mesh, &loc, p);
            assert!((got - d0 / (d0 + d1)).abs() < 1e-12, "{p:?}: {got}");
        }
        assert_eq!(b.alpha(&mesh, &loc, [7.5, 1.0, 1.0]), 1.0);
    }

    #[test]
    fn locator_finds_natural_coordinates() {
        let mut mesh = rectangle([0.0, 0.0], [3.0, 2.0], 3, 2, ElementKind::Quad4).unwrap();
        // distort an interior node so that the map is not affine
        mesh.nodes[5] = [1.3, 1.2, 0.0];
        let loc = Locator::new(&mesh);
        for p in [[0.5, 0.5, 0.0], [1.25, 1.1, 0.0], [2.9, 1.95, 0.0]] {
            let l = loc.locate(&mesh, p).unwrap();
            let x = mesh.element_coords(l.element);
            let back: Vec<f64> = (0..2)
                .map(|k| l.n.iter().zip(&x).map(|(n, q)| n * q[k]).sum())
                .collect();
            assert!((back[0] - p[0]).abs() < 1e-12 && (back[1] - p[1]).abs() < 1e-12);
        }
        assert!(loc.locate(&mesh, [3.5, 1.0, 0.0]).is_none());
        assert!(loc.locate(&mesh, [-0.1, 1.0, 0.0]).is_none());
    }
}
