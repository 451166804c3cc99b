//! The `[[tools]]`: rigid tools (`dem::tool`) from an outline, an STL mesh or a cone, with
//! their motion (constants, expressions of t, or the cutter head preset) and contact law.

use crate::dem::contact::ContactLaw;
use crate::dem::tool::{cone_mesh, deepest_vertex, Tool, ToolMotion, ToolShape};
use crate::io::case::{or, CaseError, CaseFile, TimeFunction, ToolSection};
use crate::io::expr::Expr;
use crate::math::{Dim, Vector};
use crate::world::World;
use std::sync::Arc;

/// The paper's tool-rock contact (Sec. 8): k_n = 50 GPa, mu = 0.4.
pub const PAPER_TOOL_KN: f64 = 5e10;
pub const PAPER_TOOL_FRICTION: f64 = 0.4;

/// A time function evaluated at t (an expression that fails gives NaN, which the step's
/// check stops as not finite).
fn time_function(
    cf: &CaseFile,
    key: &str,
    f: &TimeFunction,
) -> Result<Arc<dyn Fn(f64) -> f64 + Send + Sync>, CaseError> {
    match f {
        TimeFunction::Constant(c) => {
            let c = *c;
            Ok(Arc::new(move |_| c))
        }
        TimeFunction::Expression(s) => {
            let e = Expr::parse(s, &cf.case.constants).map_err(|e| cf.err(key, e.to_string()))?;
            let v0 = e
                .eval([0.0; 3], 0.0)
                .map_err(|e| cf.err(key, e.to_string()))?;
            if !v0.is_finite() {
                return Err(cf.err(key, format!("\"{s}\" is {v0} at t = 0")));
            }
            Ok(Arc::new(move |t| e.eval([0.0; 3], t).unwrap_or(f64::NAN)))
        }
    }
}

fn unit<D: Dim>(
    cf: &CaseFile,
    key: &str,
    v: Option<&[f64]>,
    default: [f64; 3],
) -> Result<D::V, CaseError> {
    let v = D::v_from(v.unwrap_or(&default[..D::D]));
    let n = v.norm();
    if n == 0.0 {
        return Err(cf.err(key, "is the zero vector"));
    }
    Ok(v * (1.0 / n))
}

/// Vertices and facets (2D: none, the outline's order).
type Surface = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// The surface at t = 0 in world coordinates: vertices and facets.
fn surface<D: Dim>(cf: &CaseFile, key: &str, ts: &ToolSection) -> Result<Surface, CaseError> {
    let given = [ts.vertices.is_some(), ts.stl.is_some(), ts.cone.is_some()];
    if given.iter().filter(|&&g| g).count() != 1 {
        return Err(cf.err(
            key,
            if D::D == 2 {
                "give the tool's outline: vertices = [[x, y], ...] (m)"
            } else {
                "give the tool's surface: stl = \"FILE.stl\" or a [tools.cone] section (one of them)"
            },
        ));
    }
    if let Some(v) = &ts.vertices {
        if D::D == 3 {
            return Err(cf.err(
                &format!("{key}.vertices"),
                "is an outline for a 2D case; a 3D tool is an stl mesh or a [tools.cone]",
            ));
        }
        return Ok((v.iter().map(|p| [p[0], p[1], 0.0]).collect(), vec![]));
    }
    if D::D == 2 {
        return Err(cf.err(
            key,
            "a 2D tool is an outline: vertices = [[x, y], ...] (stl and cone are for 3D cases)",
        ));
    }
    if let Some(c) = &ts.cone {
        let k = format!("{key}.cone.half_angle");
        let half = c.half_angle.get();
        if half >= 90.0 {
            return Err(cf.err(
                &k,
                format!("is {half} degrees; allowed is 0 < half_angle < 90"),
            ));
        }
        let segments = c.segments.unwrap_or(32) as usize;
        if segments < 3 {
            return Err(cf.err(&format!("{key}.cone.segments"), "must be at least 3"));
        }
        let axis = [c.axis[0], c.axis[1], c.axis[2]];
        if axis.iter().all(|a| *a == 0.0) {
            return Err(cf.err(&format!("{key}.cone.axis"), "is the zero vector"));
        }
        return Ok(cone_mesh(
            [c.tip[0], c.tip[1], c.tip[2]],
            axis,
            half.to_radians(),
            c.length.get(),
            segments,
        ));
    }
    let file = ts.stl.as_ref().expect("one of the three");
    let path = cf.resolve(file);
    let k = format!("{key}.stl");
    let mut f = std::fs::File::open(&path)
        .map_err(|e| cf.err(&k, format!("cannot open {}: {e}", path.display())))?;
    let mesh = stl_io::read_stl(&mut f).map_err(|e| {
        cf.err(
            &k,
            format!("{} is not a readable STL file: {e}", path.display()),
        )
    })?;
    let scale = or(ts.stl_scale, 1.0);
    let vertices = mesh
        .vertices
        .iter()
        .map(|v| {
            [
                v[0] as f64 * scale,
                v[1] as f64 * scale,
                v[2] as f64 * scale,
            ]
        })
        .collect();
    let facets = mesh
        .faces
        .iter()
        .map(|t| t.vertices.map(|k| k as u32))
        .collect();
    Ok((vertices, facets))
}

/// Adds the case's tools to the world; `contact` is the particles' law.
pub(super) fn add_tools<D: Dim>(
    cf: &CaseFile,
    w: &mut World<D>,
    contact: &ContactLaw,
) -> Result<(), CaseError> {
    for (i, ts) in cf.case.tools.iter().enumerate() {
        let key = format!("tools[{i}]");
        if w.model.domain.any_periodic() {
            return Err(cf.err(
                &key,
                "tools move in a non-periodic domain only; remove [domain] periodic",
            ));
        }
        let name = ts.name.clone().unwrap_or_else(|| format!("tool{i}"));
        if !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(cf.err(
                &format!("{key}.name"),
                format!("is \"{name}\"; allowed are letters, digits, _ and - (it names history columns)"),
            ));
        }
        let cutting = unit::<D>(
            cf,
            &format!("{key}.cutting_direction"),
            ts.cutting_direction.as_deref(),
            [1.0, 0.0, 0.0],
        )?;
        let normal = unit::<D>(
            cf,
            &format!("{key}.normal_direction"),
            ts.normal_direction.as_deref(),
            [0.0, 1.0, 0.0],
        )?;
        if cutting.dot(normal).abs() > 1e-9 {
            return Err(cf.err(
                &format!("{key}.normal_direction"),
                "must be perpendicular to cutting_direction",
            ));
        }
        let (vertices, facets) = surface::<D>(cf, &key, ts)?;
        if vertices.is_empty() {
            return Err(cf.err(&key, "has no vertices"));
        }
        // the tip: the vertex deepest along the normal (the tool's own rule)
        let tip =
            D::v_from(&vertices[deepest_vertex(vertices.iter().copied(), &normal.to3())][..D::D]);
        // the motion and the centre
        let (centre, motion, axis) = match &ts.cutter_head {
            Some(h) => {
                for (given, k) in [
                    (ts.velocity.is_some(), "velocity"),
                    (ts.angular_velocity.is_some(), "angular_velocity"),
                    (ts.centre.is_some(), "centre"),
                    (ts.axis.is_some(), "axis"),
                ] {
                    if given {
                        return Err(cf.err(
                            &format!("{key}.{k}"),
                            "is set by [tools.cutter_head]; give one or the other",
                        ));
                    }
                }
                let radius = or(h.radius, 0.7);
                let omega = or(h.angular_velocity, 1.6204);
                let swing = or(h.swing_velocity, 0.2);
                let swing_dir = match &h.swing_direction {
                    Some(s) => unit::<D>(
                        cf,
                        &format!("{key}.cutter_head.swing_direction"),
                        Some(s),
                        [0.0; 3],
                    )?,
                    None => cutting,
                };
                // the axis c x n turns the tip (radius below it) along c: (c x n) x (-r n) = r c
                let axis = D::cross(cutting, normal);
                let centre = tip + normal * radius;
                let v = swing_dir * swing;
                (centre, ToolMotion::constant(v, omega), axis)
            }
            None => {
                let centre = ts.centre.as_deref().map_or(tip, D::v_from);
                let axis = if D::D == 2 {
                    if ts.axis.is_some() {
                        return Err(cf.err(
                            &format!("{key}.axis"),
                            "a 2D tool turns about z; remove axis",
                        ));
                    }
                    D::a_from(&[1.0])
                } else {
                    let a = ts.axis.as_deref().unwrap_or(&[0.0, 0.0, 1.0]);
                    if a.iter().all(|c| *c == 0.0) {
                        return Err(cf.err(&format!("{key}.axis"), "is the zero vector"));
                    }
                    D::a_from(a)
                };
                let velocity = match &ts.velocity {
                    None => vec![TimeFunction::Constant(0.0); D::D],
                    Some(v) if v.len() == D::D => v.clone(),
                    Some(v) => {
                        return Err(cf.err(
                            &format!("{key}.velocity"),
                            format!(
                                "has {} components; a {}D case needs {}",
                                v.len(),
                                D::D,
                                D::D
                            ),
                        ))
                    }
                };
                let comps: Vec<_> = velocity
                    .iter()
                    .enumerate()
                    .map(|(k, f)| time_function(cf, &format!("{key}.velocity"), f).map(|g| (k, g)))
                    .collect::<Result<_, _>>()?;
                let spin = time_function(
                    cf,
                    &format!("{key}.angular_velocity"),
                    ts.angular_velocity
                        .as_ref()
                        .unwrap_or(&TimeFunction::Constant(0.0)),
                )?;
                let motion = ToolMotion {
                    velocity: Arc::new(move |t| {
                        let mut v = [0.0; 3];
                        for (k, g) in &comps {
                            v[*k] = g(t);
                        }
                        D::v_from(&v[..D::D])
                    }),
                    spin,
                };
                (centre, motion, axis)
            }
        };
        let relative: Vec<[f64; 3]> = vertices
            .iter()
            .map(|p| {
                let c = centre.to3();
                [p[0] - c[0], p[1] - c[1], p[2] - c[2]]
            })
            .collect();
        let shape = if D::D == 2 {
            let v2: Vec<[f64; 2]> = relative.iter().map(|p| [p[0], p[1]]).collect();
            ToolShape::polygon(&v2)
        } else {
            ToolShape::mesh(&relative, &facets)
        }
        .map_err(|e| cf.err(&key, format!("the tool's surface {e}")))?;
        // the contact law: linear springs of its own, no cohesion
        let kn = or(ts.kn, PAPER_TOOL_KN);
        let ratio = contact
            .linear_stiffness()
            .map_or(1.0, |(kn0, kt0)| kt0 / kn0);
        let law = ContactLaw::linear(
            kn,
            or(ts.kt, kn * ratio),
            or(ts.friction, PAPER_TOOL_FRICTION),
        );
        let mut tool = Tool::new(&name, shape, centre, axis, law, motion);
        tool.ramp = or(ts.ramp_time, 0.0);
        tool.set_directions(cutting, normal);
        w.tools.push(tool);
    }
    Ok(())
}
