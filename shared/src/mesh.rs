//! Cross-section mesh and materials, as on the wire (docs/http-api.md "Mesh JSON").
//!
//! Nodes are `(x2, x3)` in metres. Elements list 0-based node indices, counter-clockwise, corner nodes
//! first, then mid-side nodes (edge i joins corner i and corner i+1), then (Q9) the centre node:
//! 3-node and 6-node triangles, 4-, 8- and 9-node quadrilaterals, mixed meshes allowed. Extension of
//! the §3 list: 16-node bicubic quadrilaterals in Gmsh's type-36 order (corners, two nodes per edge
//! from corner i towards corner i+1, then the four interior nodes counter-clockwise from the one
//! nearest corner 0), and 10-node cubic triangles in Gmsh's type-21 order (corners, two nodes per
//! edge from corner i towards corner i+1, then the centroid).
//! `theta1_deg` (layer-plane angle, right-hand rotation about x1 taking (x2, x3) to the ply's tangent and
//! normal) and `theta3_deg` (ply angle, rotation about the ply normal taking x1 toward the ply tangent)
//! follow VABS (`docs/theory/section-analysis.md` §2.8).
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mesh {
    /// Node coordinates `[x2, x3]`, m.
    pub nodes: Vec<[f64; 2]>,
    pub elements: Vec<Element>,
    /// Materials by name. A BTreeMap so that the canonical form (and the content hash) is order-free.
    pub materials: BTreeMap<String, Material>,
    /// Initial twist rate and curvatures of the beam's reference line at this section (rad/m).
    /// Absent, or all three components zero, is a straight, untwisted beam: such a mesh serializes
    /// without the field, so its content hash and its results are those of a mesh that never had it.
    #[serde(default, skip_serializing_if = "InitialCurvature::is_absent")]
    pub initial_curvature: Option<InitialCurvature>,
}

/// Initial curvature of the reference line in the section frame (VABS's `curve_flag` values): `k1` the
/// twist rate (positive when `x2` turns toward `x3` as `x1` grows), `k2` and `k3` the curvatures about
/// `x2` and `x3` (the reference triad turns as `b_i' = k × b_i`). All in rad/m.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialCurvature {
    #[serde(default)]
    pub k1: f64,
    #[serde(default)]
    pub k2: f64,
    #[serde(default)]
    pub k3: f64,
}

impl InitialCurvature {
    /// `[k1, k2, k3]`.
    pub fn as_array(&self) -> [f64; 3] {
        [self.k1, self.k2, self.k3]
    }

    /// All three components are zero (either sign).
    pub fn is_zero(&self) -> bool {
        self.as_array().iter().all(|&k| k == 0.0)
    }

    /// `None` or all zero: the straight, untwisted beam (the field is then left out of the wire form).
    pub fn is_absent(k: &Option<InitialCurvature>) -> bool {
        k.is_none_or(|k| k.is_zero())
    }
}

impl Mesh {
    /// The initial curvature when it is present and not zero.
    pub fn curvature(&self) -> Option<InitialCurvature> {
        self.initial_curvature.filter(|k| !k.is_zero())
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Element {
    /// 0-based node indices; 3, 4, 6, 8 or 9 of them.
    pub nodes: Vec<usize>,
    /// Name of an entry of `Mesh::materials`.
    pub material: String,
    /// VABS layer-plane angle θ1, degrees.
    #[serde(default)]
    pub theta1_deg: f64,
    /// VABS ply (layup) angle θ3, degrees.
    #[serde(default)]
    pub theta3_deg: f64,
}

/// Material law in its own axes (1 = fibre, 2 = in-plane transverse, 3 = ply normal).
/// Moduli in Pa, density in kg/m³.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
#[allow(non_snake_case)]
pub enum Material {
    Isotropic {
        E: f64,
        nu: f64,
        rho: f64,
    },
    Orthotropic {
        E1: f64,
        E2: f64,
        E3: f64,
        G12: f64,
        G13: f64,
        G23: f64,
        nu12: f64,
        nu13: f64,
        nu23: f64,
        rho: f64,
    },
    /// `C`: the 21 upper-triangle entries, row by row, of the 6x6 stiffness in Voigt order
    /// `[11, 22, 33, 23, 13, 12]` with engineering shear strains.
    Anisotropic {
        C: Vec<f64>,
        rho: f64,
    },
}

impl Material {
    pub fn density(&self) -> f64 {
        match self {
            Material::Isotropic { rho, .. }
            | Material::Orthotropic { rho, .. }
            | Material::Anisotropic { rho, .. } => *rho,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_wire_format() {
        let json = r#"{ "nodes": [[0,0],[1,0],[0,1]],
            "elements": [ { "nodes": [0,1,2], "material": "steel" } ],
            "materials": { "steel": { "kind": "isotropic", "E": 2.0e11, "nu": 0.3, "rho": 7800 } } }"#;
        let m: Mesh = serde_json::from_str(json).unwrap();
        assert_eq!(m.elements[0].theta1_deg, 0.0);
        assert_eq!(m.materials["steel"].density(), 7800.0);
        let bad = r#"{ "kind": "isotropic", "E": 1, "nu": 0.3 }"#;
        assert!(serde_json::from_str::<Material>(bad).is_err());
    }
}
