//! The `[[particles]]` sources, the `[[prescribed]]` regions and the memory check before
//! anything is built.

use super::specimen::specimen_spec;
use crate::dem::particles::Motion;
use crate::io::case::{
    or, CaseError, CaseFile, Components, LatticeName, MotionName, ParticleSource, Positive,
    SourceKind,
};
use crate::math::{Dim, Vector};
use crate::specimen::placement::{lattice_points, random_placement};
use crate::world::World;

/// A source's or region's motion (a roller is a free particle with held components: the
/// caller's).
pub(super) fn parse_motion(cf: &CaseFile, key: &str, m: MotionName) -> Result<Motion, CaseError> {
    match m {
        MotionName::Free => Ok(Motion::Free),
        MotionName::Fixed => Ok(Motion::Fixed),
        MotionName::Prescribed => Ok(Motion::Prescribed),
        MotionName::Roller => Err(cf.err(
            key,
            "is \"roller\", a motion of [[prescribed]] regions; a source's particles are \
             \"free\", \"fixed\" or \"prescribed\"",
        )),
    }
}

pub(super) fn set_motion<D: Dim>(
    w: &mut World<D>,
    p: usize,
    motion: Motion,
    v: Option<D::V>,
    om: Option<D::A>,
    ramp: f64,
) {
    let ps = &mut w.particles;
    ps.motion[p] = motion;
    if motion == Motion::Prescribed {
        ps.presc_v[p] = v.unwrap_or_default();
        ps.presc_w[p] = om.unwrap_or_default();
        ps.presc_ramp[p] = ramp;
    }
}

/// Bytes a particle costs with its share of the pair list, bonds and outputs (measured about
/// 1 kB in 3D, docs/PERFORMANCE.md), with a margin.
const BYTES_PER_PARTICLE: f64 = 2048.0;

/// How many particles a source would make, estimated from its keys before anything is built
/// (none for a file: its size bounds it). The lattice count is the box's volume over the
/// lattice's volume per particle; a random source's is its count.
pub(super) fn estimated_count(src: &ParticleSource, d: usize) -> Option<f64> {
    match src.kind {
        SourceKind::List => src.positions.as_ref().map(|p| p.len() as f64),
        SourceKind::Random => src.count.map(|c| c as f64),
        SourceKind::Lattice => {
            let (lo, hi, r) = (src.min.as_ref()?, src.max.as_ref()?, src.radius?.get());
            let volume: f64 = (0..d).map(|k| (hi[k] - lo[k]).abs() + 2.0 * r).product();
            // hexagonal: 2 sqrt(3) r^2 per disc; fcc: 4 sqrt(2) r^3 per sphere (the square
            // and cubic lattices hold fewer)
            let per = if d == 2 {
                2.0 * 3f64.sqrt() * r * r
            } else {
                4.0 * 2f64.sqrt() * r.powi(3)
            };
            Some(volume / per)
        }
        _ => None,
    }
}

/// Refuses a case whose particles would not fit in this machine's memory, or in the 32-bit
/// indices of the pair list, before any is made: an allocation failure would abort the
/// program, and a count in the billions would stall it first.
pub(crate) fn check_memory(cf: &CaseFile, d: usize) -> Result<(), CaseError> {
    let mut total = 0.0;
    for (k, src) in cf.case.particles.iter().enumerate() {
        let Some(n) = estimated_count(src, d) else {
            continue;
        };
        total += n;
        let key = format!(
            "particles[{k}].{}",
            if src.kind == SourceKind::Lattice {
                "radius"
            } else {
                "count"
            }
        );
        let key = if src.kind == SourceKind::List {
            format!("particles[{k}].positions")
        } else {
            key
        };
        check_particle_budget(cf, &key, n, total)?;
    }
    // a generated specimen: its box filled with its smallest particles (an upper bound)
    if let Some(sp) = &cf.case.specimen {
        let z = &sp.sizes;
        let radii_min = z
            .radii
            .as_ref()
            .and_then(|r| r.iter().map(|r| r.get()).reduce(f64::min));
        if let Some(rmin) = z.min.map(|r| r.get()).or(radii_min) {
            let volume: f64 = (0..d).map(|k| (sp.max[k] - sp.min[k]).abs()).product();
            let per = if d == 2 {
                std::f64::consts::PI * rmin * rmin
            } else {
                4.0 / 3.0 * std::f64::consts::PI * rmin.powi(3)
            };
            let n = volume / per;
            check_particle_budget(cf, "specimen.sizes.min", n, total + n)?;
        }
    }
    Ok(())
}

pub(super) fn check_particle_budget(
    cf: &CaseFile,
    key: &str,
    n: f64,
    total: f64,
) -> Result<(), CaseError> {
    let bytes = total * BYTES_PER_PARTICLE;
    let limit = u32::MAX as f64 / 16.0; // pairs and their two adjacency entries in u32
    if total > limit {
        return Err(cf.err(
            key,
            format!(
                "makes about {n:.3e} particles ({total:.3e} in all), more than the {limit:.3e} \
                 one run can index; coarsen the particles or shrink the region"
            ),
        ));
    }
    if let Some(avail) = available_memory() {
        if bytes > avail {
            return Err(cf.err(
                key,
                format!(
                    "makes about {n:.3e} particles ({total:.3e} in all), which need about \
                     {:.1} GB ({} kB each); this machine has {:.1} GB available; coarsen \
                     the particles or shrink the region",
                    bytes / 1e9,
                    BYTES_PER_PARTICLE / 1024.0,
                    avail / 1e9
                ),
            ));
        }
    }
    Ok(())
}

/// The memory a run may use, bytes: MemAvailable of /proc/meminfo (Linux; elsewhere unknown,
/// and only the index limit is checked), capped by the environment's `LITHOS_MAX_MEMORY_GB`
/// where set (a shared machine, the fuzzer).
pub(super) fn available_memory() -> Option<f64> {
    let cap = std::env::var("LITHOS_MAX_MEMORY_GB")
        .ok()
        .and_then(|s| s.trim().parse::<f64>().ok())
        .filter(|g| *g > 0.0)
        .map(|g| g * 1e9);
    let meminfo = (|| {
        let text = std::fs::read_to_string("/proc/meminfo").ok()?;
        let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
        let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kb * 1024.0)
    })();
    match (cap, meminfo) {
        (Some(c), Some(m)) => Some(c.min(m)),
        (c, m) => c.or(m),
    }
}

pub(super) fn add_source<D: Dim>(
    cf: &CaseFile,
    w: &mut World<D>,
    src: &ParticleSource,
    index: usize,
) -> Result<(), CaseError> {
    let d = D::D;
    let key = format!("particles[{index}]");
    let k = |s: &str| format!("{key}.{s}");
    let rho = src.density.get();
    let sphere = cf.case.sphere_inertia_2d;
    let start = w.particles.len();
    let need = |v: Option<Positive>, name: &str| -> Result<f64, CaseError> {
        match v {
            Some(x) => Ok(x.get()),
            None => Err(cf.err(&k(name), format!("is required for kind = \"{}\"", src.kind))),
        }
    };
    let boxed = |name: &str, v: &Option<Components>| -> Result<Components, CaseError> {
        match v {
            Some(v) => Ok(v.clone()),
            None => Err(cf.err(&k(name), format!("is required for kind = \"{}\"", src.kind))),
        }
    };
    // the box the source is cut to (centres inside kept), e.g. the flat ends of a disc
    let clip = match (&src.clip_min, &src.clip_max) {
        (None, None) => None,
        (Some(a), Some(b)) => {
            if (0..d).any(|q| b[q] <= a[q]) {
                return Err(cf.err(&k("clip_max"), "must exceed clip_min in every direction"));
            }
            Some((a, b))
        }
        _ => return Err(cf.err(&k("clip_min"), "give both clip_min and clip_max")),
    };
    let keep = |x: &[f64]| {
        clip.as_ref()
            .is_none_or(|(a, b)| (0..d).all(|q| x[q] >= a[q] && x[q] <= b[q]))
    };
    let mut fixed_flags: Vec<bool> = vec![];
    match src.kind {
        SourceKind::List => {
            let pos = src
                .positions
                .as_ref()
                .ok_or_else(|| cf.err(&k("positions"), "is required for kind = \"list\""))?;
            if let Some(rs) = &src.radii {
                if rs.len() != pos.len() {
                    return Err(cf.err(
                        &k("radii"),
                        format!(
                            "has {} entries for {} positions; give one radius per position (or \
                             one `radius` for all)",
                            rs.len(),
                            pos.len()
                        ),
                    ));
                }
            }
            for (q, x) in pos.iter().enumerate() {
                let r = match (&src.radii, src.radius) {
                    (Some(rs), _) => {
                        // (as many radii as positions: checked above)
                        rs[q].get()
                    }
                    (None, r) => need(r, "radius")?,
                };
                if keep(x) {
                    w.particles.push(D::v_from(x), r, rho, sphere);
                }
            }
        }
        SourceKind::Lattice => {
            let r = need(src.radius, "radius")?;
            let lo = boxed("min", &src.min)?;
            let hi = boxed("max", &src.max)?;
            let kind = src.lattice.unwrap_or(if d == 2 {
                LatticeName::Hexagonal
            } else {
                LatticeName::Fcc
            });
            let pts = lattice_points(&lo, &hi, r, kind.name(), d).ok_or_else(|| {
                cf.err(
                    &k("lattice"),
                    format!(
                        "is \"{kind}\"; a {d}D case allows {}",
                        if d == 2 {
                            "\"hexagonal\", \"square\""
                        } else {
                            "\"cubic\", \"fcc\""
                        }
                    ),
                )
            })?;
            if pts.is_empty() {
                return Err(cf.err(&k("max"), "the box is too small to hold one particle"));
            }
            for x in pts.into_iter().filter(|x| keep(x)) {
                w.particles.push(D::v_from(&x[..d]), r, rho, sphere);
            }
        }
        SourceKind::Random => {
            let lo = boxed("min", &src.min)?;
            let hi = boxed("max", &src.max)?;
            let rmin = need(src.radius_min.or(src.radius), "radius_min")?;
            let rmax = need(src.radius_max.or(src.radius), "radius_max")?;
            if rmax < rmin {
                return Err(cf.err(&k("radius_max"), "is smaller than radius_min"));
            }
            let count = src
                .count
                .ok_or_else(|| cf.err(&k("count"), "is required for kind = \"random\""))?;
            let pts = random_placement(&lo, &hi, rmin, rmax, count, d, cf.case.seed ^ index as u64)
                .map_err(|placed| {
                    cf.err(
                        &k("count"),
                        format!(
                            "is {count}, but only {placed} non-overlapping particles fit by random placement; lower count or enlarge the box"
                        ),
                    )
                })?;
            for (x, r) in pts.into_iter().filter(|(x, _)| keep(x)) {
                w.particles.push(D::v_from(&x[..d]), r, rho, sphere);
            }
        }
        SourceKind::File => {
            let path = src
                .path
                .as_ref()
                .ok_or_else(|| cf.err(&k("path"), "is required for kind = \"file\""))?;
            let full = cf.resolve(path);
            let text = std::fs::read_to_string(&full)
                .map_err(|e| cf.err(&k("path"), format!("cannot read {}: {e}", full.display())))?;
            for (ln, row) in crate::io::xyzr_rows(&text) {
                let nums = row.map_err(|line| {
                    cf.err(
                        &k("path"),
                        format!(
                            "{}:{}: expected `x y z r [fixed]`, found \"{line}\"",
                            full.display(),
                            ln + 1
                        ),
                    )
                })?;
                if nums[3] <= 0.0 || nums.iter().any(|x| !x.is_finite()) {
                    return Err(cf.err(
                        &k("path"),
                        format!(
                            "{}:{}: radius must be > 0 and numbers finite",
                            full.display(),
                            ln + 1
                        ),
                    ));
                }
                if keep(&nums[..d]) {
                    w.particles
                        .push(D::v_from(&nums[..d]), nums[3], rho, sphere);
                    fixed_flags.push(nums[4] != 0.0);
                }
            }
        }
        SourceKind::Specimen => {
            let s = cf.case.specimen.as_ref().ok_or_else(|| {
                cf.err(
                    &k("kind"),
                    "is \"specimen\", but the case has no [specimen] section to generate",
                )
            })?;
            let spec = specimen_spec::<D>(cf, s, rho)?;
            let (g, rep) = crate::specimen::generate::generate::<D>(&spec)
                .map_err(|e| cf.err("specimen", e))?;
            if !rep.message.is_empty() {
                cf.note(rep.message.clone());
            }
            for q in g.particles.in_id_order() {
                if keep(&g.particles.x[q].to3()[..d]) {
                    w.particles
                        .push(g.particles.x[q], g.particles.radius[q], rho, sphere);
                }
            }
        }
    }
    if clip.is_some() && w.particles.len() == start {
        return Err(cf.err(
            &k("clip_min"),
            "the clip box holds no particle of this source",
        ));
    }
    let motion = parse_motion(cf, &k("motion"), src.motion.unwrap_or_default())?;
    let v = src.velocity.as_deref().map(D::v_from);
    let om = src.angular_velocity.as_deref().map(D::a_from);
    for p in start..w.particles.len() {
        if motion != Motion::Free {
            set_motion(w, p, motion, v, om, or(src.ramp_time, 0.0));
        } else {
            if let Some(v) = v {
                w.particles.v[p] = v;
            }
            if let Some(om) = om {
                w.particles.w[p] = om;
            }
        }
        if fixed_flags.get(p - start).copied().unwrap_or(false) {
            w.particles.motion[p] = Motion::Fixed;
        }
    }
    Ok(())
}

/// The `[[prescribed]]` regions: the motion of the particles whose centres lie in each box.
pub(super) fn add_prescribed<D: Dim>(cf: &CaseFile, w: &mut World<D>) -> Result<(), CaseError> {
    let d = D::D;
    for (k, reg) in cf.case.prescribed.iter().enumerate() {
        let key = format!("prescribed[{k}]");
        let (lo, hi) = (&reg.min, &reg.max);
        // a roller: free, with the listed velocity components held at zero
        let (motion, held) = if reg.motion == MotionName::Roller {
            let Some(comps) = &reg.components else {
                return Err(cf.err(
                    &format!("{key}.components"),
                    "is missing: motion = \"roller\" holds the components listed here, e.g. [\"y\"]",
                ));
            };
            let mut mask = 0u8;
            for c in comps {
                if c.index() >= d {
                    return Err(cf.err(
                        &format!("{key}.components"),
                        format!("has \"{c}\"; a {d}D case allows \"x\", \"y\""),
                    ));
                }
                mask |= 1 << c.index();
            }
            (Motion::Free, mask)
        } else {
            if reg.components.is_some() {
                return Err(cf.err(
                    &format!("{key}.components"),
                    "applies to motion = \"roller\" only",
                ));
            }
            (parse_motion(cf, &format!("{key}.motion"), reg.motion)?, 0)
        };
        let v = reg.velocity.as_deref().map(D::v_from);
        let om = reg.angular_velocity.as_deref().map(D::a_from);
        let mut hit = 0;
        for p in 0..w.particles.len() {
            let x = w.particles.x[p].to3();
            if (0..d).all(|q| x[q] >= lo[q] && x[q] <= hi[q]) {
                set_motion(w, p, motion, v, om, or(reg.ramp_time, 0.0));
                w.particles.held[p] |= held;
                hit += 1;
            }
        }
        if hit == 0 {
            return Err(cf.err(&format!("{key}.min"), "the box holds no particle centre"));
        }
    }
    Ok(())
}
