//! Coupling of the dynamics with the section analysis (architecture.md §4, §5; the seed's three-step
//! procedure): sections given as meshes or `section_id`s are resolved through a [`SectionSource`]
//! (embedded library by default, `--service URL` otherwise), and the run proceeds in one of three modes.
//!
//! - `linear`: `S = K6` (zero-strain Timoshenko stiffness), one pass.
//! - `outer` (the seed's method): pass 1 with `K6`; pass k+1 gives every Gauss point `g` the law
//!   `f = S_NL(e_k(g, t)) · e`, with `S_NL` the secant of architecture.md §2 (`S_NL(e)·e = f(e)`) evaluated at
//!   the strains `e_k` of pass k at that point, linearly interpolated in time between the sampled times (steps
//!   of different passes differ under step control). The law is read at the step's mid time (`LawClock`).
//!   The secants are queried in one batch per bar and pass. Stop when the largest relative change of the 1-D
//!   strains between passes, `max_G max_{c∈G,g,t} |e_k − e_{k−1}|_c / max_{c∈G,g,t} |e_{k−1}|_c` over the
//!   groups G of force strains and curvatures, falls under `coupling.tolerance`, or after `max_iterations`
//!   passes (reported as not converged).
//! - `inline`: the closed-form `trapeze` law is the beam's law, so it is evaluated inside every Newton
//!   iteration; the core's EPS/EDS use the AVF discrete gradient `∫₀¹ f(e_i + τ(e_f − e_i)) dτ` (2-point Gauss,
//!   exact for the quartic trapeze energy), which keeps the scheme energy consistent. One pass, then one
//!   verification query: the service's forces at a sample of the run's strain states against the law the
//!   engine evaluated.
//!
//! Skipping (§5): identical sections are analysed once (content hash); in `outer`, bars whose predicted
//! nonlinear correction `max |f_trapeze(e) − K6 e| / max |K6 e|` (per force and per moment group, over the
//! pass-1 history, evaluated with the local closed-form law: no queries) stays under the tolerance keep `K6`
//! and cause no queries; inline sections have no mesh to derive a nonlinear law from and stay linear. Every
//! skip is listed in `summary.json` `skipped` with its reason.
use crate::build::BodyLaw;
use crate::cli::CliError;
use crate::model::{BeamId, LawClock, M6, V6};
use crate::output::Skipped;
use crate::run::{run_scene_with, PassHooks, RunOptions, RunOutput};
use crate::scene::{CouplingMode, Scene};
use crate::section_source::embedded::EmbeddedSource;
use crate::section_source::http_client::{HttpConfig, HttpSource};
use crate::section_source::{ResolvedSection, SectionRef, SectionSource, SourceError};
use serde::Serialize;
use shared::law::LinearLaw;
use shared::matrix::{mat6_to_na, vec6_from_na};
use shared::{ConstitutiveLaw, LawModel, LawOutput};
use std::cell::RefCell;
use std::sync::Arc;
use std::time::Instant;

/// Largest number of time samples per Gauss point whose secant is queried per pass; the frozen law
/// interpolates between them. The strain histories of the seed's four-bar are smooth on this scale.
pub const MAX_TIME_SAMPLES: usize = 2000;
/// States sampled for the `inline` verification query, per bar.
pub const VERIFY_SAMPLES: usize = 500;

/// Does the scene need the coupling (a non-inline section or a non-linear mode)?
pub fn needs_coupling(scene: &Scene) -> bool {
    scene.coupling.mode != CouplingMode::Linear
        || scene
            .bodies
            .iter()
            .any(|b| b.section.stiffness.is_none() || b.section.mass.is_none())
}

/// The source the options ask for: `--service URL` or the embedded library with its cache.
pub fn open_source(opts: &RunOptions) -> Result<Box<dyn SectionSource>, CliError> {
    match &opts.service {
        Some(url) => Ok(Box::new(
            HttpSource::new(HttpConfig::new(url)).map_err(|e| CliError::Failed(e.to_string()))?,
        )),
        None => {
            let dir = opts
                .cache_dir
                .clone()
                .unwrap_or_else(|| std::path::PathBuf::from(".vamflex-cache"));
            Ok(Box::new(
                EmbeddedSource::open(&dir).map_err(|e| CliError::Failed(e.to_string()))?,
            ))
        }
    }
}

/// One body's section after resolution.
#[derive(Clone)]
struct BodySection {
    resolved: Option<ResolvedSection>,
    linear: BodyLaw,
}

/// Per-pass record of the `outer` iteration.
#[derive(Debug, Clone, Serialize)]
pub struct PassRecord {
    pub pass: usize,
    /// Largest relative change of the 1-D strains against the previous pass (None for pass 1).
    pub change: Option<f64>,
    pub steps: usize,
    pub wall_time_s: f64,
    /// Secant states queried to build this pass's laws.
    pub states_queried: usize,
}

/// What `summary.json` `coupling` holds.
#[derive(Debug, Clone, Serialize)]
pub struct CouplingReport {
    pub mode: String,
    pub tolerance: f64,
    pub source: String,
    pub converged: bool,
    pub passes: Vec<PassRecord>,
    /// Per body: section id (if resolved), how, and whether it ran nonlinear.
    pub sections: Vec<serde_json::Value>,
    /// Predicted relative nonlinear correction per body (`outer`, from pass 1).
    pub predicted_correction: Vec<Option<f64>>,
    pub analyses: u64,
    pub cache_hits: u64,
    pub deduplicated: u64,
    pub states_queried: u64,
    pub requests: u64,
    pub retries: u64,
    /// `inline`: largest relative difference between the source's forces and the engine's law at the
    /// verification states.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verification_max_rel_diff: Option<f64>,
}

fn source_err(field: &str, e: SourceError) -> CliError {
    match e {
        SourceError::Section(info) => CliError::BadInput(match &info.field {
            Some(f) => format!("{field}.{f}: {}", info.message),
            None => format!("{field}: {}", info.message),
        }),
        e => CliError::Failed(format!("{field}: {e}")),
    }
}

fn resolve_all(
    scene: &Scene,
    source: &dyn SectionSource,
    skipped: &mut Vec<Skipped>,
) -> Result<(Vec<BodySection>, Vec<serde_json::Value>), CliError> {
    let mut out = Vec::new();
    let mut info = Vec::new();
    let mut seen: Vec<(String, String)> = Vec::new();
    for (i, b) in scene.bodies.iter().enumerate() {
        let field = format!("bodies[{i}].section");
        let r = if let Some(m) = &b.section.mesh {
            let mesh: shared::Mesh = serde_json::from_value(m.clone())
                .map_err(|e| CliError::BadInput(format!("{field}.mesh: {e}")))?;
            Some(
                source
                    .resolve(&SectionRef::Mesh(mesh))
                    .map_err(|e| source_err(&format!("{field}.mesh"), e))?,
            )
        } else if let Some(id) = &b.section.section_id {
            Some(
                source
                    .resolve(&SectionRef::Id(id.clone()))
                    .map_err(|e| source_err(&format!("{field}.section_id"), e))?,
            )
        } else {
            None
        };
        let linear = match (&r, &b.section.stiffness, &b.section.mass) {
            (Some(r), _, _) => BodyLaw {
                law: Arc::new(LinearLaw { k6: r.k6() }),
                mass: r.mass(),
            },
            (None, Some(k), Some(m)) => BodyLaw {
                law: Arc::new(LinearLaw { k6: mat6_to_na(k) }),
                mass: mat6_to_na(m),
            },
            _ => {
                return Err(CliError::BadInput(format!(
                    "{field}: give inline 'stiffness' + 'mass', 'mesh', or 'section_id'"
                )))
            }
        };
        match &r {
            Some(r) => {
                if let Some((first, _)) = seen.iter().find(|(_, id)| *id == r.section_id) {
                    skipped.push(Skipped {
                        what: format!("section analysis of body '{}'", b.name),
                        why: format!(
                            "identical to the section of body '{first}' (content hash {}): analysed once",
                            &r.section_id[..12]
                        ),
                    });
                } else {
                    seen.push((b.name.clone(), r.section_id.clone()));
                }
                info.push(serde_json::json!({
                    "body": b.name, "section_id": r.section_id,
                    "from": if b.section.mesh.is_some() { "mesh" } else { "section_id" },
                    "area": r.properties.area, "mass_per_length": r.properties.mass_per_length,
                    "timoshenko_stiffness_diagonal":
                        (0..6).map(|k| r.properties.timoshenko_stiffness[k][k]).collect::<Vec<_>>(),
                }));
            }
            None => {
                if scene.coupling.mode != CouplingMode::Linear {
                    skipped.push(Skipped {
                        what: format!("nonlinear law of body '{}'", b.name),
                        why: "inline section: no mesh to derive S_NL from; it keeps its 6x6".into(),
                    });
                }
                info.push(serde_json::json!({ "body": b.name, "from": "inline" }));
            }
        }
        out.push(BodySection {
            resolved: r,
            linear,
        });
    }
    Ok((out, info))
}

/// Strain history of one pass: times and, per body, per Gauss point (order of `beam_sections`), strains.
#[derive(Debug, Clone, Default)]
struct History {
    t: Vec<f64>,
    /// `e[body][time][point]`
    e: Vec<Vec<Vec<V6>>>,
}

impl History {
    fn record(&mut self, v: &crate::step_control::StepView, nbodies: usize) {
        if self.e.is_empty() {
            self.e = vec![Vec::new(); nbodies];
        }
        if let Some(&last) = self.t.last() {
            if v.t <= last {
                return;
            }
        }
        self.t.push(v.t);
        for (b, hist) in self.e.iter_mut().enumerate() {
            hist.push(
                v.model
                    .beam_sections(BeamId(b))
                    .iter()
                    .map(|s| s.strain)
                    .collect(),
            );
        }
    }

    /// Strains of body `b` at time `t` (linear interpolation, clamped to the recorded interval).
    fn at(&self, b: usize, t: f64) -> Vec<V6> {
        let ts = &self.t;
        let k = ts.partition_point(|&x| x < t);
        if k == 0 {
            return self.e[b][0].clone();
        }
        if k >= ts.len() {
            return self.e[b][ts.len() - 1].clone();
        }
        let (t0, t1) = (ts[k - 1], ts[k]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        self.e[b][k - 1]
            .iter()
            .zip(&self.e[b][k])
            .map(|(a, c)| a * (1.0 - w) + c * w)
            .collect()
    }

    /// Sample times for the secant queries: the recorded times, thinned to at most `MAX_TIME_SAMPLES`.
    fn sample_times(&self) -> Vec<f64> {
        let n = self.t.len();
        if n <= MAX_TIME_SAMPLES {
            return self.t.clone();
        }
        (0..MAX_TIME_SAMPLES)
            .map(|i| self.t[i * (n - 1) / (MAX_TIME_SAMPLES - 1)])
            .collect()
    }
}

/// Largest relative change of the 1-D strains of `new` against `old` (module doc), over all bodies. The
/// strains are compared in two groups of one unit each, the force strains `(γ11, 2γ12, 2γ13)` and the
/// curvatures `(κ1, κ2, κ3)`, each normalized by its largest magnitude in `old`: a component that stays at
/// round-off level (a shear strain of a planar motion) must not dominate the measure.
fn relative_change(old: &History, new: &History) -> f64 {
    let mut diff = [0.0f64; 2];
    let mut scale = [0.0f64; 2];
    for b in 0..new.e.len() {
        for (j, &t) in new.t.iter().enumerate() {
            let prev = old.at(b, t);
            for (p, e) in prev.iter().zip(&new.e[b][j]) {
                for c in 0..6 {
                    diff[c / 3] = diff[c / 3].max((e[c] - p[c]).abs());
                    scale[c / 3] = scale[c / 3].max(p[c].abs());
                }
            }
        }
    }
    (0..2)
        .filter(|&g| scale[g] > 0.0)
        .map(|g| diff[g] / scale[g])
        .fold(0.0, f64::max)
}

/// Predicted relative nonlinear correction of one body over a history, with the local closed-form law.
fn predicted_correction(law: &dyn ConstitutiveLaw, k6: &M6, hist: &[Vec<V6>]) -> f64 {
    let (mut d, mut s) = ([0.0f64; 2], [0.0f64; 2]);
    for step in hist {
        for e in step {
            let fl = k6 * e;
            let fn_ = law.forces(e);
            for c in 0..6 {
                let g = c / 3;
                d[g] = d[g].max((fn_[c] - fl[c]).abs());
                s[g] = s[g].max(fl[c].abs());
            }
        }
    }
    (0..2)
        .filter(|&g| s[g] > 0.0)
        .map(|g| d[g] / s[g])
        .fold(0.0, f64::max)
}

/// Trapeze forces of a sampled history, answered by the source in one batch (prediction without a local law).
struct QueriedForces {
    hist: Vec<Vec<V6>>,
    forces: std::collections::HashMap<[u64; 6], V6>,
}

impl QueriedForces {
    fn new(source: &dyn SectionSource, id: &str, h: &History, b: usize) -> Result<Self, CliError> {
        let times = h.sample_times();
        let hist: Vec<Vec<V6>> = times.iter().map(|&t| h.at(b, t)).collect();
        let states: Vec<shared::Vec6> = hist.iter().flatten().map(vec6_from_na).collect();
        let res = source
            .stiffness(id, LawModel::Trapeze, &states, &[LawOutput::Forces])
            .map_err(|e| CliError::Failed(format!("trapeze forces of section {id}: {e}")))?;
        let mut forces = std::collections::HashMap::new();
        for (e, r) in states.iter().zip(res) {
            let f = r
                .forces
                .ok_or_else(|| CliError::Failed("forces missing in the answer".into()))?;
            forces.insert(e.map(f64::to_bits), shared::matrix::vec6_to_na(&f));
        }
        Ok(QueriedForces { hist, forces })
    }
}

impl ConstitutiveLaw for QueriedForces {
    fn energy(&self, _e: &V6) -> f64 {
        f64::NAN
    }
    fn forces(&self, e: &V6) -> V6 {
        self.forces
            .get(&vec6_from_na(e).map(f64::to_bits))
            .copied()
            .unwrap_or_else(|| V6::repeat(f64::NAN))
    }
    fn tangent(&self, _e: &V6) -> M6 {
        M6::repeat(f64::NAN)
    }
}

/// The `outer` law of one Gauss point: `f = S(t) e`, `S` interpolated linearly in time between the
/// queried secants, `t` read from the law clock.
struct FrozenSecant {
    times: Arc<Vec<f64>>,
    secants: Vec<M6>,
    clock: Arc<LawClock>,
}

impl FrozenSecant {
    fn s(&self) -> M6 {
        let t = self.clock.get();
        let ts = &self.times;
        let k = ts.partition_point(|&x| x < t);
        if k == 0 {
            return self.secants[0];
        }
        if k >= ts.len() {
            return self.secants[ts.len() - 1];
        }
        let (t0, t1) = (ts[k - 1], ts[k]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        self.secants[k - 1] * (1.0 - w) + self.secants[k] * w
    }
}

impl ConstitutiveLaw for FrozenSecant {
    fn energy(&self, e: &V6) -> f64 {
        0.5 * e.dot(&(self.s() * e))
    }
    fn forces(&self, e: &V6) -> V6 {
        self.s() * e
    }
    fn tangent(&self, _e: &V6) -> M6 {
        let s = self.s();
        (s + s.transpose()) * 0.5
    }
}

/// Run one pass with the given laws and point laws, recording the strain history.
fn pass(
    scene: &Scene,
    opts: &RunOptions,
    laws: Vec<BodyLaw>,
    point_laws: Vec<Option<Vec<Arc<dyn ConstitutiveLaw>>>>,
    clock: Arc<LawClock>,
) -> Result<(RunOutput, History), CliError> {
    let nb = scene.bodies.len();
    let hist = RefCell::new(History::default());
    let out = run_scene_with(
        scene,
        opts,
        PassHooks {
            laws: Some(laws),
            configure: Some(Box::new(move |built| {
                for (b, pl) in point_laws.into_iter().enumerate() {
                    if pl.is_some() {
                        built
                            .model
                            .set_point_laws(built.beams[b].id, pl)
                            .map_err(|e| e.to_string())?;
                    }
                }
                built.model.set_law_clock(Some(clock));
                Ok(())
            })),
            on_step: Some(Box::new(|v| hist.borrow_mut().record(v, nb))),
        },
    )?;
    Ok((out, hist.into_inner()))
}

/// Query the secants of body `b` at the sampled times of `hist` and build its point laws.
fn frozen_laws(
    source: &dyn SectionSource,
    id: &str,
    hist: &History,
    b: usize,
    clock: &Arc<LawClock>,
) -> Result<(Vec<Arc<dyn ConstitutiveLaw>>, usize), CliError> {
    let times = Arc::new(hist.sample_times());
    let per_time: Vec<Vec<V6>> = times.iter().map(|&t| hist.at(b, t)).collect();
    let np = per_time.first().map_or(0, |v| v.len());
    let states: Vec<shared::Vec6> = per_time
        .iter()
        .flat_map(|v| v.iter().map(vec6_from_na))
        .collect();
    let res = source
        .stiffness(id, LawModel::Trapeze, &states, &[LawOutput::Secant])
        .map_err(|e| CliError::Failed(format!("secant query of section {id}: {e}")))?;
    let mut laws: Vec<Arc<dyn ConstitutiveLaw>> = Vec::with_capacity(np);
    for p in 0..np {
        let secants = (0..times.len())
            .map(|k| {
                res[k * np + p]
                    .secant
                    .as_ref()
                    .map(mat6_to_na)
                    .ok_or_else(|| CliError::Failed("secant missing in the answer".into()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        laws.push(Arc::new(FrozenSecant {
            times: times.clone(),
            secants,
            clock: clock.clone(),
        }));
    }
    Ok((laws, states.len()))
}

/// Run a scene that needs the coupling (module doc) and return the final pass's outputs with the
/// coupling report in `summary.coupling`.
// body indices address the sections, laws, histories and reports alike
#[allow(clippy::needless_range_loop)]
pub fn run_coupled(scene: &Scene, opts: &RunOptions) -> Result<RunOutput, CliError> {
    let start = Instant::now();
    let source = open_source(opts)?;
    let mut skipped = Vec::new();
    let (sections, info) = resolve_all(scene, source.as_ref(), &mut skipped)?;
    let mode = scene.coupling.mode;
    let tol = scene.coupling.tolerance;
    let nb = sections.len();
    let linear_laws: Vec<BodyLaw> = sections.iter().map(|s| s.linear.clone()).collect();
    let clock = Arc::new(LawClock::default());
    let mut report = CouplingReport {
        mode: match mode {
            CouplingMode::Linear => "linear",
            CouplingMode::Outer => "outer",
            CouplingMode::Inline => "inline",
        }
        .into(),
        tolerance: tol,
        source: source.describe(),
        converged: true,
        passes: Vec::new(),
        sections: info,
        predicted_correction: vec![None; nb],
        analyses: 0,
        cache_hits: 0,
        deduplicated: 0,
        states_queried: 0,
        requests: 0,
        retries: 0,
        verification_max_rel_diff: None,
    };
    let trapeze = |b: usize| {
        sections[b]
            .resolved
            .as_ref()
            .and_then(|r| r.trapeze.clone())
    };
    let mut out = match mode {
        CouplingMode::Linear => {
            let t0 = Instant::now();
            let (out, _) = pass(scene, opts, linear_laws, vec![None; nb], clock.clone())?;
            report.passes.push(PassRecord {
                pass: 1,
                change: None,
                steps: out.summary.steps,
                wall_time_s: t0.elapsed().as_secs_f64(),
                states_queried: 0,
            });
            skipped.push(Skipped {
                what: "coupling passes after the first".into(),
                why: "coupling mode 'linear' uses the zero-strain stiffness: one pass is exact"
                    .into(),
            });
            out
        }
        CouplingMode::Inline => {
            let laws: Vec<BodyLaw> = (0..nb)
                .map(|b| match trapeze(b) {
                    Some(t) => BodyLaw {
                        law: t,
                        mass: sections[b].linear.mass,
                    },
                    None => sections[b].linear.clone(),
                })
                .collect();
            let t0 = Instant::now();
            let (out, hist) = pass(scene, opts, laws, vec![None; nb], clock.clone())?;
            report.passes.push(PassRecord {
                pass: 1,
                change: None,
                steps: out.summary.steps,
                wall_time_s: t0.elapsed().as_secs_f64(),
                states_queried: 0,
            });
            // verification: the source's forces at sampled states against the law the engine used
            let mut worst: f64 = 0.0;
            for b in 0..nb {
                let (Some(t), Some(r)) = (trapeze(b), sections[b].resolved.as_ref()) else {
                    continue;
                };
                if hist.t.is_empty() {
                    continue;
                }
                let n = hist.t.len();
                let states: Vec<V6> = (0..VERIFY_SAMPLES.min(n))
                    .flat_map(|i| {
                        hist.e[b][i * (n - 1) / (VERIFY_SAMPLES.min(n) - 1).max(1)].clone()
                    })
                    .collect();
                let wire: Vec<shared::Vec6> = states.iter().map(vec6_from_na).collect();
                let res = source
                    .stiffness(
                        &r.section_id,
                        LawModel::Trapeze,
                        &wire,
                        &[LawOutput::Forces],
                    )
                    .map_err(|e| CliError::Failed(format!("verification query: {e}")))?;
                let mut scale: f64 = 0.0;
                let mut diff: f64 = 0.0;
                for (e, q) in states.iter().zip(&res) {
                    let f = t.forces(e);
                    let g = q.forces.unwrap_or([f64::NAN; 6]);
                    for c in 0..6 {
                        scale = scale.max(f[c].abs());
                        diff = diff.max((f[c] - g[c]).abs());
                    }
                }
                if scale > 0.0 {
                    worst = worst.max(diff / scale);
                }
            }
            report.verification_max_rel_diff = Some(worst);
            out
        }
        CouplingMode::Outer => {
            let t0 = Instant::now();
            let (mut out, mut hist) = pass(
                scene,
                opts,
                linear_laws.clone(),
                vec![None; nb],
                clock.clone(),
            )?;
            report.passes.push(PassRecord {
                pass: 1,
                change: None,
                steps: out.summary.steps,
                wall_time_s: t0.elapsed().as_secs_f64(),
                states_queried: 0,
            });
            // the linear run, kept for the linear-versus-nonlinear outputs (run.rs)
            let pass1 = out.clone();
            let mut nonlinear = vec![false; nb];
            for b in 0..nb {
                let Some(r) = sections[b].resolved.as_ref() else {
                    continue;
                };
                if hist.e.is_empty() {
                    continue;
                }
                let c = match trapeze(b) {
                    Some(t) => predicted_correction(t.as_ref(), &r.k6(), &hist.e[b]),
                    // the source serves no closed form (a service without /law trapeze data): predict with
                    // its batched forces at a time sample of the history instead (counted as queries)
                    None => {
                        let law = QueriedForces::new(source.as_ref(), &r.section_id, &hist, b)?;
                        predicted_correction(&law, &r.k6(), &law.hist)
                    }
                };
                report.predicted_correction[b] = Some(c);
                if c < tol {
                    skipped.push(Skipped {
                        what: format!("S_NL queries of body '{}'", scene.bodies[b].name),
                        why: format!(
                            "predicted nonlinear correction {c:.2e} (closed-form trapeze law over pass 1) is under the coupling tolerance {tol:.1e}: the bar stays linear"
                        ),
                    });
                } else {
                    nonlinear[b] = true;
                }
            }
            if !nonlinear.iter().any(|&x| x) {
                skipped.push(Skipped {
                    what: "coupling passes after the first".into(),
                    why: "no bar's predicted nonlinear correction reaches the tolerance".into(),
                });
            }
            let mut k = 1;
            report.converged = !nonlinear.iter().any(|&x| x);
            while nonlinear.iter().any(|&x| x) && k < scene.coupling.max_iterations {
                k += 1;
                let t0 = Instant::now();
                let mut point_laws: Vec<Option<Vec<Arc<dyn ConstitutiveLaw>>>> = vec![None; nb];
                let mut queried = 0;
                for b in 0..nb {
                    if !nonlinear[b] {
                        continue;
                    }
                    let id = &sections[b].resolved.as_ref().unwrap().section_id;
                    let (l, n) = frozen_laws(source.as_ref(), id, &hist, b, &clock)?;
                    point_laws[b] = Some(l);
                    queried += n;
                }
                let (o, h) = pass(scene, opts, linear_laws.clone(), point_laws, clock.clone())?;
                let change = relative_change(&hist, &h);
                report.passes.push(PassRecord {
                    pass: k,
                    change: Some(change),
                    steps: o.summary.steps,
                    wall_time_s: t0.elapsed().as_secs_f64(),
                    states_queried: queried,
                });
                out = o;
                hist = h;
                if out.failure.is_some() {
                    report.converged = false;
                    break;
                }
                if change < tol {
                    report.converged = true;
                    break;
                }
            }
            if hist.t.len() > MAX_TIME_SAMPLES {
                skipped.push(Skipped {
                    what: format!(
                        "secant queries at {} of {} recorded times per Gauss point",
                        MAX_TIME_SAMPLES,
                        hist.t.len()
                    ),
                    why: "the frozen secant is interpolated linearly in time between samples"
                        .into(),
                });
            }
            if report.passes.len() > 1 {
                out.linear_pass = Some(Box::new(pass1));
            }
            out
        }
    };
    if !scene.recovery.is_empty() {
        if out.failure.is_none() {
            let ids: Vec<Option<String>> = sections
                .iter()
                .map(|s| s.resolved.as_ref().map(|r| r.section_id.clone()))
                .collect();
            out.recoveries =
                crate::recovery::recover_all(scene, source.as_ref(), &ids, &out.recovery_states)?;
        } else {
            skipped.push(Skipped {
                what: "3-D recovery requests".into(),
                why: "the run stopped early".into(),
            });
        }
    }
    out.section_laws = crate::run::SectionLaws(
        (0..nb)
            .map(|b| trapeze(b).map(|t| t as Arc<dyn ConstitutiveLaw>))
            .collect(),
    );
    let c = source.counters();
    report.analyses = c.analyses;
    report.cache_hits = c.cache_hits;
    report.deduplicated = c.deduplicated;
    report.states_queried = c.states_queried;
    report.requests = c.requests;
    report.retries = c.retries;
    out.summary.passes = report.passes.len();
    out.summary.skipped = skipped;
    out.summary.wall_time_s = start.elapsed().as_secs_f64();
    out.summary.coupling =
        Some(serde_json::to_value(&report).map_err(|e| CliError::Failed(e.to_string()))?);
    Ok(out)
}
