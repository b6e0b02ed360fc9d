//! The sectional constitutive laws of vamflex (docs/theory/nonlinear-laws.md), one implementation used bit for bit by the
//! section service (which builds and serves them) and by the dynamics engine (which evaluates them inside its
//! Newton iterations, from the service's answer or from its own cache).
//!
//! - [`ConstitutiveLaw`]: the contract, `u(e)`, `f = ∂u/∂e`, `K = ∂²u/∂e²` over
//!   `e = [γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, `f = [F1, F2, F3, M1, M2, M3]`;
//! - [`LinearLaw`]: `u = ½ eᵀ K6 e`;
//! - [`TrapezeLaw`]: the closed-form `trapeze` model, loaded from its wire form [`TrapezeLawData`]
//!   (`shared::law`, re-exported here) with all its checks, and the strain validation [`check_strain`].

mod constitutive;
mod trapeze;

pub use constitutive::{ConstitutiveLaw, LinearLaw};
pub use shared::law::{Cubic6, TrapezeLawData, N_HAT, N_NL, TRAPEZE_LAW_FORMAT};
pub use trapeze::{
    check_strain, check_strain_length, pseudo_strains, LawError, LawState, TrapezeLaw,
    MAX_DIMENSIONLESS_STRAIN,
};
