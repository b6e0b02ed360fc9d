//! Meshes and materials that several tests build by hand.
use serde_json::{json, Value};
use shared::Material;

/// Young's modulus of the tests' steel, Pa.
pub const E_STEEL: f64 = 2.0e11;
/// Poisson's ratio of the tests' steel.
pub const NU_STEEL: f64 = 0.3;
/// Density of the tests' steel, kg/m³.
pub const RHO_STEEL: f64 = 7800.0;

/// The tests' isotropic steel: E = 2e11 Pa, ν = 0.3, ρ = 7800 kg/m³.
pub fn steel() -> Material {
    Material::Isotropic {
        E: E_STEEL,
        nu: NU_STEEL,
        rho: RHO_STEEL,
    }
}

/// An orthotropic material whose stiffness is not positive definite (ν12² E2/E1 = 81 > 1), for the
/// checks that refuse it.
pub fn non_positive_definite_ply() -> Material {
    Material::Orthotropic {
        E1: 1.0,
        E2: 100.0,
        E3: 1.0,
        G12: 1.0,
        G13: 1.0,
        G23: 1.0,
        nu12: 0.9,
        nu13: 0.0,
        nu23: 0.0,
        rho: 1.0,
    }
}

/// A `b` × `h` rectangle centred on the origin, `nx` × `ny` counter-clockwise 4-node quadrilaterals of
/// the tests' steel (material `"steel"`), as the mesh JSON of the wire contract (nodes row by row from
/// the lower-left corner).
pub fn rectangle_json(b: f64, h: f64, nx: usize, ny: usize) -> Value {
    let mut nodes = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            nodes.push(json!([
                -b / 2.0 + b * i as f64 / nx as f64,
                -h / 2.0 + h * j as f64 / ny as f64
            ]));
        }
    }
    let n = |i: usize, j: usize| j * (nx + 1) + i;
    let mut elements = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            elements.push(json!({
                "nodes": [n(i, j), n(i + 1, j), n(i + 1, j + 1), n(i, j + 1)],
                "material": "steel"
            }));
        }
    }
    json!({
        "nodes": nodes,
        "elements": elements,
        "materials": {
            "steel": { "kind": "isotropic", "E": E_STEEL, "nu": NU_STEEL, "rho": RHO_STEEL }
        }
    })
}
