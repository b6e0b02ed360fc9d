//! The analysed section in-process: analysis, its content id, the laws evaluated at many states (without
//! the GIL), the law's constants and 3-D recovery. The Python class `vamflex.Section` wraps it.
use crate::error::{Error, InputKind, Result};
use crate::mesh::{from_json, from_py, PyMesh};
use nalgebra::Vector6;
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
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

/// Analyse `mesh` (a `vamflex.Mesh`) with `options` (a dict; empty in this version). Returns the native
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
    let props = serde_json::to_string(&section.properties)
        .map_err(|e| Error::Computation(shared::ErrorInfo::new("internal", e.to_string(), None)))?;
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

/// Outputs of `n` states, flat row-major: forces `n*6`, tangent and secant `n*36` (empty when not asked).
struct Buffers {
    forces: Vec<f64>,
    tangent: Vec<f64>,
    secant: Vec<f64>,
}

impl Buffers {
    fn new(n: usize, outs: &[LawOutput]) -> Buffers {
        let len = |o: LawOutput, k: usize| if outs.contains(&o) { n * k } else { 0 };
        Buffers {
            forces: vec![0.0; len(LawOutput::Forces, 6)],
            tangent: vec![0.0; len(LawOutput::Tangent, 36)],
            secant: vec![0.0; len(LawOutput::Secant, 36)],
        }
    }
}

/// Fill the buffers of a run of states with `one(state index, forces, tangent, secant)`, in parallel chunks
/// when there are many (every state is computed alone, so the numbers do not depend on the split).
fn fill<F>(n: usize, b: &mut Buffers, one: F)
where
    F: Fn(usize, Option<&mut [f64]>, Option<&mut [f64]>, Option<&mut [f64]>) + Sync,
{
    let chunk = |c: usize, f: &mut [f64], t: &mut [f64], s: &mut [f64]| {
        let start = c * CHUNK;
        let m = (n - start).min(CHUNK);
        for k in 0..m {
            one(
                start + k,
                (!f.is_empty()).then(|| &mut f[6 * k..6 * k + 6]),
                (!t.is_empty()).then(|| &mut t[36 * k..36 * k + 36]),
                (!s.is_empty()).then(|| &mut s[36 * k..36 * k + 36]),
            );
        }
    };
    let nchunks = n.div_ceil(CHUNK);
    // Split each buffer into per-chunk slices (an empty buffer gives empty slices).
    fn split(v: &mut [f64], per: usize, nchunks: usize) -> Vec<&mut [f64]> {
        if v.is_empty() {
            return (0..nchunks).map(|_| <&mut [f64]>::default()).collect();
        }
        v.chunks_mut(per).collect()
    }
    let f = split(&mut b.forces, 6 * CHUNK, nchunks);
    let t = split(&mut b.tangent, 36 * CHUNK, nchunks);
    let s = split(&mut b.secant, 36 * CHUNK, nchunks);
    let jobs: Vec<_> = f.into_iter().zip(t).zip(s).enumerate().collect();
    if nchunks > 1 {
        jobs.into_par_iter()
            .for_each(|(c, ((f, t), s))| chunk(c, f, t, s));
    } else {
        jobs.into_iter()
            .for_each(|(c, ((f, t), s))| chunk(c, f, t, s));
    }
}

/// Check every state as the library does (finite, within the moderate-strain range), naming `strains[i][k]`.
fn check(section: &Section, flat: &[f64]) -> Result<()> {
    let radius = section_radius(section);
    // The field name is only formatted for the state that fails.
    let bad = flat
        .par_chunks(6 * CHUNK)
        .enumerate()
        .find_map_first(|(c, states)| {
            states.chunks_exact(6).enumerate().find_map(|(k, e)| {
                vamflex_law::check_strain(e, radius, "")
                    .err()
                    .map(|_| c * CHUNK + k)
            })
        });
    match bad {
        None => Ok(()),
        Some(i) => {
            let e = &flat[6 * i..6 * i + 6];
            let err = vamflex_law::check_strain(e, radius, &format!("strains[{i}]"))
                .expect_err("failed above");
            Err(Error::input(
                InputKind::Strain,
                err.code,
                err.field,
                err.message,
            ))
        }
    }
}

fn compute(
    section: &Section,
    model: LawModel,
    flat: &[f64],
    outs: &[LawOutput],
) -> Result<Buffers> {
    check(section, flat)?;
    let n = flat.len() / 6;
    let mut b = Buffers::new(n, outs);
    let state = |i: usize| Vector6::from_column_slice(&flat[6 * i..6 * i + 6]);
    match model {
        LawModel::Linear => {
            let k6 = mat6_to_na(&section.properties.timoshenko_stiffness);
            fill(n, &mut b, |i, f, t, s| {
                if let Some(f) = f {
                    f.copy_from_slice((k6 * state(i)).as_slice());
                }
                if let Some(t) = t {
                    put6x6(t, &k6);
                }
                if let Some(s) = s {
                    put6x6(s, &k6);
                }
            });
        }
        LawModel::Trapeze => {
            let law = trapeze_law(section).map_err(|e| Error::section(InputKind::Strain, e))?;
            if outs == [LawOutput::Forces] {
                // The force part of `state` alone: the same operations in the same order, so the same bits,
                // without the tangent and secant work.
                fill(n, &mut b, |i, f, _, _| {
                    if let Some(f) = f {
                        f.copy_from_slice(law.forces(&state(i)).as_slice());
                    }
                });
                return Ok(b);
            }
            fill(n, &mut b, |i, f, t, s| {
                let st = law.state(&state(i));
                if let Some(f) = f {
                    f.copy_from_slice(st.forces.as_slice());
                }
                if let Some(t) = t {
                    put6x6(t, &st.tangent);
                }
                if let Some(s) = s {
                    put6x6(s, &st.secant);
                }
            });
        }
        LawModel::Exact => {
            let states: Vec<Vector6<f64>> = (0..n).map(state).collect();
            let reports = evaluate_exact(section, &states, outs)
                .map_err(|e| Error::section(InputKind::Strain, e))?;
            for (i, r) in reports.iter().enumerate() {
                if let Some(v) = &r.result.forces {
                    b.forces[6 * i..6 * i + 6].copy_from_slice(v);
                }
                for (m, buf) in [
                    (&r.result.tangent, &mut b.tangent),
                    (&r.result.secant, &mut b.secant),
                ] {
                    if let Some(m) = m {
                        for (row, vals) in m.iter().enumerate() {
                            buf[36 * i + 6 * row..36 * i + 6 * row + 6].copy_from_slice(vals);
                        }
                    }
                }
            }
        }
    }
    Ok(b)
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
    fn stiffness<'py>(
        &self,
        py: Python<'py>,
        strains: PyReadonlyArray2<'py, f64>,
        model: &str,
        outputs: Vec<String>,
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
        let section = &self.section;
        let b = py.detach(|| compute(section, model, flat, &outs))?;
        let arr = |v: Vec<f64>, dims: &[usize]| -> PyResult<Out<'py>> {
            if v.is_empty() && n > 0 {
                return Ok(None);
            }
            Ok(Some(PyArray1::from_vec(py, v).reshape(dims)?.into_any()))
        };
        let want = |o: LawOutput| outs.contains(&o);
        Ok((
            if want(LawOutput::Forces) {
                arr(b.forces, &[n, 6])?
            } else {
                None
            },
            if want(LawOutput::Tangent) {
                arr(b.tangent, &[n, 6, 6])?
            } else {
                None
            },
            if want(LawOutput::Secant) {
                arr(b.secant, &[n, 6, 6])?
            } else {
                None
            },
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
