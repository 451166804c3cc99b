//! The generator's input from a `[specimen]` section.

use crate::io::case::{or, CaseError, CaseFile, Positive};
use crate::math::Dim;

/// The generator's input from a `[specimen]` section, with the particles' density.
pub fn specimen_spec<D: Dim>(
    cf: &CaseFile,
    s: &crate::io::case::SpecimenSection,
    density: f64,
) -> Result<crate::specimen::generate::SpecimenSpec, CaseError> {
    use crate::io::case::{
        Placement as PlacementName, SizeDistribution as Sizes, SpecimenShapeName as Shape,
    };
    use crate::specimen::generate::{Placement, SizeDistribution, SpecimenShape, SpecimenSpec};
    let d = D::D;
    let z = &s.sizes;
    let bound = |name: &str, v: Option<Positive>| -> Result<f64, CaseError> {
        let key = format!("specimen.sizes.{name}");
        match v {
            Some(x) => Ok(x.get()),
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
    let sizes = match z.distribution {
        Sizes::Uniform => {
            let (min, max) = range()?;
            SizeDistribution::Uniform { min, max }
        }
        Sizes::LogUniform => {
            let (min, max) = range()?;
            SizeDistribution::LogUniform { min, max }
        }
        Sizes::ByVolume => {
            let (min, max) = range()?;
            SizeDistribution::ByVolume {
                min,
                max,
                dimension: d,
            }
        }
        Sizes::PowerLaw => {
            let (min, max) = range()?;
            let exponent = z.exponent.ok_or_else(|| {
                cf.err(
                    "specimen.sizes.exponent",
                    "is required for distribution = \"power_law\"",
                )
            })?;
            SizeDistribution::PowerLaw {
                min,
                max,
                exponent: exponent.get(),
            }
        }
        Sizes::List => {
            let values = |v: &Option<Vec<Positive>>| -> Vec<f64> {
                v.iter().flatten().map(|x| x.get()).collect()
            };
            let radii = values(&z.radii);
            if radii.is_empty() {
                return Err(cf.err(
                    "specimen.sizes.radii",
                    "is required (a non-empty list of radii, m) for distribution = \"list\"",
                ));
            }
            let weights = values(&z.weights);
            if !weights.is_empty() && weights.len() != radii.len() {
                return Err(cf.err(
                    "specimen.sizes.weights",
                    format!("has {} entries for {} radii", weights.len(), radii.len()),
                ));
            }
            SizeDistribution::List { radii, weights }
        }
    };
    let n = s.target_porosity.get();
    let shape = match (s.shape.unwrap_or(Shape::Box), d) {
        (Shape::Box, _) => SpecimenShape::Box,
        (Shape::Circle, 2) => SpecimenShape::Circle,
        (Shape::Cylinder, 3) => SpecimenShape::Cylinder,
        (Shape::Disc, 3) => SpecimenShape::Disc,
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
    let placement = match s.placement.unwrap_or(PlacementName::Front) {
        PlacementName::Front => Placement::Front,
        PlacementName::Random => Placement::Random,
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
        lo: s.min.to_vec(),
        hi: s.max.to_vec(),
        shape,
        sizes,
        target_porosity: n,
        density,
        seed: cf.case.seed,
        max_mean_overlap: or(s.max_mean_overlap, 1e-3),
        sphere_2d: cf.case.sphere_inertia_2d,
    })
}
