//! The generator's input from a `[specimen]` section.

use crate::io::case::{CaseError, CaseFile};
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
            if !exponent.is_finite() {
                return Err(cf.err("specimen.sizes.exponent", "is not finite"));
            }
            SizeDistribution::PowerLaw { min, max, exponent }
        }
        Sizes::List => {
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
    };
    let n = s.target_porosity;
    if !(n > 0.0 && n < 1.0) {
        return Err(cf.err(
            "specimen.target_porosity",
            format!("is {n}; allowed is 0 < value < 1"),
        ));
    }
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
