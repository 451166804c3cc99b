//! The finite element subdomain of `[fem]`: mesh, material, constraints, tractions, probes.

use super::fields::InitialFields;
use crate::io::case::{CaseError, CaseFile, Components};
use crate::math::Dim;

/// The finite element subdomain of `[fem]`.
pub(super) fn build_fem<D: Dim>(
    cf: &CaseFile,
    fs: &crate::io::case::FemSection,
) -> Result<crate::fem::FeBody<D>, CaseError> {
    use crate::fem::element::ElementKind;
    use crate::fem::explicit::Explicit;
    use crate::fem::material::{Kinematics2D, LinearElastic};
    use crate::fem::mesh::{cuboid, rectangle};
    use crate::fem::solid::{Integration, Solid, DEFAULT_HOURGLASS};
    let d = D::D;
    let m = &fs.mesh;
    use crate::io::case::{IntegrationName, MeshKindName, Plane};
    let mesh = if m.kind == MeshKindName::Gmsh {
        let p = m
            .path
            .as_ref()
            .ok_or_else(|| cf.err("fem.mesh.path", "is required for kind = \"gmsh\""))?;
        crate::io::gmsh::read_msh(&cf.resolve(p), d).map_err(|e| cf.err("fem.mesh.path", e))?
    } else {
        let need = |key: &str, v: &Option<Components>| -> Result<Components, CaseError> {
            match v {
                Some(v) => Ok(v.clone()),
                None => Err(cf.err(key, format!("is required for kind = \"{}\"", m.kind))),
            }
        };
        let kind = match m.element.and_then(|n| ElementKind::from_name(n.name())) {
            Some(kind) => kind,
            None => {
                return Err(cf.err(
                    "fem.mesh.element",
                    format!(
                        "is required for kind = \"{}\": \"T3\", \"Q4\" (2D), \"T4\", \"H8\" (3D)",
                        m.kind
                    ),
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
        match (m.kind, d) {
            (MeshKindName::Rectangle, 2) => {
                rectangle([lo[0], lo[1]], [hi[0], hi[1]], cells[0], cells[1], kind)
            }
            (MeshKindName::Box, 3) => cuboid(
                [lo[0], lo[1], lo[2]],
                [hi[0], hi[1], hi[2]],
                [cells[0], cells[1], cells[2]],
                kind,
            ),
            (other, _) => {
                return Err(cf.err(
                    "fem.mesh.kind",
                    format!(
                        "is \"{other}\"; a {d}D case allows \"{}\" or \"gmsh\"",
                        if d == 2 { "rectangle" } else { "box" }
                    ),
                ))
            }
        }
        .map_err(|e| cf.err("fem.mesh", e))?
    };
    let kind = mesh.kind;
    let mat = &fs.material;
    let nu = mat.poisson_ratio.get();
    let plane = if d == 2 {
        match mat.plane.unwrap_or(Plane::Strain) {
            Plane::Strain => Some(Kinematics2D::PlaneStrain),
            Plane::Stress => Some(Kinematics2D::PlaneStress),
        }
    } else {
        None
    };
    let material = LinearElastic::new(mat.youngs_modulus.get(), nu, mat.density.get(), plane);
    let quality = mesh.check().map_err(|e| cf.err("fem.mesh", e))?;
    cf.note(format!(
        "mesh: {} {} elements, {} nodes; smallest relative Jacobian {:.3}, worst aspect ratio {:.2}",
        mesh.elements(),
        kind.name(),
        mesh.nodes.len(),
        quality.min_relative_jacobian,
        quality.worst_aspect_ratio
    ));
    let integration = match fs.integration.unwrap_or(IntegrationName::Full) {
        IntegrationName::Full => {
            if fs.hourglass.is_some() {
                return Err(cf.err(
                    "fem.hourglass",
                    "is the coefficient of integration = \"reduced\"; this mesh is integrated in full",
                ));
            }
            Integration::Full
        }
        IntegrationName::Reduced => {
            if !matches!(kind, ElementKind::Quad4 | ElementKind::Hex8) {
                return Err(cf.err(
                    "fem.integration",
                    format!(
                        "is \"reduced\", which Q4 and H8 elements have; {} elements are one-point already (use \"full\")",
                        kind.name()
                    ),
                ));
            }
            Integration::Reduced {
                hourglass: fs.hourglass.map_or(DEFAULT_HOURGLASS, |h| h.get()),
            }
        }
    };
    let mut solid = Solid::<D, LinearElastic>::with_integration(mesh, material, integration)
        .map_err(|e| cf.err("fem.mesh", e))?;
    let mut driver = Explicit::new(&solid, 0.0);
    driver.damping = fs.damping.get();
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
            let axis = comp.index();
            if axis >= d {
                return Err(cf.err(
                    &format!("{key}.components"),
                    format!("has \"{comp}\"; a {d}D case allows \"x\", \"y\""),
                ));
            }
            let v = c.velocity.as_ref().map_or(0.0, |v| v[q]);
            let start = driver.constraints.len();
            driver.constrain(&nodes, axis, v);
            reaction_groups.push((format!("{}_{comp}", c.set), start..driver.constraints.len()));
        }
    }
    for (k, t) in fs.tractions.iter().enumerate() {
        let key = format!("fem.tractions[{k}]");
        let nodes = set(&format!("{key}.set"), &t.set)?;
        let tv = D::v_from(&t.traction);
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
    for p in &fs.probes {
        let x = &p.point;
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

#[cfg(test)]
mod tests {
    /// Every element name the case file accepts is an element type of the library.
    #[test]
    fn every_element_name_is_an_element_type() {
        use crate::fem::element::ElementKind;
        use crate::io::case::ElementName;
        let names: Vec<&str> = ElementName::ALL.iter().map(|n| n.name()).collect();
        assert_eq!(names, ElementKind::NAMES);
        for n in ElementName::ALL {
            assert_eq!(
                ElementKind::from_name(n.name()).map(|k| k.name()),
                Some(n.name())
            );
        }
    }
}
