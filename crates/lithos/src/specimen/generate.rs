//! Dense random packings by radius expansion (the constructive method of PFC-type codes).
//!
//! Particles are drawn from a size distribution until their volume fills the box to the
//! target solid fraction, placed at random with their radii shrunk, then grown back in stages
//! while frictionless, damped dynamics push them apart inside frictionless walls. The masses
//! are those of the final sizes throughout, so the time step stays valid. If the grown packing
//! keeps a mean overlap above the limit, all radii are shrunk a little and the packing relaxed
//! again, until the overlap is small: the porosity then ends above the target, and the report
//! says so. Deterministic for a seed; every stage costs O(N) per step.

use super::metrics::{coordination, fabric_anisotropy, mean_relative_overlap, porosity};
use crate::dem::contact::ContactLaw;
use crate::dem::walls::Wall;
use crate::math::{Dim, Vector};
use crate::world::{Damping, TimeStepChoice, World};
use rand::{RngExt, SeedableRng};

/// Radius distributions.
#[derive(Clone, Debug, PartialEq)]
pub enum SizeDistribution {
    /// Radii uniform in [min, max].
    Uniform { min: f64, max: f64 },
    /// Number density proportional to r^exponent on [min, max] (e.g. -3.5: skewed to small).
    PowerLaw { min: f64, max: f64, exponent: f64 },
    /// log r uniform on [log min, log max].
    LogUniform { min: f64, max: f64 },
}

impl SizeDistribution {
    pub fn range(&self) -> (f64, f64) {
        match *self {
            SizeDistribution::Uniform { min, max }
            | SizeDistribution::PowerLaw { min, max, .. }
            | SizeDistribution::LogUniform { min, max } => (min, max),
        }
    }

    /// Inverse-CDF sample from a uniform `u` in [0, 1).
    pub fn sample(&self, u: f64) -> f64 {
        match *self {
            SizeDistribution::Uniform { min, max } => min + u * (max - min),
            SizeDistribution::LogUniform { min, max } => {
                (min.ln() + u * (max.ln() - min.ln())).exp()
            }
            SizeDistribution::PowerLaw { min, max, exponent } => {
                let a = exponent + 1.0;
                if a.abs() < 1e-12 {
                    (min.ln() + u * (max.ln() - min.ln())).exp()
                } else {
                    (min.powf(a) + u * (max.powf(a) - min.powf(a))).powf(1.0 / a)
                }
            }
        }
    }
}

/// What to generate.
#[derive(Clone, Debug)]
pub struct SpecimenSpec {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub sizes: SizeDistribution,
    pub target_porosity: f64,
    pub density: f64,
    pub seed: u64,
    /// Largest acceptable mean overlap, relative to the mean diameter.
    pub max_mean_overlap: f64,
    /// 2D discs with sphere mass and inertia.
    pub sphere_2d: bool,
}

/// What was generated.
#[derive(Clone, Debug)]
pub struct SpecimenReport {
    pub particles: usize,
    pub porosity: f64,
    /// Over the interior window, 2 r_max from the walls.
    pub porosity_interior: f64,
    pub mean_overlap: f64,
    pub fabric_anisotropy: f64,
    pub z_geometric: f64,
    pub z_mechanical: f64,
    pub rattlers: usize,
    pub target_reached: bool,
    pub message: String,
    pub steps: u64,
}

/// Generates the packing; the returned world holds the particles (walls removed) at rest.
pub fn generate<D: Dim>(spec: &SpecimenSpec) -> Result<(World<D>, SpecimenReport), String> {
    let d = D::D;
    let (rmin, rmax) = spec.sizes.range();
    if !(rmin > 0.0 && rmax >= rmin) {
        return Err(format!("radius range [{rmin}, {rmax}] is not valid"));
    }
    if !(spec.target_porosity > 0.0 && spec.target_porosity < 1.0) {
        return Err(format!(
            "target porosity {} is not in (0, 1)",
            spec.target_porosity
        ));
    }
    let box_vol: f64 = (0..d).map(|k| spec.hi[k] - spec.lo[k]).product();
    if (0..d).any(|k| spec.hi[k] - spec.lo[k] < 4.0 * rmax) {
        return Err("the box must be at least 4 r_max wide in every direction".into());
    }
    let mut rng = rand_pcg::Pcg64::seed_from_u64(spec.seed);
    // radii until the solid volume is reached
    let want = (1.0 - spec.target_porosity) * box_vol;
    let mut radii = vec![];
    let mut vol = 0.0;
    while vol < want {
        let r = spec.sizes.sample(rng.random_range(0.0..1.0));
        vol += D::particle_volume(r);
        radii.push(r);
        if radii.len() > 10_000_000 {
            return Err("more than 1e7 particles: enlarge the radii or shrink the box".into());
        }
    }
    // contact law for compaction: stiff enough for small overlaps, frictionless
    let kn = 1e8 * rmax.max(1e-12).powi(d as i32 - 2);
    let law = ContactLaw {
        kn,
        kt: 0.0,
        friction: 0.0,
    };
    let mut w = World::<D>::new(law);
    // large radii first, so that the last placed are the small ones
    radii.sort_by(|a, b| b.total_cmp(a));
    for &r in &radii {
        let mut p = [0.0; 3];
        for (k, pk) in p.iter_mut().enumerate().take(d) {
            *pk = rng.random_range(spec.lo[k] + r..spec.hi[k] - r);
        }
        w.particles
            .push(D::v_from(&p[..d]), r, spec.density, spec.sphere_2d);
    }
    for k in 0..d {
        let mut e = [0.0; 3];
        e[k] = 1.0;
        let n = D::v_from(&e[..d]);
        let mut lo = [0.0; 3];
        lo[k] = spec.lo[k];
        let mut hi = [0.0; 3];
        hi[k] = spec.hi[k];
        w.walls.push(Wall::new("min", D::v_from(&lo[..d]), n, law));
        w.walls
            .push(Wall::new("max", D::v_from(&hi[..d]), n * -1.0, law));
    }
    w.damping = Damping {
        alpha_t: 0.7,
        alpha_r: 0.7,
    };
    w.skin = 0.2 * rmin;
    let finals = radii.clone();
    let set_scale = |w: &mut World<D>, s: f64| {
        for (r, f) in w.particles.radius.iter_mut().zip(&finals) {
            *r = s * f;
        }
    };
    // the final radii are in the order of the particles as pushed; `initialize` renumbers,
    // so scale through the global ids
    let mut scale = 0.6;
    set_scale(&mut w, scale);
    // The network changes at every growth stage; a step of 0.3 sqrt(m_min/k_n) stays well
    // below the critical step of any packing of discs or spheres with fewer than ~20
    // contacts each (the divergence check stays on).
    let m_min = w
        .particles
        .mass
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    w.force_time_step = true;
    w.initialize(TimeStepChoice::Fixed(0.3 * (m_min / kn).sqrt()))
        .map_err(|e| e.to_string())?;
    let resize = |w: &mut World<D>, s: f64| {
        for k in 0..w.particles.len() {
            w.particles.radius[k] = s * finals[w.particles.gid[k] as usize];
        }
        w.rebuild_neighbours();
    };
    let stages = 20;
    let steps_per_stage = 300;
    for stage in 1..=stages {
        scale = 0.6 + 0.4 * stage as f64 / stages as f64;
        resize(&mut w, scale);
        for _ in 0..steps_per_stage {
            w.step().map_err(|e| e.to_string())?;
        }
    }
    let relax = |w: &mut World<D>| -> Result<(), String> {
        for _ in 0..3000 {
            w.step().map_err(|e| e.to_string())?;
        }
        Ok(())
    };
    relax(&mut w)?;
    let mut target_reached = true;
    let mut shrink_rounds = 0;
    while mean_relative_overlap(&w) > spec.max_mean_overlap && shrink_rounds < 40 {
        target_reached = false;
        scale *= 1.0 - 0.5 * mean_relative_overlap(&w);
        resize(&mut w, scale);
        relax(&mut w)?;
        shrink_rounds += 1;
    }
    // stop the particles and take the walls away
    for v in w.particles.v.iter_mut() {
        *v = D::V::zero();
    }
    for om in w.particles.w.iter_mut() {
        *om = D::A::zero();
    }
    let interior_lo: Vec<f64> = (0..d).map(|k| spec.lo[k] + 2.0 * rmax).collect();
    let interior_hi: Vec<f64> = (0..d).map(|k| spec.hi[k] - 2.0 * rmax).collect();
    let z = coordination(&w);
    let n_box = porosity(&w, &spec.lo, &spec.hi);
    let report = SpecimenReport {
        particles: w.particles.len(),
        porosity: n_box,
        porosity_interior: porosity(&w, &interior_lo, &interior_hi),
        mean_overlap: mean_relative_overlap(&w),
        fabric_anisotropy: fabric_anisotropy(&w),
        z_geometric: z.geometric,
        z_mechanical: z.mechanical,
        rattlers: z.rattlers,
        target_reached,
        message: if target_reached {
            String::new()
        } else {
            format!(
                "porosity {:.4} could not be reached with a mean overlap below {:.1e} of the mean diameter: the packing jammed; reached {n_box:.4}",
                spec.target_porosity, spec.max_mean_overlap
            )
        },
        steps: w.steps,
    };
    w.walls.clear();
    Ok((w, report))
}

/// Writes the packing as `x y z r` lines (the `kind = "file"` particle source).
pub fn write_xyzr<D: Dim>(w: &World<D>, path: &std::path::Path) -> std::io::Result<()> {
    let mut s = String::from("# lithos specimen: x y z r (m)\n");
    let mut order: Vec<usize> = (0..w.particles.len()).collect();
    order.sort_by_key(|&k| w.particles.gid[k]);
    for k in order {
        let x = w.particles.x[k].to3();
        s.push_str(&format!(
            "{:.12e} {:.12e} {:.12e} {:.12e}\n",
            x[0], x[1], x[2], w.particles.radius[k]
        ));
    }
    crate::io::atomic_write(path, s.as_bytes())
}
