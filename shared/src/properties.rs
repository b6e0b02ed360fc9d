//! Sectional properties as on the wire (docs/http-api.md `properties`).
use crate::matrix::{Mat4, Mat6};
use serde::{Deserialize, Serialize};

/// Linear sectional properties of one cross-section, about the mesh origin unless a field name says
/// otherwise. Orders: `timoshenko_stiffness` is `[F1, F2, F3, M1, M2, M3]` x `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`;
/// `classical_stiffness` is `[F1, M1, M2, M3]` x `[γ11, κ1, κ2, κ3]` (the Euler–Bernoulli 4x4, which is
/// not the classical block of the 6x6); `mass_matrix` maps `[v1, v2, v3, ω1, ω2, ω3]` to momenta
/// (`docs/theory/section-analysis.md` §2.10). Centres are `[x2, x3]` in m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectionProperties {
    pub timoshenko_stiffness: Mat6,
    pub classical_stiffness: Mat4,
    pub mass_matrix: Mat6,
    /// kg/m
    pub mass_per_length: f64,
    /// m²
    pub area: f64,
    pub mass_center: [f64; 2],
    pub tension_center: [f64; 2],
    pub shear_center: [f64; 2],
    /// Angle from x2 to the first principal bending axis, degrees in (−90, 90]: VABS's definition, the axes
    /// in which bending is uncoupled with extension and twist free (`docs/theory/section-analysis.md` §2.9).
    pub principal_bending_angle_deg: f64,
    pub mesh_stats: MeshStats,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeshStats {
    pub nodes: usize,
    pub elements: usize,
    /// Warping unknowns (3 per node).
    pub dofs: usize,
    /// Element counts by type name (`tri3`, `tri6`, `tri10`, `quad4`, `quad8`, `quad9`, `quad16`).
    pub element_types: std::collections::BTreeMap<String, usize>,
}
