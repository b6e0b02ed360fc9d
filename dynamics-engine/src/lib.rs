//! vamflex dynamics engine: geometrically exact beams, joints, energy-preserving (EPS) and
//! energy-decaying (EDS) time integration with step-size control, driven by scene files.
//!
//! Data flow: scene -> constitutive laws (inline, embedded section solver or HTTP service) -> beam
//! elements -> assembly -> integrator -> sensors and outputs.
//!
//! The numerical core, in layers (each imports only the ones before it): [`math`] (dual numbers,
//! rotations, interpolation) -> `state` (node state, [`Scheme`], the increment and the laws' time) ->
//! `elements` (beam, inertia and joint kernels) -> [`model`] (the model, its builder and queries) ->
//! `system` (assembly, sparse LU, Newton) -> [`integrators`] (EPS, EDS, step control, statics). Its
//! public API is re-exported here.
//!
//! Scenes and outputs: [`scene`] (JSON types), [`validate`], [`build`] (scene → model),
//! [`sensors`], [`run`], [`recovery`] (3-D recovery requests), [`output`] (CSV, summary, figures,
//! surfaces), [`progress`], [`cli`], [`bench`](mod@bench).
mod elements;
pub mod integrators;
pub mod math;
pub mod model;
mod state;
mod system;

pub use elements::TimedLaw;
pub use integrators::{
    simulate, simulate_on, solve_static, Integrator, NewtonFailure, NewtonStarts, Replay, SimStats,
    StaticOptions, StaticReport, StepView,
};
pub use model::{
    BeamGeometry, BeamHandle, BeamId, BeamSpec, DynError, ElementOrder, Energies, JointId,
    JointKind, JointSpec, LoadSpec, Model, NodeId, NodeSpec, SectionState, M3, M6, V3, V6,
};
pub use state::Scheme;

pub mod output;
pub mod progress;
pub mod scene;
pub mod validate;

pub mod bench;
pub mod build;
pub mod cli;
pub mod coupling;
pub mod recovery;
pub mod run;
pub mod section_source;
pub mod sensors;
