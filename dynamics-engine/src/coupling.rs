//! Coupling of the dynamics with the section analysis (architecture.md §4, §5; the seed's three-step
//! procedure): sections given as meshes or `section_id`s are resolved through a [`SectionSource`]
//! (embedded library by default, `--service URL` otherwise), and the run proceeds in one of three modes.
//!
//! - `linear`: `S = K6` (zero-strain Timoshenko stiffness), one pass.
//! - `outer` (the seed's method): pass 1 with `K6` under the scene's step control; pass k+1 gives every
//!   Gauss point `g` the law `f = S_NL(e_k(g, t)) · e`, with `S_NL` the secant of architecture.md §2
//!   (`S_NL(e)·e = f(e)`) evaluated at the strains `e_k` of pass k at that point and time, linearly
//!   interpolated in time between the sampled times. The law is read at the step's mid time (`LawClock`).
//!   The secants are queried in one batch per bar and pass.
//!
//!   **Time grid.** Passes 2, 3, … replay pass 1's accepted time grid (`step_control::simulate_on`) instead of
//!   running their own step control. Each pass is then the same discrete map applied to a different law,
//!   so the pass-to-pass change measures the law's effect alone, the secants are sampled exactly at the
//!   step times, and the fixed-point iteration contracts geometrically. With step control in every pass
//!   (the first version), passes landed on different grids and the strain histories differed by the
//!   integrator's own error (at tolerance 1e-6 an `inline` run on its own grid differs from the
//!   outer-converged strains by ~1e-3, against 3e-6 on the same grid), which set a floor of 6e-4–9e-4 under
//!   which the change could never fall: on the four-bar the
//!   iteration stalled at that level for 10 passes; with the replayed grid the change goes
//!   0.11 → 6.4e-4 → 3.2e-5 and it converges at pass 4. The seed's procedure (its §2, "repeat the process
//!   till the 1-D strain measures converge", 8 passes) compares the strain field pass to pass, which is
//!   only meaningful on one grid. Pass 1's grid was chosen by the error control for the linear law; the
//!   nonlinear trajectory differs from it by under 1 % in the curvatures and displacements (four-bar), so
//!   the grid still resolves it.
//!
//!   **Law time.** The frozen secant is interpolated in time and read at the mid-step time, except inside the
//!   EDS jump stage whose state lies at `t_i`, where it is read at `t_i` (`model::LawClock`): with the mid time
//!   there, the frozen law was first-order wrong by `½ (S(t_f) − S(t_i)) e_j`, and the fixed point of the
//!   iteration sat 4.9e-4 away from the `inline` solution on the same grid; now 3.3e-6.
//!
//!   **Convergence measure** ([`StrainChange`]): per body and per group of one unit — the force strains
//!   `(γ11, 2γ12, 2γ13)` and the curvatures `(κ1, κ2, κ3)` — the largest change over all Gauss points and
//!   times, divided by that group's largest magnitude in the previous pass; the iteration stops when the
//!   largest of these falls under `coupling.tolerance`, or after `max_iterations` passes (reported as not
//!   converged). Per body, because one bar's strains must not be measured against another's scale (bars 2
//!   and 3 of the four-bar curve 8x more than bar 1: with a scale shared by all bodies, bar 1's change was
//!   under-weighted 8x); per group, not per component, because a component that stays near round-off (a
//!   shear strain of a planar motion) must not dominate. The max over the whole history is the strictest
//!   norm of the strain field and the one the seed's "1-D strains converge" needs for its figures.
//! - `inline`: the closed-form `trapeze` law is the beam's law, so it is evaluated inside every Newton
//!   iteration; the core's EPS/EDS use the AVF discrete gradient `∫₀¹ f(e_i + τ(e_f − e_i)) dτ` (2-point Gauss,
//!   exact for the quartic trapeze energy), which keeps the scheme energy consistent. One pass, then one
//!   verification query: the service's forces at a sample of the run's strain states against the law the
//!   engine evaluated.
//!
//! **Linear versus nonlinear** (`outer`): pass 1 is the linear run; `summary.json` `coupling.linear_vs_nonlinear`
//! compares it with the final pass (same grid: point by point in time): every sensor's peaks and the largest
//! difference of its time history, and per body and strain component the largest difference relative to
//! that component's linear peak.
//!
//! **Size of the nonlinear correction** (checked, not a bug): on the four-bar the predicted correction
//! `max |f_trapeze(e) − K6 e| / max |K6 e|` is 2.9 % for bar 1 and 19 % for bars 2 and 3. It is the axial
//! force: bars 2 and 3 reach κ2 ≈ 0.57 1/m, κ1 ≈ 0.24 1/m (2.4 % fibre strain at the 5° defect) with γ11 only
//! ≈ 1.6e-3, and the cubic energy term `(3/2 − ν)·E·I22·γ11·κ2²` (architecture.md §2) adds
//! `(3/2 − ν)·E·I22·κ2² ≈ 1.4e4 N` to F1 ≈ 6e4 N. The exact section solve at the same states gives the same
//! forces within 5e-4 (so the trapeze law is right there), and the resulting change of the dynamics is
//! small, as the seed says: γ11 of bars 2/3 changes by ~23 % of its peak, the curvatures by 0.3–1.1 %,
//! z_C and the root forces by well under 1 % (`linear_vs_nonlinear`).
//!
//! Skipping (§5): identical sections are analysed once (content hash); in `outer`, bars whose predicted
//! nonlinear correction (per force and per moment group, over the pass-1 history, evaluated with the local
//! closed-form law: no queries) stays under the tolerance keep `K6` and cause no queries; inline sections
//! have no mesh to derive a nonlinear law from and stay linear. Every skip is listed in `summary.json`
//! `skipped` with its reason.
use crate::build::BodyLaw;
use crate::cli::CliError;
use crate::model::{BeamId, LawClock, M6, V6};
use crate::output::Skipped;
use crate::run::{run_scene_with, PassGrid, PassHooks, RunOptions, RunOutput};
use crate::scene::{CouplingMode, Scene};
use crate::section_source::embedded::EmbeddedSource;
use crate::section_source::http_client::{HttpConfig, HttpSource};
use crate::section_source::{ResolvedSection, SectionRef, SectionSource, SourceError};
use serde::Serialize;
use shared::matrix::{mat6_to_na, vec6_from_na};
use shared::{LawModel, LawOutput};
use std::cell::RefCell;
use std::sync::Arc;
use std::time::Instant;
use vamflex_law::ConstitutiveLaw;
use vamflex_law::LinearLaw;
use vamflex_law::TrapezeLaw;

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

/// Per-pass record of the coupling iteration.
#[derive(Debug, Clone, Serialize)]
pub struct PassRecord {
    pub pass: usize,
    /// Largest relative change of the 1-D strains against the previous pass (None for pass 1).
    pub change: Option<f64>,
    /// The change per body, `[force strains, curvatures]` ([`StrainChange`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub change_per_body: Option<Vec<[f64; 2]>>,
    pub steps: usize,
    pub newton_iterations: usize,
    /// Jacobian evaluations of the pass.
    pub jacobians: usize,
    pub wall_time_s: f64,
    /// Secant states queried to build this pass's laws.
    pub states_queried: usize,
    /// `step_control` (the scene's step control), `replay` (pass 1's accepted grid) or `given`
    /// ([`run_coupled_on`]).
    pub grid: &'static str,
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
    /// `outer`: pass 1 (linear) against the final pass (module doc).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_vs_nonlinear: Option<serde_json::Value>,
}

/// The data of a coupled run beyond its summary: what the figures of the seed's §4 (S_NL and strain surfaces
/// over time and span) are drawn from.
#[derive(Debug, Clone, Default)]
pub struct CouplingData {
    /// Scene body names, in scene order (the body index of [`History`]).
    pub bodies: Vec<String>,
    /// Strain history of every pass, in pass order (`outer`: pass 1 is the linear run; the last is the final
    /// pass; `linear`/`inline`: one).
    pub passes: Vec<History>,
    /// Per body: the closed-form trapeze law when the section has one (`History::secants`).
    pub laws: Vec<Option<Arc<TrapezeLaw>>>,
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

/// Strain history of one coupling pass, sampled after every accepted step (and at the start).
///
/// Orderings: `t[k]` ascending (s); `s[body][point]` the reference arclength (m) of each Gauss point, in the
/// order of `Model::beam_sections` (element by element, Gauss points along each element);
/// `e[body][k][point]` the strains `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]` in section axes at `t[k]`. Bodies are the
/// scene's, in order.
#[derive(Debug, Clone, Default)]
pub struct History {
    pub t: Vec<f64>,
    pub s: Vec<Vec<f64>>,
    pub e: Vec<Vec<Vec<V6>>>,
}

impl History {
    fn record(&mut self, v: &crate::step_control::StepView, nbodies: usize) {
        if self.e.is_empty() {
            self.e = vec![Vec::new(); nbodies];
            self.s = (0..nbodies)
                .map(|b| {
                    v.model
                        .beam_sections(BeamId(b))
                        .iter()
                        .map(|s| s.s)
                        .collect()
                })
                .collect();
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
    pub fn at(&self, b: usize, t: f64) -> Vec<V6> {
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

    /// The secant `S_NL(e)` of body `b` at every recorded time and Gauss point (`[time][point]`), from the
    /// closed-form law (the seed's Figs. 9–12 plot its (1,4), (1,5), (1,6) entries over time and span).
    pub fn secants(&self, b: usize, law: &TrapezeLaw) -> Vec<Vec<M6>> {
        self.e[b]
            .iter()
            .map(|row| row.iter().map(|e| law.secant(e)).collect())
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

/// Relative change of the 1-D strains between two passes (module doc): per body and group `G` (force
/// strains `(γ11, 2γ12, 2γ13)`, curvatures `(κ1, κ2, κ3)`),
/// `max_{c∈G, g, t} |e_new − e_old|_c / max_{c∈G, g, t} |e_old|_c`, the old pass interpolated to the new
/// pass's times (on a replayed grid the times coincide and nothing is interpolated).
#[derive(Debug, Clone, Serialize)]
pub struct StrainChange {
    /// The largest entry of `per_body`.
    pub worst: f64,
    /// Per body: `[force strains, curvatures]`.
    pub per_body: Vec<[f64; 2]>,
}

pub fn relative_change(old: &History, new: &History) -> StrainChange {
    let same_grid = old.t == new.t;
    let mut per_body = Vec::with_capacity(new.e.len());
    for b in 0..new.e.len() {
        let mut diff = [0.0f64; 2];
        let mut scale = [0.0f64; 2];
        for (j, &t) in new.t.iter().enumerate() {
            let interpolated;
            let prev = if same_grid {
                &old.e[b][j]
            } else {
                interpolated = old.at(b, t);
                &interpolated
            };
            for (p, e) in prev.iter().zip(&new.e[b][j]) {
                for c in 0..6 {
                    diff[c / 3] = diff[c / 3].max((e[c] - p[c]).abs());
                    scale[c / 3] = scale[c / 3].max(p[c].abs());
                }
            }
        }
        per_body.push(std::array::from_fn(|g| {
            if scale[g] > 0.0 {
                diff[g] / scale[g]
            } else {
                0.0
            }
        }));
    }
    let worst = per_body.iter().flatten().copied().fold(0.0, f64::max);
    StrainChange { worst, per_body }
}

/// Pass 1 (linear) against the final pass (module doc): sensors and strains.
fn linear_vs_nonlinear(
    lin: &RunOutput,
    lin_h: &History,
    nl: &RunOutput,
    nl_h: &History,
    bodies: &[String],
) -> serde_json::Value {
    let mut sensors = serde_json::Map::new();
    let ls = &lin.series;
    for (name, st) in &nl.summary.sensors {
        let (Some(kn), Some(kl)) = (nl.series.column_index(name), ls.column_index(name)) else {
            continue;
        };
        let Some(lst) = lin.summary.sensors.get(name) else {
            continue;
        };
        let peak = |a: f64, b: f64| a.abs().max(b.abs());
        let (pl, pn) = (peak(lst.min, lst.max), peak(st.min, st.max));
        // largest difference of the two time histories, the linear one interpolated to the final pass's times
        let mut dmax: f64 = 0.0;
        for (t, row) in nl.series.t.iter().zip(&nl.series.values) {
            let j = ls.t.partition_point(|&x| x < *t);
            let yl = if j == 0 {
                ls.values[0][kl]
            } else if j >= ls.t.len() {
                ls.values[ls.t.len() - 1][kl]
            } else {
                let (t0, t1) = (ls.t[j - 1], ls.t[j]);
                let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
                ls.values[j - 1][kl] * (1.0 - w) + ls.values[j][kl] * w
            };
            dmax = dmax.max((row[kn] - yl).abs());
        }
        sensors.insert(
            name.clone(),
            serde_json::json!({
                "linear": { "min": lst.min, "max": lst.max },
                "nonlinear": { "min": st.min, "max": st.max },
                "peak_rel_diff": if pl > 0.0 { (pn - pl) / pl } else { 0.0 },
                "history_max_abs_diff": dmax,
                "history_max_rel_diff": if pl > 0.0 { dmax / pl } else { 0.0 },
            }),
        );
    }
    let mut strains = serde_json::Map::new();
    let names = ["g11", "g12", "g13", "k1", "k2", "k3"];
    for (b, name) in bodies
        .iter()
        .enumerate()
        .take(nl_h.e.len().min(lin_h.e.len()))
    {
        let mut d = [0.0f64; 6];
        let (mut pl, mut pn) = ([0.0f64; 6], [0.0f64; 6]);
        for (j, &t) in nl_h.t.iter().enumerate() {
            let l = lin_h.at(b, t);
            for (el, en) in l.iter().zip(&nl_h.e[b][j]) {
                for c in 0..6 {
                    d[c] = d[c].max((en[c] - el[c]).abs());
                    pl[c] = pl[c].max(el[c].abs());
                    pn[c] = pn[c].max(en[c].abs());
                }
            }
        }
        let mut m = serde_json::Map::new();
        for c in 0..6 {
            m.insert(
                names[c].into(),
                serde_json::json!({
                    "linear_peak": pl[c], "nonlinear_peak": pn[c],
                    "max_abs_diff": d[c],
                    "max_rel_diff": if pl[c] > 0.0 { d[c] / pl[c] } else { 0.0 },
                }),
            );
        }
        strains.insert(name.clone(), serde_json::Value::Object(m));
    }
    serde_json::json!({
        "note": "pass 1 (K6) against the final pass; strains: largest difference over all Gauss points and times relative to the component's linear peak",
        "sensors": sensors,
        "strains": strains,
    })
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

/// Run one pass with the given laws and point laws, recording the strain history; `grid` replays a
/// time grid (`step_control::simulate_on`) with Newton starts from an earlier pass on it.
fn pass(
    scene: &Scene,
    opts: &RunOptions,
    laws: Vec<BodyLaw>,
    point_laws: Vec<Option<Vec<Arc<dyn ConstitutiveLaw>>>>,
    clock: Arc<LawClock>,
    grid: PassGrid,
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
            grid,
        },
    )?;
    Ok((out, hist.into_inner()))
}

fn pass_record(
    pass: usize,
    out: &RunOutput,
    t0: Instant,
    change: Option<&StrainChange>,
    states_queried: usize,
    grid: &'static str,
) -> PassRecord {
    PassRecord {
        pass,
        change: change.map(|c| c.worst),
        change_per_body: change.map(|c| c.per_body.clone()),
        steps: out.summary.steps,
        newton_iterations: out.summary.newton_iterations,
        jacobians: out.summary.jacobians,
        wall_time_s: t0.elapsed().as_secs_f64(),
        states_queried,
        grid,
    }
}

/// The frozen point laws of the bodies `bodies` that share the section `id`, from one batched secant query
/// at the sampled times of `hist` (bit-identical states are sent once). Returns the laws per body (in the
/// order of `bodies`) and the number of states sent.
#[allow(clippy::type_complexity)]
fn frozen_laws(
    source: &dyn SectionSource,
    id: &str,
    hist: &History,
    bodies: &[usize],
    clock: &Arc<LawClock>,
) -> Result<(Vec<Vec<Arc<dyn ConstitutiveLaw>>>, usize), CliError> {
    let times = Arc::new(hist.sample_times());
    let mut index: std::collections::HashMap<[u64; 6], usize> = std::collections::HashMap::new();
    let mut states: Vec<shared::Vec6> = Vec::new();
    // slot[body][time][point] -> index into `states`
    let mut slots: Vec<Vec<Vec<usize>>> = Vec::with_capacity(bodies.len());
    for &b in bodies {
        let mut per_time = Vec::with_capacity(times.len());
        for &t in times.iter() {
            let row: Vec<usize> = hist
                .at(b, t)
                .iter()
                .map(|e| {
                    let w = vec6_from_na(e);
                    *index.entry(w.map(f64::to_bits)).or_insert_with(|| {
                        states.push(w);
                        states.len() - 1
                    })
                })
                .collect();
            per_time.push(row);
        }
        slots.push(per_time);
    }
    let res = source
        .stiffness(id, LawModel::Trapeze, &states, &[LawOutput::Secant])
        .map_err(|e| CliError::Failed(format!("secant query of section {id}: {e}")))?;
    let secants: Vec<M6> = res
        .iter()
        .map(|r| {
            r.secant
                .as_ref()
                .map(mat6_to_na)
                .ok_or_else(|| CliError::Failed("secant missing in the answer".into()))
        })
        .collect::<Result<_, _>>()?;
    let mut out = Vec::with_capacity(bodies.len());
    for per_time in &slots {
        let np = per_time.first().map_or(0, |v| v.len());
        let laws: Vec<Arc<dyn ConstitutiveLaw>> = (0..np)
            .map(|p| {
                Arc::new(FrozenSecant {
                    times: times.clone(),
                    secants: per_time.iter().map(|row| secants[row[p]]).collect(),
                    clock: clock.clone(),
                }) as Arc<dyn ConstitutiveLaw>
            })
            .collect();
        out.push(laws);
    }
    Ok((out, states.len()))
}

/// Run a scene that needs the coupling (module doc) and return the final pass's outputs with the
/// coupling report in `summary.coupling` and the pass histories in `RunOutput::coupling`.
// body indices address the sections, laws, histories and reports alike
#[allow(clippy::needless_range_loop)]
pub fn run_coupled(scene: &Scene, opts: &RunOptions) -> Result<RunOutput, CliError> {
    run_coupled_on(scene, opts, None)
}

/// [`run_coupled`] with every pass on the given time grid (step end times, `step_control::simulate_on`)
/// instead of pass 1 under step control: compares modes on one discretization (e.g. `inline` on the grid of
/// an `outer` run, so that their difference is the coupling's alone).
#[allow(clippy::needless_range_loop)]
pub fn run_coupled_on(
    scene: &Scene,
    opts: &RunOptions,
    grid: Option<&[f64]>,
) -> Result<RunOutput, CliError> {
    let given = grid.map(|g| g.to_vec());
    let first_grid = if given.is_some() {
        "given"
    } else {
        "step_control"
    };
    let start = Instant::now();
    let source = open_source(opts)?;
    let mut skipped = Vec::new();
    let (sections, info) = resolve_all(scene, source.as_ref(), &mut skipped)?;
    let mode = scene.coupling.mode;
    let tol = scene.coupling.tolerance;
    let nb = sections.len();
    let bodies: Vec<String> = scene.bodies.iter().map(|b| b.name.clone()).collect();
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
        linear_vs_nonlinear: None,
    };
    let trapeze = |b: usize| {
        sections[b]
            .resolved
            .as_ref()
            .and_then(|r| r.trapeze.clone())
    };
    // Pass 1 is the same in every mode but for its laws: `inline` runs the nonlinear law from the start.
    let first_laws: Vec<BodyLaw> = match mode {
        CouplingMode::Inline => (0..nb)
            .map(|b| match trapeze(b) {
                Some(t) => BodyLaw {
                    law: t,
                    mass: sections[b].linear.mass,
                },
                None => sections[b].linear.clone(),
            })
            .collect(),
        CouplingMode::Linear | CouplingMode::Outer => linear_laws.clone(),
    };
    let t0 = Instant::now();
    let (out1, hist1) = pass(
        scene,
        opts,
        first_laws,
        vec![None; nb],
        clock.clone(),
        PassGrid {
            schedule: given.clone(),
            starts: None,
            // passes 2+ of `outer` start Newton from the previous pass's solution
            record: mode == CouplingMode::Outer,
        },
    )?;
    report
        .passes
        .push(pass_record(1, &out1, t0, None, 0, first_grid));
    let mut histories = Vec::new();
    let mut out = match mode {
        CouplingMode::Linear => {
            histories.push(hist1);
            skipped.push(Skipped {
                what: "coupling passes after the first".into(),
                why: "coupling mode 'linear' uses the zero-strain stiffness: one pass is exact"
                    .into(),
            });
            out1
        }
        CouplingMode::Inline => {
            report.verification_max_rel_diff =
                Some(verify_inline(source.as_ref(), &sections, &hist1)?);
            histories.push(hist1);
            out1
        }
        CouplingMode::Outer => {
            let mut nonlinear = vec![false; nb];
            for b in 0..nb {
                let Some(r) = sections[b].resolved.as_ref() else {
                    continue;
                };
                if hist1.e.is_empty() {
                    continue;
                }
                let c = match trapeze(b) {
                    Some(t) => predicted_correction(t.as_ref(), &r.k6(), &hist1.e[b]),
                    // the source serves no closed form (a service without /law trapeze data): predict with
                    // its batched forces at a time sample of the history instead (counted as queries)
                    None => {
                        let law = QueriedForces::new(source.as_ref(), &r.section_id, &hist1, b)?;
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
            // passes 2, 3, ... replay pass 1's accepted grid (module doc: time grid)
            let replay = scene.integrator.tolerance.is_some() || given.is_some();
            let grid = replay.then(|| hist1.t.iter().skip(1).copied().collect::<Vec<f64>>());
            let grid_name = if replay { "replay" } else { "step_control" };
            let mut k = 1;
            report.converged = !nonlinear.iter().any(|&x| x);
            let mut out = out1.clone();
            // Newton starts of the next pass: the previous pass's converged steps (on a replayed grid the
            // steps coincide; under free step control they rarely do and the predictor is used instead)
            let mut starts = out1.newton_starts.clone();
            histories.push(hist1);
            while out.failure.is_none()
                && nonlinear.iter().any(|&x| x)
                && k < scene.coupling.max_iterations
            {
                k += 1;
                let t0 = Instant::now();
                let prev = histories.last().expect("pass 1 is recorded");
                let mut point_laws: Vec<Option<Vec<Arc<dyn ConstitutiveLaw>>>> = vec![None; nb];
                let mut queried = 0;
                // one batch per section: bodies with identical sections share it
                let mut groups: Vec<(&str, Vec<usize>)> = Vec::new();
                for b in (0..nb).filter(|&b| nonlinear[b]) {
                    let id = sections[b]
                        .resolved
                        .as_ref()
                        .expect("nonlinear bodies are resolved")
                        .section_id
                        .as_str();
                    match groups.iter_mut().find(|g| g.0 == id) {
                        Some(g) => g.1.push(b),
                        None => groups.push((id, vec![b])),
                    }
                }
                for (id, members) in &groups {
                    let (laws, n) = frozen_laws(source.as_ref(), id, prev, members, &clock)?;
                    for (&b, l) in members.iter().zip(laws) {
                        point_laws[b] = Some(l);
                    }
                    queried += n;
                }
                let (o, h) = pass(
                    scene,
                    opts,
                    linear_laws.clone(),
                    point_laws,
                    clock.clone(),
                    PassGrid {
                        schedule: grid.clone(),
                        starts: starts.take(),
                        record: true,
                    },
                )?;
                starts = o.newton_starts.clone();
                let change = relative_change(prev, &h);
                report
                    .passes
                    .push(pass_record(k, &o, t0, Some(&change), queried, grid_name));
                out = o;
                histories.push(h);
                if out.failure.is_some() {
                    report.converged = false;
                    break;
                }
                if change.worst < tol {
                    report.converged = true;
                    break;
                }
            }
            if histories.len() > 1 {
                report.linear_vs_nonlinear = Some(linear_vs_nonlinear(
                    &out1,
                    &histories[0],
                    &out,
                    histories.last().expect("several passes"),
                    &bodies,
                ));
            }
            let n_t = histories[0].t.len();
            if n_t > MAX_TIME_SAMPLES {
                skipped.push(Skipped {
                    what: format!(
                        "secant queries at {MAX_TIME_SAMPLES} of {n_t} recorded times per Gauss point"
                    ),
                    why: "the frozen secant is interpolated linearly in time between samples"
                        .into(),
                });
            }
            if histories.len() > 1 {
                // the linear run, for the linear-versus-nonlinear figures and surfaces (run.rs)
                out.linear_pass = Some(Box::new(out1.clone()));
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
    out.coupling = Some(CouplingData {
        bodies,
        passes: histories,
        laws: (0..nb).map(trapeze).collect(),
    });
    Ok(out)
}

/// `inline` verification: the source's forces at sampled states of the run against the law the engine
/// evaluated; returns the largest difference relative to the largest force component.
fn verify_inline(
    source: &dyn SectionSource,
    sections: &[BodySection],
    hist: &History,
) -> Result<f64, CliError> {
    let mut worst: f64 = 0.0;
    for (b, sec) in sections.iter().enumerate() {
        let Some(r) = sec.resolved.as_ref() else {
            continue;
        };
        let Some(t) = r.trapeze.as_ref() else {
            continue;
        };
        if hist.t.is_empty() {
            continue;
        }
        let n = hist.t.len();
        let m = VERIFY_SAMPLES.min(n);
        let states: Vec<V6> = (0..m)
            .flat_map(|i| hist.e[b][i * (n - 1) / (m - 1).max(1)].clone())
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
    Ok(worst)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn history(scale: &[f64], factor: f64) -> History {
        // body b: e_c(t) = scale[b]·(c + 1)·sin(t)·factor at 3 points; 50 times on [0, 1]
        let t: Vec<f64> = (0..50).map(|k| k as f64 / 49.0).collect();
        History {
            s: scale.iter().map(|_| vec![0.0, 0.5, 1.0]).collect(),
            e: scale
                .iter()
                .map(|&a| {
                    t.iter()
                        .map(|&x| {
                            vec![V6::from_fn(|c, _| a * (c as f64 + 1.0) * x.sin() * factor); 3]
                        })
                        .collect()
                })
                .collect(),
            t,
        }
    }

    #[test]
    fn strain_change_is_relative_per_body_and_group() {
        // a uniform scaling by (1 + δ) changes every body and group by exactly δ relative to its own peak,
        // whatever the bodies' magnitudes (closed form: |(1+δ)e − e| / |e| = δ)
        let old = history(&[1.0, 10.0], 1.0);
        let new = history(&[1.0, 10.0], 1.0 + 1e-3);
        let c = relative_change(&old, &new);
        for b in &c.per_body {
            for g in b {
                assert!((g - 1e-3).abs() < 1e-12, "{c:?}");
            }
        }
        // a change confined to the small body is measured against that body's scale, not the large one's
        let mut new = history(&[1.0, 10.0], 1.0);
        for row in &mut new.e[0] {
            for e in row {
                e[3] += 1e-3;
            }
        }
        let c = relative_change(&old, &new);
        // curvature group of body 0: peak |κ3| = 6·sin(1); change 1e-3
        let want = 1e-3 / (6.0 * 1f64.sin());
        assert!((c.per_body[0][1] - want).abs() < 1e-12 * want, "{c:?}");
        assert_eq!(c.per_body[1], [0.0, 0.0]);
        assert_eq!(c.worst, c.per_body[0][1]);
    }

    #[test]
    fn strain_change_interpolates_a_different_grid() {
        // the old pass on a coarser grid of the same linear-in-time field: linear interpolation is exact
        let mk = |n: usize| History {
            t: (0..n).map(|k| k as f64 / (n - 1) as f64).collect(),
            s: vec![vec![0.0]],
            e: vec![(0..n)
                .map(|k| vec![V6::repeat(1.0 + k as f64 / (n - 1) as f64)])
                .collect()],
        };
        let c = relative_change(&mk(5), &mk(17));
        assert!(c.worst < 1e-15, "{c:?}");
    }
}
