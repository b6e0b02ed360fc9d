//! 3-D strain and stress recovery over a cross-section (docs/http-api.md `POST /v1/sections/{id}/recover`,
//! `docs/theory/section-analysis.md` §2.11): wire types shared by the section library, the HTTP route and the engine.
//!
//! Conventions:
//! - 1-D strains `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]` (1/m for curvatures), forces `[F1, F2, F3, M1, M2, M3]`
//!   (N, N·m), in section axes about the mesh origin; their x1-derivatives in the same order per metre.
//! - 3-D strains and stresses in Voigt order `[11, 22, 33, 23, 13, 12]` with engineering shear strains
//!   (`2ε23, 2ε13, 2ε12`); stresses in Pa.
//! - Beam frame: axes (x1, x2, x3) of the section. Material frame: the element's material axes
//!   (1 = fibre, 2 = in-plane transverse, 3 = ply normal) from its VABS angles θ1, θ3 (`shared::mesh`).
use crate::matrix::Vec6;
use serde::{Deserialize, Serialize};

/// The 1-D state to recover from (the body of `POST /v1/sections/{id}/recover` and the argument of the
/// library's recovery): exactly one of `strains` (`[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`) or `forces`
/// (`[F1, F2, F3, M1, M2, M3]`), and optionally the strains' x1-derivatives (1/m). Without derivatives the recovery is the Saint-Venant central solution, whose forces
/// vary only as equilibrium without distributed load demands (`M2' = F3`, `M3' = −F2`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct RecoverInput {
    /// Which 3-D field to rebuild (default `linear`).
    #[serde(default, skip_serializing_if = "RecoveryModel::is_linear")]
    pub model: RecoveryModel,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strains: Option<Vec6>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub forces: Option<Vec6>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_derivatives: Option<Vec6>,
}

/// The section model whose 3-D field a recovery returns (`docs/theory/recovery.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RecoveryModel {
    /// The linear field of the Saint-Venant central solution: engineering strain and Cauchy stress of
    /// small displacements; resultants `K6 · e`.
    #[default]
    Linear,
    /// The field of the `exact` sectional law at the strain state: the Green–Lagrange strain and the second
    /// Piola–Kirchhoff stress of the nonlinear uniform-strain (helical) state, plus the linear Timoshenko
    /// correction that the law adds to it; resultants = the `exact` law's forces at that state.
    Exact,
    /// The consistent field of the `trapeze` law at the strain state: the linear central solution of `K6 · e`
    /// plus the law's pseudo-strain terms (the axial strains `½|h1|²` of the tilted fibres with their warping
    /// responses); the traction carries the axial stress along the tilted fibre. Its resultants plus
    /// `correction_forces` (the cubic correction, which has no field) are the `trapeze` law's forces.
    Trapeze,
}

impl RecoveryModel {
    pub fn is_linear(&self) -> bool {
        *self == RecoveryModel::Linear
    }
}

/// 3-D strain and stress at one point of one element, in beam and material frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointRecovery {
    /// Position `[x2, x3]`, m.
    pub position: [f64; 2],
    /// Global node index (for element-node values), absent at Gauss points.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<usize>,
    /// Gauss weight times Jacobian (m²) at Gauss points, so that `Σ weight · σ` integrates over the section;
    /// absent at nodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
    pub strain_beam: Vec6,
    pub stress_beam: Vec6,
    pub strain_material: Vec6,
    pub stress_material: Vec6,
    /// `exact` only (absent for `trapeze`, whose positions stay `(0, x2, x3)`): the section's warping displacement `[w1, w2, w3]` at the point, m (the deformed
    /// position in the section frame is `y = (w1, x2 + w2, x3 + w3)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warping: Option<[f64; 3]>,
    /// `exact` and `trapeze`: the traction on the section per unit reference area in the section frame, Pa;
    /// `exact`: `t = F·S·e1` (the first Piola–Kirchhoff stress's axial column); `trapeze`: `[σ11, σ12, σ13]`
    /// plus the trapeze part's axial stress along the tilted fibre, `σ11ᵀ h1` (docs/theory/recovery.md §5).
    /// Its resultants are `F = ∫ t dA`, `M = ∫ y × t dA`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub traction: Option<[f64; 3]>,
}

/// Recovery for one element: its Gauss points (in the analysis' rule order) and its nodes (in the element's
/// node order; values from this element alone, so they may jump between elements of different materials).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ElementRecovery {
    pub element: usize,
    pub gauss_points: Vec<PointRecovery>,
    pub nodes: Vec<PointRecovery>,
}

/// The answer of a recovery: the 1-D state it used and the 3-D fields of every element.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecoverOutput {
    /// The model of the field (`linear` unless asked otherwise).
    #[serde(default)]
    pub model: RecoveryModel,
    /// 1-D strains used (given, or `K6⁻¹ · forces`).
    pub strains: Vec6,
    /// 1-D forces used (given, or `K6 · strains`).
    pub forces: Vec6,
    /// Force derivatives used: from `strain_derivatives` (`K6 · e'`) or the Saint-Venant equilibrium values.
    pub force_derivatives: Vec6,
    /// `trapeze` only: the forces of the law's cubic correction `3 dT(e, e, ·)` (docs/theory/recovery.md §5),
    /// the part of the law that no 3-D field carries; [`RecoverOutput::resultants`] adds them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correction_forces: Option<Vec6>,
    pub elements: Vec<ElementRecovery>,
}

impl RecoverOutput {
    /// Resultants `F = ∫ t dA`, `M = ∫ y × t dA` of the Gauss-point values (order `[F1, F2, F3, M1, M2, M3]`):
    /// equal to `forces` for a correct recovery. Linear: `t = [σ11, σ12, σ13]` (beam frame) and
    /// `y = (0, x2, x3)`, i.e. `∫ [σ11, σ12, σ13, x2σ13 − x3σ12, x3σ11, −x2σ11] dA`; exact: the points'
    /// `traction` and the deformed position `y = (w1, x2 + w2, x3 + w3)`; trapeze: the points' `traction`,
    /// `y = (0, x2, x3)`, plus `correction_forces`.
    pub fn resultants(&self) -> Vec6 {
        let mut r = self.correction_forces.unwrap_or([0.0; 6]);
        for el in &self.elements {
            for p in &el.gauss_points {
                let w = p.weight.unwrap_or(0.0);
                let [x2, x3] = p.position;
                let s = &p.stress_beam;
                let t = p.traction.unwrap_or([s[0], s[5], s[4]]);
                let u = p.warping.unwrap_or([0.0; 3]);
                let y = [u[0], x2 + u[1], x3 + u[2]];
                r[0] += w * t[0];
                r[1] += w * t[1];
                r[2] += w * t[2];
                r[3] += w * (y[1] * t[2] - y[2] * t[1]);
                r[4] += w * (y[2] * t[0] - y[0] * t[2]);
                r[5] += w * (y[0] * t[1] - y[1] * t[0]);
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_rejects_unknown_fields_and_defaults_the_rest() {
        let ok: RecoverInput = serde_json::from_str(r#"{ "forces": [1,0,0,0,0,0] }"#).unwrap();
        assert_eq!(ok.forces, Some([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
        assert!(ok.strains.is_none() && ok.strain_derivatives.is_none());
        assert!(serde_json::from_str::<RecoverInput>(r#"{ "force": [1,0,0,0,0,0] }"#).is_err());
    }

    #[test]
    fn resultants_of_a_uniform_axial_stress() {
        // σ11 = 2 Pa on two unit-weight points at (±1, 0.5): F1 = 4, M2 = Σ w x3 σ11 = 2, M3 = 0.
        let p = |x2: f64| PointRecovery {
            position: [x2, 0.5],
            node: None,
            weight: Some(1.0),
            strain_beam: [0.0; 6],
            stress_beam: [2.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            strain_material: [0.0; 6],
            stress_material: [0.0; 6],
            warping: None,
            traction: None,
        };
        let out = RecoverOutput {
            model: RecoveryModel::Linear,
            strains: [0.0; 6],
            forces: [0.0; 6],
            force_derivatives: [0.0; 6],
            correction_forces: None,
            elements: vec![ElementRecovery {
                element: 0,
                gauss_points: vec![p(1.0), p(-1.0)],
                nodes: vec![],
            }],
        };
        assert_eq!(out.resultants(), [4.0, 0.0, 0.0, 0.0, 2.0, 0.0]);
    }
}
