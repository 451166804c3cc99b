//! Rigid tools: a closed polygon in 2D, a closed triangle mesh in 3D, moving by a prescribed
//! translation of a centre and a rotation about an axis through it (each a function of time),
//! touching the particles through their own contact law (no cohesion), with the force,
//! moment and work they exert kept for the histories and the energy ledger.
//!
//! The surface is held in the tool's body frame: the world frame at t = 0, its origin moved
//! to the centre. A particle's contact is found there, against an index of the facets built
//! once (`FacetIndex`: a uniform grid, each cell listing the facets within reach of it), and
//! the particles near the tool come from the cell list of the neighbour rebuild
//! (`CellList::visit_box`), never from a scan of all particles.
//!
//! One contact per particle and tool, at the nearest point of the surface: exact for a
//! convex tool; at a concave corner the nearer face alone pushes. The side a point lies on
//! is that of the nearest feature's pseudo-normal (the facet's normal, at an edge or vertex
//! the sum of the facets' that meet there, weighted by angle in 3D), which gives the sign of
//! the distance exactly for a closed surface (Baerentzen & Aanaes 2005).

use super::contact::{frictional_contact, opening_dissipation, ContactLaw};
use super::grid::CellList;
use super::particles::{ramp_factor, Motion, Particles};
use super::walls::WallEnergy;
use crate::math::{Dim, Vector};
use crate::reduce::ExactSums;
use glam::DVec3;
use std::sync::Arc;

/// Why a surface cannot be a tool.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ToolError {
    #[error("has {0} vertices; a tool's outline needs at least 3")]
    TooFewVertices(usize),
    #[error("encloses no area or volume (its vertices lie on a line or a plane)")]
    Degenerate,
    #[error("facet {facet} names vertex {vertex}, but there are {count}")]
    BadIndex {
        facet: usize,
        vertex: u32,
        count: usize,
    },
    #[error(
        "is not a closed surface: the edge between vertices {a} and {b} belongs to {count} \
         facet(s) in that direction (a closed, consistently oriented mesh has each edge once \
         each way); repair the mesh (e.g. in Gmsh or MeshLab)"
    )]
    NotClosed { a: u32, b: u32, count: usize },
    #[error("facet {0} has zero area")]
    ZeroAreaFacet(usize),
    #[error("its outline crosses itself (edges {0} and {1} intersect)")]
    SelfCrossing(usize, usize),
}

/// Where the nearest point of a facet lies.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Feature {
    Vertex(usize),
    /// Edge `k` of the facet: from its vertex k to vertex k + 1 (mod the facet's size).
    Edge(usize),
    Face,
}

/// The closed surface in the body frame, with what the signed distance needs.
#[derive(Clone, Debug)]
pub struct ToolShape {
    /// Vertices in the body frame (padded to three components).
    pub vertices: Vec<DVec3>,
    /// 2D: edges `[a, b, b]` of a counter-clockwise outline; 3D: triangles `[a, b, c]`
    /// counter-clockwise seen from outside.
    pub facets: Vec<[u32; 3]>,
    pub dim: usize,
    /// Outward unit normal of each facet.
    facet_normal: Vec<DVec3>,
    /// The pseudo-normal of each vertex.
    vertex_normal: Vec<DVec3>,
    /// 3D: the pseudo-normal of each facet's edges (the two facets' normals summed).
    edge_normal: Vec<[DVec3; 3]>,
    /// The largest distance of a vertex from the body origin (the centre).
    pub radius: f64,
    /// Area (2D, per unit thickness: the volume) or volume.
    pub volume: f64,
}

impl ToolShape {
    /// A polygon from its vertices in order (either sense), relative to the centre.
    pub fn polygon(vertices: &[[f64; 2]]) -> Result<Self, ToolError> {
        let n = vertices.len();
        if n < 3 {
            return Err(ToolError::TooFewVertices(n));
        }
        let mut v: Vec<DVec3> = vertices
            .iter()
            .map(|p| DVec3::new(p[0], p[1], 0.0))
            .collect();
        let area2: f64 = (0..n)
            .map(|k| {
                let (a, b) = (v[k], v[(k + 1) % n]);
                a.x * b.y - a.y * b.x
            })
            .sum();
        if area2.abs() <= 1e-14 * v.iter().map(|p| p.length_squared()).fold(0.0, f64::max) {
            return Err(ToolError::Degenerate);
        }
        if area2 < 0.0 {
            v.reverse();
        }
        let facets: Vec<[u32; 3]> = (0..n)
            .map(|k| [k as u32, ((k + 1) % n) as u32, ((k + 1) % n) as u32])
            .collect();
        for (e, f) in facets.iter().enumerate() {
            if (v[f[1] as usize] - v[f[0] as usize]).length() == 0.0 {
                return Err(ToolError::ZeroAreaFacet(e));
            }
        }
        // a self-crossing outline has no inside
        for a in 0..n {
            for b in a + 2..n {
                if a == 0 && b == n - 1 {
                    continue;
                }
                let (p, q) = (v[a], v[(a + 1) % n]);
                let (r, s) = (v[b], v[(b + 1) % n]);
                let side = |o: DVec3, x: DVec3, y: DVec3| {
                    (x.x - o.x) * (y.y - o.y) - (x.y - o.y) * (y.x - o.x)
                };
                if side(p, q, r) * side(p, q, s) < 0.0 && side(r, s, p) * side(r, s, q) < 0.0 {
                    return Err(ToolError::SelfCrossing(a, b));
                }
            }
        }
        let facet_normal: Vec<DVec3> = facets
            .iter()
            .map(|f| {
                let d = v[f[1] as usize] - v[f[0] as usize];
                DVec3::new(d.y, -d.x, 0.0).normalize()
            })
            .collect();
        let vertex_normal: Vec<DVec3> = (0..n)
            .map(|k| facet_normal[(k + n - 1) % n] + facet_normal[k])
            .collect();
        Ok(Self::finish(
            v,
            facets,
            2,
            facet_normal,
            vertex_normal,
            vec![],
            0.5 * area2.abs(),
        ))
    }

    /// A closed triangle mesh, relative to the centre. Vertices are welded where they
    /// coincide exactly; the mesh must be closed and consistently oriented (it is turned
    /// outward if all its facets face in).
    pub fn mesh(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<Self, ToolError> {
        // weld coincident vertices (an STL file repeats every vertex per facet)
        let mut index = std::collections::HashMap::new();
        let mut v: Vec<DVec3> = vec![];
        let mut id_of = Vec::with_capacity(vertices.len());
        for p in vertices {
            let key = [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()];
            let id = *index.entry(key).or_insert_with(|| {
                v.push(DVec3::from_array(*p));
                (v.len() - 1) as u32
            });
            id_of.push(id);
        }
        if v.len() < 4 {
            return Err(ToolError::TooFewVertices(v.len()));
        }
        let mut facets = Vec::with_capacity(triangles.len());
        for (f, t) in triangles.iter().enumerate() {
            let mut w = [0u32; 3];
            for c in 0..3 {
                let k = t[c] as usize;
                if k >= id_of.len() {
                    return Err(ToolError::BadIndex {
                        facet: f,
                        vertex: t[c],
                        count: vertices.len(),
                    });
                }
                w[c] = id_of[k];
            }
            facets.push(w);
        }
        // closed first (a missing facet is named as such, not as a flat body)
        let mut directed = closed(&facets)?;
        let volume6: f64 = facets
            .iter()
            .map(|f| {
                let (a, b, c) = (v[f[0] as usize], v[f[1] as usize], v[f[2] as usize]);
                a.dot(b.cross(c))
            })
            .sum();
        let scale = v.iter().map(|p| p.length()).fold(0.0, f64::max);
        if volume6.abs() <= 1e-12 * scale.powi(3) {
            return Err(ToolError::Degenerate);
        }
        if volume6 < 0.0 {
            for f in facets.iter_mut() {
                f.swap(1, 2);
            }
            directed = closed(&facets)?;
        }
        let mut facet_normal = Vec::with_capacity(facets.len());
        for (fi, f) in facets.iter().enumerate() {
            let (a, b, c) = (v[f[0] as usize], v[f[1] as usize], v[f[2] as usize]);
            let n = (b - a).cross(c - a);
            if n.length() == 0.0 {
                return Err(ToolError::ZeroAreaFacet(fi));
            }
            facet_normal.push(n.normalize());
        }
        let mut vertex_normal = vec![DVec3::ZERO; v.len()];
        for (fi, f) in facets.iter().enumerate() {
            for c in 0..3 {
                let (p, q, r) = (
                    v[f[c] as usize],
                    v[f[(c + 1) % 3] as usize],
                    v[f[(c + 2) % 3] as usize],
                );
                let angle = (q - p).angle_between(r - p);
                vertex_normal[f[c] as usize] += facet_normal[fi] * angle;
            }
        }
        let edge_normal = facets
            .iter()
            .enumerate()
            .map(|(fi, f)| {
                let mut e3 = [DVec3::ZERO; 3];
                for (e, en) in e3.iter_mut().enumerate() {
                    let other = directed[&(f[(e + 1) % 3], f[e])].1;
                    *en = facet_normal[fi] + facet_normal[other];
                }
                e3
            })
            .collect();
        Ok(Self::finish(
            v,
            facets,
            3,
            facet_normal,
            vertex_normal,
            edge_normal,
            volume6.abs() / 6.0,
        ))
    }

    fn finish(
        vertices: Vec<DVec3>,
        facets: Vec<[u32; 3]>,
        dim: usize,
        facet_normal: Vec<DVec3>,
        vertex_normal: Vec<DVec3>,
        edge_normal: Vec<[DVec3; 3]>,
        volume: f64,
    ) -> Self {
        let radius = vertices.iter().map(|p| p.length()).fold(0.0, f64::max);
        Self {
            vertices,
            facets,
            dim,
            facet_normal,
            vertex_normal,
            edge_normal,
            radius,
            volume,
        }
    }

    /// The facet's corners (2D: the edge's two, the second repeated).
    #[inline(always)]
    fn corners(&self, f: usize) -> [DVec3; 3] {
        let t = self.facets[f];
        [
            self.vertices[t[0] as usize],
            self.vertices[t[1] as usize],
            self.vertices[t[2] as usize],
        ]
    }

    /// Nearest point of facet `f` to `x` and the feature it lies on.
    #[inline(always)]
    fn nearest_on(&self, f: usize, x: DVec3) -> (DVec3, Feature) {
        let [a, b, c] = self.corners(f);
        if self.dim == 2 {
            segment_nearest(x, a, b)
        } else {
            triangle_nearest(x, a, b, c)
        }
    }

    /// The pseudo-normal of a facet's feature (its sign test gives the side).
    #[inline(always)]
    fn pseudo_normal(&self, f: usize, feature: Feature) -> DVec3 {
        match feature {
            Feature::Face => self.facet_normal[f],
            Feature::Edge(e) => {
                if self.dim == 2 {
                    self.facet_normal[f]
                } else {
                    self.edge_normal[f][e]
                }
            }
            Feature::Vertex(c) => self.vertex_normal[self.facets[f][c] as usize],
        }
    }

    /// The signed distance of `x` (body frame) from the surface among the facets `candidates`
    /// (negative inside) and the unit normal along which it pushes a particle there (out of
    /// the body); `None` without candidates.
    fn signed_distance(
        &self,
        x: DVec3,
        candidates: impl Iterator<Item = usize>,
    ) -> Option<(f64, DVec3)> {
        let mut best: Option<(f64, usize, DVec3, Feature)> = None;
        for f in candidates {
            let (q, feat) = self.nearest_on(f, x);
            let d2 = (x - q).length_squared();
            if best.is_none_or(|b| d2 < b.0) {
                best = Some((d2, f, q, feat));
            }
        }
        let (d2, f, q, feat) = best?;
        let pn = self.pseudo_normal(f, feat);
        let d = d2.sqrt();
        let outside = (x - q).dot(pn) >= 0.0;
        let n = if d > 0.0 {
            (x - q) * (if outside { 1.0 / d } else { -1.0 / d })
        } else {
            pn.normalize()
        };
        Some((if outside { d } else { -d }, n))
    }

    /// The signed distance over every facet: the reference the index is tested against.
    pub fn signed_distance_brute(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        let (d, n) = self
            .signed_distance(DVec3::from_array(x), 0..self.facets.len())
            .expect("a shape has facets");
        (d, n.to_array())
    }

    /// Whether `x` lies inside, by the parity of a ray's crossings (2D: along +x in the plane;
    /// 3D: along a fixed skew direction), for the index's deep cells.
    fn inside_by_parity(&self, x: DVec3) -> bool {
        let mut inside = false;
        if self.dim == 2 {
            for f in 0..self.facets.len() {
                let [a, b, _] = self.corners(f);
                if (a.y > x.y) != (b.y > x.y) {
                    let xc = a.x + (x.y - a.y) / (b.y - a.y) * (b.x - a.x);
                    if xc > x.x {
                        inside = !inside;
                    }
                }
            }
            return inside;
        }
        let dir = DVec3::new(0.8126, 0.4137, 0.4103).normalize();
        for f in 0..self.facets.len() {
            let [a, b, c] = self.corners(f);
            // Moller-Trumbore
            let (e1, e2) = (b - a, c - a);
            let p = dir.cross(e2);
            let det = e1.dot(p);
            if det.abs() < 1e-300 {
                continue;
            }
            let s = x - a;
            let u = s.dot(p) / det;
            let q = s.cross(e1);
            let v = dir.dot(q) / det;
            let t = e2.dot(q) / det;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 {
                inside = !inside;
            }
        }
        inside
    }
}

/// The index of the vertex deepest along `-normal` (the first of equals): a tool's tip.
pub fn deepest_vertex(vertices: impl Iterator<Item = [f64; 3]>, normal: &[f64; 3]) -> usize {
    let depth = |v: &[f64; 3]| v[0] * normal[0] + v[1] * normal[1] + v[2] * normal[2];
    vertices
        .enumerate()
        .min_by(|a, b| depth(&a.1).total_cmp(&depth(&b.1)))
        .map_or(0, |(k, _)| k)
}

/// A closed box (a block tool) from its corners `lo`, `hi`: 8 vertices, 12 triangles.
pub fn box_mesh(lo: [f64; 3], hi: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let v = (0..8)
        .map(|k| [0, 1, 2].map(|a| if (k >> a) & 1 == 1 { hi[a] } else { lo[a] }))
        .collect();
    // the faces as quads, counter-clockwise seen from outside
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let tris = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, tris)
}

/// A closed cone (a conical pick): its tip at `tip`, opening along the unit `axis` with
/// `half_angle` over `length`, its base a `segments`-gon (vertices and triangles, outward).
pub fn cone_mesh(
    tip: [f64; 3],
    axis: [f64; 3],
    half_angle: f64,
    length: f64,
    segments: usize,
) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let a = DVec3::from_array(axis).normalize();
    // two unit vectors across the axis
    let helper = if a.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let (u, w) = {
        let u = a.cross(helper).normalize();
        (u, a.cross(u))
    };
    let t = DVec3::from_array(tip);
    let base = t + a * length;
    let rb = length * half_angle.tan();
    let mut v = vec![tip, base.to_array()];
    for k in 0..segments {
        let phi = 2.0 * std::f64::consts::PI * k as f64 / segments as f64;
        v.push((base + (u * phi.cos() + w * phi.sin()) * rb).to_array());
    }
    let mut tris = vec![];
    for k in 0..segments {
        let (p, q) = (2 + k as u32, 2 + ((k + 1) % segments) as u32);
        tris.push([0, q, p]);
        tris.push([1, p, q]);
    }
    (v, tris)
}

/// Each directed edge of a mesh: how many facets have it, and the last of them.
type EdgeFacets = std::collections::BTreeMap<(u32, u32), (usize, usize)>;

/// Checks that a mesh is closed and consistently oriented (each directed edge once, its
/// reverse once); returns each directed edge's facet.
fn closed(facets: &[[u32; 3]]) -> Result<EdgeFacets, ToolError> {
    let mut directed = EdgeFacets::new();
    for (fi, f) in facets.iter().enumerate() {
        for e in 0..3 {
            directed.entry((f[e], f[(e + 1) % 3])).or_insert((0, fi)).0 += 1;
        }
    }
    for (&(a, b), &(count, _)) in &directed {
        let back = directed.get(&(b, a)).map_or(0, |x| x.0);
        if count != 1 || back != 1 {
            return Err(ToolError::NotClosed {
                a,
                b,
                count: if count != 1 { count } else { back },
            });
        }
    }
    Ok(directed)
}

/// Nearest point of segment ab to x.
#[inline(always)]
fn segment_nearest(x: DVec3, a: DVec3, b: DVec3) -> (DVec3, Feature) {
    let ab = b - a;
    let t = (x - a).dot(ab) / ab.length_squared();
    if t <= 0.0 {
        (a, Feature::Vertex(0))
    } else if t >= 1.0 {
        (b, Feature::Vertex(1))
    } else {
        (a + ab * t, Feature::Face)
    }
}

/// Nearest point of triangle abc to x, by its Voronoi regions (Ericson, Real-Time Collision
/// Detection, 5.1.5).
#[inline(always)]
fn triangle_nearest(x: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, Feature) {
    let (ab, ac, ap) = (b - a, c - a, x - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = x - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge(0));
    }
    let cp = x - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (a + ab * v + ac * w, Feature::Face)
}

/// The facets near each cell of a uniform grid over the body frame: built once for a reach
/// (the largest particle radius plus the skin), so that a point's contact is tested against
/// the few facets of its cell, not the whole surface.
#[derive(Clone, Debug, Default)]
pub struct FacetIndex {
    lo: [f64; 3],
    h: f64,
    n: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
    /// Cells with no facet within reach whose centre lies inside the body.
    deep: Vec<bool>,
    /// The distance from the surface within which every facet is listed.
    pub reach: f64,
}

/// What the index says of a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Near {
    /// Farther than the reach from the surface, outside.
    Far,
    /// Farther than the reach from the surface, inside the body: a particle there has gone
    /// through the tool.
    Deep,
    /// Within reach: signed distance (negative inside) and the unit normal (body frame).
    Surface(f64, DVec3),
}

impl FacetIndex {
    pub fn build(shape: &ToolShape, reach: f64) -> Self {
        let d = shape.dim;
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for v in &shape.vertices {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        for k in 0..3 {
            if k < d {
                lo[k] -= reach;
                hi[k] += reach;
            } else {
                (lo[k], hi[k]) = (0.0, 0.0);
            }
        }
        let extent = (0..d).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
        // cells about the reach wide, at most ~2e5 of them
        let mut h = reach.max(extent * 1e-6);
        let count = |h: f64| -> [usize; 3] {
            let mut n = [1; 3];
            for k in 0..d {
                n[k] = (((hi[k] - lo[k]) / h).ceil() as usize).max(1);
            }
            n
        };
        while {
            let n = count(h);
            n[0] * n[1] * n[2] > 200_000
        } {
            h *= 1.5;
        }
        let n = count(h);
        let total = n[0] * n[1] * n[2];
        let mut lists: Vec<Vec<u32>> = vec![vec![]; total];
        for f in 0..shape.facets.len() {
            let c = shape.corners(f);
            let (mut a, mut b) = ([0usize; 3], [0usize; 3]);
            for k in 0..d {
                let fl = c.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min) - reach;
                let fh = c.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max) + reach;
                let q = |x: f64| (((x - lo[k]) / h).floor().max(0.0) as usize).min(n[k] - 1);
                (a[k], b[k]) = (q(fl), q(fh));
            }
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        lists[x + n[0] * (y + n[1] * z)].push(f as u32);
                    }
                }
            }
        }
        let mut start = Vec::with_capacity(total + 1);
        let mut items = vec![];
        let mut deep = vec![false; total];
        start.push(0);
        for (c, l) in lists.iter().enumerate() {
            items.extend_from_slice(l);
            start.push(items.len() as u32);
            if l.is_empty() {
                let (x, y, z) = (c % n[0], (c / n[0]) % n[1], c / (n[0] * n[1]));
                let centre = DVec3::new(
                    lo[0] + (x as f64 + 0.5) * h,
                    lo[1] + (y as f64 + 0.5) * h,
                    if d == 3 {
                        lo[2] + (z as f64 + 0.5) * h
                    } else {
                        0.0
                    },
                );
                deep[c] = shape.inside_by_parity(centre);
            }
        }
        Self {
            lo,
            h,
            n,
            start,
            items,
            deep,
            reach,
        }
    }

    /// The cell of a body-frame point, if it lies in the grid.
    #[inline(always)]
    fn cell(&self, x: DVec3) -> Option<usize> {
        let mut c = [0usize; 3];
        // (2D: z is 0, in the single layer of cells from lo[2] = 0)
        for k in 0..3 {
            let q = ((x[k] - self.lo[k]) / self.h).floor();
            if !(q >= 0.0 && q < self.n[k] as f64) {
                return None;
            }
            c[k] = q as usize;
        }
        Some(c[0] + self.n[0] * (c[1] + self.n[1] * c[2]))
    }

    /// The point's distance from the shape, if within reach.
    #[inline(always)]
    pub fn near(&self, shape: &ToolShape, x: DVec3) -> Near {
        let Some(c) = self.cell(x) else {
            return Near::Far;
        };
        let (a, b) = (self.start[c] as usize, self.start[c + 1] as usize);
        if a == b {
            return if self.deep[c] { Near::Deep } else { Near::Far };
        }
        match shape.signed_distance(x, self.items[a..b].iter().map(|&f| f as usize)) {
            Some((d, n)) if d.abs() <= self.reach => Near::Surface(d, n),
            _ => Near::Far,
        }
    }
}

/// The tool's prescribed motion: the velocity of its centre and its rate of rotation about
/// the axis, each a function of time (a constant, an expression of t, or a preset).
#[derive(Clone)]
pub struct ToolMotion<D: Dim> {
    pub velocity: Arc<dyn Fn(f64) -> D::V + Send + Sync>,
    pub spin: Arc<dyn Fn(f64) -> f64 + Send + Sync>,
}

impl<D: Dim> ToolMotion<D> {
    pub fn constant(v: D::V, spin: f64) -> Self {
        Self {
            velocity: Arc::new(move |_| v),
            spin: Arc::new(move |_| spin),
        }
    }
}

impl<D: Dim> std::fmt::Debug for ToolMotion<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ToolMotion {{ v(0) = {:?}, spin(0) = {} }}",
            (self.velocity)(0.0),
            (self.spin)(0.0)
        )
    }
}

/// What of a tool evolves (a checkpoint holds it).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct ToolState<D: Dim> {
    /// Where the centre is, and the angle turned about the axis since t = 0.
    pub centre: D::V,
    pub angle: f64,
    /// Particles within reach (local indices, increasing) and their tangential springs.
    pub contacts: Vec<u32>,
    pub shear: Vec<D::V>,
    /// The total force the tool exerts on the particles at the last evaluation, and its
    /// moment about the centre.
    pub force_on_particles: D::V,
    pub moment_on_particles: D::A,
    /// Running integrals of the force and moment the particles exert on the tool,
    /// `sum F^n dt` (the histories' interval means), and the tool's work on the particles
    /// through the last level (trapezoidal, as the ledger's `work_tools`).
    pub impulse: D::V,
    pub angular_impulse: D::A,
    pub work: f64,
    /// The half step of work after the last level, booked with the next (as the ledger).
    pub work_pending: f64,
    /// The length of the tip's path so far, m.
    pub travel: f64,
    /// Centre and angle at the last neighbour rebuild (the skin's check).
    pub centre_at_build: D::V,
    pub angle_at_build: f64,
}

/// A rigid tool: its surface, contact law and motion (the model), and its state.
#[derive(Clone, Debug)]
pub struct Tool<D: Dim> {
    pub name: String,
    pub shape: ToolShape,
    pub index: FacetIndex,
    pub law: ContactLaw,
    pub motion: ToolMotion<D>,
    /// The rotation axis (2D: 1, about z; 3D: a unit vector), through the centre.
    pub axis: D::A,
    /// Smooth start of the motion, s.
    pub ramp: f64,
    /// The directions the force is read in: the cutting force against `cutting`, the normal
    /// force along `normal` (the rock surface's outward normal), the side force across both
    /// (3D); and the tip, the vertex deepest along `-normal`, whose path is the travel.
    pub cutting: D::V,
    pub normal: D::V,
    pub tip: usize,
    pub state: ToolState<D>,
}

impl<D: Dim> Tool<D> {
    /// A tool whose surface (`shape`, relative to the centre) stands at `centre` at t = 0.
    pub fn new(
        name: &str,
        shape: ToolShape,
        centre: D::V,
        axis: D::A,
        law: ContactLaw,
        motion: ToolMotion<D>,
    ) -> Self {
        let axis = if axis.norm() > 0.0 {
            axis * (1.0 / axis.norm())
        } else {
            axis
        };
        Self {
            name: name.to_string(),
            shape,
            index: FacetIndex::default(),
            law,
            motion,
            axis,
            ramp: 0.0,
            cutting: D::v_from(&[1.0, 0.0, 0.0][..D::D]),
            normal: D::v_from(&[0.0, 1.0, 0.0][..D::D]),
            tip: 0,
            state: ToolState {
                centre,
                angle: 0.0,
                contacts: vec![],
                shear: vec![],
                force_on_particles: D::V::zero(),
                moment_on_particles: D::A::zero(),
                impulse: D::V::zero(),
                angular_impulse: D::A::zero(),
                work: 0.0,
                work_pending: 0.0,
                travel: 0.0,
                centre_at_build: centre,
                angle_at_build: 0.0,
            },
        }
    }

    /// Sets the directions the force is read in (unit, perpendicular) and the tip by them.
    pub fn set_directions(&mut self, cutting: D::V, normal: D::V) {
        self.cutting = cutting;
        self.normal = normal;
        self.tip = deepest_vertex(
            self.shape.vertices.iter().map(|v| v.to_array()),
            &normal.to3(),
        );
    }

    /// The force the particles exert on the tool, read as (cutting, normal, side): the
    /// cutting force against the cutting direction, the normal force along the normal, the
    /// side force along their cross product (0 in 2D).
    pub fn force_components(&self, on_tool: D::V) -> [f64; 3] {
        let (c, n) = (self.cutting.to3(), self.normal.to3());
        let s = [
            c[1] * n[2] - c[2] * n[1],
            c[2] * n[0] - c[0] * n[2],
            c[0] * n[1] - c[1] * n[0],
        ];
        let f = on_tool.to3();
        let dot = |a: [f64; 3]| a[0] * f[0] + a[1] * f[1] + a[2] * f[2];
        [-dot(c), dot(n), if D::D == 3 { dot(s) } else { 0.0 }]
    }

    /// The tip's position now.
    pub fn tip_position(&self) -> D::V {
        let v = self.shape.vertices[self.tip];
        self.state.centre + D::rot_apply(self.orientation(), D::v_from(&v.to_array()[..D::D]))
    }

    /// The orientation at the current angle.
    #[inline(always)]
    pub fn orientation(&self) -> D::R {
        D::rot_integrate(D::rot_identity(), self.axis * self.state.angle)
    }

    /// The velocity of the centre and the angular velocity at time `t`.
    pub fn velocity_at(&self, t: f64) -> (D::V, D::A) {
        let r = ramp_factor(t, self.ramp);
        (
            (self.motion.velocity)(t) * r,
            self.axis * ((self.motion.spin)(t) * r),
        )
    }

    /// A world point in the body frame.
    #[inline(always)]
    fn to_body(&self, q: D::R, x: D::V) -> DVec3 {
        DVec3::from_array(D::rot_inv_apply(q, x - self.state.centre).to3())
    }

    #[inline(always)]
    fn to_world_dir(q: D::R, n: DVec3) -> D::V {
        D::rot_apply(q, D::v_from(&n.to_array()[..D::D]))
    }

    /// The vertices in the world frame now (for output).
    pub fn world_vertices(&self) -> Vec<D::V> {
        let q = self.orientation();
        self.shape
            .vertices
            .iter()
            .map(|v| self.state.centre + D::rot_apply(q, D::v_from(&v.to_array()[..D::D])))
            .collect()
    }

    /// Builds the facet index for particles up to `reach` (largest radius plus skin) away.
    pub fn build_index(&mut self, reach: f64) {
        self.index = FacetIndex::build(&self.shape, reach);
    }

    /// Signed distance of a world point from the surface (negative inside) and the unit
    /// normal pushing out (world frame), if within the index's reach.
    pub fn gap_normal(&self, x: D::V) -> Option<(f64, D::V)> {
        let q = self.orientation();
        match self.index.near(&self.shape, self.to_body(q, x)) {
            Near::Surface(d, n) => Some((d, Self::to_world_dir(q, n))),
            _ => None,
        }
    }

    /// The first of `points` (world frame) that lies inside the tool or within `gap` of its
    /// surface.
    pub fn first_reached(&self, mut points: impl Iterator<Item = D::V>, gap: f64) -> Option<usize> {
        let q = self.orientation();
        points.position(|x| match self.index.near(&self.shape, self.to_body(q, x)) {
            Near::Surface(d, _) => d < gap,
            Near::Deep => true,
            Near::Far => false,
        })
    }

    /// The largest distance any point of the surface has moved since the last rebuild.
    pub fn move_since_build(&self) -> f64 {
        let s = &self.state;
        (s.centre - s.centre_at_build).norm()
            + (s.angle - s.angle_at_build).abs() * self.shape.radius
    }

    /// Lists the particles within `radius + skin` of the surface, found through the cell
    /// list `cells` (built on the current positions), keeping surviving histories. Returns
    /// the least id of the particles found inside the body beyond the reach, if any.
    /// Only the particles that pass `held` are listed (a split run's own, not its ghosts).
    pub fn rebuild(
        &mut self,
        p: &Particles<D>,
        cells: &CellList,
        skin: f64,
        held: impl Fn(usize) -> bool,
    ) -> Option<u64> {
        let rmax = p.max_radius();
        if rmax + skin > self.index.reach || self.index.start.is_empty() {
            self.build_index((rmax + skin) * 1.25);
        }
        let q = self.orientation();
        // the tool's box in the world
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for v in self.world_vertices() {
            let c = v.to3();
            for k in 0..D::D {
                lo[k] = lo[k].min(c[k] - self.index.reach);
                hi[k] = hi[k].max(c[k] + self.index.reach);
            }
        }
        for k in D::D..3 {
            (lo[k], hi[k]) = (0.0, 0.0);
        }
        let mut found: Vec<u32> = vec![];
        let mut deep = None;
        cells.visit_box(lo, hi, |k| {
            if p.motion[k] == Motion::Fixed || !held(k) {
                return;
            }
            let c = p.x[k].to3();
            if (0..D::D).any(|a| c[a] < lo[a] || c[a] > hi[a]) {
                return;
            }
            match self.index.near(&self.shape, self.to_body(q, p.x[k])) {
                Near::Surface(d, _) if d < p.radius[k] + skin => found.push(k as u32),
                // (the least id: the same whoever holds which particles)
                Near::Deep => deep = Some(deep.map_or(p.gid[k], |d: u64| d.min(p.gid[k]))),
                _ => {}
            }
        });
        found.sort_unstable();
        super::walls::keep_springs::<D>(&mut self.state.contacts, &mut self.state.shear, &found);
        self.state.centre_at_build = self.state.centre;
        self.state.angle_at_build = self.state.angle;
        deep
    }

    /// Renumbers the particles (`new_of[old]`), keeping the contacts in increasing order.
    pub fn renumber(&mut self, new_of: &[usize]) {
        let s = &mut self.state;
        super::walls::renumber_contacts::<D>(&mut s.contacts, &mut s.shear, new_of);
    }

    /// Keeps the contacts of the particles that map (`new_of[k] != u32::MAX`), as
    /// `Wall::keep_mapped`.
    pub fn keep_mapped(&mut self, new_of: &[u32]) {
        let s = &mut self.state;
        super::walls::keep_mapped_contacts::<D>(&mut s.contacts, &mut s.shear, new_of);
    }

    /// Adds the tool's contact forces at x^n to `f`, `t` and returns the exact sums of its
    /// force and moment on the particles (about the centre) and its energies, which `finish`
    /// takes (a split run merges them over the ranks between, as a wall's). The surface moves
    /// with the tool's velocity at `t_half` = t^(n-1/2), like the particles' `v`.
    #[allow(clippy::too_many_arguments)]
    pub fn compute_forces(
        &mut self,
        x: &[D::V],
        v: &[D::V],
        w: &[D::A],
        radius: &[f64],
        t_half: f64,
        dt: f64,
        f: &mut [D::V],
        t: &mut [D::A],
    ) -> ExactSums<8> {
        let (vc, omega) = self.velocity_at(t_half);
        let q = self.orientation();
        let centre = self.state.centre;
        // force, moment (three components each) and energies summed exactly
        // (`reduce::ExactSum`), as a wall's
        let mut sums = ExactSums::<8>::default();
        let (shape, index, law) = (&self.shape, &self.index, &self.law);
        let s = &mut self.state;
        for (c, sh) in s.contacts.iter().zip(s.shear.iter_mut()) {
            let k = *c as usize;
            let body = DVec3::from_array(D::rot_inv_apply(q, x[k] - centre).to3());
            let near = index.near(shape, body);
            let (dist, n) = match near {
                Near::Surface(d, nb) => (d, Self::to_world_dir(q, nb)),
                _ => (f64::INFINITY, D::V::zero()),
            };
            let overlap = radius[k] - dist;
            // from the particle's centre to the contact point, midway through the overlap
            let lever = n * (-(radius[k] - 0.5 * overlap));
            let v_rel = |lever: D::V| {
                let xc = x[k] + lever;
                v[k] + D::ang_cross(w[k], lever) - (vc + D::ang_cross(omega, xc - centre))
            };
            if overlap <= 0.0 {
                if *sh != D::V::zero() {
                    let d = if n != D::V::zero() {
                        opening_dissipation::<D>(law, n, *sh, v_rel(lever), dt)
                    } else {
                        // gone beyond reach in one step: the spring's energy is lost as friction
                        0.5 * law.opening_kt() * sh.norm2()
                    };
                    sums.add([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d]);
                    *sh = D::V::zero();
                }
                continue;
            }
            let twist = 0.5 * (D::ang_along(w[k], n) + D::ang_along(omega, n));
            let r =
                frictional_contact::<D>(law, n, overlap, radius[k], v_rel(lever), twist, dt, sh);
            f[k] += r.f;
            t[k] += D::cross(lever, r.f);
            let ([fx, fy, fz], [mx, my, mz]) =
                (r.f.to3(), D::cross(x[k] + lever - centre, r.f).to3());
            sums.add([fx, fy, fz, mx, my, mz, r.energy, r.dissipated]);
        }
        sums
    }

    /// Keeps the total force and moment of `compute_forces`' sums (every rank's, merged) and
    /// returns their energies.
    pub fn finish(&mut self, sums: &ExactSums<8>) -> WallEnergy {
        let v = sums.values();
        let s = &mut self.state;
        s.force_on_particles = D::v_from(&v[..D::D]);
        // the moment's components as `to3` gave them: in 2D the one about z, the last
        s.moment_on_particles = D::a_from(&v[6 - D::DR..6]);
        WallEnergy {
            elastic: v[6],
            friction_dissipated: v[7],
        }
    }

    /// The power of the tool's forces on the particles at level n with the tool's velocity
    /// at `t` (a half step before or after): `F . v_c + M . omega`.
    pub fn power_at(&self, t: f64) -> f64 {
        let (vc, omega) = self.velocity_at(t);
        self.state.force_on_particles.dot(vc) + self.state.moment_on_particles.dot(omega)
    }

    /// Moves the tool by its velocity at t^(n+1/2) = `t_half`, and adds the step's impulse of
    /// the force on the tool (the reaction of the particles').
    pub fn advance(&mut self, t_half: f64, dt: f64) {
        let (vc, omega) = self.velocity_at(t_half);
        let lever = self.tip_position() - self.state.centre;
        let s = &mut self.state;
        s.travel += (vc + D::ang_cross(omega, lever)).norm() * dt;
        s.impulse -= s.force_on_particles * dt;
        s.angular_impulse -= s.moment_on_particles * dt;
        s.centre += vc * dt;
        s.angle += omega.dot(self.axis) * dt;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_distance_sign_and_normal() {
        // unit square given clockwise: turned counter-clockwise
        let s = ToolShape::polygon(&[[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]).unwrap();
        assert!((s.volume - 1.0).abs() < 1e-15);
        let (d, n) = s.signed_distance_brute([0.5, 1.25, 0.0]);
        assert!((d - 0.25).abs() < 1e-15 && (n[1] - 1.0).abs() < 1e-15);
        let (d, n) = s.signed_distance_brute([0.5, 0.9, 0.0]);
        assert!(
            (d + 0.1).abs() < 1e-15 && (n[1] - 1.0).abs() < 1e-15,
            "{d} {n:?}"
        );
        // beyond a corner: distance to the vertex
        let (d, _) = s.signed_distance_brute([1.3, 1.4, 0.0]);
        assert!((d - 0.5).abs() < 1e-15);
        assert!(matches!(
            ToolShape::polygon(&[[0.0, 0.0], [3.0, 1.0], [3.0, 0.0], [0.0, 2.0]]),
            Err(ToolError::SelfCrossing(..))
        ));
    }

    /// A cube as 12 triangles: distances inside, outside, at an edge and a corner.
    #[test]
    fn mesh_distance_sign_and_closedness() {
        let (v, tris) = box_mesh([0.0; 3], [1.0; 3]);
        let s = ToolShape::mesh(&v, &tris).unwrap();
        assert!((s.volume - 1.0).abs() < 1e-14);
        let (d, _) = s.signed_distance_brute([0.5, 0.5, 0.8]);
        assert!((d + 0.2).abs() < 1e-14, "{d}");
        let (d, n) = s.signed_distance_brute([0.5, 0.5, 1.3]);
        assert!((d - 0.3).abs() < 1e-14 && (n[2] - 1.0).abs() < 1e-14);
        let (d, _) = s.signed_distance_brute([1.3, 0.5, 1.4]);
        assert!((d - 0.5).abs() < 1e-14);
        let (d, _) = s.signed_distance_brute([1.1, 1.1, 1.1]);
        assert!((d - 0.03f64.sqrt()).abs() < 1e-14);
        assert!(s.inside_by_parity(DVec3::new(0.3, 0.6, 0.7)));
        assert!(!s.inside_by_parity(DVec3::new(1.3, 0.6, 0.7)));
        let open = &tris[..11];
        assert!(matches!(
            ToolShape::mesh(&v, open),
            Err(ToolError::NotClosed { .. })
        ));
    }
}
