//! The drivers that move a model: time integration with the energy-preserving (`eps`) or
//! energy-decaying (`eds`) scheme under fixed steps or step-size control (`step_control`, with
//! `replay` of an earlier run's grid and Newton starts), and static load stepping (`statics`). Each
//! step is one increment of the nonlinear system (`crate::system`); `increment` starts it from the
//! scheme's predictor and moves the model to its end once Newton has converged.
mod eds;
mod eps;
mod feed;
mod increment;
mod replay;
mod statics;
mod steady;
mod step_control;

pub use crate::system::JacobianRefreshes;
pub use feed::{FeedEnd, StepFeed, StrainRow};
pub(crate) use increment::initial_guess;
pub use replay::NewtonStarts;
pub use statics::{solve_static, StaticOptions, StaticReport};
pub use steady::{solve_steady, SteadyOptions, SteadyReport};
pub use step_control::{
    newton_tol_for, simulate, simulate_on, Integrator, NewtonFailure, Replay, SimStats, StepView,
    NEWTON_TOL_DEFAULT, NEWTON_TOL_STEP_FRACTION,
};
