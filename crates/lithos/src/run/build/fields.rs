//! Initial fields of `[initial]` and `[fem.initial]`: expressions of position.

use crate::dem::particles::Motion;
use crate::io::case::{CaseError, CaseFile};
use crate::io::expr::Expr;
use crate::math::{Dim, Vector};
use crate::world::World;

/// Initial fields of `[initial]` or `[fem.initial]`, parsed once.
pub(super) struct InitialFields {
    pub(super) prefix: &'static str,
    pub(super) velocity: Option<Vec<Expr>>,
    pub(super) displacement: Option<Vec<Expr>>,
    pub(super) angular_velocity: Option<Vec<Expr>>,
    lo: Option<Vec<f64>>,
    hi: Option<Vec<f64>>,
}

impl InitialFields {
    /// `d` components for velocity and displacement, `dr` for the angular velocity.
    pub(super) fn parse(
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
        Ok(Self {
            prefix,
            velocity: parse("velocity", &init.velocity, d)?,
            displacement: parse("displacement", &init.displacement, d)?,
            angular_velocity: parse("angular_velocity", &init.angular_velocity, dr)?,
            lo: init.support_min.as_deref().map(<[f64]>::to_vec),
            hi: init.support_max.as_deref().map(<[f64]>::to_vec),
        })
    }

    /// Whether the fields apply at `x` (inside the support box).
    pub(super) fn applies(&self, x: [f64; 3], d: usize) -> bool {
        (0..d).all(|k| {
            self.lo.as_ref().is_none_or(|l| x[k] >= l[k])
                && self.hi.as_ref().is_none_or(|h| x[k] <= h[k])
        })
    }

    /// Values of one field at `x`, or `None` if the case does not give it.
    pub(super) fn eval(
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

pub(super) fn apply_initial_fields<D: Dim>(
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
