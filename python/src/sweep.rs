//! `vamflex.sweep`: a parameter sweep through the engine's sweep library (docs/sweeps.md), into the same
//! sweep folder as `dynamics-engine sweep`.
use crate::error::{Error, InputKind, Result};
use crate::run::limits;
use dynamics_engine::run::RunOptions;
use dynamics_engine::sweep::{
    check_folder, collect, freeze, run_indices, spec::SweepError, FolderError, Outcome, RunSpec,
    SweepOptions, ValidSweep,
};
use pyo3::prelude::*;
use std::path::PathBuf;

/// One run of a sweep call: its index, `ok` / `failed` / `skipped`, and its wall time in seconds.
type RunLine = (usize, String, f64);

/// A sweep error as a Python exception: a field of the sweep file (or of a run's scene) is a
/// `SceneError` naming it; a file that cannot be read an `OSError`.
fn sweep_error(e: SweepError) -> Error {
    let msg = e.to_string();
    let scene =
        |code: &str, field: String| Error::input(InputKind::Scene, code, field, msg.clone());
    match e {
        SweepError::Read { path, source } => Error::Io {
            path: path.display().to_string(),
            source,
        },
        SweepError::Parse { .. } => scene("invalid_sweep", "(root)".into()),
        SweepError::Field { field, .. } => scene("invalid_sweep", field),
        SweepError::Pointer { field, .. } => scene("invalid_sweep", field),
        SweepError::Metric { field, .. } => scene("invalid_sweep", field),
        SweepError::Scene { source, .. } => {
            scene("invalid_scene", format!("scene.{}", source.field))
        }
    }
}

fn folder_error(e: FolderError) -> Error {
    match e {
        FolderError::Sweep(s) => sweep_error(s),
        e @ (FolderError::Refused { .. } | FolderError::OtherSweep { .. }) => {
            Error::input(InputKind::Other, "invalid_out", "out", e.to_string())
        }
        e => Error::Computation(shared::ErrorInfo::new("sweep_failed", e.to_string(), None)),
    }
}

/// Check and expand a sweep file (JSON text; a relative `scene` is read beside `path`); returns the number
/// of runs.
#[pyfunction]
pub fn check_sweep(sweep_json: &str, path: PathBuf) -> PyResult<usize> {
    let s = ValidSweep::from_json(sweep_json, &path).map_err(sweep_error)?;
    Ok(s.runs.len())
}

/// Run every run of the sweep (JSON text read from `path`, which locates a relative `scene`) into the
/// sweep folder `out`, `jobs` at a time, without the GIL; runs finished before with the same scene are
/// skipped. Writes `out/sweep.csv` and the plots. Returns the text of `sweep.csv` and, per run in index
/// order, `(index, status, seconds)` with status `ok`, `failed` or `skipped`.
#[pyfunction(name = "sweep")]
#[pyo3(signature = (sweep_json, path, out, jobs=1, cache_dir=None, service=None, figures=true,
    service_connect_timeout=None, service_timeout=None, service_deadline=None, service_attempts=None))]
#[allow(clippy::too_many_arguments)]
pub fn run_sweep(
    py: Python<'_>,
    sweep_json: &str,
    path: PathBuf,
    out: PathBuf,
    jobs: usize,
    cache_dir: Option<PathBuf>,
    service: Option<String>,
    figures: bool,
    service_connect_timeout: Option<f64>,
    service_timeout: Option<f64>,
    service_deadline: Option<f64>,
    service_attempts: Option<i64>,
) -> PyResult<(String, Vec<RunLine>)> {
    if !(1..=64).contains(&jobs) {
        return Err(Error::input(
            InputKind::Other,
            "invalid_argument",
            "jobs",
            format!("{jobs} is not a number of runs at a time in [1, 64]"),
        )
        .into());
    }
    let service_limits = limits(
        service_connect_timeout,
        service_timeout,
        service_deadline,
        service_attempts,
    )?;
    let valid = ValidSweep::from_json(sweep_json, &path).map_err(sweep_error)?;
    let opts = SweepOptions {
        run: RunOptions {
            service,
            service_limits,
            cache_dir,
            figures,
            progress: false,
            on_step: None,
        },
        jobs,
    };
    let done = py.detach(|| -> Result<_> {
        check_folder(&out).map_err(folder_error)?;
        freeze(&out, &valid, &path, true).map_err(folder_error)?;
        let indices: Vec<usize> = (0..valid.runs.len()).collect();
        let quiet = |_: &RunSpec, _: &Outcome| {};
        let outcomes = run_indices(&out, &valid, &indices, &opts, &quiet).map_err(folder_error)?;
        collect(&out, &valid).map_err(folder_error)?;
        let csv = std::fs::read_to_string(out.join("sweep.csv")).map_err(|source| Error::Io {
            path: out.join("sweep.csv").display().to_string(),
            source,
        })?;
        let runs = outcomes
            .iter()
            .map(|o| {
                let r = o.record();
                let status = match o {
                    Outcome::Skipped(_) => "skipped",
                    Outcome::Ran(r) if r.ok() => "ok",
                    Outcome::Ran(_) => "failed",
                };
                (r.index, status.to_string(), r.wall_time_s)
            })
            .collect::<Vec<_>>();
        Ok((csv, runs))
    })?;
    Ok(done)
}
