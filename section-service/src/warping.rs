//! Warping fields kept in a `Section` for 3-D recovery (`docs/theory/section-analysis.md` §2.11).
//!
//! Dof layout of every n-row block: `3a + c`, node `a`, component `c` (0: w1 axial, 1: w2, 2: w3).
//! Giavotto (per unit generalized force `[F1, F2, F3, M1, M2, M3]`, one column each): for forces `θ`,
//! `u = x θ`, `u' = dx θ`, `ψ = y θ` and the 3-D strain is `Γ = Γ_ε ψ + Γ_h N u + Γ_l N u'`.
//! Classical (per unit classical strain `[γ11, κ1, κ2, κ3]`): `V = v0 ε`, with `E v0 = −D_hε`
//! normalized by the 4 area-weighted null-mode constraints (`∫w dA = 0`, `∫(x2 w3 − x3 w2) dA = 0`).
//!
//! Gauge of the Giavotto fields (see `giavotto`): the shear rows of `y` are zero and the shear
//! deformation lives in the out-of-plane rotation part of `x`; `x` and `dx` have zero warping at the 4
//! pinned dofs (`SaddleSystem::pinned`). Recover stresses from the combined 3-D strain `Γ`, never from `y`
//! alone. The compliance does not depend on this gauge (the BECAS and VABS-route tests check it); whether
//! the recovered strain field is gauge-free has not been tested yet.
use faer::Mat;
use nalgebra::Matrix6;

#[derive(Debug, Clone)]
pub struct WarpingFields {
    pub x: Mat<f64>,
    pub dx: Mat<f64>,
    pub y: Matrix6<f64>,
    pub v0: Mat<f64>,
}
