//! Shared types of vamflex: the JSON wire format and the conventions that both programs rely on.
//!
//! Conventions (fixed by `../shared/docs/architecture.md` §1; every type below repeats the part it carries):
//! - SI units (m, N, Pa, kg, s, rad); angles in files are degrees and named `*_deg`.
//! - Beam axis x1; cross-section coordinates (x2, x3), right-handed.
//! - Generalized strains `e = [γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, sectional forces `f = [F1, F2, F3, M1, M2, M3]`
//!   (VABS order). Classical subset `[γ11, κ1, κ2, κ3]` and `[F1, M1, M2, M3]`.
//! - 6x6 matrices on the wire: row-major array of 6 rows of 6 numbers. Properties are about the mesh origin
//!   unless a field name says otherwise.
//! - 3-D strain/stress Voigt order `[11, 22, 33, 23, 13, 12]`, engineering shear strains.

pub mod api;
pub mod api_extra;
#[cfg(feature = "cli")]
pub mod cli_error;
pub mod error;
pub mod hash;
pub mod law;
pub mod matrix;
pub mod mesh;
pub mod properties;
pub mod recovery;
pub mod trapeze_law;

pub use error::{ErrorBody, ErrorInfo};
pub use law::{ConstitutiveLaw, LawModel, LawOutput};
pub use matrix::{Mat4, Mat6, Vec6};
pub use mesh::{Element, Material, Mesh};
pub use properties::{MeshStats, SectionProperties};
pub use trapeze_law::TrapezeLaw;
