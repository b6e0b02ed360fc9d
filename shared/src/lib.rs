//! The wire contract of vamflex: the JSON types both programs exchange (the HTTP routes of the section
//! service, the files of the engine's section cache), the conventions they rely on, and the section id
//! ([`section_id`]) that service and clients both compute. Nothing here computes numbers: the law numerics are
//! in the `vamflex-law` crate, the section analysis in `section-service`.
//!
//! Conventions (fixed by docs/conventions.md; every type below repeats the part it carries):
//! - SI units (m, N, Pa, kg, s, rad); angles in files are degrees and named `*_deg`.
//! - Beam axis x1; cross-section coordinates (x2, x3), right-handed.
//! - Generalized strains `e = [γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, sectional forces `f = [F1, F2, F3, M1, M2, M3]`
//!   (VABS order). Classical subset `[γ11, κ1, κ2, κ3]` and `[F1, M1, M2, M3]` ([`matrix::CLASSICAL`]).
//! - 6x6 matrices on the wire: row-major array of 6 rows of 6 numbers. Properties are about the mesh origin
//!   unless a field name says otherwise.
//! - 3-D strain/stress Voigt order `[11, 22, 33, 23, 13, 12]`, engineering shear strains.
//!
//! Feature `cli`: [`cli_error`], the one-line command-line error contract of both binaries (needs clap), and
//! [`cli_output`], their behaviour on a closed pipe.

pub mod api;
#[cfg(feature = "cli")]
pub mod cli_error;
#[cfg(feature = "cli")]
pub mod cli_output;
pub mod error;
#[cfg(feature = "font")]
pub mod font;
pub mod law;
pub mod matrix;
pub mod mesh;
pub mod properties;
pub mod recovery;
pub mod section_id;

pub use error::{ErrorBody, ErrorInfo};
pub use law::{LawModel, LawOutput};
pub use matrix::{Mat4, Mat6, Vec6};
pub use mesh::{Element, InitialCurvature, Material, Mesh};
pub use properties::{MeshStats, SectionProperties};
pub use section_id::{section_id, SECTION_ID_HEADER};
