//! The nonlinear system of one increment: its sparsity pattern (`pattern`), the residual and exact
//! Jacobian assembled from the element kernels (`assembly`), the sparse LU (`factorization`), the
//! Newton iteration that solves it (`newton`) with its refresh counts (`refreshes`) and the model
//! scales the norms use (`scaling`); a helper thread takes half of each evaluation (`second_core`).
//!
//! It reads the model and the increment (`crate::state::Ctx`) and writes only its own buffers; moving
//! the model to the end of an increment is the integrators' work.
pub(crate) mod assembly;
pub(crate) mod factorization;
pub(crate) mod newton;
pub(crate) mod pattern;
pub(crate) mod refreshes;
pub(crate) mod scaling;
pub(crate) mod second_core;

pub(crate) use assembly::System;
pub(crate) use factorization::dt_distance;
/// A numeric LU of a `System`'s iteration matrix, shared: a recorded coupling pass keeps the
/// factorizations it iterated on and the next pass installs them, and neither copies the factor (a
/// factorization in use by more than one holder is never refactored in place,
/// [`factorization::Factorization::factor`]).
pub(crate) type Lu = std::sync::Arc<faer::sparse::linalg::lu::NumericLu<usize, f64>>;
pub(crate) use newton::{solve, NewtonOpts, REPLAY_KEPT_FACTORIZATIONS, REPLAY_STALE_DT, STALE_DT};
pub use refreshes::JacobianRefreshes;
pub(crate) use scaling::{length_scale, make_ctx};
pub(crate) use second_core::evaluation_threads;
pub use second_core::set_evaluation_threads;
