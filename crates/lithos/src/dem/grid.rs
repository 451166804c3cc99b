//! Contact detection: a cell list with a Verlet skin, cost linear in N.
//!
//! Every pair closer than `r_i + r_j + skin` is listed; the list stays valid until some
//! particle has moved more than half the skin since it was built (then two particles can
//! have closed the gap by at most a whole skin). Periodic directions use the minimum image.

use crate::math::{Dim, Vector};
use rayon::prelude::*;

/// The simulation box: bounds and periodicity of each direction.
#[derive(Clone, Debug)]
pub struct Domain {
    pub periodic: [bool; 3],
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

impl Default for Domain {
    fn default() -> Self {
        Self {
            periodic: [false; 3],
            lo: [0.0; 3],
            hi: [0.0; 3],
        }
    }
}

impl Domain {
    pub fn any_periodic(&self) -> bool {
        self.periodic.iter().any(|&p| p)
    }
    pub fn length(&self, k: usize) -> f64 {
        self.hi[k] - self.lo[k]
    }
    /// `b - a` under the minimum-image convention.
    #[inline(always)]
    pub fn delta<D: Dim>(&self, a: D::V, b: D::V) -> D::V {
        let d = b - a;
        if !self.any_periodic() {
            return d;
        }
        let mut c = d.to3();
        for (k, ck) in c.iter_mut().enumerate().take(D::D) {
            if self.periodic[k] {
                let l = self.length(k);
                *ck -= l * (*ck / l).round();
            }
        }
        D::v_from(&c[..D::D])
    }
    /// Maps a position back into the box along periodic directions.
    pub fn wrap<D: Dim>(&self, x: D::V) -> D::V {
        if !self.any_periodic() {
            return x;
        }
        let mut c = x.to3();
        for (k, ck) in c.iter_mut().enumerate().take(D::D) {
            if self.periodic[k] {
                let l = self.length(k);
                *ck -= l * ((*ck - self.lo[k]) / l).floor();
            }
        }
        D::v_from(&c[..D::D])
    }
}

/// Reusable buffers of the cell list (no allocation once warmed up).
#[derive(Default, Clone, Debug)]
pub struct CellList {
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    items: Vec<u32>,
    /// The pair search's blocks of particles, searched in parallel (`build_pairs`).
    blocks: Vec<PairBlock>,
    /// The grid of the last build: its corner, cell sizes and counts per direction.
    lo: [f64; 3],
    size: [f64; 3],
    ncell: [usize; 3],
}

/// Particles per block of the parallel pair search: a few blocks per thread for a lab
/// specimen of some thousand particles.
const PAIR_BLOCK: usize = 1024;

/// One block's found pairs and its buffers (kept from build to build).
#[derive(Default, Clone, Debug)]
struct PairBlock {
    i: Vec<u32>,
    j: Vec<u32>,
    /// One particle's partners, sorted before they are listed.
    near: Vec<u32>,
    /// The cells around one particle's.
    cells: Vec<usize>,
}

impl CellList {
    /// Lists every pair `i < j` with `|x_j - x_i| < r_i + r_j + skin`, sorted by `(i, j)`,
    /// skipping pairs whose both members are in `skip_pair_of_both` (fixed particles).
    #[allow(clippy::too_many_arguments)]
    pub fn build_pairs<D: Dim>(
        &mut self,
        x: &[D::V],
        radius: &[f64],
        skip_both: &[bool],
        domain: &Domain,
        skin: f64,
        out_i: &mut Vec<u32>,
        out_j: &mut Vec<u32>,
    ) {
        out_i.clear();
        out_j.clear();
        let n = x.len();
        if n == 0 {
            // no cells either: what visits them (the tools) finds nothing, not the last
            // build's particles (a split run's rank may come to hold none)
            self.cell_start.clear();
            self.items.clear();
            return;
        }
        let rmax = radius.iter().cloned().fold(0.0, f64::max);
        self.bin::<D>(x, 2.0 * rmax + skin, domain);
        // the search, particle by particle, in blocks of particles searched in parallel and
        // joined in block order: the list of a serial scan, whatever the number of threads
        let n_blocks = n.div_ceil(PAIR_BLOCK);
        let mut blocks = std::mem::take(&mut self.blocks);
        blocks.resize_with(n_blocks, Default::default);
        let this = &*self;
        blocks.par_iter_mut().enumerate().for_each(|(b, blk)| {
            blk.i.clear();
            blk.j.clear();
            for i in b * PAIR_BLOCK..((b + 1) * PAIR_BLOCK).min(n) {
                this.partners_of::<D>(i, x, radius, skip_both, domain, skin, blk);
            }
        });
        for blk in &blocks {
            out_i.extend_from_slice(&blk.i);
            out_j.extend_from_slice(&blk.j);
        }
        self.blocks = blocks;
    }

    /// Sorts the particles into cells at least `cs` wide over their extent (the domain along
    /// periodic directions), so that particles closer than `cs` are in the same or adjacent
    /// cells: the grid of `build_pairs`, and of `visit_box` for a search near a point (the
    /// averaging's RVEs).
    pub fn bin<D: Dim>(&mut self, x: &[D::V], cs: f64, domain: &Domain) {
        let n = x.len();
        // Box of the cells: the domain along periodic directions, the particles' extent otherwise.
        let mut lo = [0.0; 3];
        let mut ncell = [1usize; 3];
        let mut csk = [cs; 3];
        for k in 0..D::D {
            let extent = if domain.periodic[k] {
                lo[k] = domain.lo[k];
                domain.length(k)
            } else {
                let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
                for p in x {
                    let c = p.to3()[k];
                    a = a.min(c);
                    b = b.max(c);
                }
                lo[k] = a;
                b - a
            };
            // cells at least `cs` wide, so that neighbours are in adjacent cells
            let nk = (extent / cs).floor();
            ncell[k] = if nk.is_finite() && nk >= 1.0 {
                nk.min(1e9) as usize
            } else {
                1
            };
            csk[k] = if ncell[k] > 1 {
                extent / ncell[k] as f64
            } else {
                cs.max(extent)
            };
        }
        // A scattered (e.g. exploded) system would need more cells than particles: coarsen.
        let limit = 64 * n + 4096;
        while ncell[0] * ncell[1] * ncell[2] > limit {
            let k = (0..D::D).max_by_key(|&k| ncell[k]).unwrap_or(0);
            let extent = csk[k] * ncell[k] as f64;
            ncell[k] = ncell[k].div_ceil(2);
            csk[k] = extent / ncell[k] as f64;
        }
        let total = ncell[0] * ncell[1] * ncell[2];
        (self.lo, self.size, self.ncell) = (lo, csk, ncell);
        let coord = |p: [f64; 3], k: usize| -> usize {
            let c = ((p[k] - lo[k]) / csk[k]).floor();
            if c < 0.0 {
                if domain.periodic[k] {
                    ncell[k] - 1
                } else {
                    0
                }
            } else {
                (c as usize).min(ncell[k] - 1)
            }
        };
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(total + 1, 0);
        for p in x {
            let q = domain.wrap::<D>(*p).to3();
            let c = coord(q, 0) + ncell[0] * (coord(q, 1) + ncell[1] * coord(q, 2));
            self.cell_of.push(c as u32);
            self.cell_start[c + 1] += 1;
        }
        for c in 0..total {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.items.clear();
        self.items.resize(n, 0);
        {
            let mut fill = self.cell_start.clone();
            for (i, &c) in self.cell_of.iter().enumerate() {
                self.items[fill[c as usize] as usize] = i as u32;
                fill[c as usize] += 1;
            }
        }
    }

    /// Appends the pairs `(i, j)`, `j > i`, of particle `i` to the block, in increasing `j`.
    #[allow(clippy::too_many_arguments)]
    fn partners_of<D: Dim>(
        &self,
        i: usize,
        x: &[D::V],
        radius: &[f64],
        skip_both: &[bool],
        domain: &Domain,
        skin: f64,
        blk: &mut PairBlock,
    ) {
        let ncell = self.ncell;
        let span = |k: usize| -> i64 {
            if k < D::D {
                1
            } else {
                0
            }
        };
        let c = self.cell_of[i] as usize;
        let ci = [
            c % ncell[0],
            (c / ncell[0]) % ncell[1],
            c / (ncell[0] * ncell[1]),
        ];
        let neigh = &mut blk.cells;
        neigh.clear();
        for dz in -span(2)..=span(2) {
            for dy in -span(1)..=span(1) {
                'dx: for dx in -span(0)..=span(0) {
                    let d = [dx, dy, dz];
                    let mut cc = [0usize; 3];
                    for k in 0..3 {
                        let v = ci[k] as i64 + d[k];
                        let nk = ncell[k] as i64;
                        cc[k] = if v < 0 || v >= nk {
                            if domain.periodic[k] {
                                v.rem_euclid(nk) as usize
                            } else {
                                continue 'dx;
                            }
                        } else {
                            v as usize
                        };
                    }
                    neigh.push(cc[0] + ncell[0] * (cc[1] + ncell[1] * cc[2]));
                }
            }
        }
        neigh.sort_unstable();
        neigh.dedup();
        blk.near.clear();
        let xi = x[i];
        let ri = radius[i];
        for &cn in neigh.iter() {
            let (a, b) = (
                self.cell_start[cn] as usize,
                self.cell_start[cn + 1] as usize,
            );
            for &j in &self.items[a..b] {
                let j = j as usize;
                if j <= i || (skip_both[i] && skip_both[j]) {
                    continue;
                }
                let cut = ri + radius[j] + skin;
                if domain.delta::<D>(xi, x[j]).norm2() < cut * cut {
                    blk.near.push(j as u32);
                }
            }
        }
        blk.near.sort_unstable();
        for &j in &blk.near {
            blk.i.push(i as u32);
            blk.j.push(j);
        }
    }
}

impl CellList {
    /// Calls `visit(k)` for every particle of the last build (`build_pairs`) whose cell
    /// overlaps the box `[lo, hi]` (components padded to three): the particles near a body
    /// without a scan of them all. Each particle once, in cell order; those outside the box
    /// but in its cells too (the caller tests them). Non-periodic directions only (a point
    /// beyond the grid belongs to its edge cell, as in the build).
    pub fn visit_box(&self, lo: [f64; 3], hi: [f64; 3], mut visit: impl FnMut(usize)) {
        if self.cell_start.len() < 2 {
            return;
        }
        let range = |k: usize| -> (usize, usize) {
            let c = |x: f64| {
                let q = ((x - self.lo[k]) / self.size[k]).floor();
                if q.is_nan() || q < 0.0 {
                    0
                } else {
                    (q.min(1e9) as usize).min(self.ncell[k] - 1)
                }
            };
            (c(lo[k]), c(hi[k]))
        };
        let ((a0, b0), (a1, b1), (a2, b2)) = (range(0), range(1), range(2));
        for cz in a2..=b2 {
            for cy in a1..=b1 {
                let row = self.ncell[0] * (cy + self.ncell[1] * cz);
                let (s, e) = (
                    self.cell_start[row + a0] as usize,
                    self.cell_start[row + b0 + 1] as usize,
                );
                for &k in &self.items[s..e] {
                    visit(k as usize);
                }
            }
        }
    }
}

/// The same pairs by an O(N^2) search: the reference for the cell list's tests.
pub fn brute_force_pairs<D: Dim>(
    x: &[D::V],
    radius: &[f64],
    domain: &Domain,
    skin: f64,
) -> Vec<(u32, u32)> {
    let mut out = vec![];
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let cut = radius[i] + radius[j] + skin;
            if domain.delta::<D>(x[i], x[j]).norm2() < cut * cut {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}
