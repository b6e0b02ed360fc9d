//! Wire types of the sectional law (docs/theory/nonlinear-laws.md, §3): the model and output names of
//! `/v1/sections/{id}/stiffness`, the answer of `GET /v1/sections/{id}/law` and the wire form of the
//! closed-form `trapeze` law. The numerics that evaluate them are in the `vamflex-law` crate.
use crate::matrix::{Mat4, Mat6};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LawModel {
    Linear,
    #[default]
    Trapeze,
    Exact,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawOutput {
    Forces,
    Tangent,
    Secant,
}

/// Number of pseudo-strains `ε_NL`.
pub const N_NL: usize = 7;
/// Size of `ε̂ = (c, ε_NL)`.
pub const N_HAT: usize = 4 + N_NL;
/// Format version of the wire form (bump on any change of meaning).
pub const TRAPEZE_LAW_FORMAT: u32 = 1;

/// A symmetric 6x6x6 cubic tensor over `e`: `T(e,e,e) = Σ_ijk T[i][j][k] e_i e_j e_k`.
pub type Cubic6 = [[[f64; 6]; 6]; 6];

/// The wire form of the closed-form `trapeze` law (JSON, row-major nested arrays); `vamflex_law::TrapezeLaw`
/// validates and evaluates it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrapezeLawData {
    /// [`TRAPEZE_LAW_FORMAT`].
    pub format: u32,
    /// Linear Timoshenko stiffness `K6`, `[F1..M3] x [γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, about the mesh origin.
    pub k6: [[f64; 6]; 6],
    /// Augmented constant stiffness `Ŝ` over `ε̂ = (γ11, κ1, κ2, κ3, ε_NL[0..7])` (`vamflex_law::TrapezeLaw` for `ε_NL`).
    pub s_hat: [[f64; N_HAT]; N_HAT],
    /// Symmetric cubic correction `dT[i][j][k]` over the six strains `e`; its energy is `Σ dT_ijk e_i e_j e_k`.
    pub d_t: Cubic6,
    /// `H_NL = ∇²u_NL(0)` (6x6, `A` at the classical slots). Redundant with `s_hat`; checked on load.
    pub h_nl: [[f64; 6]; 6],
    /// Largest distance of material from the origin, m (`ρ` of `vamflex_law::MAX_DIMENSIONLESS_STRAIN`).
    pub radius: f64,
}

/// `GET /v1/sections/{id}/law`: what an engine needs to evaluate the section's law itself.
///
/// `linear` is always complete: `u = ½ eᵀ K6 e` with `K6 = timoshenko_stiffness` (rows
/// `[F1, F2, F3, M1, M2, M3]`, columns `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, about the mesh origin).
/// `trapeze` carries the constant coefficients of the `trapeze` model (docs/theory/nonlinear-laws.md), in the wire form
/// [`TrapezeLawData`]; load it with `vamflex_law::TrapezeLaw::try_from` and evaluate it with `TrapezeLaw::state`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LawResponse {
    pub section_id: String,
    /// Solver build that produced the numbers (also part of the section id).
    pub solver_version: String,
    /// Models this answer lets a client evaluate locally.
    pub local_models: Vec<LawModel>,
    pub timoshenko_stiffness: Mat6,
    /// Classical 4x4, order `[γ11, κ1, κ2, κ3]`.
    pub classical_stiffness: Mat4,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trapeze: Option<TrapezeLawData>,
}
