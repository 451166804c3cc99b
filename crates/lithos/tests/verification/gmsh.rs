//! Gmsh 4.1 meshes (ASCII and binary) with physical groups as named node sets.

use lithos::fem::element::ElementKind;
use lithos::fem::material::Kinematics2D;
use lithos::fem::solid::Solid;
use lithos::io::gmsh::read_msh;
use lithos::{D2, D3};
use std::path::Path;

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn a_gmsh_quadrangle_mesh_is_read_with_its_sets_in_ascii_and_binary() {
    let a = read_msh(&data("plate_q4.msh"), 2).unwrap();
    let b = read_msh(&data("plate_q4_bin.msh"), 2).unwrap();
    for m in [&a, &b] {
        assert_eq!(m.kind, ElementKind::Quad4);
        assert_eq!(m.elements(), 8 * 4);
        assert_eq!(m.nodes.len(), 9 * 5);
        assert_eq!(m.node_sets["left"].len(), 5);
        assert_eq!(m.node_sets["bottom"].len(), 9);
        assert_eq!(m.node_sets["plate"].len(), 45);
        assert!(m.node_sets["left"]
            .iter()
            .all(|&n| m.nodes[n as usize][0].abs() < 1e-12));
        assert!(m.node_sets["right"]
            .iter()
            .all(|&n| (m.nodes[n as usize][0] - 0.2).abs() < 1e-12));
        assert!(m.node_sets["top"]
            .iter()
            .all(|&n| (m.nodes[n as usize][1] - 0.1).abs() < 1e-12));
        // every element is valid and counter-clockwise; the lumped mass is the plate's
        let s = Solid::<D2, _>::new(
            m.clone(),
            super::fem_elements::steel(Some(Kinematics2D::PlaneStress)),
        )
        .unwrap();
        let mass: f64 = s.lumped_mass().iter().sum();
        assert!((mass / (7800.0 * 0.2 * 0.1) - 1.0).abs() < 1e-12);
    }
    // ASCII holds 16 digits, binary the exact doubles
    for (p, q) in a.nodes.iter().zip(&b.nodes) {
        assert!((0..3).all(|k| (p[k] - q[k]).abs() < 1e-15));
    }
    assert_eq!(a.connectivity, b.connectivity);
}

#[test]
fn a_gmsh_tetrahedron_mesh_is_read_with_its_face_sets() {
    let m = read_msh(&data("block_t4.msh"), 3).unwrap();
    assert_eq!(m.kind, ElementKind::Tet4);
    assert!(m.elements() > 50);
    assert!(m.node_sets["xmin"]
        .iter()
        .all(|&n| m.nodes[n as usize][0].abs() < 1e-12));
    assert!(m.node_sets["xmax"]
        .iter()
        .all(|&n| (m.nodes[n as usize][0] - 0.1).abs() < 1e-12));
    let s = Solid::<D3, _>::new(m, super::fem_elements::steel(None)).unwrap();
    let mass: f64 = s.lumped_mass().iter().sum();
    assert!((mass / (7800.0 * 1e-3) - 1.0).abs() < 1e-12, "{mass}");
}

#[test]
fn wrong_meshes_are_refused_with_a_reason() {
    let e = read_msh(&data("plate_q4.msh"), 3).unwrap_err();
    let e = e.to_string();
    assert!(e.contains("no 3D elements"), "{e}");
    let e = read_msh(&data("plate.geo"), 2).unwrap_err();
    let e = e.to_string();
    assert!(e.contains("not a readable Gmsh"), "{e}");
    let e = read_msh(&data("missing.msh"), 2).unwrap_err();
    let e = e.to_string();
    assert!(e.contains("cannot read"), "{e}");
}
