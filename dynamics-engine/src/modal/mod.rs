//! Linearization and modes (docs/theory/linearization.md): the natural frequencies, damping ratios and
//! mode shapes of the model linearized about its current state, at rest in the inertial frame or in a
//! frame turning steadily about a fixed axis ([`Rotation`]); and, above it, the `dynamics-engine modes`
//! command's work on a scene ([`run`]: the reference, the static equilibrium or a steady rotation, a
//! sweep of the rotor speed, `modes.json`, `campbell.csv`, `campbell.png`).
//!
//! The linear problem is `M q̈ + G q̇ + K q = 0` with `B q = 0` over the node unknowns `[Δx, r]` of the
//! static problem (per node: the displacement in m and the spatial Cayley rotation increment, rad to
//! first order). There is no damping in it but what the gyroscopic terms and an unstable stiffness
//! give: the numerical damping of the EDS is a property of the scheme and its step, not of the model.
mod eigen;
pub mod exact;
mod linearize;
pub mod run;

pub use crate::elements::Rotation;
pub use eigen::{WarmStart, GYRO_BASIS, SPARSE_FROM};
use serde::Serialize;

use crate::model::{DynError, Model};

/// Options of [`modes`].
#[derive(Debug, Clone, Copy)]
pub struct ModalOptions {
    /// Modes to return (the lowest by frequency).
    pub count: usize,
    /// The turning frame (default: the inertial frame).
    pub rotation: Rotation,
}

/// Which eigenproblem gave the modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Problem {
    /// `K y = ω² M y`: no gyroscopic terms and a symmetric stiffness; every damping ratio is 0.
    Undamped,
    /// The first-order (state-space) form of `M q̈ + G q̇ + K q = 0`; `basis` is the number of undamped
    /// modes it was projected onto, when it was.
    Gyroscopic { basis: Option<usize> },
}

/// One mode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    /// `[Re λ, Im λ]` (1/s).
    pub eigenvalue: [f64; 2],
    /// `|Im λ|/2π` (Hz); 0 for a real eigenvalue (a rigid-body mode or a divergence).
    pub frequency_hz: f64,
    /// `−Re λ/|λ|`; 0 for `λ = 0`, −1 for a divergence (a real positive `λ`).
    pub damping_ratio: f64,
    /// Per node (model order) `[Δx, Δy, Δz, r_x, r_y, r_z]` (global), real part, normalized so that the
    /// largest component (rotations weighted by the model length) is 1.
    pub shape: Vec<[f64; 6]>,
    /// The imaginary part of the same normalized shape (zero for the undamped problem).
    pub shape_imag: Vec<[f64; 6]>,
}

/// The modes of a linearized model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Modes {
    pub problem: Problem,
    /// Unknowns of the eigenproblem: node unknowns less independent constraints less massless directions.
    pub dofs: usize,
    /// Independent constraint rows.
    pub constraint_rank: usize,
    /// Massless directions condensed statically.
    pub massless: usize,
    pub modes: Vec<Mode>,
}

/// A failure of the linearization or of the eigenproblem.
#[derive(Debug, thiserror::Error)]
pub enum ModalError {
    #[error(transparent)]
    Model(#[from] DynError),
    #[error("{what}: the eigendecomposition failed ({why})")]
    Eigen { what: &'static str, why: String },
    #[error("the constraints leave no motion: no modes")]
    NoMotion,
    #[error("the model has no mass: no modes")]
    NoMass,
    #[error("massless unknowns are free (a mechanism without mass): no modes")]
    MasslessMechanism,
}

/// The `opts.count` lowest modes of `model` linearized about its current configuration and
/// multipliers, at rest in the frame turning with `opts.rotation` (docs/theory/linearization.md).
/// The model is not changed.
pub fn modes(model: &Model, opts: &ModalOptions) -> Result<Modes, ModalError> {
    modes_warm(model, opts, &mut WarmStart::default())
}

/// [`modes`] starting the subspace iteration of a large model from `warm` (the previous call's lowest
/// modes, e.g. at the neighbouring rate of a sweep), which it updates: the same modes, fewer iterations.
pub fn modes_warm(
    model: &Model,
    opts: &ModalOptions,
    warm: &mut WarmStart,
) -> Result<Modes, ModalError> {
    modes_linearized(model, opts, warm, false)
}

/// [`modes`] about the model's velocities relative to the frame turning with `opts.rotation`
/// (docs/theory/linearization.md §3, `t=T`): the inertia rows are the derivatives at those velocities,
/// so a node's own motion relative to the frame adds its gyroscopic and Coriolis terms.
pub fn modes_in_motion(model: &Model, opts: &ModalOptions) -> Result<Modes, ModalError> {
    modes_linearized(model, opts, &mut WarmStart::default(), true)
}

/// The frame of the rigid motion with the model's momentum (docs/theory/linearization.md §3): turning
/// with its angular velocity about its axis; `None` for a model without rotational momentum.
pub fn momentum_frame(model: &Model) -> Option<Rotation> {
    linearize::momentum_frame(model)
}

fn modes_linearized(
    model: &Model,
    opts: &ModalOptions,
    warm: &mut WarmStart,
    moving: bool,
) -> Result<Modes, ModalError> {
    let lin = linearize::linearize(model, &opts.rotation, moving)?;
    let len = crate::system::length_scale(model);
    let s = eigen::solve(&lin, opts.count, len, warm)?;
    Ok(Modes {
        problem: s.problem,
        dofs: s.dofs,
        constraint_rank: s.constraint_rank,
        massless: s.massless,
        modes: s.modes,
    })
}
