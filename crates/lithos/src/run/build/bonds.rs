//! The `[bonds]` section: the bond law and which pairs are bonded (the gap rule or a file).

use crate::dem::contact::BondLaw;
use crate::io::case::{or, CaseError, CaseFile};
use crate::math::Dim;
use crate::world::World;

pub(super) fn read_bond_file<D: Dim>(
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

/// The bond law of `[bonds]` and the bonds: between neighbours within the gap, or listed in a
/// file (eqs. 19-24).
pub(super) fn add_bonds<D: Dim>(
    cf: &CaseFile,
    w: &mut World<D>,
    b: &crate::io::case::BondSection,
) -> Result<(), CaseError> {
    // eq. (59): sigma_c r^(D-1) / R_n is a property of the packing, so the strengths found
    // on particles of mean radius r_ref give the same rock on particles of mean radius r when
    // scaled by (r / r_ref)^(D-1)
    let scale = match b.strength_reference_radius {
        None => 1.0,
        Some(r_ref) => {
            let p = &w.particles;
            if p.is_empty() {
                return Err(cf.err(
                    "bonds.strength_reference_radius",
                    "scales the strengths to the particles' mean radius, but the case has none",
                ));
            }
            let mean = p.radius.iter().sum::<f64>() / p.len() as f64;
            let s = (mean / r_ref.get()).powi(D::D as i32 - 1);
            cf.note(format!(
                "[bonds] strengths scaled by {s:.6} (mean radius {mean:.6e} m against the \
                 reference {:.6e} m): strength_normal {:.6e}, strength_tangential {:.6e}",
                r_ref.get(),
                b.strength_normal.get() * s,
                b.strength_tangential.get() * s
            ));
            s
        }
    };
    let law = BondLaw {
        unbreakable: b.unbreakable,
        ..BondLaw::brittle(
            b.kn.get(),
            b.kt.get(),
            b.strength_normal.get() * scale,
            b.strength_tangential.get() * scale,
            or(b.shear_friction, 0.0),
        )
    };
    if let Some(m) = b.weibull_modulus {
        w.model.bond_strength_scatter = Some(crate::dem::contact::WeibullScatter {
            modulus: m.get(),
            seed: cf.case.seed,
        });
    }
    if let Some(file) = &b.file {
        read_bond_file(cf, w, file, law)?;
    } else {
        match (b.gap, b.gap_absolute) {
            (Some(_), Some(_)) => {
                return Err(cf.err("bonds.gap", "give either gap or gap_absolute, not both"))
            }
            (_, Some(g)) => {
                w.create_bonds(g.get(), true, law);
            }
            (g, None) => {
                w.create_bonds(or(g, 0.0), false, law);
            }
        };
    }
    Ok(())
}
