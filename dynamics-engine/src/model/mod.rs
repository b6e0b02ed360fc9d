//! The multibody model: build a [`Model`] of beams, nodes, joints and loads and read its state. The
//! drivers that move it in time or load are in `crate::integrators` (`simulate`: EPS or EDS time
//! integration, `docs/theory/time-integration.md` §5–§7 and `docs/theory/step-control.md` §8; `solve_static`: load stepping).
//!
//! Conventions (carried by every type below):
//! - SI units; all vectors given to the builder are in the inertial (global) frame unless named
//!   `*_material`.
//! - A node carries a position `x` and a triad `Q` (3x3 rotation matrix whose columns are the section /
//!   body axes e1, e2, e3 in the inertial frame; for beam nodes e1 is the beam tangent).
//! - Velocities are stored in material form `nu = [v*; w*]`, `v* = Qᵀ ẋ`, `w* = axial(Qᵀ Q̇)`;
//!   accessors return inertial (global) vectors.
//! - 6x6 sectional matrices: strains `e = [γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, forces `[F1, F2, F3, M1, M2,
//!   M3]` in section axes (the `vamflex_law::ConstitutiveLaw` contract). The sectional mass per unit length is
//!   the 6x6 matrix pairing `[v*; w*]` of the reference line (kinetic energy ½ nuᵀ M nu per unit length),
//!   so a mass-centre offset appears as the off-diagonal blocks `m η̃ᵀ`, `m η̃`.
//! - Joint relative rotation φ: rotation of node `b` relative to side `a` (or ground) about the joint
//!   axis, right-handed, zero in the reference configuration.
//!
//! What the observer can read after every accepted step (`StepView::model`): `position`, `triad`,
//! `velocity`, `angular_velocity` of any node; `beam_sections` (Gauss points) and `section_at`
//! (strains/forces interpolated from the element's Gauss points, e.g. `s = 0` for a root force);
//! `joint_rotation` (unwrapped φ of revolute-type joints), `joint_multipliers` (physical multipliers
//! in row order: 3 position rows = force in N, then orientation/drive rows in N·m), and
//! `flexible_joint_force`; `energies()` (kinetic, strain, gravity, driver work), `linear_momentum`,
//! `angular_momentum`, `constraint_violation`. `StepView` also carries t, Δt, Newton iterations and
//! the rejected attempts before the step.
//!
//! Solver settings that matter (`crate::integrators::Integrator`): `newton_tol` bounds the estimated error of the Newton
//! iterate on the increments (translations relative to the model size, rotations in rad); energy and
//! momentum statements hold to that level (velocity errors scale as 2·tol/Δt). For EDS `with_tolerance` sets it
//! to a hundredth of the step-control target (not below the fixed-step 1e-10); assign it afterwards to override. The first step under
//! step control is accepted with `dt0` (no error history yet), so choose `dt0` small.
//!
//! Typical use:
//! ```ignore
//! let mut m = Model::new();
//! let bar = m.add_beam(BeamSpec { name: "bar1".into(), geometry: BeamGeometry::Straight {
//!     start: v(0.,0.,0.), end: v(0.,0.12,0.), e2: v(-1.,0.,0.) }, n_elements: 2,
//!     order: ElementOrder::Quadratic, law, mass })?;
//! let a = m.add_joint(JointSpec { name: "A".into(), kind: JointKind::DrivenRevolute {
//!     axis: v(0.,0.,1.), phi: Arc::new(|t| 20.0 * t) }, a: None, b: bar.start })?;
//! let stats = simulate(&mut m, &Integrator::eds(0.5, 1e-4).with_tolerance(1e-6), &mut |view| {
//!     let z = view.model.position(bar.end).z; Ok(()) })?;
//! ```
mod build;
mod error;
#[cfg(test)]
pub(crate) mod fixtures;
mod ids;
mod queries;
mod spec;
mod stations;

use std::sync::Arc;

use vamflex_law::ConstitutiveLaw;

pub use error::DynError;
pub use ids::{BeamId, JointId, NodeId};
pub use spec::{
    BeamGeometry, BeamHandle, BeamSpec, ElementOrder, Energies, JointFrame, JointKind, JointSpec,
    LoadSpec, NodeSpec, SectionState, SpringDamper,
};
pub use stations::{nearest_station, BeamStations, StationLaw};

use crate::elements::beam::Element;
use crate::elements::joints::Joint;
pub use crate::math::{M3, M6, V3, V6};
use crate::state::Node;

/// One beam (internal): its law, elements and nodes.
#[derive(Clone)]
pub(crate) struct Beam {
    pub name: String,
    pub law: Arc<dyn ConstitutiveLaw>,
    pub elements: Vec<usize>,
    pub length: f64,
}

/// The multibody model and its current state (time, configuration, velocities, multipliers).
#[derive(Clone, Default)]
pub struct Model {
    pub(crate) nodes: Vec<Node>,
    pub(crate) beams: Vec<Beam>,
    pub(crate) elements: Vec<Element>,
    pub(crate) joints: Vec<Joint>,
    pub(crate) loads: Vec<LoadSpec>,
    pub(crate) gravity: V3,
    pub(crate) t: f64,
    pub(crate) driver_work: f64,
    pub(crate) damper_work: f64,
    pub(crate) external_work: f64,
}
