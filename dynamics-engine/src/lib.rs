//! vamflex dynamics engine: geometrically exact beams, joints, energy-preserving (EPS) and
//! energy-decaying (EDS) time integration with step-size control, driven by scene files.
//!
//! Data flow: scene -> constitutive laws (inline, embedded section solver or HTTP service) -> beam
//! elements -> assembly -> integrator -> sensors and outputs.
//!
//! Numerical core (public API in [`model`]): [`rotation`], [`beam_element`], [`joint`], [`inertia`],
//! [`assembly`], [`newton`], [`eps`], [`eds`], [`step_control`], [`statics`], [`energy`].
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

pub use model::*;
pub use step_control::StepView;
