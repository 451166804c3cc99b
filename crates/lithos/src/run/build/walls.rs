//! The `[[walls]]`: rigid planes with their own contact law (default: the particles').

use super::opt_vec;
use crate::dem::contact::ContactLaw;
use crate::dem::walls::Wall;
use crate::io::case::{CaseError, CaseFile};
use crate::math::{Dim, Vector};
use crate::world::World;

/// Adds the case's walls to the world; `contact` is the particles' law.
pub(super) fn add_walls<D: Dim>(
    cf: &CaseFile,
    w: &mut World<D>,
    contact: &ContactLaw,
) -> Result<(), CaseError> {
    let d = D::D;
    for (k, ws) in cf.case.walls.iter().enumerate() {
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
        let law = match contact.linear_stiffness() {
            Some((kn, kt)) => ContactLaw::linear(
                cf.positive(&format!("{key}.kn"), ws.kn.unwrap_or(kn), false)?,
                cf.positive(&format!("{key}.kt"), ws.kt.unwrap_or(kt), true)?,
                friction,
            ),
            // a wall of the particles' material, R* = r
            None => {
                if ws.kn.is_some() || ws.kt.is_some() {
                    return Err(cf.err(
                        &format!("{key}.kn"),
                        "is a linear contact's stiffness; with [contact] model = \"hertz_mindlin\" \
                         a wall touches with the particles' Young's modulus and Poisson's ratio",
                    ));
                }
                ContactLaw {
                    friction,
                    ..*contact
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
    Ok(())
}
