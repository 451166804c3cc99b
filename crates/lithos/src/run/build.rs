//! From a case file to a `World`: particles, motions, bonds, walls, initial fields.

use crate::dem::contact::{BondLaw, ContactLaw, ContactModel};
use crate::dem::grid::Domain;
use crate::dem::particles::Motion;
use crate::dem::walls::Wall;
use crate::io::case::{CaseError, CaseFile, ParticleSource};
use crate::io::expr::Expr;
use crate::math::{Dim, Vector};
use crate::world::{Damping, TimeStepChoice, World};
use rand::{RngExt, SeedableRng};

/// Default fraction of the guaranteed critical step.
pub const DEFAULT_TIME_STEP_FACTOR: f64 = 0.8;

/// Builds the world of a case and tells how to choose its time step.
pub fn build_world<D: Dim>(cf: &CaseFile) -> Result<(World<D>, TimeStepChoice), CaseError> {
    build_world_as::<D>(cf, false)
}

/// The `[contact]` law: its model and that model's parameters.
fn contact_law(
    cf: &CaseFile,
    s: &crate::io::case::ContactSection,
    d: usize,
) -> Result<ContactLaw, CaseError> {
    use crate::io::case::ContactModelName;
    let friction = cf.positive("contact.friction", s.friction, true)?;
    let required = |key: &str, v: Option<f64>, what: &str| {
        v.ok_or_else(|| cf.err(key, format!("is missing: {what}")))
    };
    match s.model {
        ContactModelName::Linear => {
            for (key, v) in [
                ("contact.youngs_modulus", s.youngs_modulus),
                ("contact.poisson_ratio", s.poisson_ratio),
                ("contact.bound_overlap", s.bound_overlap),
            ] {
                if v.is_some() {
                    return Err(cf.err(
                        key,
                        "belongs to model = \"hertz_mindlin\"; the linear model takes kn and kt",
                    ));
                }
            }
            let kn = required(
                "contact.kn",
                s.kn,
                "the normal stiffness (N/m; 2D: N/m per m)",
            )?;
            let kt = required("contact.kt", s.kt, "the tangential stiffness")?;
            Ok(ContactLaw::linear(
                cf.positive("contact.kn", kn, false)?,
                cf.positive("contact.kt", kt, true)?,
                friction,
            ))
        }
        ContactModelName::HertzMindlin => {
            if d != 3 {
                return Err(cf.err(
                    "contact.model",
                    "is \"hertz_mindlin\", a law of spheres: it needs dimension = 3 (discs use \
                     model = \"linear\")",
                ));
            }
            for (key, v) in [("contact.kn", s.kn), ("contact.kt", s.kt)] {
                if v.is_some() {
                    return Err(cf.err(
                        key,
                        "belongs to model = \"linear\"; hertz_mindlin takes youngs_modulus and \
                         poisson_ratio",
                    ));
                }
            }
            let e = required(
                "contact.youngs_modulus",
                s.youngs_modulus,
                "the particles' Young's modulus (Pa)",
            )?;
            let e = cf.positive("contact.youngs_modulus", e, false)?;
            let nu = required(
                "contact.poisson_ratio",
                s.poisson_ratio,
                "the particles' Poisson's ratio",
            )?;
            if !(-1.0 < nu && nu < 0.5) {
                return Err(cf.err(
                    "contact.poisson_ratio",
                    format!("is {nu}; allowed is -1 < value < 0.5"),
                ));
            }
            let bound = cf.positive(
                "contact.bound_overlap",
                s.bound_overlap.unwrap_or(0.01),
                false,
            )?;
            Ok(ContactLaw::hertz_mindlin(e, nu, friction, bound))
        }
    }
}

/// The case's world; with `reference`, a coupled case's all-particle reference instead: no
/// mesh, no coupling, the particles everywhere (`[coupling.reference]`).
pub fn build_world_as<D: Dim>(
    cf: &CaseFile,
    reference: bool,
) -> Result<(World<D>, TimeStepChoice), CaseError> {
    let c = &cf.case;
    let coupling = if reference { None } else { c.coupling.as_ref() };
    let d = D::D;
    let contact = match &c.contact {
        Some(s) => contact_law(cf, s, d)?,
        // a finite element run without particles needs no contact law
        None if c.particles.is_empty() && c.fem.is_some() => ContactLaw::linear(0.0, 0.0, 0.0),
        None => {
            return Err(cf.err(
                "contact",
                "is missing: give [contact] kn, kt (stiffnesses) and friction",
            ))
        }
    };
    let mut w = World::<D>::new(contact);
    if let Some(g) = &c.gravity {
        w.gravity = D::v_from(&cf.vector("gravity", g, d)?);
    }
    w.damping = Damping {
        alpha_t: unit_interval(cf, "damping.alpha_t", c.damping.alpha_t)?,
        alpha_r: unit_interval(cf, "damping.alpha_r", c.damping.alpha_r)?,
    };
    if let Some(dom) = &c.domain {
        let mut domain = Domain::default();
        if dom.periodic.len() != d {
            return Err(cf.err(
                "domain.periodic",
                format!("has {} entries; a {d}D case needs {d}", dom.periodic.len()),
            ));
        }
        let lo = cf.vector("domain.min", &dom.min, d)?;
        let hi = cf.vector("domain.max", &dom.max, d)?;
        for k in 0..d {
            domain.periodic[k] = dom.periodic[k];
            domain.lo[k] = lo[k];
            domain.hi[k] = hi[k];
            if hi[k] <= lo[k] {
                return Err(cf.err("domain.max", "must exceed domain.min in every component"));
            }
        }
        w.domain = domain;
    }
    if c.particles.is_empty() && c.fem.is_none() {
        return Err(cf.err(
            "particles",
            "no [[particles]] and no [fem] given: add at least one particle source (kind = list, lattice, random or file) or a finite element mesh",
        ));
    }
    if let Some(fs) = &c.fem {
        if !reference {
            w.fem = Some(build_fem::<D>(cf, fs)?);
        }
    }
    check_memory(cf, d)?;
    for (k, src) in c.particles.iter().enumerate() {
        add_source(cf, &mut w, src, k)?;
    }
    let region = match coupling {
        Some(cs) => Some(particle_region::<D>(cf, &cs.particle_region)?),
        None => None,
    };
    for (k, reg) in c.prescribed.iter().enumerate() {
        let key = format!("prescribed[{k}]");
        let lo = cf.vector(&format!("{key}.min"), &reg.min, d)?;
        let hi = cf.vector(&format!("{key}.max"), &reg.max, d)?;
        // a roller: free, with the listed velocity components held at zero
        let (motion, held) = if reg.motion == "roller" {
            let Some(comps) = &reg.components else {
                return Err(cf.err(
                    &format!("{key}.components"),
                    "is missing: motion = \"roller\" holds the components listed here, e.g. [\"y\"]",
                ));
            };
            let mut mask = 0u8;
            for c in comps {
                let k = cf.choice(
                    &format!("{key}.components"),
                    c,
                    &[("x", 0), ("y", 1), ("z", 2)][..d],
                )?;
                mask |= 1 << k;
            }
            (Motion::Free, mask)
        } else {
            if reg.components.is_some() {
                return Err(cf.err(
                    &format!("{key}.components"),
                    "applies to motion = \"roller\" only",
                ));
            }
            if !["free", "fixed", "prescribed"].contains(&reg.motion.as_str()) {
                return Err(cf.err(
                    &format!("{key}.motion"),
                    format!(
                        "is \"{}\"; allowed are \"free\", \"fixed\", \"prescribed\", \"roller\"",
                        reg.motion
                    ),
                ));
            }
            (parse_motion(cf, &format!("{key}.motion"), &reg.motion)?, 0)
        };
        let v = opt_vec::<D>(cf, &format!("{key}.velocity"), &reg.velocity, d)?;
        let om = opt_ang::<D>(
            cf,
            &format!("{key}.angular_velocity"),
            &reg.angular_velocity,
        )?;
        let mut hit = 0;
        for p in 0..w.particles.len() {
            let x = w.particles.x[p].to3();
            if (0..d).all(|q| x[q] >= lo[q] && x[q] <= hi[q]) {
                set_motion(&mut w, p, motion, v, om, reg.ramp_time.unwrap_or(0.0));
                w.particles.held[p] |= held;
                hit += 1;
            }
        }
        if hit == 0 {
            return Err(cf.err(&format!("{key}.min"), "the box holds no particle centre"));
        }
    }
    if let Some(region) = &region {
        // Omega_D: the particles outside the particle region are the mesh's part
        let tol = 1e-9 * region.size();
        let keep: Vec<bool> = (0..w.particles.len())
            .map(|k| region.contains(w.particles.x_ref[k].to3(), tol))
            .collect();
        w.particles.retain(&keep);
        if w.particles.is_empty() {
            return Err(cf.err(
                "coupling.particle_region",
                "holds no particle centre of the [[particles]] sources",
            ));
        }
    }
    if let Some(b) = &c.bonds {
        let law = BondLaw {
            kn: cf.positive("bonds.kn", b.kn, false)?,
            kt: cf.positive("bonds.kt", b.kt, true)?,
            strength_normal: cf.positive("bonds.strength_normal", b.strength_normal, true)?,
            strength_tangential: cf.positive(
                "bonds.strength_tangential",
                b.strength_tangential,
                true,
            )?,
            shear_friction: cf.positive(
                "bonds.shear_friction",
                b.shear_friction.unwrap_or(0.0),
                true,
            )?,
            unbreakable: b.unbreakable,
        };
        if let Some(m) = b.weibull_modulus {
            w.bond_strength_scatter = Some(crate::dem::contact::WeibullScatter {
                modulus: cf.positive("bonds.weibull_modulus", m, false)?,
                seed: c.seed,
            });
        }
        if let Some(file) = &b.file {
            read_bond_file(cf, &mut w, file, law)?;
        } else {
            match (b.gap, b.gap_absolute) {
                (Some(_), Some(_)) => {
                    return Err(cf.err("bonds.gap", "give either gap or gap_absolute, not both"))
                }
                (_, Some(g)) => {
                    w.create_bonds(cf.positive("bonds.gap_absolute", g, true)?, true, law);
                }
                (g, None) => {
                    w.create_bonds(
                        cf.positive("bonds.gap", g.unwrap_or(0.0), true)?,
                        false,
                        law,
                    );
                }
            };
        }
    }
    for (k, ws) in c.walls.iter().enumerate() {
        let key = format!("walls[{k}]");
        let point = D::v_from(&cf.vector(&format!("{key}.point"), &ws.point, d)?);
        let normal = D::v_from(&cf.vector(&format!("{key}.normal"), &ws.normal, d)?);
        if normal.norm() == 0.0 {
            return Err(cf.err(&format!("{key}.normal"), "is the zero vector"));
        }
        let friction = cf.positive(
            &format!("{key}.friction"),
            ws.friction.unwrap_or(contact.friction),
            true,
        )?;
        let law = match contact.model {
            ContactModel::Linear => ContactLaw {
                kn: cf.positive(&format!("{key}.kn"), ws.kn.unwrap_or(contact.kn), false)?,
                kt: cf.positive(&format!("{key}.kt"), ws.kt.unwrap_or(contact.kt), true)?,
                friction,
                model: ContactModel::Linear,
            },
            // a wall of the particles' material, R* = r
            ContactModel::HertzMindlin { .. } => {
                if ws.kn.is_some() || ws.kt.is_some() {
                    return Err(cf.err(
                        &format!("{key}.kn"),
                        "is a linear contact's stiffness; with [contact] model = \"hertz_mindlin\" \
                         a wall touches with the particles' Young's modulus and Poisson's ratio",
                    ));
                }
                ContactLaw {
                    friction,
                    ..contact
                }
            }
        };
        let name = ws.name.clone().unwrap_or_else(|| format!("wall{k}"));
        let mut wall = Wall::new(&name, point, normal, law);
        if let Some(v) = opt_vec::<D>(cf, &format!("{key}.velocity"), &ws.velocity, d)? {
            wall.velocity = v;
        }
        wall.ramp = cf.positive(
            &format!("{key}.ramp_time"),
            ws.ramp_time.unwrap_or(0.0),
            true,
        )?;
        w.walls.push(wall);
    }
    if let (Some(cs), Some(region)) = (coupling, region) {
        let options = coupling_options(cf, cs)?;
        if w.fem.is_none() {
            return Err(cf.err("coupling", "needs a finite element subdomain: add [fem]"));
        }
        w.couple(region, options)
            .map_err(|e| cf.err("coupling.particle_region", e))?;
    }
    if let Some(init) = &c.initial {
        apply_initial_fields(cf, &mut w, init)?;
    }
    if let Some(s) = c.time.skin {
        w.skin = cf.positive("time.skin", s, false)?;
    }
    w.force_time_step = c.time.force_time_step;
    w.track_orientation = c.output.orientation;
    let choice = match (c.time.time_step, c.time.time_step_factor) {
        (Some(_), Some(_)) => {
            return Err(cf.err(
                "time.time_step",
                "give either time_step or time_step_factor, not both",
            ))
        }
        (Some(dt), None) => TimeStepChoice::Fixed(cf.positive("time.time_step", dt, false)?),
        (None, f) => TimeStepChoice::Factor(cf.positive(
            "time.time_step_factor",
            f.unwrap_or(DEFAULT_TIME_STEP_FACTOR),
            false,
        )?),
    };
    Ok((w, choice))
}

/// The `[coupling] particle_region`: a box, or a polygon in 2D.
fn particle_region<D: Dim>(
    cf: &CaseFile,
    r: &crate::io::case::RegionSection,
) -> Result<crate::coupling::geometry::ParticleRegion, CaseError> {
    use crate::coupling::geometry::ParticleRegion;
    let key = "coupling.particle_region";
    if let Some(planes) = &r.planes {
        if r.min.is_some() || r.max.is_some() || r.polygon.is_some() {
            return Err(cf.err(key, "give one of min and max, polygon or planes"));
        }
        if D::D != 3 {
            return Err(cf.err(&format!("{key}.planes"), "is 3D only; in 2D give a polygon"));
        }
        if planes.len() < 4 {
            return Err(cf.err(
                &format!("{key}.planes"),
                format!(
                    "has {} planes; a closed convex polyhedron needs at least 4",
                    planes.len()
                ),
            ));
        }
        for (k, pl) in planes.iter().enumerate() {
            if pl.normal.iter().all(|c| *c == 0.0) {
                return Err(cf.err(&format!("{key}.planes[{k}].normal"), "is the zero vector"));
            }
        }
        return Ok(ParticleRegion::Polyhedron {
            planes: planes.iter().map(|p| (p.point, p.normal)).collect(),
        });
    }
    match (&r.min, &r.max, &r.polygon) {
        (Some(lo), Some(hi), None) => {
            let lo = cf.vector(&format!("{key}.min"), lo, D::D)?;
            let hi = cf.vector(&format!("{key}.max"), hi, D::D)?;
            if (0..D::D).any(|k| hi[k] <= lo[k]) {
                return Err(cf.err(&format!("{key}.max"), "must exceed min in every component"));
            }
            let mut a = [0.0; 3];
            let mut b = [0.0; 3];
            a[..D::D].copy_from_slice(&lo);
            b[..D::D].copy_from_slice(&hi);
            Ok(ParticleRegion::Box {
                lo: a,
                hi: b,
                dimension: D::D,
            })
        }
        (None, None, Some(poly)) => {
            if D::D != 2 {
                return Err(cf.err(&format!("{key}.polygon"), "is 2D only; give min and max"));
            }
            if poly.len() < 3 {
                return Err(cf.err(
                    &format!("{key}.polygon"),
                    format!("has {} vertices; a polygon needs at least 3", poly.len()),
                ));
            }
            Ok(ParticleRegion::Polygon {
                vertices: poly.clone(),
            })
        }
        _ => Err(cf.err(
            key,
            "give one of: min and max (a box), polygon (2D: [[x, y], ...]) or planes (3D: [{ point, normal }, ...])",
        )),
    }
}

/// The `[coupling]` options.
fn coupling_options(
    cf: &CaseFile,
    cs: &crate::io::case::CouplingSection,
) -> Result<crate::coupling::CouplingOptions, CaseError> {
    use crate::coupling::{CouplingOptions, ForceWeighting, MassWeighting, Method};
    let method = match cs.method.as_str() {
        "lagrange" => Method::Lagrange,
        "penalty" => Method::Penalty {
            factor: cf.positive(
                "coupling.penalty_factor",
                cs.penalty_factor.unwrap_or(0.5),
                false,
            )?,
            stiffness: match cs.penalty_stiffness {
                Some(k) => Some(cf.positive("coupling.penalty_stiffness", k, false)?),
                None => None,
            },
        },
        other => {
            return Err(cf.err(
                "coupling.method",
                format!("is \"{other}\"; allowed are \"lagrange\" and \"penalty\""),
            ))
        }
    };
    let force_weighting = cf.choice(
        "coupling.force_weighting",
        &cs.force_weighting,
        &[
            ("per_contact", ForceWeighting::PerContact),
            ("per_particle", ForceWeighting::PerParticle),
        ],
    )?;
    let mass_weighting = cf.choice(
        "coupling.mass_weighting",
        &cs.mass_weighting,
        &[
            ("complement", MassWeighting::Complement),
            ("local", MassWeighting::Local),
        ],
    )?;
    let mut o = CouplingOptions {
        method,
        force_weighting,
        mass_weighting,
        ..Default::default()
    };
    if let Some(t) = cs.slave_threshold {
        o.slave_threshold = unit_interval(cf, "coupling.slave_threshold", t)?;
    }
    Ok(o)
}

fn unit_interval(cf: &CaseFile, key: &str, v: f64) -> Result<f64, CaseError> {
    if (0.0..1.0).contains(&v) {
        Ok(v)
    } else {
        Err(cf.err(key, format!("is {v}; allowed is 0 <= value < 1")))
    }
}

fn parse_motion(cf: &CaseFile, key: &str, s: &str) -> Result<Motion, CaseError> {
    cf.choice(
        key,
        s,
        &[
            ("free", Motion::Free),
            ("fixed", Motion::Fixed),
            ("prescribed", Motion::Prescribed),
        ],
    )
}

fn opt_vec<D: Dim>(
    cf: &CaseFile,
    key: &str,
    v: &Option<Vec<f64>>,
    d: usize,
) -> Result<Option<D::V>, CaseError> {
    v.as_ref()
        .map(|v| cf.vector(key, v, d).map(|v| D::v_from(&v)))
        .transpose()
}

fn opt_ang<D: Dim>(
    cf: &CaseFile,
    key: &str,
    v: &Option<Vec<f64>>,
) -> Result<Option<D::A>, CaseError> {
    v.as_ref()
        .map(|v| cf.vector(key, v, D::DR).map(|v| D::a_from(&v)))
        .transpose()
}

fn set_motion<D: Dim>(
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
fn estimated_count(src: &ParticleSource, d: usize) -> Option<f64> {
    match src.kind.as_str() {
        "list" => src.positions.as_ref().map(|p| p.len() as f64),
        "random" => src.count.map(|c| c as f64),
        "lattice" => {
            let (lo, hi, r) = (src.min.as_ref()?, src.max.as_ref()?, src.radius?);
            if lo.len() < d || hi.len() < d || r <= 0.0 || !r.is_finite() {
                return None; // the source's own checks name the key
            }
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
            if src.kind == "lattice" {
                "radius"
            } else {
                "count"
            }
        );
        let key = if src.kind == "list" {
            format!("particles[{k}].positions")
        } else {
            key
        };
        check_particle_budget(cf, &key, n, total)?;
    }
    // a generated specimen: its box filled with its smallest particles (an upper bound)
    if let Some(sp) = cf
        .case
        .specimen
        .as_ref()
        .filter(|sp| sp.min.len() >= d && sp.max.len() >= d)
    {
        let z = &sp.sizes;
        let radii_min = z
            .radii
            .as_ref()
            .and_then(|r| r.iter().cloned().reduce(f64::min));
        if let Some(rmin) = z.min.or(radii_min).filter(|r| *r > 0.0) {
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

fn check_particle_budget(cf: &CaseFile, key: &str, n: f64, total: f64) -> Result<(), CaseError> {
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
fn available_memory() -> Option<f64> {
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

fn add_source<D: Dim>(
    cf: &CaseFile,
    w: &mut World<D>,
    src: &ParticleSource,
    index: usize,
) -> Result<(), CaseError> {
    let d = D::D;
    let key = format!("particles[{index}]");
    let k = |s: &str| format!("{key}.{s}");
    let rho = cf.positive(&k("density"), src.density, false)?;
    let sphere = cf.case.sphere_inertia_2d;
    let start = w.particles.len();
    let need = |v: Option<f64>, name: &str| -> Result<f64, CaseError> {
        match v {
            Some(x) => cf.positive(&k(name), x, false),
            None => Err(cf.err(&k(name), format!("is required for kind = \"{}\"", src.kind))),
        }
    };
    let boxed = |name: &str, v: &Option<Vec<f64>>| -> Result<Vec<f64>, CaseError> {
        match v {
            Some(v) => cf.vector(&k(name), v, d),
            None => Err(cf.err(&k(name), format!("is required for kind = \"{}\"", src.kind))),
        }
    };
    // the box the source is cut to (centres inside kept), e.g. the flat ends of a disc
    let clip = match (&src.clip_min, &src.clip_max) {
        (None, None) => None,
        (Some(a), Some(b)) => {
            let (a, b) = (
                cf.vector(&k("clip_min"), a, d)?,
                cf.vector(&k("clip_max"), b, d)?,
            );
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
    match src.kind.as_str() {
        "list" => {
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
                let x = cf.vector(&format!("{key}.positions[{q}]"), x, d)?;
                let r = match (&src.radii, src.radius) {
                    (Some(rs), _) => {
                        let r = *rs.get(q).ok_or_else(|| {
                            cf.err(
                                &k("radii"),
                                format!("has {} entries for {} positions", rs.len(), pos.len()),
                            )
                        })?;
                        cf.positive(&k("radii"), r, false)?
                    }
                    (None, r) => need(r, "radius")?,
                };
                if keep(&x) {
                    w.particles.push(D::v_from(&x), r, rho, sphere);
                }
            }
        }
        "lattice" => {
            let r = need(src.radius, "radius")?;
            let lo = boxed("min", &src.min)?;
            let hi = boxed("max", &src.max)?;
            let kind = src
                .lattice
                .as_deref()
                .unwrap_or(if d == 2 { "hexagonal" } else { "fcc" });
            let pts = lattice_points(&lo, &hi, r, kind, d).ok_or_else(|| {
                cf.err(
                    &k("lattice"),
                    format!(
                        "is \"{kind}\"; allowed are {}",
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
        "random" => {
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
        "file" => {
            let path = src
                .path
                .as_ref()
                .ok_or_else(|| cf.err(&k("path"), "is required for kind = \"file\""))?;
            let full = cf.resolve(path);
            let text = std::fs::read_to_string(&full)
                .map_err(|e| cf.err(&k("path"), format!("cannot read {}: {e}", full.display())))?;
            for (ln, line) in text.lines().enumerate() {
                let line = line.trim();
                if line.is_empty() || line.starts_with('#') {
                    continue;
                }
                let nums: Result<Vec<f64>, _> =
                    line.split_whitespace().map(|s| s.parse::<f64>()).collect();
                let nums = nums.ok().filter(|v| v.len() >= 4).ok_or_else(|| {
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
                    fixed_flags.push(nums.get(4).is_some_and(|f| *f != 0.0));
                }
            }
        }
        "specimen" => {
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
        other => {
            return Err(cf.err(
                &k("kind"),
                format!("is \"{other}\"; allowed are \"list\", \"lattice\", \"random\", \"file\", \"specimen\""),
            ))
        }
    }
    if clip.is_some() && w.particles.len() == start {
        return Err(cf.err(
            &k("clip_min"),
            "the clip box holds no particle of this source",
        ));
    }
    let motion = parse_motion(cf, &k("motion"), src.motion.as_deref().unwrap_or("free"))?;
    let v = opt_vec::<D>(cf, &k("velocity"), &src.velocity, d)?;
    let om = opt_ang::<D>(cf, &k("angular_velocity"), &src.angular_velocity)?;
    for p in start..w.particles.len() {
        if motion != Motion::Free {
            set_motion(w, p, motion, v, om, src.ramp_time.unwrap_or(0.0));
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

/// The generator's input from a `[specimen]` section, with the particles' density.
pub fn specimen_spec<D: Dim>(
    cf: &CaseFile,
    s: &crate::io::case::SpecimenSection,
    density: f64,
) -> Result<crate::specimen::generate::SpecimenSpec, CaseError> {
    use crate::specimen::generate::{Placement, SizeDistribution, SpecimenShape, SpecimenSpec};
    let d = D::D;
    let z = &s.sizes;
    let bound = |name: &str, v: Option<f64>| -> Result<f64, CaseError> {
        let key = format!("specimen.sizes.{name}");
        match v {
            Some(x) => cf.positive(&key, x, false),
            None => Err(cf.err(
                &key,
                format!("is required for distribution = \"{}\"", z.distribution),
            )),
        }
    };
    let range = || -> Result<(f64, f64), CaseError> {
        let (a, b) = (bound("min", z.min)?, bound("max", z.max)?);
        if b < a {
            return Err(cf.err("specimen.sizes.max", "is below specimen.sizes.min"));
        }
        Ok((a, b))
    };
    let sizes = match z.distribution.as_str() {
        "uniform" => {
            let (min, max) = range()?;
            SizeDistribution::Uniform { min, max }
        }
        "log_uniform" => {
            let (min, max) = range()?;
            SizeDistribution::LogUniform { min, max }
        }
        "by_volume" => {
            let (min, max) = range()?;
            SizeDistribution::ByVolume {
                min,
                max,
                dimension: d,
            }
        }
        "power_law" => {
            let (min, max) = range()?;
            let exponent = z.exponent.ok_or_else(|| {
                cf.err(
                    "specimen.sizes.exponent",
                    "is required for distribution = \"power_law\"",
                )
            })?;
            if !exponent.is_finite() {
                return Err(cf.err("specimen.sizes.exponent", "is not finite"));
            }
            SizeDistribution::PowerLaw { min, max, exponent }
        }
        "list" => {
            let radii = z.radii.clone().unwrap_or_default();
            if radii.is_empty() {
                return Err(cf.err(
                    "specimen.sizes.radii",
                    "is required (a non-empty list of radii, m) for distribution = \"list\"",
                ));
            }
            for &r in &radii {
                cf.positive("specimen.sizes.radii", r, false)?;
            }
            let weights = z.weights.clone().unwrap_or_default();
            if !weights.is_empty() && weights.len() != radii.len() {
                return Err(cf.err(
                    "specimen.sizes.weights",
                    format!("has {} entries for {} radii", weights.len(), radii.len()),
                ));
            }
            for &q in &weights {
                cf.positive("specimen.sizes.weights", q, false)?;
            }
            SizeDistribution::List { radii, weights }
        }
        other => {
            return Err(cf.err(
                "specimen.sizes.distribution",
                format!(
                    "is \"{other}\"; allowed are \"uniform\", \"power_law\", \"log_uniform\", \"by_volume\", \"list\""
                ),
            ))
        }
    };
    let n = s.target_porosity;
    if !(n > 0.0 && n < 1.0) {
        return Err(cf.err(
            "specimen.target_porosity",
            format!("is {n}; allowed is 0 < value < 1"),
        ));
    }
    let shape = match (s.shape.as_deref().unwrap_or("box"), d) {
        ("box", _) => SpecimenShape::Box,
        ("circle", 2) => SpecimenShape::Circle,
        ("cylinder", 3) => SpecimenShape::Cylinder,
        ("disc", 3) => SpecimenShape::Disc,
        (other, _) => {
            return Err(cf.err(
                "specimen.shape",
                format!(
                    "is \"{other}\"; allowed in {d}D are \"box\", {}",
                    if d == 2 {
                        "\"circle\""
                    } else {
                        "\"cylinder\", \"disc\""
                    }
                ),
            ))
        }
    };
    let placement = match s.placement.as_deref().unwrap_or("front") {
        "front" => Placement::Front,
        "random" => Placement::Random,
        other => {
            return Err(cf.err(
                "specimen.placement",
                format!("is \"{other}\"; allowed are \"front\", \"random\""),
            ))
        }
    };
    let compaction = s.compaction.unwrap_or(true);
    if !compaction && placement == Placement::Random {
        return Err(cf.err(
            "specimen.compaction",
            "is false, which keeps the advancing front's packing: it needs placement = \"front\"",
        ));
    }
    Ok(SpecimenSpec {
        placement,
        compaction,
        lo: cf.vector("specimen.min", &s.min, d)?,
        hi: cf.vector("specimen.max", &s.max, d)?,
        shape,
        sizes,
        target_porosity: n,
        density: cf.positive("specimen.density", density, false)?,
        seed: cf.case.seed,
        max_mean_overlap: cf.positive(
            "specimen.max_mean_overlap",
            s.max_mean_overlap.unwrap_or(1e-3),
            false,
        )?,
        sphere_2d: cf.case.sphere_inertia_2d,
    })
}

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

fn read_bond_file<D: Dim>(
    cf: &CaseFile,
    w: &mut World<D>,
    file: &str,
    law: BondLaw,
) -> Result<(), CaseError> {
    let full = cf.resolve(file);
    let text = std::fs::read_to_string(&full)
        .map_err(|e| cf.err("bonds.file", format!("cannot read {}: {e}", full.display())))?;
    let n = w.particles.len();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        let parsed = (f.len() >= 3).then(|| {
            (
                f[0].parse::<usize>(),
                f[1].parse::<usize>(),
                f[2].parse::<f64>(),
            )
        });
        match parsed {
            Some((Ok(i), Ok(j), Ok(l))) if i < n && j < n && i != j && l > 0.0 => {
                w.add_bond(i, j, l, law)
            }
            _ => {
                return Err(cf.err(
                    "bonds.file",
                    format!(
                        "{}:{}: expected `i j rest_length` with 0 <= i != j < {n} and rest_length > 0, found \"{line}\"",
                        full.display(),
                        ln + 1
                    ),
                ))
            }
        }
    }
    Ok(())
}

/// Initial fields of `[initial]` or `[fem.initial]`, parsed once.
struct InitialFields {
    prefix: &'static str,
    velocity: Option<Vec<Expr>>,
    displacement: Option<Vec<Expr>>,
    angular_velocity: Option<Vec<Expr>>,
    lo: Option<Vec<f64>>,
    hi: Option<Vec<f64>>,
}

impl InitialFields {
    /// `d` components for velocity and displacement, `dr` for the angular velocity.
    fn parse(
        cf: &CaseFile,
        prefix: &'static str,
        init: &crate::io::case::InitialSection,
        d: usize,
        dr: usize,
    ) -> Result<Self, CaseError> {
        let parse = |name: &str,
                     v: &Option<Vec<String>>,
                     n: usize|
         -> Result<Option<Vec<Expr>>, CaseError> {
            let key = format!("{prefix}.{name}");
            match v {
                None => Ok(None),
                Some(list) if list.len() != n => Err(cf.err(
                    &key,
                    format!("has {} expressions; this case needs {n}", list.len()),
                )),
                Some(list) => list
                    .iter()
                    .map(|s| Expr::parse(s, &cf.case.constants).map_err(|e| cf.err(&key, e)))
                    .collect::<Result<Vec<_>, _>>()
                    .map(Some),
            }
        };
        let bound = |name: &str, v: &Option<Vec<f64>>| {
            v.as_ref()
                .map(|v| cf.vector(&format!("{prefix}.{name}"), v, d))
                .transpose()
        };
        Ok(Self {
            prefix,
            velocity: parse("velocity", &init.velocity, d)?,
            displacement: parse("displacement", &init.displacement, d)?,
            angular_velocity: parse("angular_velocity", &init.angular_velocity, dr)?,
            lo: bound("support_min", &init.support_min)?,
            hi: bound("support_max", &init.support_max)?,
        })
    }

    /// Whether the fields apply at `x` (inside the support box).
    fn applies(&self, x: [f64; 3], d: usize) -> bool {
        (0..d).all(|k| {
            self.lo.as_ref().is_none_or(|l| x[k] >= l[k])
                && self.hi.as_ref().is_none_or(|h| x[k] <= h[k])
        })
    }

    /// Values of one field at `x`, or `None` if the case does not give it.
    fn eval(
        &self,
        cf: &CaseFile,
        field: &Option<Vec<Expr>>,
        name: &str,
        x: [f64; 3],
    ) -> Result<Option<Vec<f64>>, CaseError> {
        field
            .as_ref()
            .map(|es| {
                es.iter()
                    .map(|e| {
                        e.eval(x, 0.0)
                            .map_err(|m| cf.err(&format!("{}.{name}", self.prefix), m))
                    })
                    .collect()
            })
            .transpose()
    }
}

fn apply_initial_fields<D: Dim>(
    cf: &CaseFile,
    w: &mut World<D>,
    init: &crate::io::case::InitialSection,
) -> Result<(), CaseError> {
    let fields = InitialFields::parse(cf, "initial", init, D::D, D::DR)?;
    for p in 0..w.particles.len() {
        let x = w.particles.x_ref[p].to3();
        if w.particles.motion[p] != Motion::Free || !fields.applies(x, D::D) {
            continue;
        }
        if let Some(v) = fields.eval(cf, &fields.velocity, "velocity", x)? {
            w.particles.v[p] = D::v_from(&v);
        }
        if let Some(om) = fields.eval(cf, &fields.angular_velocity, "angular_velocity", x)? {
            w.particles.w[p] = D::a_from(&om);
        }
        if let Some(u) = fields.eval(cf, &fields.displacement, "displacement", x)? {
            // bonds stay referenced to the undisplaced positions: the field carries strain
            w.particles.x[p] += D::v_from(&u);
        }
    }
    Ok(())
}

/// The finite element subdomain of `[fem]`.
fn build_fem<D: Dim>(
    cf: &CaseFile,
    fs: &crate::io::case::FemSection,
) -> Result<crate::fem::FeBody<D>, CaseError> {
    use crate::fem::element::ElementKind;
    use crate::fem::explicit::Explicit;
    use crate::fem::material::{Kinematics2D, LinearElastic};
    use crate::fem::mesh::{cuboid, rectangle};
    use crate::fem::solid::Solid;
    let d = D::D;
    let m = &fs.mesh;
    let mesh = if m.kind == "gmsh" {
        let p = m
            .path
            .as_ref()
            .ok_or_else(|| cf.err("fem.mesh.path", "is required for kind = \"gmsh\""))?;
        crate::io::gmsh::read_msh(&cf.resolve(p), d).map_err(|e| cf.err("fem.mesh.path", e))?
    } else {
        let need = |key: &str, v: &Option<Vec<f64>>| -> Result<Vec<f64>, CaseError> {
            match v {
                Some(v) => cf.vector(key, v, d),
                None => Err(cf.err(key, format!("is required for kind = \"{}\"", m.kind))),
            }
        };
        let element = m.element.as_deref().unwrap_or("");
        let kind = match element {
            "T3" => ElementKind::Tri3,
            "Q4" => ElementKind::Quad4,
            "T4" => ElementKind::Tet4,
            "H8" => ElementKind::Hex8,
            other => {
                return Err(cf.err(
                    "fem.mesh.element",
                    format!("is \"{other}\"; allowed are \"T3\", \"Q4\" (2D), \"T4\", \"H8\" (3D)"),
                ))
            }
        };
        if kind.dimension() != d {
            return Err(cf.err(
                "fem.mesh.element",
                format!(
                    "{} elements are {}D; this case is {d}D",
                    kind.name(),
                    kind.dimension()
                ),
            ));
        }
        let lo = need("fem.mesh.min", &m.min)?;
        let hi = need("fem.mesh.max", &m.max)?;
        let cells = m.cells.clone().unwrap_or_default();
        if cells.len() != d || cells.contains(&0) {
            return Err(cf.err(
                "fem.mesh.cells",
                format!("is {cells:?}; give {d} cell counts, each at least 1"),
            ));
        }
        if (0..d).any(|k| hi[k] <= lo[k]) {
            return Err(cf.err(
                "fem.mesh.max",
                "must exceed fem.mesh.min in every component",
            ));
        }
        match (m.kind.as_str(), d) {
            ("rectangle", 2) => rectangle([lo[0], lo[1]], [hi[0], hi[1]], cells[0], cells[1], kind),
            ("box", 3) => cuboid(
                [lo[0], lo[1], lo[2]],
                [hi[0], hi[1], hi[2]],
                [cells[0], cells[1], cells[2]],
                kind,
            ),
            (other, _) => {
                return Err(cf.err(
                    "fem.mesh.kind",
                    format!(
                        "is \"{other}\"; allowed are \"rectangle\" (2D), \"box\" (3D), \"gmsh\""
                    ),
                ))
            }
        }
        .map_err(|e| cf.err("fem.mesh", e))?
    };
    let kind = mesh.kind;
    let mat = &fs.material;
    let nu = mat.poisson_ratio;
    if !(nu > -1.0 && nu < 0.5) {
        return Err(cf.err(
            "fem.material.poisson_ratio",
            format!("is {nu}; allowed is -1 < nu < 0.5"),
        ));
    }
    let plane = if d == 2 {
        match mat.plane.as_deref().unwrap_or("strain") {
            "strain" => Some(Kinematics2D::PlaneStrain),
            "stress" => Some(Kinematics2D::PlaneStress),
            other => {
                return Err(cf.err(
                    "fem.material.plane",
                    format!("is \"{other}\"; allowed are \"strain\" and \"stress\""),
                ))
            }
        }
    } else {
        None
    };
    let material = LinearElastic {
        youngs_modulus: cf.positive("fem.material.youngs_modulus", mat.youngs_modulus, false)?,
        poisson_ratio: nu,
        density: cf.positive("fem.material.density", mat.density, false)?,
        plane,
    };
    let quality = mesh.check().map_err(|e| cf.err("fem.mesh", e))?;
    cf.note(format!(
        "mesh: {} {} elements, {} nodes; smallest relative Jacobian {:.3}, worst aspect ratio {:.2}",
        mesh.elements(),
        kind.name(),
        mesh.nodes.len(),
        quality.min_relative_jacobian,
        quality.worst_aspect_ratio
    ));
    let mut solid =
        Solid::<D, LinearElastic>::new(mesh, material).map_err(|e| cf.err("fem.mesh", e))?;
    let mut driver = Explicit::new(&solid, 0.0);
    driver.damping = cf.positive("fem.damping", fs.damping, true)?;
    let set = |key: &str, name: &str| -> Result<Vec<u32>, CaseError> {
        solid.mesh.node_sets.get(name).cloned().ok_or_else(|| {
            let known: Vec<&str> = solid.mesh.node_sets.keys().map(|s| s.as_str()).collect();
            cf.err(
                key,
                format!(
                    "names no node set \"{name}\"; the mesh has {}",
                    known.join(", ")
                ),
            )
        })
    };
    let mut reaction_groups = vec![];
    for (k, c) in fs.constraints.iter().enumerate() {
        let key = format!("fem.constraints[{k}]");
        let nodes = set(&format!("{key}.set"), &c.set)?;
        if let Some(v) = &c.velocity {
            if v.len() != c.components.len() {
                return Err(cf.err(
                    &format!("{key}.velocity"),
                    format!(
                        "has {} values for {} components",
                        v.len(),
                        c.components.len()
                    ),
                ));
            }
        }
        for (q, comp) in c.components.iter().enumerate() {
            let axis = match comp.as_str() {
                "x" => 0,
                "y" => 1,
                "z" if d == 3 => 2,
                other => {
                    return Err(cf.err(
                        &format!("{key}.components"),
                        format!(
                            "has \"{other}\"; allowed are {}",
                            if d == 2 {
                                "\"x\", \"y\""
                            } else {
                                "\"x\", \"y\", \"z\""
                            }
                        ),
                    ))
                }
            };
            let v = c.velocity.as_ref().map_or(0.0, |v| v[q]);
            let start = driver.constraints.len();
            driver.constrain(&nodes, axis, v);
            reaction_groups.push((format!("{}_{comp}", c.set), start..driver.constraints.len()));
        }
    }
    for (k, t) in fs.tractions.iter().enumerate() {
        let key = format!("fem.tractions[{k}]");
        let nodes = set(&format!("{key}.set"), &t.set)?;
        let tv = D::v_from(&cf.vector(&format!("{key}.traction"), &t.traction, d)?);
        driver.add_traction(&solid, &nodes, tv);
    }
    if let Some(init) = &fs.initial {
        if init.angular_velocity.is_some() {
            return Err(cf.err(
                "fem.initial.angular_velocity",
                "finite element nodes have no rotations; give displacement and velocity",
            ));
        }
        let fields = InitialFields::parse(cf, "fem.initial", init, d, 0)?;
        for a in 0..solid.mesh.nodes.len() {
            let x = solid.mesh.nodes[a];
            if !fields.applies(x, d) {
                continue;
            }
            if let Some(u) = fields.eval(cf, &fields.displacement, "displacement", x)? {
                solid.u[a] = D::v_from(&u);
            }
            if let Some(v) = fields.eval(cf, &fields.velocity, "velocity", x)? {
                solid.v[a] = D::v_from(&v);
            }
        }
    }
    let mut probes = vec![];
    for (k, p) in fs.probes.iter().enumerate() {
        let x = cf.vector(&format!("fem.probes[{k}].point"), &p.point, d)?;
        let a = (0..solid.mesh.nodes.len())
            .min_by(|&a, &b| {
                let dist = |n: usize| {
                    (0..d)
                        .map(|q| (solid.mesh.nodes[n][q] - x[q]).powi(2))
                        .sum::<f64>()
                };
                dist(a).total_cmp(&dist(b))
            })
            .unwrap_or(0);
        probes.push((p.name.clone(), a as u32));
    }
    let safety = fs.safety_factor.unwrap_or(0.9);
    if !(safety > 0.0 && safety <= 0.9) {
        return Err(cf.err(
            "fem.safety_factor",
            format!("is {safety}; allowed is 0 < value <= 0.9"),
        ));
    }
    Ok(crate::fem::FeBody {
        solid,
        driver,
        probes,
        reaction_groups,
        safety,
        body_force_applied: false,
    })
}
