//! `vamflex.run`: a scene through the dynamics engine's library, in memory, optionally writing the same
//! output folder as `dynamics-engine run`.
use crate::error::{Error, InputKind, Result};
use dynamics_engine::run::{needs_coupling, run_coupled, run_scene, RunOptions, StepCallback};
use dynamics_engine::scene::ValidScene;
use dynamics_engine::section_source::http_client::ServiceLimits;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

fn validate(text: &str) -> Result<ValidScene> {
    ValidScene::from_json(text).map_err(|s| Error::Input {
        kind: InputKind::Scene,
        info: shared::ErrorInfo::new("invalid_scene", s.message, Some(s.field)),
    })
}

/// Validate a scene (JSON text) without running it; raises `SceneError` naming the field.
#[pyfunction]
pub fn check_scene(scene_json: &str) -> PyResult<()> {
    validate(scene_json)?;
    Ok(())
}

/// `value` seconds as a duration: a number in (0, 86400], as the CLI's `--service-*` seconds.
fn seconds(field: &str, value: Option<f64>, default: Duration) -> Result<Duration> {
    match value {
        None => Ok(default),
        Some(v) if v > 0.0 && v <= 86_400.0 => Ok(Duration::from_secs_f64(v)),
        Some(v) => Err(Error::input(
            InputKind::Other,
            "invalid_argument",
            field,
            format!("{v} is not a number of seconds in (0, 86400]"),
        )),
    }
}

/// The limits of the service client from the keyword arguments, each defaulting to the CLI's default.
pub(crate) fn limits(
    connect_timeout: Option<f64>,
    timeout: Option<f64>,
    deadline: Option<f64>,
    attempts: Option<i64>,
) -> Result<ServiceLimits> {
    let d = ServiceLimits::default();
    let attempts = match attempts {
        None => d.attempts,
        Some(n @ 1..=100) => n as u32,
        Some(n) => {
            return Err(Error::input(
                InputKind::Other,
                "invalid_argument",
                "service_attempts",
                format!("{n} is not a number of attempts in [1, 100]"),
            ))
        }
    };
    Ok(ServiceLimits {
        connect_timeout: seconds(
            "service_connect_timeout",
            connect_timeout,
            d.connect_timeout,
        )?,
        request_timeout: seconds("service_timeout", timeout, d.request_timeout)?,
        deadline: seconds("service_deadline", deadline, d.deadline)?,
        attempts,
    })
}

/// Run the scene (JSON text). `out`: also write the output folder of `dynamics-engine run` there.
/// `progress`: `True` for the terminal progress bar, or a callable `f(t, t_end)` called after every
/// accepted step (an exception it raises stops the run). Returns a dict: `summary` (JSON text of
/// `summary.json`), `columns` (sensor column names), `t` (n,), `values` (n, columns), and `steps` (a dict
/// of per-step arrays), `failure` (None, or why the integration stopped early). `service_*`: the limits
/// of the `--service-*` flags of `dynamics-engine run` (seconds; attempts), `None` for the CLI's default.
#[pyfunction]
#[pyo3(signature = (scene_json, out=None, progress=None, cache_dir=None, service=None, figures=true,
    service_connect_timeout=None, service_timeout=None, service_deadline=None, service_attempts=None))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    scene_json: &str,
    out: Option<PathBuf>,
    progress: Option<Bound<'py, PyAny>>,
    cache_dir: Option<PathBuf>,
    service: Option<String>,
    figures: bool,
    service_connect_timeout: Option<f64>,
    service_timeout: Option<f64>,
    service_deadline: Option<f64>,
    service_attempts: Option<i64>,
) -> PyResult<Bound<'py, PyDict>> {
    let service_limits = limits(
        service_connect_timeout,
        service_timeout,
        service_deadline,
        service_attempts,
    )?;
    let scene = validate(scene_json)?;
    let (bar, callback) = match &progress {
        None => (false, None),
        Some(p) if p.is_callable() => (false, Some(p.clone().unbind())),
        Some(p) => (p.is_truthy()?, None),
    };
    // The callback's Python exception is kept here and re-raised once the run has stopped.
    let raised: Arc<std::sync::Mutex<Option<PyErr>>> = Arc::default();
    let on_step = callback.map(|cb| {
        let raised = raised.clone();
        StepCallback(Arc::new(move |t: f64, t_end: f64| {
            Python::attach(|py| {
                let r = py
                    .check_signals()
                    .and_then(|_| cb.call1(py, (t, t_end)).map(|_| ()));
                r.map_err(|e| {
                    let msg = e.to_string();
                    *raised.lock().expect("not poisoned") = Some(e);
                    format!("stopped by the progress callback: {msg}")
                })
            })
        }))
    });
    let opts = RunOptions {
        service,
        service_limits,
        cache_dir,
        figures,
        progress: bar,
        on_step,
    };
    let result = py.detach(|| -> Result<_> {
        let output = if needs_coupling(&scene) {
            run_coupled(&scene, &opts)?
        } else {
            run_scene(&scene, &opts)?
        };
        let summary = match &out {
            Some(dir) => dynamics_engine::output::write_run(
                dir,
                &scene,
                &output.records(),
                opts.figures,
                output.summary.clone(),
            )
            .map_err(dynamics_engine::run::RunError::from)?,
            None => output.summary.clone(),
        };
        Ok((output, summary))
    });
    if let Some(e) = raised.lock().expect("not poisoned").take() {
        return Err(e);
    }
    let (output, summary) = result?;
    let d = PyDict::new(py);
    let summary = serde_json::to_string(&summary)
        .map_err(|e| Error::Run(dynamics_engine::run::RunError::Report(e)))?;
    d.set_item("summary", summary)?;
    let series = &output.series;
    d.set_item("columns", series.columns.clone())?;
    d.set_item("t", PyArray1::from_slice(py, &series.t))?;
    let flat: Vec<f64> = series.values.iter().flatten().copied().collect();
    d.set_item(
        "values",
        PyArray1::from_vec(py, flat).reshape([series.t.len(), series.columns.len()])?,
    )?;
    let steps = PyDict::new(py);
    let col = |f: &dyn Fn(&dynamics_engine::output::StepRecord) -> f64| -> Vec<f64> {
        output.steps.iter().map(f).collect()
    };
    steps.set_item("t", PyArray1::from_vec(py, col(&|s| s.t)))?;
    steps.set_item("dt", PyArray1::from_vec(py, col(&|s| s.dt)))?;
    let ints = |f: &dyn Fn(&dynamics_engine::output::StepRecord) -> usize| -> Vec<i64> {
        output.steps.iter().map(|s| f(s) as i64).collect()
    };
    steps.set_item(
        "newton_iterations",
        PyArray1::from_vec(py, ints(&|s| s.newton_iterations)),
    )?;
    steps.set_item("rejected", PyArray1::from_vec(py, ints(&|s| s.rejected)))?;
    steps.set_item(
        "energy_total",
        PyArray1::from_vec(py, col(&|s| s.energy_total)),
    )?;
    steps.set_item("work", PyArray1::from_vec(py, col(&|s| s.work)))?;
    d.set_item("steps", steps)?;
    d.set_item("failure", output.failure.clone())?;
    Ok(d)
}
