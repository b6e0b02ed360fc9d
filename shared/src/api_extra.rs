//! Wire types of the section-service routes that `api.rs` does not cover (architecture.md §3):
//! `/v1/sections/{id}/law` and `/v1/sections/{id}/recover`.
use crate::matrix::{Mat4, Mat6, Vec6};
use serde::{Deserialize, Serialize};

/// `POST /v1/sections/{id}/recover`: exactly one of `strains` (`[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`) or
/// `forces` (`[F1, F2, F3, M1, M2, M3]`), and optionally the strains' derivatives along x1 (1/m).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecoverRequest {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strains: Option<Vec6>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub forces: Option<Vec6>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_derivatives: Option<Vec6>,
}

/// `GET /v1/sections/{id}/law`: what an engine needs to evaluate the section's law itself.
///
/// `linear` is always complete: `u = ½ eᵀ K6 e` with `K6 = timoshenko_stiffness` (rows
/// `[F1, F2, F3, M1, M2, M3]`, columns `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, about the mesh origin).
/// `trapeze` carries the constant coefficients of the `trapeze` model (architecture.md §2), in the wire form
/// of [`crate::trapeze_law::TrapezeLaw`] (validated on load); evaluate it with `TrapezeLaw::state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LawResponse {
    pub section_id: String,
    /// Solver build that produced the numbers (also part of the section id).
    pub solver_version: String,
    /// Models this answer lets a client evaluate locally.
    pub local_models: Vec<crate::law::LawModel>,
    pub timoshenko_stiffness: Mat6,
    /// Classical 4x4, order `[γ11, κ1, κ2, κ3]`.
    pub classical_stiffness: Mat4,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trapeze: Option<crate::trapeze_law::TrapezeLaw>,
}
