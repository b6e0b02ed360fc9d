//! vamflex dynamics engine: geometrically exact beams, joints, energy-preserving (EPS) and
//! energy-decaying (EDS) time integration with step-size control, driven by scene files.
//!
//! Data flow: scene -> constitutive laws (inline, embedded section solver or HTTP service) -> beam
//! elements -> assembly -> integrator -> sensors and outputs.
//!
//! Numerical core (public API in [`model`]): [`rotation`], [`beam_element`], [`joint`], [`inertia`],
//! [`assembly`], [`newton`], [`eps`], [`eds`], [`step_control`], [`statics`], [`energy`].
//!
//! Scenes and outputs: [`scene`] (JSON types), [`validate`], [`build`] (scene → model),
//! [`sensors`], [`run`], [`recovery`] (3-D recovery requests), [`output`] (CSV, summary, figures,
//! surfaces), [`progress`], [`cli`], [`bench`].
pub mod assembly;
pub mod autodiff;
pub mod beam_element;
pub mod eds;
pub mod energy;
pub mod eps;
pub mod inertia;
pub mod interpolation;
pub mod joint;
pub mod model;
pub mod newton;
pub mod rotation;
pub mod statics;
pub mod step_control;

pub mod output;
pub mod progress;
pub mod scene;
pub mod validate;

pub use model::*;
pub use step_control::StepView;

pub mod bench;
pub mod build;
pub mod cli;
pub mod coupling;
pub mod recovery;
pub mod run;
pub mod section_source;
pub mod sensors;
