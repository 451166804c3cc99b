//! Gmsh meshes, format 4.1 (ASCII and binary). Nodes, elements and entities are read with
//! the mshio crate; `$PhysicalNames`, which mshio skips, is read here (it is text in both
//! formats). Every physical group becomes a named node set: the nodes of the group's
//! elements (lines for a physical curve, faces for a physical surface, ...).

use crate::fem::element::{point_gradients, ElementKind};
use crate::fem::mesh::Mesh;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

/// Why a Gmsh file cannot be read: the file, and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {problem}")]
pub struct GmshError {
    pub path: String,
    pub problem: GmshProblem,
}

#[derive(Debug, thiserror::Error)]
pub enum GmshProblem {
    #[error("cannot read the file: {0}")]
    Read(std::io::Error),
    #[error("not a readable Gmsh 4.1 mesh: {0}")]
    Parse(String),
    #[error("Gmsh format {0} is not supported; save as format 4.1 (gmsh -format msh41)")]
    Version(f64),
    #[error("no ${0} section")]
    Missing(&'static str),
    #[error("element refers to unknown node {0}")]
    UnknownNode(u64),
    #[error(
        "element type {element_type} (entity {entity} of dimension {entity_dimension}) is not \
         supported; lithos reads {allowed} meshes of one type"
    )]
    ElementType {
        element_type: String,
        entity: i32,
        entity_dimension: i32,
        allowed: String,
    },
    #[error("mixed element types ({0} and {1}); lithos reads meshes of one type")]
    Mixed(&'static str, &'static str),
    #[error("no {dimension}D elements (a {dimension}D case needs {needs})")]
    NoElements {
        dimension: usize,
        needs: &'static str,
    },
}

/// Reads a Gmsh 4.1 mesh whose volume elements (surface elements in 2D) are of one type among
/// T3, Q4 (2D) and T4, H8 (3D). 2D elements numbered clockwise are renumbered
/// counter-clockwise.
pub fn read_msh(path: &Path, dimension: usize) -> Result<Mesh, GmshError> {
    let err = |problem| GmshError {
        path: path.display().to_string(),
        problem,
    };
    let bytes = std::fs::read(path).map_err(|e| err(GmshProblem::Read(e)))?;
    let msh = mshio::parse_msh_bytes(&bytes).map_err(|e| err(GmshProblem::Parse(e.to_string())))?;
    if msh.header.version < 4.1 {
        return Err(err(GmshProblem::Version(msh.header.version as f64)));
    }
    let names = physical_names(&bytes);
    let nodes_sec = msh
        .data
        .nodes
        .as_ref()
        .ok_or_else(|| err(GmshProblem::Missing("Nodes")))?;
    let elems_sec = msh
        .data
        .elements
        .as_ref()
        .ok_or_else(|| err(GmshProblem::Missing("Elements")))?;
    // node tag -> index
    let mut nodes = vec![];
    let mut index: HashMap<u64, u32> = HashMap::new();
    let sparse = nodes_sec.node_blocks.iter().any(|b| b.node_tags.is_some());
    for b in &nodes_sec.node_blocks {
        let offset = nodes.len();
        if let Some(tags) = &b.node_tags {
            for (tag, &i) in tags {
                index.insert(*tag, (offset + i) as u32);
            }
        }
        for n in &b.nodes {
            nodes.push([n.x, n.y, if dimension == 2 { 0.0 } else { n.z }]);
        }
    }
    let node_index = |tag: u64| -> Result<u32, GmshError> {
        let i = if sparse {
            index.get(&tag).copied()
        } else {
            tag.checked_sub(nodes_sec.min_node_tag)
                .map(|i| i as u32)
                .filter(|&i| (i as usize) < nodes.len())
        };
        i.ok_or_else(|| err(GmshProblem::UnknownNode(tag)))
    };
    // entity (dim, tag) -> physical tags
    let mut phys: HashMap<(i32, i32), Vec<i32>> = HashMap::new();
    if let Some(ent) = &msh.data.entities {
        for p in &ent.points {
            phys.insert((0, p.tag), p.physical_tags.clone());
        }
        for c in &ent.curves {
            phys.insert((1, c.tag), c.physical_tags.clone());
        }
        for s in &ent.surfaces {
            phys.insert((2, s.tag), s.physical_tags.clone());
        }
        for v in &ent.volumes {
            phys.insert((3, v.tag), v.physical_tags.clone());
        }
    }
    let mut kind: Option<ElementKind> = None;
    let mut conn = vec![];
    let mut sets: BTreeMap<String, BTreeSet<u32>> = BTreeMap::new();
    for b in &elems_sec.element_blocks {
        let mut block_nodes = vec![];
        for e in &b.elements {
            for &t in &e.nodes {
                block_nodes.push(node_index(t)?);
            }
        }
        if b.entity_dim as usize == dimension {
            // (mshio's element types are numbered by Gmsh's codes)
            let code = b.element_type as i32;
            let known = ElementKind::ALL
                .into_iter()
                .find(|k| k.gmsh_type() == code && k.dimension() == dimension);
            let Some(k) = known else {
                let allowed: Vec<&str> = ElementKind::ALL
                    .iter()
                    .filter(|k| k.dimension() == dimension)
                    .map(|k| k.name())
                    .collect();
                return Err(err(GmshProblem::ElementType {
                    element_type: format!("{:?}", b.element_type),
                    entity: b.entity_tag,
                    entity_dimension: b.entity_dim,
                    allowed: allowed.join(" or "),
                }));
            };
            if kind.is_some_and(|k0| k0 != k) {
                return Err(err(GmshProblem::Mixed(
                    kind.map(|k| k.name()).unwrap_or(""),
                    k.name(),
                )));
            }
            kind = Some(k);
            conn.extend_from_slice(&block_nodes);
        }
        for &pt in phys
            .get(&(b.entity_dim, b.entity_tag))
            .into_iter()
            .flatten()
        {
            let name = names
                .get(&(b.entity_dim, pt.abs()))
                .cloned()
                .unwrap_or_else(|| format!("physical_{}_{}", b.entity_dim, pt.abs()));
            sets.entry(name)
                .or_default()
                .extend(block_nodes.iter().copied());
        }
    }
    let kind = kind.ok_or_else(|| {
        err(GmshProblem::NoElements {
            dimension,
            needs: if dimension == 2 {
                "triangles or quadrangles"
            } else {
                "tetrahedra or hexahedra"
            },
        })
    })?;
    let mut mesh = Mesh {
        kind,
        nodes,
        connectivity: conn,
        node_sets: sets
            .into_iter()
            .map(|(k, v)| (k, v.into_iter().collect()))
            .collect(),
    };
    mesh.node_sets
        .insert("all".into(), (0..mesh.nodes.len() as u32).collect());
    if dimension == 2 {
        orient_counter_clockwise(&mut mesh);
    }
    Ok(mesh)
}

/// Renumbers 2D elements whose Jacobian is negative (a surface meshed with its normal along
/// -z) so that they run counter-clockwise.
fn orient_counter_clockwise(mesh: &mut Mesh) {
    let npe = mesh.kind.nodes();
    let q = mesh.kind.quadrature()[0];
    for e in 0..mesh.elements() {
        let x = mesh.element_coords(e);
        if point_gradients(mesh.kind, &x, &q).is_none() {
            let c = &mut mesh.connectivity[e * npe..(e + 1) * npe];
            c.swap(1, npe - 1);
        }
    }
}

/// `(dim, tag) -> name` from the text section `$PhysicalNames`.
fn physical_names(bytes: &[u8]) -> HashMap<(i32, i32), String> {
    let mut out = HashMap::new();
    let key = b"$PhysicalNames";
    let Some(start) = bytes.windows(key.len()).position(|w| w == key) else {
        return out;
    };
    let text = String::from_utf8_lossy(&bytes[start..(start + (1 << 16)).min(bytes.len())]);
    let mut lines = text.lines().skip(1);
    let n: usize = lines
        .next()
        .and_then(|l| l.trim().parse().ok())
        .unwrap_or(0);
    for line in lines.take(n) {
        let mut it = line.splitn(3, ' ');
        let (d, t, name) = (it.next(), it.next(), it.next());
        if let (Some(d), Some(t), Some(name)) = (d, t, name) {
            if let (Ok(d), Ok(t)) = (d.trim().parse(), t.trim().parse()) {
                out.insert((d, t), name.trim().trim_matches('"').to_string());
            }
        }
    }
    out
}
