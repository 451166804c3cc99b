//! The `[[walls]]`: rigid planes with their own contact law (default: the particles').

use crate::dem::contact::ContactLaw;
use crate::dem::walls::Wall;
use crate::io::case::{or, CaseError, CaseFile};
use crate::math::{Dim, Vector};
use crate::world::World;

/// Adds the case's walls to the world; `contact` is the particles' law.
pub(super) fn add_walls<D: Dim>(
    cf: &CaseFile,
    w: &mut World<D>,
    contact: &ContactLaw,
) -> Result<(), CaseError> {
    for (k, ws) in cf.case.walls.iter().enumerate() {
        let key = format!("walls[{k}]");
        let point = D::v_from(&ws.point);
        let normal = D::v_from(&ws.normal);
        if normal.norm() == 0.0 {
            return Err(cf.err(&format!("{key}.normal"), "is the zero vector"));
        }
        let friction = or(ws.friction, contact.friction);
        let law = match contact.linear_stiffness() {
            Some((kn, kt)) => ContactLaw::linear(or(ws.kn, kn), or(ws.kt, kt), friction),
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
        if let Some(v) = &ws.velocity {
            wall.velocity = D::v_from(v);
        }
        wall.ramp = or(ws.ramp_time, 0.0);
        w.walls.push(wall);
    }
    Ok(())
}
