//! vamflex dynamics engine: geometrically exact beams, joints, energy-preserving (EPS) and
//! energy-decaying (EDS) time integration with step-size control, driven by scene files.
//!
//! Data flow: scene -> constitutive laws (inline, embedded section solver or HTTP service) -> beam
//! elements -> assembly -> integrator -> sensors and outputs.
//!
//! Numerical core (public API in [`model`]): [`rotation`], [`beam_element`], [`joint`], [`inertia`],
//! [`assembly`], [`newton`], [`eps`], [`eds`], [`step_control`], [`statics`], [`energy`].
//!
//! Application layers, data flowing one way: [`scene`] (the JSON types, validation into a
//! [`scene::ValidScene`], the model it builds) → [`section_source`] (sections given as meshes or ids) →
//! [`run`] (one pass, sensors, 3-D recovery states, the coupling with the section analysis) → [`output`]
//! (records and their writers: CSV, summary, figures, surfaces, recovery). The command line
//! (`dynamics-engine run | check | bench`) is the binary's own, over [`run::run_to_dir`].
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
pub mod run;
pub mod scene;
pub mod section_source;

pub use model::*;
pub use step_control::StepView;
