//! Bad meshes give one clear error naming the field, never a panic.
mod common;
use common::*;
use section_service::analyze;
use shared::api::SectionOptions;
use shared::{Material, Mesh};

fn good() -> Mesh {
    rect(1.0, 1.0, 2, 2, Kind::Q4, iso(1.0, 0.3, 1.0))
}

fn err(mesh: &Mesh) -> (String, Option<String>, String) {
    let e = analyze(mesh, &SectionOptions::default()).expect_err("the mesh must be rejected");
    let i = e.info();
    (i.code.clone(), i.field.clone(), i.message.clone())
}

fn expect(mesh: &Mesh, code: &str, field: &str) {
    let (c, f, msg) = err(mesh);
    assert_eq!(c, code, "message: {msg}");
    assert_eq!(f.as_deref(), Some(field), "message: {msg}");
    assert!(!msg.is_empty());
}

#[test]
fn good_mesh_is_accepted() {
    assert!(analyze(&good(), &SectionOptions::default()).is_ok());
}

#[test]
fn empty_mesh() {
    let mut m = good();
    m.elements.clear();
    expect(&m, "empty_mesh", "elements");
    m.nodes.clear();
    expect(&m, "empty_mesh", "nodes");
}

#[test]
fn nan_coordinate() {
    let mut m = good();
    m.nodes[4][1] = f64::NAN;
    expect(&m, "non_finite_coordinate", "nodes[4]");
}

#[test]
fn infinite_coordinate() {
    let mut m = good();
    m.nodes[2][0] = f64::INFINITY;
    expect(&m, "non_finite_coordinate", "nodes[2]");
}

#[test]
fn node_index_out_of_range() {
    let mut m = good();
    m.elements[3].nodes[2] = 99;
    expect(&m, "node_index_out_of_range", "elements[3].nodes[2]");
}

#[test]
fn wrong_node_count() {
    let mut m = good();
    m.elements[1].nodes.pop();
    m.elements[1].nodes.pop();
    expect(&m, "invalid_node_count", "elements[1].nodes");
    m.elements[1].nodes = vec![0, 1, 2, 3, 4];
    expect(&m, "invalid_node_count", "elements[1].nodes");
}

#[test]
fn repeated_node_in_element() {
    let mut m = good();
    m.elements[0].nodes[3] = m.elements[0].nodes[0];
    expect(&m, "repeated_node", "elements[0].nodes[3]");
}

#[test]
fn unknown_material() {
    let mut m = good();
    m.elements[2].material = "steel".into();
    expect(&m, "unknown_material", "elements[2].material");
}

#[test]
fn inverted_element() {
    // clockwise node order: negative Jacobian everywhere
    let mut m = good();
    m.elements[1].nodes.reverse();
    expect(&m, "inverted_element", "elements[1].nodes");
}

#[test]
fn inverted_at_one_corner_only() {
    // A non-convex quadrilateral: positive area, but the Jacobian is negative at the re-entrant corner.
    let mut m = good();
    // element 0 has corners (nodes 0, 1, 4, 3) = (-½,-½), (0,-½), (0,0), (-½,0); push node 4 (shared) far
    // toward node 0, making element 0 re-entrant at that corner
    m.nodes[4] = [-0.4, -0.4];
    let (c, f, _) = err(&m);
    assert_eq!(c, "inverted_element");
    assert_eq!(f.as_deref(), Some("elements[0].nodes"));
}

#[test]
fn degenerate_element() {
    // three collinear corners of a triangle: zero area
    let mut m = good();
    // node 2 is (0.5, -0.5): put the two new nodes on the same line
    m.nodes.push([1.5, -0.5]);
    m.nodes.push([2.5, -0.5]);
    let n = m.nodes.len();
    m.elements.push(shared::Element {
        nodes: vec![2, n - 2, n - 1],
        material: "m".into(),
        theta1_deg: 0.0,
        theta3_deg: 0.0,
    });
    expect(&m, "degenerate_element", "elements[4].nodes");
}

#[test]
fn dangling_node() {
    let mut m = good();
    m.nodes.push([5.0, 5.0]);
    expect(&m, "unused_node", "nodes[9]");
}

#[test]
fn disconnected_regions() {
    let mut m = good();
    let base = m.nodes.len();
    for p in [[3.0, 0.0], [4.0, 0.0], [4.0, 1.0], [3.0, 1.0]] {
        m.nodes.push(p);
    }
    m.elements.push(shared::Element {
        nodes: vec![base, base + 1, base + 2, base + 3],
        material: "m".into(),
        theta1_deg: 0.0,
        theta3_deg: 0.0,
    });
    expect(&m, "disconnected_mesh", "elements[4]");
}

#[test]
fn poisson_ratio_out_of_range() {
    for nu in [0.5, 0.7, -1.0, -1.5] {
        let mut m = good();
        m.materials.insert("m".into(), iso(1.0, nu, 1.0));
        expect(&m, "invalid_poisson_ratio", "materials.m.nu");
    }
}

#[test]
fn non_positive_definite_material() {
    let mut m = good();
    m.materials
        .insert("m".into(), test_support::non_positive_definite_ply());
    expect(&m, "not_positive_definite", "materials.m");
    let mut c = vec![0.0; 21];
    // diagonal entries of rows 0..5 in the upper-triangle layout: 0, 6, 11, 15, 18, 20
    for k in [0, 6, 11, 15, 18, 20] {
        c[k] = 1.0;
    }
    c[1] = 2.0; // C12 > sqrt(C11 C22)
    m.materials
        .insert("m".into(), Material::Anisotropic { C: c, rho: 1.0 });
    expect(&m, "not_positive_definite", "materials.m");
}

#[test]
fn non_positive_modulus_and_density() {
    let mut m = good();
    m.materials.insert("m".into(), iso(-1.0, 0.3, 1.0));
    expect(&m, "invalid_modulus", "materials.m.E");
    m.materials.insert("m".into(), iso(1.0, 0.3, -2.0));
    expect(&m, "invalid_density", "materials.m.rho");
}

#[test]
fn non_finite_ply_angle() {
    let mut m = good();
    m.elements[3].theta3_deg = f64::NAN;
    expect(&m, "non_finite_angle", "elements[3].theta3_deg");
}

#[test]
fn inverted_and_folded_quad16_elements() {
    // A clockwise Q16 (the wire order reversed consistently: corners 0 3 2 1, edges reversed, interior
    // likewise) has a negative Jacobian everywhere; one with an edge node dragged past the next corner
    // keeps a positive area but folds its bottom edge, so the Jacobian changes sign inside: both are
    // rejected naming the element.
    use section_service::mesh::{self, reverse_orientation, ElementKind};
    let good =
        || mesh::rectangle(2.0, 1.0, 2, 1, ElementKind::Quad16, "m", iso(1.0, 0.3, 1.0)).unwrap();
    assert!(analyze(&good(), &SectionOptions::default()).is_ok());
    let mut m = good();
    reverse_orientation(&mut m.elements[1].nodes);
    let (c, f, msg) = err(&m);
    assert_eq!(c, "inverted_element", "{msg}");
    assert_eq!(f.as_deref(), Some("elements[1].nodes"));
    assert!(msg.contains("element 1"), "{msg}");
    let mut m = good();
    // element 0 spans x in [-1, 0]; its first bottom edge node (x = -2/3) moved to x = 0.3, beyond
    // corner 1 at x = 0 (the node belongs to element 0 only)
    let node = m.elements[0].nodes[4];
    m.nodes[node][0] = 0.3;
    let (c, f, msg) = err(&m);
    assert_eq!(c, "inverted_element", "{msg}");
    assert_eq!(f.as_deref(), Some("elements[0].nodes"));
}
