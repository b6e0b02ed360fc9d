//! The errors of a run: bad input (the scene, or a section it names, is rejected: the CLI exits 2) or a
//! run that started and failed (a source unreachable, a query failing, the integration stopping, an output
//! not written: exit 1). Each displays as one line naming the field or the step that failed.
use crate::model::DynError;
use crate::output::OutputError;
use crate::scene::SceneError;
use crate::section_source::SourceError;
use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scene does not describe a model this build can run (bad input).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The section source rejected a section the scene names (bad input); `field` is the scene path of
    /// the section, `info.field` the path inside it.
    #[error("{field}{}: {}", .info.field.as_ref().map(|f| format!(".{f}")).unwrap_or_default(), .info.message)]
    Section {
        field: String,
        info: shared::ErrorInfo,
    },
    /// A `mesh` section is not a mesh (bad input).
    #[error("{field}: {source}")]
    Mesh {
        field: String,
        source: serde_json::Error,
    },
    /// The section source could not be opened.
    #[error(transparent)]
    OpenSource(SourceError),
    /// A question to the section source failed; `what` says which.
    #[error("{what}: {source}")]
    Query { what: String, source: SourceError },
    /// The source answered without an output that was asked for.
    #[error("{0} missing in the answer")]
    MissingOutput(&'static str),
    /// The core rejected a law or setting of a pass.
    #[error(transparent)]
    Model(#[from] DynError),
    /// A sensor could not be sampled.
    #[error("{0}")]
    Sample(String),
    /// Recovery times the run never reached.
    #[error("the run did not reach {0} (requested times must lie in [0, t_end])")]
    Unreached(String),
    /// The coupling report could not be serialised.
    #[error(transparent)]
    Report(#[from] serde_json::Error),
    /// An output could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The integration stopped early; the outputs up to `t` were written into `dir` (`--out`'s
    /// `partial/`, beside the `FAILED` marker).
    #[error("run stopped at t = {t}: {reason} (partial outputs in {})", .dir.display())]
    Stopped {
        t: f64,
        reason: String,
        dir: PathBuf,
    },
}

impl RunError {
    /// Bad input (the scene or a section it names), as opposed to a run that failed.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            RunError::Scene(_)
                | RunError::Section { .. }
                | RunError::Mesh { .. }
                | RunError::Output(crate::output::OutputError::NotResultDir { .. })
        )
    }
}
