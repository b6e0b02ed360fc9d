//! The extension's errors and their Python classes (`vamflex.errors`): bad input becomes an `InputError`
//! subclass (itself a `ValueError`) carrying `code` and `field`, a failed computation a `ComputationError`, a
//! run that started and stopped a `RunError`.
use pyo3::prelude::*;
use shared::ErrorInfo;

/// Which Python class an input error is raised as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A mesh, material or generator parameter (`MeshError`).
    Mesh,
    /// A strain or force state (`StrainError`).
    Strain,
    /// A scene (`SceneError`).
    Scene,
    /// Anything else: options, model names, arguments (`InputError`).
    Other,
}

impl InputKind {
    fn class(self) -> &'static str {
        match self {
            InputKind::Mesh => "MeshError",
            InputKind::Strain => "StrainError",
            InputKind::Scene => "SceneError",
            InputKind::Other => "InputError",
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: `info.field` is the path of the offending value (`elements[3].nodes[2]`, `strains[7][4]`).
    #[error("{info}")]
    Input { kind: InputKind, info: ErrorInfo },
    /// The computation failed on valid input (no field to blame).
    #[error("{0}")]
    Computation(ErrorInfo),
    /// A run started and failed (Newton divergence, a section source that cannot be reached, outputs).
    #[error(transparent)]
    Run(#[from] dynamics_engine::run::RunError),
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// A Python call made by the extension failed (its error is re-raised as it is).
    #[error(transparent)]
    Python(#[from] PyErr),
}

impl Error {
    pub fn input(
        kind: InputKind,
        code: &str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Input {
            kind,
            info: ErrorInfo::new(code, message, Some(field.into())),
        }
    }

    /// A section library error: an input error when it names a field, else a failed computation.
    pub fn section(kind: InputKind, e: section_service::SectionError) -> Self {
        if e.0.field.is_some() {
            Error::Input { kind, info: e.0 }
        } else {
            Error::Computation(e.0)
        }
    }

    /// A JSON document (given as text or converted from a dict) that does not have the expected shape;
    /// `prefix` is prepended to the path where parsing stopped.
    pub fn json(
        kind: InputKind,
        prefix: &str,
        e: serde_path_to_error::Error<serde_json::Error>,
    ) -> Self {
        let path = e.path().to_string();
        let field = match (prefix.is_empty(), path.as_str()) {
            (true, ".") => "(root)".to_string(),
            (false, ".") => prefix.to_string(),
            (true, p) => p.to_string(),
            (false, p) if p.starts_with('[') => format!("{prefix}{p}"),
            (false, p) => format!("{prefix}.{p}"),
        };
        let inner = e.into_inner();
        let code = if inner.is_syntax() || inner.is_eof() {
            "malformed_json"
        } else {
            "invalid_request"
        };
        Error::input(kind, code, field, inner.to_string())
    }
}

fn raise(
    py: Python<'_>,
    class: &str,
    message: String,
    code: Option<String>,
    field: Option<String>,
) -> PyErr {
    let made = py
        .import("vamflex.errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1((message, code, field)));
    match made {
        Ok(obj) => PyErr::from_value(obj),
        Err(e) => e,
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        Python::attach(|py| match e {
            Error::Input { kind, info } => {
                raise(py, kind.class(), info.message, Some(info.code), info.field)
            }
            Error::Computation(info) => {
                raise(py, "ComputationError", info.message, Some(info.code), None)
            }
            Error::Run(dynamics_engine::run::RunError::Scene(s)) => raise(
                py,
                "SceneError",
                s.message,
                Some("invalid_scene".into()),
                Some(s.field),
            ),
            Error::Run(r @ dynamics_engine::run::RunError::Section { .. })
            | Error::Run(r @ dynamics_engine::run::RunError::Mesh { .. }) => {
                let field = match &r {
                    dynamics_engine::run::RunError::Section { field, info } => match &info.field {
                        Some(inner) => format!("{field}.{inner}"),
                        None => field.clone(),
                    },
                    dynamics_engine::run::RunError::Mesh { field, .. } => field.clone(),
                    _ => unreachable!("matched above"),
                };
                raise(
                    py,
                    "SceneError",
                    r.to_string(),
                    Some("invalid_section".into()),
                    Some(field),
                )
            }
            Error::Run(r) => raise(
                py,
                "RunError",
                r.to_string(),
                Some("run_failed".into()),
                None,
            ),
            e @ Error::Io { .. } => pyo3::exceptions::PyOSError::new_err(e.to_string()),
            Error::Python(e) => e,
        })
    }
}

pub type Result<T> = std::result::Result<T, Error>;
