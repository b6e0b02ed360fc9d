//! vamflex section analysis: a pure library (mesh -> sectional properties -> constitutive law) with the
//! `section-service` binary (CLI and, with the `server` feature, the HTTP service) as a thin layer over it.
//!
//! Data flow: `Mesh` (shared) -> validated mesh -> element matrices -> sparse assembly -> one
//! factorization -> Giavotto 6x6 / classical 4x4 / centres / mass / warping (`Section`) -> laws.
//!
//! Every module is private; the public API is what this file re-exports, grouped by physics:
//! - the crate root: [`analyze`] and its [`Section`], [`SectionError`], 3-D [`recover`]y, and the persistent
//!   [`Cache`] of analysed sections keyed by [`section_id`] (the engine's warm cache uses it too);
//! - [`mesh`]: generated meshes (rectangle, box, tube), Gmsh import, validation;
//! - [`fe`]: the isoparametric elements and the integration-point model with its assembled matrices;
//! - [`linear`]: the factorization, the Giavotto 6x6, closed forms and reference formulas;
//! - [`nonlinear`]: the sectional laws (`linear`, `trapeze`, `exact`) evaluated at strain states;
//! - [`materials`]: reference plies (the BECAS benchmark ply, a carbon ply) for tests and examples;
//! - [`http`] (feature `server`): the HTTP service.

mod analysis;
mod assembly;
pub mod blade;
mod cache;
mod centres;
mod classical;
mod curvature;
mod curvature_shear;
mod curved;
mod curved_shear;
mod dense;
mod element;
mod error;
mod exact;
mod formats;
mod giavotto;
mod gmsh;
mod helical_strain;
#[cfg(feature = "server")]
pub mod http;
mod inplane_quadratic;
mod input;
mod law;
mod mass;
mod material;
mod mesh_gen;
mod model;
mod on_demand;
mod pipeline;
mod recovery;
mod reference_materials;
mod saddle;
mod saint_venant;
mod sparse;
mod trapeze;
mod vabs;
mod validate;
mod warping;

pub use analysis::{analyze, analyze_properties, Section, LEAN_DOFS};
pub use cache::{
    section_id, trees, Cache, CacheConfig, CacheError, DamageCause, OnDamage, SOLVER_VERSION,
};
pub use error::SectionError;
pub use on_demand::OnDemand;
pub use recovery::recover;

/// Cross-section meshes: generators (every element counter-clockwise, corner nodes first), the Mesh JSON
/// and Gmsh readers, and the validation every analysis starts with.
pub mod mesh {
    pub use crate::element::ElementKind;
    pub use crate::gmsh::{parse_msh, read_msh, GroupAssignment};
    pub use crate::input::mesh_from_json;
    pub use crate::mesh_gen::{
        rectangle, rectangle_graded, rectangle_graded_with_diagonal, reverse_orientation,
        signed_area, thin_walled_box, tube, BoxSpec, Corners, Diagonal, Ply, TubeSpec,
        THETA1_BOTTOM, THETA1_LEFT, THETA1_RIGHT, THETA1_TOP,
    };
    pub use crate::validate::{validate, ValidMesh};
}

/// Other tools' section files (docs/formats.md): VABS input (read, write) and `.K` report, BECAS input
/// (read), BeamDyn blade files (read; the writer is `blade::output`); errors carry the line and column.
pub mod files {
    pub use crate::formats::beamdyn::{
        from_beamdyn, parse_beamdyn_blade, to_beamdyn, BeamDynBlade, BeamDynStation, DampType,
    };
    pub use crate::formats::becas::{
        parse_becas, read_becas_dir, BecasError, BecasFile, BecasFiles,
    };
    pub use crate::formats::vabs::{k_report, parse_vabs, write_vabs, VABS_TO_VOIGT};
    pub use crate::formats::FormatError;
}

/// Finite elements of the section: shape functions and Gauss rules, the integration-point model, and
/// the six assembled matrices `E, R, A, C, L, M`.
pub mod fe {
    pub use crate::assembly::{assemble, SectionMatrices};
    pub use crate::element::{jacobian_det, map_point, ElementKind, ShapeValues, MAX_NODES};
    pub use crate::model::SectionModel;
}

/// Linear analysis: the one factorization, the Giavotto 6x6 and the classical warping, the VABS
/// Timoshenko reduction, the centre transfer and closed-form references; timing helpers of the pipeline.
pub mod linear {
    pub use crate::analysis::{ordering_cost, OrderingCost};
    pub use crate::centres::transfer_matrix;
    pub use crate::classical::zeroth_order_warping;
    pub use crate::curvature::classical_correction;
    pub use crate::curved::{curved_classical, CurvedClassical};
    pub use crate::giavotto::giavotto;
    pub use crate::pipeline::{process_cpu_ns, PARALLEL_MIN_DOFS};
    pub use crate::saddle::SaddleSystem;
    pub use crate::saint_venant::rectangle_torsion_constant;
    pub use crate::vabs::vabs_timoshenko;
}

/// Nonlinear sectional laws of an analysed section: evaluation of `linear`, `trapeze` (closed form, built
/// once per section) and `exact` (Newton on the warping) at strain states.
pub mod nonlinear {
    pub use crate::exact::{ExactOptions, ExactSolver, ExactState};
    pub use crate::input::strains_from_json;
    pub use crate::law::{
        check_strains, energy, evaluate, evaluate_cancellable, evaluate_exact,
        evaluate_exact_cancellable, exact_solver, section_radius, trapeze_error_estimates,
        trapeze_law, Cancel, ExactReport, CANCELLED,
    };
    pub use crate::trapeze::error_estimate;
}

/// Reference plies of the benchmarks and examples.
pub mod materials {
    pub use crate::reference_materials::{becas_s3_ply, cfrp_ply};
}
