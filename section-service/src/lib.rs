//! vamflex section analysis: a pure library (mesh -> sectional properties -> constitutive law) with the
//! `section-service` binary (CLI and HTTP service) as a thin layer over it.
//!
//! Data flow: `Mesh` (shared) -> validated mesh -> element matrices -> sparse assembly -> one
//! factorization -> Giavotto 6x6 / classical 4x4 / centres / mass / warping (`Section`) -> laws.

pub mod analysis;
pub mod assembly;
pub mod cache;
pub mod centres;
pub mod classical;
pub mod element;
pub mod error;
pub mod exact;
pub mod giavotto;
pub mod gmsh;
pub mod helical_strain;
pub mod http;
pub mod law;
pub mod mass;
pub mod material;
pub mod mesh_gen;
pub mod model;
pub mod pipeline;
pub mod recovery;
pub mod saint_venant;
pub mod trapeze;
pub mod vabs;
pub mod validate;
pub mod warping;

pub use analysis::{analyze, Section};
pub use error::SectionError;
