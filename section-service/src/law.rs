//! Evaluation of a section's constitutive law at strain states (docs/theory/nonlinear-laws.md): the entry the
//! CLI `stiffness` command and the HTTP `/stiffness` route share.
//!
//! Models: `linear` (`u = ½eᵀK6e`), `trapeze` (closed form, [`vamflex_law::TrapezeLaw`], built once per section by
//! [`crate::trapeze`]), `exact` (Newton on the warping per state, [`crate::exact`]). The per-section objects
//! (trapeze constants, exact solver with its symbolic factorization) are built on first use and held by the
//! section (and its clones) for as long as it lives, so calling [`evaluate`] on many small chunks costs nothing
//! extra.
//!
//! Every state is validated first (6 finite components, dimensionless strain within
//! [`vamflex_law::MAX_DIMENSIONLESS_STRAIN`]); the error names `strains[i]` (or `strains[i][k]`), with
//! `i` the index in the slice given to the call.
use crate::analysis::Section;
use crate::error::SectionError;
use crate::exact::ExactSolver;
use crate::trapeze::{build_trapeze, error_estimate};
use nalgebra::Vector6;
use rayon::prelude::*;
use shared::api::StiffnessResult;
use shared::matrix::{mat6_from_na, mat6_to_na, vec6_from_na};
use shared::{LawModel, LawOutput, Vec6};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;
use vamflex_law::{check_strain, ConstitutiveLaw, LawError, TrapezeLaw};

/// Cooperative cancellation of an evaluation: set by [`Cancel::cancel`] (e.g. the client went away) or
/// reached by its deadline. `exact` evaluations check it before every state (a state costs milliseconds),
/// and stop with the error code [`CANCELLED`]; the closed-form models do not check it.
#[derive(Debug, Clone, Default)]
pub struct Cancel {
    flag: Arc<AtomicBool>,
    deadline: Option<Instant>,
}

/// The error code of an evaluation stopped by its [`Cancel`].
pub const CANCELLED: &str = "cancelled";

impl Cancel {
    /// A token that is cancelled at `deadline` (never, if `None`) or by [`Cancel::cancel`].
    pub fn new(deadline: Option<Instant>) -> Self {
        Cancel {
            flag: Arc::default(),
            deadline,
        }
    }
    /// Cancel this token and every clone of it.
    pub fn cancel(&self) {
        self.flag.store(true, Ordering::Relaxed);
    }
    pub fn is_cancelled(&self) -> bool {
        self.flag.load(Ordering::Relaxed) || self.deadline.is_some_and(|d| Instant::now() >= d)
    }
    fn check(&self) -> Result<(), SectionError> {
        if self.is_cancelled() {
            Err(SectionError::numerical(
                CANCELLED,
                "the evaluation was cancelled (time limit reached or client gone)",
            ))
        } else {
            Ok(())
        }
    }
}

/// Per-section nonlinear objects, built on first use and held by the [`Section`] (and its clones) for as
/// long as it lives.
#[derive(Default)]
pub(crate) struct SectionLaws {
    trapeze: OnceLock<Result<Arc<TrapezeLaw>, SectionError>>,
    /// The warping responses of the trapeze law's strain modes (`crate::trapeze::mode_warping`).
    trapeze_modes: OnceLock<Arc<faer::Mat<f64>>>,
    exact: OnceLock<Result<Arc<ExactSolver>, SectionError>>,
}

impl std::fmt::Debug for SectionLaws {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SectionLaws")
            .field("trapeze", &self.trapeze.get().map(|r| r.is_ok()))
            .field("exact", &self.exact.get().map(|r| r.is_ok()))
            .finish()
    }
}

/// The section's `trapeze` law (what `GET /v1/sections/{id}/law` serves), built once per section.
pub fn trapeze_law(section: &Section) -> Result<Arc<TrapezeLaw>, SectionError> {
    section
        .laws
        .trapeze
        .get_or_init(|| build_trapeze(section).map(Arc::new))
        .clone()
}

/// The warping responses of the trapeze law's strain modes (n × 13), solved once per section: the law
/// builder integrates them, the `trapeze` recovery evaluates them at points.
pub(crate) fn trapeze_mode_warping(section: &Section) -> Arc<faer::Mat<f64>> {
    section
        .laws
        .trapeze_modes
        .get_or_init(|| Arc::new(crate::trapeze::mode_warping(section)))
        .clone()
}

/// The section's exact solver, built once per section.
pub fn exact_solver(section: &Section) -> Result<Arc<ExactSolver>, SectionError> {
    section
        .laws
        .exact
        .get_or_init(|| ExactSolver::new(section).map(Arc::new))
        .clone()
}

/// The input error of a strain state the law refuses (same code, field and message).
pub(crate) fn strain_error(e: LawError) -> SectionError {
    SectionError::input(e.code, e.field, e.message)
}

/// Largest distance of a node of the analysed mesh from the origin of the section's axes: the length
/// that turns curvatures into strains (strain limits, the trapeze law's radius, error scales).
pub fn section_radius(section: &Section) -> f64 {
    section
        .model
        .nodes
        .iter()
        .map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt())
        .fold(0.0, f64::max)
}

/// Validate all states (errors name `strains[i]`).
pub fn check_strains(
    section: &Section,
    strains: &[Vec6],
) -> Result<Vec<Vector6<f64>>, SectionError> {
    let radius = section_radius(section);
    strains
        .iter()
        .enumerate()
        .map(|(i, e)| check_strain(e, radius, &format!("strains[{i}]")).map_err(strain_error))
        .collect()
}

/// Evaluate `model` at every state of `strains` (order `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`), returning only
/// the requested `outputs`, in the order of `strains`.
pub fn evaluate(
    section: &Section,
    model: LawModel,
    strains: &[Vec6],
    outputs: &[LawOutput],
) -> Result<Vec<StiffnessResult>, SectionError> {
    evaluate_cancellable(section, model, strains, outputs, &Cancel::default())
}

/// [`evaluate`], stopped with the error code [`CANCELLED`] once `cancel` is cancelled (`exact` only: the
/// closed forms finish a batch in less time than the checks would be worth).
pub fn evaluate_cancellable(
    section: &Section,
    model: LawModel,
    strains: &[Vec6],
    outputs: &[LawOutput],
    cancel: &Cancel,
) -> Result<Vec<StiffnessResult>, SectionError> {
    let states = check_strains(section, strains)?;
    let want = |o: LawOutput| outputs.contains(&o);
    match model {
        LawModel::Linear => {
            // u = ½ eᵀ K6 e: tangent and secant are K6 itself.
            let k6 = mat6_to_na(&section.properties.timoshenko_stiffness);
            Ok(states
                .iter()
                .map(|e| StiffnessResult {
                    forces: want(LawOutput::Forces).then(|| vec6_from_na(&(k6 * e))),
                    tangent: want(LawOutput::Tangent).then(|| mat6_from_na(&k6)),
                    secant: want(LawOutput::Secant).then(|| mat6_from_na(&k6)),
                })
                .collect())
        }
        LawModel::Trapeze => {
            let law = trapeze_law(section)?;
            let one = |e: &Vector6<f64>| {
                let s = law.state(e);
                StiffnessResult {
                    forces: want(LawOutput::Forces).then(|| vec6_from_na(&s.forces)),
                    tangent: want(LawOutput::Tangent).then(|| mat6_from_na(&s.tangent)),
                    secant: want(LawOutput::Secant).then(|| mat6_from_na(&s.secant)),
                }
            };
            Ok(if states.len() > 8192 {
                states.par_iter().map(one).collect()
            } else {
                states.iter().map(one).collect()
            })
        }
        LawModel::Exact => Ok(
            evaluate_exact_cancellable(section, &states, outputs, cancel)?
                .into_iter()
                .map(|r| r.result)
                .collect(),
        ),
    }
}

/// One exact state with its solver statistics.
#[derive(Debug, Clone)]
pub struct ExactReport {
    pub result: StiffnessResult,
    /// Newton iterations (summed over the quadrature points in `t` when the secant was asked for).
    pub newton_iterations: usize,
    /// Final relative residual of the solve at `e`.
    pub residual: f64,
}

/// `exact` at validated states, with iteration counts (states in parallel).
pub fn evaluate_exact(
    section: &Section,
    states: &[Vector6<f64>],
    outputs: &[LawOutput],
) -> Result<Vec<ExactReport>, SectionError> {
    evaluate_exact_cancellable(section, states, outputs, &Cancel::default())
}

/// [`evaluate_exact`], checking `cancel` before every state.
pub fn evaluate_exact_cancellable(
    section: &Section,
    states: &[Vector6<f64>],
    outputs: &[LawOutput],
    cancel: &Cancel,
) -> Result<Vec<ExactReport>, SectionError> {
    let solver = exact_solver(section)?;
    let want = |o: LawOutput| outputs.contains(&o);
    let one = |(i, e): (usize, &Vector6<f64>)| -> Result<ExactReport, SectionError> {
        cancel.check()?;
        let named = |err: SectionError| {
            let mut info = err.0;
            info.field = Some(format!("strains[{i}]"));
            SectionError(info)
        };
        if want(LawOutput::Secant) {
            let (s, st, it) = solver.secant(e).map_err(named)?;
            Ok(ExactReport {
                result: StiffnessResult {
                    forces: want(LawOutput::Forces).then(|| vec6_from_na(&st.forces)),
                    tangent: want(LawOutput::Tangent)
                        .then(|| mat6_from_na(&st.tangent.expect("asked for"))),
                    secant: Some(mat6_from_na(&s)),
                },
                newton_iterations: it,
                residual: st.residual,
            })
        } else {
            let st = solver
                .solve(e, None, want(LawOutput::Tangent))
                .map_err(named)?;
            Ok(ExactReport {
                result: StiffnessResult {
                    forces: want(LawOutput::Forces).then(|| vec6_from_na(&st.forces)),
                    tangent: st.tangent.map(|t| mat6_from_na(&t)),
                    secant: None,
                },
                newton_iterations: st.iterations,
                residual: st.residual,
            })
        }
    };
    states.par_iter().enumerate().map(one).collect()
}

/// Error estimates of the `trapeze` forces at validated states ([`crate::trapeze::error_estimate`]), N / N·m.
pub fn trapeze_error_estimates(
    section: &Section,
    states: &[Vector6<f64>],
) -> Result<Vec<f64>, SectionError> {
    let law = trapeze_law(section)?;
    Ok(states.iter().map(|e| error_estimate(&law, e)).collect())
}

/// Energy of a model at a validated state (tests, invariance checks).
pub fn energy(section: &Section, model: LawModel, e: &Vector6<f64>) -> Result<f64, SectionError> {
    match model {
        LawModel::Linear => {
            let k6 = mat6_to_na(&section.properties.timoshenko_stiffness);
            Ok(0.5 * e.dot(&(k6 * e)))
        }
        LawModel::Trapeze => Ok(trapeze_law(section)?.energy(e)),
        LawModel::Exact => Ok(exact_solver(section)?.solve(e, None, false)?.energy),
    }
}
