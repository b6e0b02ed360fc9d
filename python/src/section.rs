//! The analysed section in-process: analysis, its content id, the laws evaluated at many states (without
//! the GIL), the law's constants and 3-D recovery. The Python class `vamflex.Section` wraps it.
use crate::error::{Error, InputKind, Result};
use crate::mesh::{from_json, from_py, PyMesh};
use nalgebra::Vector6;
use numpy::{
    PyArrayDyn, PyArrayMethods, PyReadonlyArray2, PyReadwriteArrayDyn, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use rayon::prelude::*;
use section_service::nonlinear::{evaluate_exact, section_radius, trapeze_law};
use section_service::{Section, SOLVER_VERSION};
use shared::api::SectionOptions;
use shared::law::LawResponse;
use shared::matrix::mat6_to_na;
use shared::recovery::RecoverInput;
use shared::{LawModel, LawOutput, Mesh};
use std::sync::OnceLock;
use vamflex_law::ConstitutiveLaw;

/// States per parallel task: large enough that scheduling costs nothing next to the evaluations.
const CHUNK: usize = 4096;

/// An analysed section held by the extension (`vamflex._native.Section`).
#[pyclass(name = "Section", module = "vamflex._native", frozen)]
pub struct PySection {
    section: Section,
    mesh: Mesh,
    options: SectionOptions,
    id: OnceLock<String>,
}

/// Analyse `mesh` (a `vamflex.Mesh`) with `options` (a dict of the analysis options, docs/http-api.md
/// `options`: `{"curvature": "expansion" | "exact"}`, default expansion). Returns the native
/// section and its properties as the JSON text of `properties` (docs/http-api.md).
#[pyfunction]
#[pyo3(signature = (mesh, options=None))]
pub fn analyze(
    py: Python<'_>,
    mesh: &PyMesh,
    options: Option<&Bound<'_, PyAny>>,
) -> PyResult<(PySection, String)> {
    let options: SectionOptions = match options {
        Some(o) => from_py(InputKind::Other, "options", o)?,
        None => SectionOptions::default(),
    };
    let mesh = mesh.mesh.clone();
    let section = py
        .detach(|| section_service::analyze(&mesh, &options))
        .map_err(|e| Error::section(InputKind::Mesh, e))?;
    Ok(PySection::new(section, mesh, options)?)
}

impl PySection {
    /// Wrap an analysed section; with the JSON text of its `properties` (docs/http-api.md).
    pub fn new(section: Section, mesh: Mesh, options: SectionOptions) -> Result<(Self, String)> {
        let props = serde_json::to_string(&section.properties).map_err(|e| {
            Error::Computation(shared::ErrorInfo::new("internal", e.to_string(), None))
        })?;
        Ok((
            PySection {
                section,
                mesh,
                options,
                id: OnceLock::new(),
            },
            props,
        ))
    }
}

fn model(s: &str) -> Result<LawModel> {
    match s {
        "linear" => Ok(LawModel::Linear),
        "trapeze" => Ok(LawModel::Trapeze),
        "exact" => Ok(LawModel::Exact),
        _ => Err(Error::input(
            InputKind::Other,
            "unknown_model",
            "model",
            format!("unknown model '{s}' (expected linear, trapeze or exact)"),
        )),
    }
}

fn outputs(names: &[String]) -> Result<Vec<LawOutput>> {
    if names.is_empty() {
        return Err(Error::input(
            InputKind::Other,
            "no_outputs",
            "outputs",
            "name at least one of forces, tangent, secant",
        ));
    }
    names
        .iter()
        .enumerate()
        .map(|(i, n)| match n.as_str() {
            "forces" => Ok(LawOutput::Forces),
            "tangent" => Ok(LawOutput::Tangent),
            "secant" => Ok(LawOutput::Secant),
            _ => Err(Error::input(
                InputKind::Other,
                "unknown_output",
                format!("outputs[{i}]"),
                format!("unknown output '{n}' (expected forces, tangent, secant)"),
            )),
        })
        .collect()
}

/// Row-major copy of a nalgebra 6x6 into `out[..36]`.
#[inline]
fn put6x6(out: &mut [f64], m: &nalgebra::Matrix6<f64>) {
    for i in 0..6 {
        for j in 0..6 {
            out[6 * i + j] = m[(i, j)];
        }
    }
}

/// Where the outputs of `n` states go: flat row-major slices of the numpy arrays (forces `n*6`, tangent and
/// secant `n*36`), `None` for an output not asked for.
struct Outs<'a> {
    forces: Option<&'a mut [f64]>,
    tangent: Option<&'a mut [f64]>,
    secant: Option<&'a mut [f64]>,
}

/// One chunk's slices of (forces, tangent) and secant, as the zipped per-output splits give them.
type ChunkJob<'a> = (
    (Option<&'a mut [f64]>, Option<&'a mut [f64]>),
    Option<&'a mut [f64]>,
);

/// Fill the outputs of a run of states with `one(state index, forces, tangent, secant)`, in parallel chunks
/// when there are many (every state is computed alone, so the numbers do not depend on the split). `one`
/// returns false for a state it refuses; each chunk stops at its first refusal and the lowest refused index
/// is returned (`None`: every state written).
fn fill<F>(n: usize, outs: Outs<'_>, one: F) -> Option<usize>
where
    F: Fn(usize, Option<&mut [f64]>, Option<&mut [f64]>, Option<&mut [f64]>) -> bool + Sync,
{
    let nchunks = n.div_ceil(CHUNK);
    // Per-chunk slices of one output; an output not asked for gives `None` for every chunk.
    fn split(v: Option<&mut [f64]>, per: usize, nchunks: usize) -> Vec<Option<&mut [f64]>> {
        match v {
            Some(v) => v.chunks_mut(per * CHUNK).map(Some).collect(),
            None => (0..nchunks).map(|_| None).collect(),
        }
    }
    let chunk = |c: usize, ((mut f, mut t), mut s): ChunkJob<'_>| {
        let start = c * CHUNK;
        for k in 0..(n - start).min(CHUNK) {
            let ok = one(
                start + k,
                f.as_deref_mut().map(|f| &mut f[6 * k..6 * k + 6]),
                t.as_deref_mut().map(|t| &mut t[36 * k..36 * k + 36]),
                s.as_deref_mut().map(|s| &mut s[36 * k..36 * k + 36]),
            );
            if !ok {
                return Some(start + k);
            }
        }
        None
    };
    let jobs = split(outs.forces, 6, nchunks)
        .into_iter()
        .zip(split(outs.tangent, 36, nchunks))
        .zip(split(outs.secant, 36, nchunks))
        .enumerate();
    if nchunks > 1 {
        jobs.collect::<Vec<_>>()
            .into_par_iter()
            .filter_map(|(c, job)| chunk(c, job))
            .min()
    } else {
        jobs.filter_map(|(c, job)| chunk(c, job)).min()
    }
}

/// The index of the first state that is not finite or beyond the moderate-strain range.
fn first_bad(radius: f64, flat: &[f64]) -> Option<usize> {
    flat.par_chunks(6 * CHUNK)
        .enumerate()
        .find_map_first(|(c, states)| {
            states
                .chunks_exact(6)
                .position(|e| vamflex_law::check_strain(e, radius, "").is_err())
                .map(|k| c * CHUNK + k)
        })
}

/// The error of state `i`, which the library's check refuses, naming `strains[i][k]`.
fn strain_error(radius: f64, flat: &[f64], i: usize) -> Error {
    let e = &flat[6 * i..6 * i + 6];
    match vamflex_law::check_strain(e, radius, &format!("strains[{i}]")) {
        Err(err) => Error::input(InputKind::Strain, err.code, err.field, err.message),
        Ok(_) => Error::Computation(shared::ErrorInfo::new(
            "internal",
            format!("state {i} was refused and then accepted"),
            None,
        )),
    }
}

/// Evaluate `model` at the states `flat` (`n*6`) into `outs`, every state checked as the library does
/// (finite, within the moderate-strain range). With `keep_on_error` (an `out=` array the caller keeps) all
/// states are checked before anything is written, so the array keeps its contents when the call fails;
/// otherwise (new arrays, dropped on an error) each state is checked as it is evaluated, in one pass.
fn compute(
    section: &Section,
    model: LawModel,
    flat: &[f64],
    outs: Outs<'_>,
    keep_on_error: bool,
) -> Result<()> {
    let radius = section_radius(section);
    if keep_on_error || model == LawModel::Exact {
        if let Some(i) = first_bad(radius, flat) {
            return Err(strain_error(radius, flat, i));
        }
    }
    let n = flat.len() / 6;
    let state = |i: usize| Vector6::from_column_slice(&flat[6 * i..6 * i + 6]);
    // Checked here unless checked above; a refused state stops its chunk (the arrays are dropped).
    let checked = |i: usize| -> Option<Vector6<f64>> {
        if keep_on_error {
            Some(state(i))
        } else {
            vamflex_law::check_strain(&flat[6 * i..6 * i + 6], radius, "").ok()
        }
    };
    let refused = match model {
        LawModel::Linear => {
            let k6 = mat6_to_na(&section.properties.timoshenko_stiffness);
            fill(n, outs, |i, f, t, s| {
                let Some(e) = checked(i) else { return false };
                if let Some(f) = f {
                    f.copy_from_slice((k6 * e).as_slice());
                }
                if let Some(t) = t {
                    put6x6(t, &k6);
                }
                if let Some(s) = s {
                    put6x6(s, &k6);
                }
                true
            })
        }
        LawModel::Trapeze => {
            let law = trapeze_law(section).map_err(|e| Error::section(InputKind::Strain, e))?;
            if outs.tangent.is_none() && outs.secant.is_none() {
                // The force part of `state` alone: the same operations in the same order, so the same bits,
                // without the tangent and secant work.
                fill(n, outs, |i, f, _, _| {
                    let Some(e) = checked(i) else { return false };
                    if let Some(f) = f {
                        f.copy_from_slice(law.forces(&e).as_slice());
                    }
                    true
                })
            } else {
                fill(n, outs, |i, f, t, s| {
                    let Some(e) = checked(i) else { return false };
                    let st = law.state(&e);
                    if let Some(f) = f {
                        f.copy_from_slice(st.forces.as_slice());
                    }
                    if let Some(t) = t {
                        put6x6(t, &st.tangent);
                    }
                    if let Some(s) = s {
                        put6x6(s, &st.secant);
                    }
                    true
                })
            }
        }
        LawModel::Exact => {
            let asked: Vec<LawOutput> = [
                (outs.forces.is_some(), LawOutput::Forces),
                (outs.tangent.is_some(), LawOutput::Tangent),
                (outs.secant.is_some(), LawOutput::Secant),
            ]
            .into_iter()
            .filter_map(|(want, o)| want.then_some(o))
            .collect();
            let states: Vec<Vector6<f64>> = (0..n).map(state).collect();
            let reports = evaluate_exact(section, &states, &asked)
                .map_err(|e| Error::section(InputKind::Strain, e))?;
            let Outs {
                mut forces,
                mut tangent,
                mut secant,
            } = outs;
            // Every asked output of every state is written (a new output array holds stale values).
            let missing = |what: &str| {
                Error::Computation(shared::ErrorInfo::new(
                    "internal",
                    format!("the exact solve returned no {what}"),
                    None,
                ))
            };
            for (i, r) in reports.iter().enumerate() {
                if let Some(out) = forces.as_deref_mut() {
                    let v = r.result.forces.as_ref().ok_or_else(|| missing("forces"))?;
                    out[6 * i..6 * i + 6].copy_from_slice(v);
                }
                for (out, m, what) in [
                    (tangent.as_deref_mut(), &r.result.tangent, "tangent"),
                    (secant.as_deref_mut(), &r.result.secant, "secant"),
                ] {
                    if let Some(out) = out {
                        let m = m.as_ref().ok_or_else(|| missing(what))?;
                        for (row, vals) in m.iter().enumerate() {
                            out[36 * i + 6 * row..36 * i + 6 * row + 6].copy_from_slice(vals);
                        }
                    }
                }
            }
            None
        }
    };
    match refused {
        Some(i) => Err(strain_error(radius, flat, i)),
        None => Ok(()),
    }
}

/// The array an output is written into: `given` when the caller passed one (it must have `shape`), else a
/// new C-ordered array on recycled memory ([`crate::pool`]) whose every element the evaluation writes
/// before it is returned.
fn target<'py>(
    py: Python<'py>,
    given: Option<Bound<'py, PyArrayDyn<f64>>>,
    field: &str,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    match given {
        Some(a) if a.shape() == shape => Ok(a),
        Some(a) => Err(Error::input(
            InputKind::Other,
            "invalid_out",
            field,
            format!("expected shape {shape:?}, got {:?}", a.shape()),
        )
        .into()),
        None => crate::pool::array(py, shape),
    }
}

type Out<'py> = Option<Bound<'py, PyAny>>;

#[pymethods]
impl PySection {
    /// The section's content id (SHA-256 hex of the canonical mesh, options and solver version): the id the
    /// service and the CLI give the same mesh.
    #[getter]
    fn id(&self) -> PyResult<String> {
        if let Some(id) = self.id.get() {
            return Ok(id.clone());
        }
        let id = section_service::section_id(&self.mesh, &self.options).map_err(|e| {
            Error::Computation(shared::ErrorInfo::new("internal", e.to_string(), None))
        })?;
        Ok(self.id.get_or_init(|| id).clone())
    }

    /// Evaluate `model` at the `(n, 6)` float64 C-contiguous `strains`; returns `(forces (n, 6) | None,
    /// tangent (n, 6, 6) | None, secant (n, 6, 6) | None)`, each computed only when named in `outputs`.
    /// `out_forces`, `out_tangent`, `out_secant`: C-contiguous writeable float64 arrays of those shapes to
    /// write into (and return) instead of new ones; `None` allocates.
    #[pyo3(signature = (strains, model, outputs, out_forces=None, out_tangent=None, out_secant=None))]
    #[allow(clippy::too_many_arguments)]
    fn stiffness<'py>(
        &self,
        py: Python<'py>,
        strains: PyReadonlyArray2<'py, f64>,
        model: &str,
        outputs: Vec<String>,
        out_forces: Option<Bound<'py, PyArrayDyn<f64>>>,
        out_tangent: Option<Bound<'py, PyArrayDyn<f64>>>,
        out_secant: Option<Bound<'py, PyArrayDyn<f64>>>,
    ) -> PyResult<(Out<'py>, Out<'py>, Out<'py>)> {
        let model = self::model(model)?;
        let outs = self::outputs(&outputs)?;
        let shape = strains.shape();
        if shape[1] != 6 {
            return Err(Error::input(
                InputKind::Strain,
                "wrong_length",
                "strains",
                format!(
                    "a strain state has 6 components [γ11, 2γ12, 2γ13, κ1, κ2, κ3], got {}",
                    shape[1]
                ),
            )
            .into());
        }
        let n = shape[0];
        let flat = strains.as_slice().map_err(|e| {
            Error::input(
                InputKind::Strain,
                "not_contiguous",
                "strains",
                e.to_string(),
            )
        })?;
        let want = |o: LawOutput| outs.contains(&o);
        let (out_forces_given, out_tangent_given, out_secant_given) = (
            out_forces.is_some(),
            out_tangent.is_some(),
            out_secant.is_some(),
        );
        let forces = want(LawOutput::Forces)
            .then(|| target(py, out_forces, "out.forces", &[n, 6]))
            .transpose()?;
        let tangent = want(LawOutput::Tangent)
            .then(|| target(py, out_tangent, "out.tangent", &[n, 6, 6]))
            .transpose()?;
        let secant = want(LawOutput::Secant)
            .then(|| target(py, out_secant, "out.secant", &[n, 6, 6]))
            .transpose()?;
        {
            // Write access to every output for the call: the borrow checking of `numpy` refuses an
            // output that overlaps `strains` or another output, or is read-only.
            let borrow = |a: &Bound<'py, PyArrayDyn<f64>>, field: &str| {
                a.try_readwrite().map_err(|e| {
                    Error::input(InputKind::Other, "invalid_out", field, e.to_string())
                })
            };
            let mut gf = forces
                .as_ref()
                .map(|a| borrow(a, "out.forces"))
                .transpose()?;
            let mut gt = tangent
                .as_ref()
                .map(|a| borrow(a, "out.tangent"))
                .transpose()?;
            let mut gs = secant
                .as_ref()
                .map(|a| borrow(a, "out.secant"))
                .transpose()?;
            fn slice<'a>(
                g: &'a mut PyReadwriteArrayDyn<'_, f64>,
                field: &str,
            ) -> Result<&'a mut [f64]> {
                g.as_slice_mut().map_err(|e| {
                    Error::input(InputKind::Other, "invalid_out", field, e.to_string())
                })
            }
            let dest = Outs {
                forces: gf.as_mut().map(|g| slice(g, "out.forces")).transpose()?,
                tangent: gt.as_mut().map(|g| slice(g, "out.tangent")).transpose()?,
                secant: gs.as_mut().map(|g| slice(g, "out.secant")).transpose()?,
            };
            let section = &self.section;
            let keep = out_forces_given || out_tangent_given || out_secant_given;
            py.detach(|| compute(section, model, flat, dest, keep))?;
        }
        Ok((
            forces.map(Bound::into_any),
            tangent.map(Bound::into_any),
            secant.map(Bound::into_any),
        ))
    }

    /// The JSON text of `GET /v1/sections/{id}/law` for this section (the closed-form law's constants).
    fn law_json(&self, py: Python<'_>) -> PyResult<String> {
        let section = &self.section;
        let trapeze = py
            .detach(|| trapeze_law(section))
            .map_err(|e| Error::section(InputKind::Other, e))?;
        let p = &section.properties;
        let answer = LawResponse {
            section_id: self.id()?,
            solver_version: SOLVER_VERSION.to_string(),
            local_models: vec![LawModel::Linear, LawModel::Trapeze],
            timoshenko_stiffness: p.timoshenko_stiffness,
            classical_stiffness: p.classical_stiffness,
            trapeze: Some((*trapeze).clone().into()),
        };
        serde_json::to_string(&answer)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
    }

    /// 3-D recovery: `body` is the JSON text of a `POST /v1/sections/{id}/recover` body; returns the JSON
    /// text of its answer.
    fn recover_json(&self, py: Python<'_>, body: &str) -> PyResult<String> {
        let input: RecoverInput = from_json(InputKind::Strain, "", body)?;
        let section = &self.section;
        let out = py
            .detach(|| section_service::recover(section, &input))
            .map_err(|e| Error::section(InputKind::Strain, e))?;
        serde_json::to_string(&out)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
    }
}
