//! The `[coupling]` section: the particle region Omega_D and the coupling's options (Sec. 5).

use crate::io::case::{or, CaseError, CaseFile};
use crate::math::Dim;

/// The `[coupling] particle_region`: a box, or a polygon in 2D.
pub(super) fn particle_region<D: Dim>(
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
            if (0..D::D).any(|k| hi[k] <= lo[k]) {
                return Err(cf.err(&format!("{key}.max"), "must exceed min in every component"));
            }
            let mut a = [0.0; 3];
            let mut b = [0.0; 3];
            a[..D::D].copy_from_slice(lo);
            b[..D::D].copy_from_slice(hi);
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
pub(super) fn coupling_options(
    cs: &crate::io::case::CouplingSection,
) -> crate::coupling::CouplingOptions {
    use crate::coupling::{CouplingOptions, ForceWeighting, MassWeighting, Method};
    use crate::io::case::{CouplingMethodName, ForceWeightingName, MassWeightingName};
    let method = match cs.method {
        CouplingMethodName::Lagrange => Method::Lagrange,
        CouplingMethodName::Penalty => Method::Penalty {
            factor: or(cs.penalty_factor, 0.5),
            stiffness: cs.penalty_stiffness.map(|k| k.get()),
        },
    };
    let force_weighting = match cs.force_weighting {
        ForceWeightingName::PerContact => ForceWeighting::PerContact,
        ForceWeightingName::PerParticle => ForceWeighting::PerParticle,
    };
    let mass_weighting = match cs.mass_weighting {
        MassWeightingName::Complement => MassWeighting::Complement,
        MassWeightingName::Local => MassWeighting::Local,
    };
    let mut o = CouplingOptions {
        method,
        force_weighting,
        mass_weighting,
        ..Default::default()
    };
    if let Some(t) = cs.slave_threshold {
        o.slave_threshold = t.get();
    }
    o
}
