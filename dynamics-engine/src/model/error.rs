//! The error of model building and solving.
/// Errors of model building and solving. `item` names the offending beam / node / joint / field.
#[derive(Debug, thiserror::Error)]
pub enum DynError {
    #[error("{item}: {why}")]
    InvalidInput { item: String, why: String },
    #[error("Newton did not converge at t = {t}: {why}")]
    NewtonFailed { t: f64, why: String },
    #[error("step size collapsed to {dt:e} s at t = {t}")]
    StepCollapse { t: f64, dt: f64 },
    #[error("observer stopped the run: {0}")]
    Observer(String),
    /// The run this one follows (`Replay::follow`) stopped, or this run is no longer wanted.
    #[error("the followed run stopped: {0}")]
    FeedAbandoned(&'static str),
}

impl DynError {
    pub(crate) fn input(item: impl Into<String>, why: impl Into<String>) -> Self {
        DynError::InvalidInput {
            item: item.into(),
            why: why.into(),
        }
    }
}
