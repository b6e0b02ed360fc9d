//! vamflex dynamics engine: geometrically exact beams, joints, energy-preserving (EPS) and
//! energy-decaying (EDS) time integration with step-size control, driven by scene files.
//!
//! Data flow: scene -> constitutive laws (inline, embedded section solver or HTTP service) -> beam
//! elements -> assembly -> integrator -> sensors and outputs.

pub mod output;
pub mod progress;
pub mod scene;
pub mod validate;
