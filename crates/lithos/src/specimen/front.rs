//! Constructive placement: an advancing front of touching particles, grown from the box's
//! centre (after Feng, Han and Owen's advancing front for discs and Löhner and Oñate's for
//! spheres, in one code path for 2D and 3D).
//!
//! The particles are placed one at a time, radii in draw order. Each new particle goes next
//! to a front particle drawn at random (Eden growth: a hash of its index and the seed), at
//! the position nearest to the centre among those where it touches `d` placed particles or
//! walls (two in 2D, three in 3D) and overlaps none. Every placed particle therefore touches
//! at least `d` others, with no overlap at all: the dynamic stage that follows starts from a
//! dense, connected packing instead of a random gas, and only has to close the front's last
//! gaps and carry the load. A front particle around which not even the smallest radius fits
//! leaves the front. (Growing always from the front particle nearest to the centre packs
//! denser but orderly around the start; docs/theory.md gives the measurement.)
//!
//! "Nearest to the centre" is measured in the box's own proportions (the largest of
//! |x_k - c_k| / half-width_k), which keeps the cluster compact and of the box's shape.
//! Neighbour queries use a uniform cell grid with cells 2 r_max wide: each placement costs
//! O(1), the packing O(N). The placement is sequential and its only randomness is the seeded
//! hash: the same radii and seed give the same bits.

use crate::math::splitmix64;
use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};

/// Relative tolerance of the touching and non-overlap tests.
const TOUCH_TOL: f64 = 1e-9;

/// A packing being built: particles, walls, and the grid that finds neighbours.
pub struct Front {
    d: usize,
    lo: [f64; 3],
    hi: [f64; 3],
    centre: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    cells: Vec<Vec<u32>>,
    pub x: Vec<[f64; 3]>,
    pub r: Vec<f64>,
    /// Particles that left the front: not even the smallest radius fits beside them (so no
    /// new particle can touch them).
    retired: Vec<bool>,
    r_min: f64,
    r_max: f64,
    /// Seed of the order in which front particles are grown from.
    seed: u64,
}

/// Buffers of one candidate search, reused from placement to placement.
#[derive(Default)]
struct Scratch {
    candidates: Vec<[f64; 3]>,
    /// Placed particles a candidate beside `a` could overlap, nearest to `a` first (so that
    /// the overlap test stops early).
    near: Vec<usize>,
    /// Those of them still on the front: the ones a new particle can touch.
    partners: Vec<usize>,
}

/// One touching constraint of a candidate position.
#[derive(Clone, Copy)]
enum Touch {
    /// |x - c| = radius
    Sphere([f64; 3], f64),
    /// x_axis = value
    Plane(usize, f64),
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn axpy(a: [f64; 3], s: f64, b: [f64; 3]) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// The (at most two) points that satisfy `d` touching constraints in `d` dimensions. The
/// planes fix their coordinates; the spheres, cut by them, leave m = d - planes spheres in
/// the m free coordinates: m = 1 two ends of a segment, m = 2 two circles' crossings, m = 3
/// three spheres' crossings (trilateration).
fn touching_points(d: usize, touches: &[Touch], out: &mut Vec<[f64; 3]>) {
    let mut p = [0.0; 3];
    let mut fixed = [false; 3];
    for t in touches {
        if let Touch::Plane(k, v) = *t {
            p[k] = v;
            fixed[k] = true;
        }
    }
    let mut free_axes = [0usize; 3];
    let mut n_free = 0;
    for k in (0..d).filter(|&k| !fixed[k]) {
        free_axes[n_free] = k;
        n_free += 1;
    }
    let free = &free_axes[..n_free];
    // the spheres in the free coordinates: centre and squared radius after the cut
    let mut spheres: [([f64; 3], f64); 3] = [([0.0; 3], 0.0); 3];
    let mut m = 0;
    for t in touches {
        if let Touch::Sphere(c, rho) = *t {
            let mut rho2 = rho * rho;
            for k in 0..d {
                if fixed[k] {
                    rho2 -= (p[k] - c[k]).powi(2);
                }
            }
            if rho2 < 0.0 || m == 3 {
                return;
            }
            let mut cf = [0.0; 3];
            for (i, &k) in free.iter().enumerate() {
                cf[i] = c[k];
            }
            spheres[m] = (cf, rho2);
            m += 1;
        }
    }
    if m != free.len() || m == 0 {
        return;
    }
    let mut emit = |q: [f64; 3]| {
        let mut x = p;
        for (i, &k) in free.iter().enumerate() {
            x[k] = q[i];
        }
        out.push(x);
    };
    let (c1, r1) = spheres[0];
    match m {
        1 => {
            let s = r1.sqrt();
            emit([c1[0] - s, 0.0, 0.0]);
            emit([c1[0] + s, 0.0, 0.0]);
        }
        2 => {
            let (c2, r2) = spheres[1];
            let e = sub(c2, c1);
            let l2 = dot(e, e);
            if l2 <= 0.0 {
                return;
            }
            let l = l2.sqrt();
            let t = (r1 - r2 + l2) / (2.0 * l);
            let h2 = r1 - t * t;
            if h2 < 0.0 {
                return;
            }
            let h = h2.sqrt();
            let ex = [e[0] / l, e[1] / l, 0.0];
            let ey = [-ex[1], ex[0], 0.0];
            let base = axpy(c1, t, ex);
            emit(axpy(base, h, ey));
            emit(axpy(base, -h, ey));
        }
        _ => {
            let (c2, r2) = spheres[1];
            let (c3, r3) = spheres[2];
            let e21 = sub(c2, c1);
            let l = dot(e21, e21).sqrt();
            if l <= 0.0 {
                return;
            }
            let ex = [e21[0] / l, e21[1] / l, e21[2] / l];
            let e31 = sub(c3, c1);
            let i = dot(ex, e31);
            let ey0 = axpy(e31, -i, ex);
            let j = dot(ey0, ey0).sqrt();
            if j <= 1e-12 * l {
                return; // the three centres on a line
            }
            let ey = [ey0[0] / j, ey0[1] / j, ey0[2] / j];
            let ez = [
                ex[1] * ey[2] - ex[2] * ey[1],
                ex[2] * ey[0] - ex[0] * ey[2],
                ex[0] * ey[1] - ex[1] * ey[0],
            ];
            let x = (r1 - r2 + l * l) / (2.0 * l);
            let y = (r1 - r3 + i * i + j * j) / (2.0 * j) - i / j * x;
            let z2 = r1 - x * x - y * y;
            if z2 < 0.0 {
                return;
            }
            let z = z2.sqrt();
            let base = axpy(axpy(c1, x, ex), y, ey);
            emit(axpy(base, z, ez));
            emit(axpy(base, -z, ez));
        }
    }
}

impl Front {
    /// An empty box [lo, hi] for particles with radii in [r_min, r_max].
    pub fn new(d: usize, lo: &[f64], hi: &[f64], r_min: f64, r_max: f64, seed: u64) -> Self {
        let cell = 2.0 * r_max;
        let mut l = [0.0; 3];
        let mut h = [0.0; 3];
        let mut centre = [0.0; 3];
        let mut dims = [1; 3];
        for k in 0..d {
            l[k] = lo[k];
            h[k] = hi[k];
            centre[k] = 0.5 * (lo[k] + hi[k]);
            dims[k] = (((hi[k] - lo[k]) / cell).ceil() as usize).max(1);
        }
        Front {
            d,
            lo: l,
            hi: h,
            centre,
            cell,
            dims,
            cells: vec![Vec::new(); dims[0] * dims[1] * dims[2]],
            x: Vec::new(),
            r: Vec::new(),
            retired: Vec::new(),
            r_min,
            r_max,
            seed,
        }
    }

    fn cell_coord(&self, x: f64, k: usize) -> usize {
        (((x - self.lo[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1)
    }

    /// Calls `f` for every placed particle whose cell meets the cube of half-width `reach`
    /// around `p`.
    fn for_near(&self, p: [f64; 3], reach: f64, mut f: impl FnMut(usize)) {
        let mut a = [0; 3];
        let mut b = [0; 3];
        for k in 0..self.d {
            a[k] = self.cell_coord(p[k] - reach, k);
            b[k] = self.cell_coord(p[k] + reach, k);
        }
        for i in a[0]..=b[0] {
            for j in a[1]..=b[1] {
                for l in a[2]..=b[2] {
                    let c = (l * self.dims[1] + j) * self.dims[0] + i;
                    for &q in &self.cells[c] {
                        f(q as usize);
                    }
                }
            }
        }
    }

    fn inside(&self, p: [f64; 3], r: f64) -> bool {
        (0..self.d).all(|k| {
            p[k] >= self.lo[k] + r * (1.0 - TOUCH_TOL) && p[k] <= self.hi[k] - r * (1.0 - TOUCH_TOL)
        })
    }

    /// Distance from the centre in the box's proportions (the front's order).
    fn priority(&self, p: [f64; 3]) -> f64 {
        (0..self.d)
            .map(|k| (p[k] - self.centre[k]).abs() / (0.5 * (self.hi[k] - self.lo[k])))
            .fold(0.0, f64::max)
    }

    fn insert(&mut self, p: [f64; 3], r: f64) -> usize {
        let id = self.x.len();
        let mut c = [0; 3];
        for (k, ck) in c.iter_mut().enumerate().take(self.d) {
            *ck = self.cell_coord(p[k], k);
        }
        let cell = (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0];
        self.cells[cell].push(id as u32);
        self.x.push(p);
        self.r.push(r);
        self.retired.push(false);
        id
    }

    /// The best free position for radius r touching front particle `a`, if any.
    fn best_next_to(&self, a: usize, r: f64, s: &mut Scratch) -> Option<[f64; 3]> {
        let d = self.d;
        let Scratch {
            candidates,
            near,
            partners,
        } = s;
        let (xa, ra) = (self.x[a], self.r[a]);
        let sphere = |q: usize| Touch::Sphere(self.x[q], self.r[q] + r);
        near.clear();
        self.for_near(xa, ra + 2.0 * r + self.r_max, |q| {
            let e = sub(self.x[q], xa);
            if q != a && dot(e, e) <= (ra + self.r[q] + 2.0 * r).powi(2) {
                near.push(q);
            }
        });
        near.sort_by(|&p, &q| {
            let (ep, eq) = (sub(self.x[p], xa), sub(self.x[q], xa));
            dot(ep, ep).total_cmp(&dot(eq, eq)).then(p.cmp(&q))
        });
        partners.clear();
        partners.extend(near.iter().filter(|&&q| !self.retired[q]));
        // the walls within reach (at most two per axis)
        let mut wall = [Touch::Plane(0, 0.0); 6];
        let mut n_walls = 0;
        for (k, &xk) in xa.iter().enumerate().take(d) {
            for v in [self.lo[k] + r, self.hi[k] - r] {
                if (xk - v).abs() <= ra + r {
                    wall[n_walls] = Touch::Plane(k, v);
                    n_walls += 1;
                }
            }
        }
        let planes = &wall[..n_walls];
        candidates.clear();
        let ta = sphere(a);
        if self.x.len() < d {
            // the first few: touching all placed, in the plane through the first one's centre
            let mut t: Vec<Touch> = (0..self.x.len()).map(sphere).collect();
            for k in self.x.len()..d {
                t.push(Touch::Plane(k, self.x[0][k]));
            }
            touching_points(d, &t, candidates);
        } else if d == 2 {
            for &b in partners.iter() {
                touching_points(2, &[ta, sphere(b)], candidates);
            }
            for &pl in planes {
                touching_points(2, &[ta, pl], candidates);
            }
        } else {
            for (i, &b) in partners.iter().enumerate() {
                for &c in &partners[i + 1..] {
                    let e = sub(self.x[b], self.x[c]);
                    if dot(e, e) <= (self.r[b] + self.r[c] + 2.0 * r).powi(2) {
                        touching_points(3, &[ta, sphere(b), sphere(c)], candidates);
                    }
                }
                for &pl in planes {
                    touching_points(3, &[ta, sphere(b), pl], candidates);
                }
            }
            for (i, &p1) in planes.iter().enumerate() {
                for &p2 in &planes[i + 1..] {
                    if let (Touch::Plane(k1, _), Touch::Plane(k2, _)) = (p1, p2) {
                        if k1 != k2 {
                            touching_points(3, &[ta, p1, p2], candidates);
                        }
                    }
                }
            }
        }
        // the free candidate nearest to the centre (the first of equals): only a candidate
        // nearer than the best so far is tested. A particle that overlaps a candidate
        // touching a lies within r_a + 2 r + r_q of a: it is in `near`.
        let overlaps = |p: [f64; 3]| {
            near.iter().any(|&q| {
                let s = r + self.r[q];
                let e = sub(p, self.x[q]);
                dot(e, e) < (s * (1.0 - TOUCH_TOL)).powi(2)
            })
        };
        let mut best: Option<(f64, [f64; 3])> = None;
        for &p in candidates.iter() {
            if !self.inside(p, r) {
                continue;
            }
            let key = self.priority(p);
            if best.is_some_and(|(b, _)| key >= b) {
                continue;
            }
            if !overlaps(p) {
                best = Some((key, p));
            }
        }
        best.map(|(_, p)| p)
    }

    /// Where the next particle goes beside front particle `a`: the site and radius, and the
    /// radius's index in the queue. The next radius if it fits; else, if a smaller one does,
    /// the largest radius that fits is found by bisection and the next queued radius not above
    /// it (within `LOOK_AHEAD`) is taken; else none (a leaves the front).
    fn site_beside(
        &self,
        a: usize,
        queue: &VecDeque<f64>,
        s: &mut Scratch,
    ) -> Option<([f64; 3], f64, usize)> {
        /// How far down the queue a radius for a tight site is looked for.
        const LOOK_AHEAD: usize = 256;
        let r = queue[0];
        if let Some(p) = self.best_next_to(a, r, s) {
            return Some((p, r, 0));
        }
        if r <= self.r_min || self.best_next_to(a, self.r_min, s).is_none() {
            return None;
        }
        let (mut fits, mut fails) = (self.r_min, r);
        while fails - fits > 0.02 * (self.r_max - self.r_min) {
            let mid = 0.5 * (fits + fails);
            if self.best_next_to(a, mid, s).is_some() {
                fits = mid;
            } else {
                fails = mid;
            }
        }
        let j = queue.iter().take(LOOK_AHEAD).position(|&q| q <= fits)?;
        self.best_next_to(a, queue[j], s).map(|p| (p, queue[j], j))
    }

    /// Places the radii in order; returns how many were placed (all, unless the box filled
    /// up first). Where the next radius does not fit beside the front particle drawn, a
    /// smaller one of the queue may ([`Front::site_beside`]): the gaps of the front fill with
    /// the small particles of the same draw, and the large ones wait for an open site.
    pub fn place(&mut self, radii: &[f64]) -> usize {
        // the front grows from a particle drawn at random (a hash of its index and the seed)
        let key = |f: &Front, q: usize| Reverse((splitmix64(f.seed ^ q as u64), q));
        let mut heap = BinaryHeap::new();
        let mut scratch = Scratch::default();
        let mut queue: VecDeque<f64> = radii.iter().copied().collect();
        if let Some(r) = queue.pop_front() {
            let mut p = self.centre;
            for (k, pk) in p.iter_mut().enumerate().take(self.d) {
                *pk = pk.clamp(self.lo[k] + r, self.hi[k] - r);
            }
            let id = self.insert(p, r);
            heap.push(key(self, id));
        }
        while !queue.is_empty() {
            let Some(Reverse((_, a))) = heap.pop() else {
                break; // the box is full
            };
            match self.site_beside(a, &queue, &mut scratch) {
                Some((p, radius, j)) => {
                    queue.remove(j);
                    let id = self.insert(p, radius);
                    heap.push(key(self, a));
                    heap.push(key(self, id));
                }
                // nothing from the queue fits beside a: it leaves the front
                None => self.retired[a] = true,
            }
        }
        self.x.len()
    }

    /// Stretches the packing about the centre, axis by axis, until it touches the walls
    /// (the front stops where the radii run out, short of them).
    pub fn stretch_to_walls(&mut self) {
        for k in 0..self.d {
            let half = 0.5 * (self.hi[k] - self.lo[k]);
            let mut lambda = f64::INFINITY;
            for (x, r) in self.x.iter().zip(&self.r) {
                let e = (x[k] - self.centre[k]).abs();
                if e > 0.0 {
                    lambda = lambda.min((half - r) / e);
                }
            }
            if lambda.is_finite() && lambda > 1.0 {
                for x in self.x.iter_mut() {
                    x[k] = self.centre[k] + lambda * (x[k] - self.centre[k]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every particle touches at least d others or walls, none overlaps, all inside: checked
    /// pair by pair (O(N^2), an independent computation of what the grid promises).
    fn check(d: usize, lo: &[f64], hi: &[f64], f: &Front) {
        let n = f.x.len();
        let mut touching = vec![0usize; n];
        for i in 0..n {
            for k in 0..d {
                assert!(f.x[i][k] >= lo[k] + f.r[i] * (1.0 - 1e-8));
                assert!(f.x[i][k] <= hi[k] - f.r[i] * (1.0 - 1e-8));
                if (f.x[i][k] - lo[k] - f.r[i]).abs() < 1e-8 * f.r[i]
                    || (hi[k] - f.x[i][k] - f.r[i]).abs() < 1e-8 * f.r[i]
                {
                    touching[i] += 1;
                }
            }
            for j in i + 1..n {
                let e = sub(f.x[i], f.x[j]);
                let dist = dot(e, e).sqrt();
                let s = f.r[i] + f.r[j];
                assert!(
                    dist >= s * (1.0 - 1e-8),
                    "{i} and {j} overlap: {dist} < {s}"
                );
                if dist <= s * (1.0 + 1e-8) {
                    touching[i] += 1;
                    touching[j] += 1;
                }
            }
        }
        // the particles placed after the first d touch d (those before: all placed ones)
        let few = touching.iter().skip(d).filter(|&&t| t < d).count();
        assert_eq!(few, 0, "{few} particles touch fewer than {d}");
    }

    fn radii(n: usize, seed: u64) -> Vec<f64> {
        // a portable sequence in [0.4, 0.6] (a linear congruential generator)
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                0.4 + 0.2 * ((s >> 11) as f64 / (1u64 << 53) as f64)
            })
            .collect()
    }

    /// Solid fraction of the window [a, b]^d, by counting grid points inside a particle.
    fn solid_fraction(f: &Front, d: usize, a: f64, b: f64, n: usize) -> f64 {
        let h = (b - a) / n as f64;
        let (mut inside, mut total) = (0usize, 0usize);
        let nz = if d == 3 { n } else { 1 };
        for i in 0..n {
            for j in 0..n {
                for k in 0..nz {
                    let p = [
                        a + (i as f64 + 0.5) * h,
                        a + (j as f64 + 0.5) * h,
                        if d == 3 {
                            a + (k as f64 + 0.5) * h
                        } else {
                            0.0
                        },
                    ];
                    total += 1;
                    if f.x.iter().zip(&f.r).any(|(x, r)| {
                        let e = sub(p, *x);
                        dot(e, e) < r * r
                    }) {
                        inside += 1;
                    }
                }
            }
        }
        inside as f64 / total as f64
    }

    /// Fills the cube [0, side]^d with radii in 0.4-0.6; checks it; returns the number placed
    /// and the solid fraction of the window [a, b]^d.
    fn filled(d: usize, side: f64, seed: u64, window: (f64, f64), grid: usize) -> (usize, f64) {
        let (lo, hi) = ([0.0; 3], [side; 3]);
        let mut f = Front::new(d, &lo[..d], &hi[..d], 0.4, 0.6, seed);
        let n = f.place(&radii(2000, seed));
        assert!(n > 300 && n < 2000, "{n} placed");
        check(d, &lo[..d], &hi[..d], &f);
        let phi = solid_fraction(&f, d, window.0, window.1, grid);
        println!("{d}D: {n} placed, interior solid fraction {phi}");
        (n, phi)
    }

    /// A box filled by the front: no overlap, every disc touching two, and the interior solid
    /// fraction of a random touching packing (0.798 measured; jammed frictionless discs reach
    /// about 0.84).
    #[test]
    fn discs_touch_two_and_overlap_none() {
        let (_, phi) = filled(2, 24.0, 1, (4.0, 20.0), 200);
        assert!(phi > 0.78 && phi < 0.82, "interior solid fraction {phi}");
    }

    /// The same in 3D: touching three, an interior solid fraction of 0.63 measured (Bennett's
    /// sequential packing of equal spheres: 0.61; here the small radii fill the tight sites).
    #[test]
    fn spheres_touch_three_and_overlap_none() {
        let (_, phi) = filled(3, 8.0, 2, (2.0, 6.0), 40);
        assert!(phi > 0.6 && phi < 0.66, "interior solid fraction {phi}");
    }

    /// Radii not in the queue's order where a tight site takes a smaller one: the set of
    /// placed radii is still the drawn one while the box has room.
    #[test]
    fn a_roomy_box_takes_every_radius() {
        let (lo, hi) = ([0.0, 0.0], [30.0, 30.0]);
        let mut f = Front::new(2, &lo, &hi, 0.4, 0.6, 4);
        let want = radii(800, 4);
        assert_eq!(f.place(&want), 800);
        let mut a = want.clone();
        let mut b = f.r.clone();
        a.sort_by(f64::total_cmp);
        b.sort_by(f64::total_cmp);
        assert_eq!(a, b);
        check(2, &lo, &hi, &f);
    }
}
