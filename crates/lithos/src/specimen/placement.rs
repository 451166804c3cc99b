//! Placing particles in a box: regular lattices and random sequential placement, the starts
//! of `[[particles]]` sources and of tests that need a packing without a generator run.

use rand::{RngExt, SeedableRng};

/// Centres of a regular lattice of particles of radius r inside the box [lo, hi].
pub fn lattice_points(
    lo: &[f64],
    hi: &[f64],
    r: f64,
    kind: &str,
    d: usize,
) -> Option<Vec<[f64; 3]>> {
    let mut out = vec![];
    let inside = |p: &[f64; 3]| {
        (0..d).all(|k| p[k] >= lo[k] + r - 1e-12 * r && p[k] <= hi[k] - r + 1e-12 * r)
    };
    match (d, kind) {
        (2, "hexagonal") => {
            let dy = r * 3f64.sqrt();
            let mut row = 0;
            loop {
                let y = lo[1] + r + row as f64 * dy;
                if y > hi[1] - r + 1e-12 * r {
                    break;
                }
                let mut x = lo[0] + r + if row % 2 == 1 { r } else { 0.0 };
                while x <= hi[0] - r + 1e-12 * r {
                    out.push([x, y, 0.0]);
                    x += 2.0 * r;
                }
                row += 1;
            }
        }
        (2, "square") | (3, "cubic") => {
            let n: Vec<usize> = (0..d)
                .map(|k| (((hi[k] - lo[k]) / (2.0 * r)) + 1e-9).floor() as usize)
                .collect();
            let nz = if d == 3 { n[2] } else { 1 };
            for c in 0..nz {
                for b in 0..n[1] {
                    for a in 0..n[0] {
                        let z = if d == 3 {
                            lo[2] + r + 2.0 * r * c as f64
                        } else {
                            0.0
                        };
                        out.push([
                            lo[0] + r + 2.0 * r * a as f64,
                            lo[1] + r + 2.0 * r * b as f64,
                            z,
                        ]);
                    }
                }
            }
        }
        (3, "fcc") => {
            let a = 2.0 * 2f64.sqrt() * r;
            let basis = [
                [0.0, 0.0, 0.0],
                [0.5, 0.5, 0.0],
                [0.5, 0.0, 0.5],
                [0.0, 0.5, 0.5],
            ];
            let n: Vec<usize> = (0..3)
                .map(|k| ((hi[k] - lo[k]) / a).ceil() as usize + 1)
                .collect();
            for c in 0..n[2] {
                for b in 0..n[1] {
                    for aa in 0..n[0] {
                        for bs in &basis {
                            let p = [
                                lo[0] + r + a * (aa as f64 + bs[0]),
                                lo[1] + r + a * (b as f64 + bs[1]),
                                lo[2] + r + a * (c as f64 + bs[2]),
                            ];
                            if inside(&p) {
                                out.push(p);
                            }
                        }
                    }
                }
            }
        }
        _ => return None,
    }
    Some(out)
}

/// Random sequential placement of `count` non-overlapping particles, radii uniform in
/// [rmin, rmax], wholly inside the box. Deterministic for a seed; a cell grid keeps each
/// overlap test local. Err(placed) when it cannot place them all.
pub fn random_placement(
    lo: &[f64],
    hi: &[f64],
    rmin: f64,
    rmax: f64,
    count: usize,
    d: usize,
    seed: u64,
) -> Result<Vec<([f64; 3], f64)>, usize> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let cs = 2.0 * rmax;
    let n: Vec<usize> = (0..3)
        .map(|k| {
            if k < d {
                (((hi[k] - lo[k]) / cs).ceil() as usize).max(1)
            } else {
                1
            }
        })
        .collect();
    let mut cells: Vec<Vec<usize>> = vec![vec![]; n[0] * n[1] * n[2]];
    let cell = |p: &[f64; 3]| -> [usize; 3] {
        let mut c = [0; 3];
        for k in 0..d {
            c[k] = (((p[k] - lo[k]) / cs).floor().max(0.0) as usize).min(n[k] - 1);
        }
        c
    };
    let mut out: Vec<([f64; 3], f64)> = Vec::with_capacity(count);
    let mut attempts = 0usize;
    let max_attempts = 1000 * count.max(1);
    while out.len() < count {
        attempts += 1;
        if attempts > max_attempts {
            return Err(out.len());
        }
        let r = if rmax > rmin {
            rng.random_range(rmin..rmax)
        } else {
            rmin
        };
        let mut p = [0.0; 3];
        for k in 0..d {
            if hi[k] - lo[k] < 2.0 * r {
                return Err(out.len());
            }
            p[k] = rng.random_range(lo[k] + r..hi[k] - r);
        }
        let c = cell(&p);
        let mut ok = true;
        let span = |k: usize| if k < d { 1i64 } else { 0 };
        'search: for dz in -span(2)..=span(2) {
            for dy in -span(1)..=span(1) {
                for dx in -span(0)..=span(0) {
                    let q = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                    if (0..3).any(|k| q[k] < 0 || q[k] >= n[k] as i64) {
                        continue;
                    }
                    let idx = q[0] as usize + n[0] * (q[1] as usize + n[1] * q[2] as usize);
                    for &o in &cells[idx] {
                        let (x, ro) = out[o];
                        let dist2: f64 = (0..d).map(|k| (x[k] - p[k]).powi(2)).sum();
                        if dist2 < (r + ro) * (r + ro) {
                            ok = false;
                            break 'search;
                        }
                    }
                }
            }
        }
        if ok {
            cells[c[0] + n[0] * (c[1] + n[1] * c[2])].push(out.len());
            out.push((p, r));
        }
    }
    Ok(out)
}
