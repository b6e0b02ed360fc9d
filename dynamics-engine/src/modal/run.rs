//! `dynamics-engine modes` on a scene (docs/cli.md, "modes"): build the scene's model (inline sections
//! as given, mesh and `section_id` sections with the law of the scene's coupling mode,
//! `crate::run::coupling::modal_laws`), bring it to the state asked for, compute its modes and write
//! `modes.json`; with a sweep of the rotor speed, the modes at every speed, tracked across the speeds
//! ([`track`]), into `campbell.csv` and `campbell.png`.
//!
//! States: `reference` (the scene's reference configuration, multipliers zero), `static` (the static
//! equilibrium under the scene's loads and gravity, the scene's `load_steps`), `steady` (at rest in the
//! frame turning with the rotor joint: a `driven_revolute` with one side on the ground, at the rate of
//! its `phi` at the scene's `t_end`, or at each rate of the sweep), `t=T` (the scene's run at `T`,
//! linearized about its velocities relative to the rotor's frame at its rate at `T`, or to the frame of
//! its momentum without a rotor). A sweep runs by continuation: every steady state starts from the
//! previous one.
use super::exact::ExactLaw;
use super::{
    modes, modes_in_motion, modes_warm, momentum_frame, ModalError, ModalOptions, Mode, Modes,
    Problem, Rotation, WarmStart,
};
use crate::integrators::{simulate, Integrator};
use crate::integrators::{solve_static, solve_steady, StaticOptions, SteadyOptions};
use crate::model::DynError;
use crate::output::figures::{draw, Figure, Series};
use crate::run::coupling::{modal_laws, modal_stations, open_source, set_station_point_laws};
use crate::run::{needs_coupling, RunError, RunOptions};
use crate::scene::{
    build, build_with, BodyLaw, Built, JointKind, Load, SceneError, ValidScene, GROUND,
};
use crate::section_source::{SectionRef, SectionSource};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The state the modes are computed about.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum At {
    Reference,
    Static,
    Steady,
    /// The state of the scene's run at this time (s): `--at t=T`.
    Time(f64),
}

impl At {
    /// `reference`, `static`, `steady` or `t=T` (`T` in s, as given).
    pub fn name(self) -> String {
        match self {
            At::Reference => "reference".into(),
            At::Static => "static".into(),
            At::Steady => "steady".into(),
            At::Time(t) => format!("t={t}"),
        }
    }

    /// Parses `reference`, `static`, `steady` or `t=T` (T a finite number of seconds; the range is
    /// checked against the scene by [`run_modes`]).
    pub fn parse(s: &str) -> Result<At, String> {
        match s {
            "reference" => Ok(At::Reference),
            "static" => Ok(At::Static),
            "steady" => Ok(At::Steady),
            _ => {
                let t = s
                    .strip_prefix("t=")
                    .ok_or_else(|| format!("'{s}' is not one of reference, static, steady, t=T"))?;
                t.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|t| t.is_finite())
                    .map(At::Time)
                    .ok_or_else(|| format!("'{s}': T must be a finite number of seconds"))
            }
        }
    }
}

/// A sweep of a rotor joint's rate: `n` rates from `from` to `to` (rad/s, the sign of the scene's `phi`).
#[derive(Debug, Clone, PartialEq)]
pub struct RateSweep {
    pub joint: String,
    pub from: f64,
    pub to: f64,
    pub n: usize,
}

impl RateSweep {
    /// Parses `JOINT.rate=a:b:n` (n ≥ 2 rates, a and b finite).
    pub fn parse(s: &str) -> Result<RateSweep, String> {
        let bad = || format!("'{s}' is not JOINT.rate=FROM:TO:N");
        let (lhs, rhs) = s.split_once('=').ok_or_else(bad)?;
        let joint = lhs.strip_suffix(".rate").ok_or_else(bad)?;
        if joint.is_empty() {
            return Err(bad());
        }
        let parts: Vec<&str> = rhs.split(':').collect();
        let [a, b, n] = parts.as_slice() else {
            return Err(bad());
        };
        let num = |x: &str| x.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        let (Some(from), Some(to)) = (num(a), num(b)) else {
            return Err(format!("'{s}': FROM and TO must be finite numbers (rad/s)"));
        };
        let n: usize = n
            .trim()
            .parse()
            .ok()
            .filter(|&n| (2..=10_000).contains(&n))
            .ok_or_else(|| format!("'{s}': N must be an integer in [2, 10000]"))?;
        Ok(RateSweep {
            joint: joint.to_string(),
            from,
            to,
            n,
        })
    }

    fn rates(&self) -> Vec<f64> {
        (0..self.n)
            .map(|k| self.from + (self.to - self.from) * k as f64 / (self.n - 1) as f64)
            .collect()
    }
}

/// Which law mesh and `section_id` sections take in `modes` (docs/cli.md, "modes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SectionLaw {
    /// The scene's coupling mode decides: `linear` → `K6`, `inline` and `outer` → `trapeze`.
    #[default]
    Coupling,
    /// The section source's `exact` law (the helical-strain solve), for the state and the tangent,
    /// whatever the coupling mode.
    Exact,
}

impl SectionLaw {
    /// Parses `coupling` or `exact` (`--law`).
    pub fn parse(s: &str) -> Result<SectionLaw, String> {
        match s {
            "coupling" => Ok(SectionLaw::Coupling),
            "exact" => Ok(SectionLaw::Exact),
            _ => Err(format!("'{s}' is not one of coupling, exact")),
        }
    }
}

/// What `modes` is asked to do.
#[derive(Debug, Clone)]
pub struct ModesRequest {
    pub at: At,
    pub sweep: Option<RateSweep>,
    /// Modes per state (≥ 1).
    pub count: usize,
    /// The law of mesh and `section_id` sections: [`SectionLaw::Coupling`] (the coupling mode's) or
    /// [`SectionLaw::Exact`] (`--law exact`).
    pub law: SectionLaw,
    /// Where mesh and `section_id` sections are resolved (`service`, `cache_dir`) and, for `--at t=T`,
    /// nothing else: the run to `T` writes no files.
    pub sections: RunOptions,
}

/// A failure of `modes`.
#[derive(Debug, thiserror::Error)]
pub enum ModesError {
    /// The scene or an option does not fit (exit 2).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The static or steady solve or the eigenproblem failed.
    #[error(transparent)]
    Modal(#[from] ModalError),
    /// A section could not be resolved (bad input when the section or its field is).
    #[error(transparent)]
    Sections(#[from] RunError),
    /// The run to `--at t=T` stopped before `T`.
    #[error("--at t={t}: the run stopped at t = {stopped} s: {source}")]
    Run {
        t: f64,
        stopped: f64,
        source: DynError,
    },
    #[error("{}: {source}", .path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {source}", .path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{0}")]
    Figure(String),
}

impl ModesError {
    /// Bad input (exit 2) rather than a failed computation (exit 1).
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            ModesError::Scene(_)
                | ModesError::Modal(ModalError::Model(DynError::InvalidInput { .. }))
        ) || matches!(self, ModesError::Sections(e) if e.is_bad_input())
    }
}

impl From<DynError> for ModesError {
    fn from(e: DynError) -> Self {
        ModesError::Modal(ModalError::Model(e))
    }
}

/// A node of `modes.json`: its body, its index along the body, its position at the state (m).
#[derive(Debug, Clone, Serialize)]
pub struct NodeInfo {
    pub body: Option<String>,
    pub index: Option<usize>,
    pub x: [f64; 3],
}

/// `modes.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ModesFile {
    pub scene: Option<String>,
    /// `reference`, `static`, `steady` or `t=T`.
    pub at: String,
    /// The time of the state (s), for `t=T`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// The rotor joint and its rate (rad/s), for a steady state.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotor: Option<RotorInfo>,
    /// For `t=T` without a rotor, when the model moves: the frame of its momentum's rigid motion.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub spin: Option<SpinInfo>,
    pub problem: Problem,
    pub dofs: usize,
    pub constraint_rank: usize,
    pub massless: usize,
    pub frequencies_hz: Vec<f64>,
    pub damping_ratios: Vec<f64>,
    pub nodes: Vec<NodeInfo>,
    pub modes: Vec<Mode>,
}

/// The turning frame of a `t=T` state without a rotor: the angular velocity (rad/s, global) and a
/// point of the axis (m) of the rigid motion with the model's momentum.
#[derive(Debug, Clone, Serialize)]
pub struct SpinInfo {
    pub omega_rad_s: [f64; 3],
    pub point: [f64; 3],
}

/// The rotor of a steady state.
#[derive(Debug, Clone, Serialize)]
pub struct RotorInfo {
    pub joint: String,
    pub rate_rad_s: f64,
    pub axis: [f64; 3],
    pub point: [f64; 3],
}

/// One row of a Campbell diagram: the rate (rad/s), and per line (a mode tracked across the rates,
/// [`track`]) its frequency (Hz), its damping ratio and its MAC with the line's mode at the previous
/// rate (NaN at the first rate, and NaN everywhere for a line without a mode at this rate).
pub type CampbellRow = (f64, Vec<f64>, Vec<f64>, Vec<f64>);

/// The modal assurance criterion `|aᴴb|² / (aᴴa · bᴴb)` of two complex mode shapes, rotations counted
/// times `len` (as in their normalization); 0 for a zero shape.
pub fn mac(a: &Mode, b: &Mode, len: f64) -> f64 {
    let (mut re, mut im, mut na, mut nb) = (0.0, 0.0, 0.0, 0.0);
    for n in 0..a.shape.len().min(b.shape.len()) {
        for c in 0..6 {
            let w = if c < 3 { 1.0 } else { len };
            let (ar, ai) = (a.shape[n][c] * w, a.shape_imag[n][c] * w);
            let (br, bi) = (b.shape[n][c] * w, b.shape_imag[n][c] * w);
            re += ar * br + ai * bi;
            im += ar * bi - ai * br;
            na += ar * ar + ai * ai;
            nb += br * br + bi * bi;
        }
    }
    if na > 0.0 && nb > 0.0 {
        (re * re + im * im) / (na * nb)
    } else {
        0.0
    }
}

/// Assigns the modes `cur` of one rate to the lines whose modes at the previous rate are `prev`
/// (docs/cli.md, "modes"): the pairs (line, mode) are taken by decreasing [`mac`], each line and mode
/// once; modes left over (entering the `--count` lowest) take the free lines in line order, by
/// frequency. Returns per line the index into `cur` (`None`: no mode) and the MAC of the pair (NaN for
/// a mode that took a free line). With no previous rate the lines are the modes in frequency order.
pub fn track(prev: &[Option<Mode>], cur: &[Mode], len: f64) -> Vec<Option<(usize, f64)>> {
    let lines = prev.len().max(cur.len());
    let mut out: Vec<Option<(usize, f64)>> = vec![None; lines];
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (k, p) in prev.iter().enumerate() {
        if let Some(p) = p {
            pairs.extend(cur.iter().enumerate().map(|(j, c)| (mac(p, c, len), k, j)));
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut used = vec![false; cur.len()];
    for (m, k, j) in pairs {
        if out[k].is_none() && !used[j] {
            out[k] = Some((j, m));
            used[j] = true;
        }
    }
    let free_lines: Vec<usize> = (0..lines).filter(|&k| out[k].is_none()).collect();
    let mut free = free_lines.into_iter();
    for j in (0..cur.len()).filter(|&j| !used[j]) {
        if let Some(k) = free.next() {
            out[k] = Some((j, f64::NAN));
        }
    }
    out
}

/// What `modes` wrote.
#[derive(Debug, Clone)]
pub struct ModesSummary {
    pub file: ModesFile,
    /// Per sweep rate (rad/s) the frequencies (Hz), damping ratios and MACs of the tracked lines.
    pub campbell: Vec<CampbellRow>,
    pub written: Vec<PathBuf>,
}

/// The rotor joint: its scene index and name, the unit angular velocity of the body per unit scene
/// rate (global), the axis point, and the scene's rate at `t_end`.
struct Rotor {
    name: String,
    dir: crate::math::V3,
    point: crate::math::V3,
    scene_rate: f64,
}

fn rotor(
    scene: &ValidScene,
    built: &Built,
    name: Option<&str>,
    t_rate: f64,
) -> Result<Rotor, SceneError> {
    let field = if name.is_some() { "--sweep" } else { "--at" };
    let i = match name {
        Some(n) => scene
            .joints
            .iter()
            .position(|j| j.name.as_deref() == Some(n))
            .ok_or_else(|| SceneError::new(field, format!("no joint named '{n}'")))?,
        None => scene
            .joints
            .iter()
            .position(|j| j.kind == JointKind::DrivenRevolute)
            .ok_or_else(|| {
                SceneError::new(
                    field,
                    "steady needs a driven_revolute joint (the rotor) in the scene",
                )
            })?,
    };
    let j = &scene.joints[i];
    let f = format!("joints[{i}]");
    if j.kind != JointKind::DrivenRevolute {
        return Err(SceneError::new(
            format!("{f}.type"),
            "the rotor of a steady state must be a driven_revolute",
        ));
    }
    if !j.bodies.iter().any(|b| b == GROUND) {
        return Err(SceneError::new(
            format!("{f}.bodies"),
            "the rotor of a steady state must turn against the ground",
        ));
    }
    let (id, sign) = built.joints[i];
    let core = &built.model.joints[id.0];
    let scene_rate = j.phi.as_ref().map(|p| p.rate(t_rate)).unwrap_or(0.0);
    Ok(Rotor {
        name: j.name.clone().unwrap_or(f),
        dir: core.ea.column(2).into_owned() * sign,
        point: core.d,
        scene_rate,
    })
}

/// Gravity must be along the rotor axis for a steady state (else it turns in the rotating frame).
fn check_gravity(scene: &ValidScene, dir: &crate::math::V3) -> Result<(), SceneError> {
    for (i, l) in scene.loads.iter().enumerate() {
        if let Load::Gravity { g } = l {
            let g = crate::math::V3::new(g[0], g[1], g[2]);
            if g.cross(dir).norm() > 1e-9 * g.norm() {
                return Err(SceneError::new(
                    format!("loads[{i}].g"),
                    "a steady rotation needs gravity along the rotor axis (or none)",
                ));
            }
        }
    }
    Ok(())
}

fn node_infos(scene: &ValidScene, built: &Built) -> Vec<NodeInfo> {
    let m = &built.model;
    let mut out: Vec<NodeInfo> = (0..m.nodes.len())
        .map(|k| {
            let x = m.nodes[k].x;
            NodeInfo {
                body: None,
                index: None,
                x: [x.x, x.y, x.z],
            }
        })
        .collect();
    for (bi, h) in built.beams.iter().enumerate() {
        for (k, n) in h.nodes.iter().enumerate() {
            out[n.0].body = Some(scene.bodies[bi].name.clone());
            out[n.0].index = Some(k);
        }
    }
    out
}

/// Runs `modes` (module doc) and writes its files into `out` (created if missing).
pub fn run_modes(
    scene: &ValidScene,
    req: &ModesRequest,
    out: &Path,
) -> Result<ModesSummary, ModesError> {
    if req.count == 0 {
        return Err(SceneError::new("--count", "must be at least 1").into());
    }
    if req.sweep.is_some() && req.at != At::Steady {
        return Err(SceneError::new("--at", "a --sweep needs --at steady").into());
    }
    // mesh and section_id stations: resolved into inline stations, their laws per Gauss point below
    let (resolved, station_laws) = modal_stations(scene, &req.sections)?;
    let scene = resolved.as_ref().unwrap_or(scene);
    let mut exact_laws = Vec::new();
    let mut built = if req.law == SectionLaw::Exact {
        let (laws, exact) = exact_body_laws(scene, &req.sections)?;
        exact_laws = exact;
        build_with(scene, &laws)?
    } else if needs_coupling(scene) {
        build_with(scene, &modal_laws(scene, &req.sections)?)?
    } else {
        build(scene)?
    };
    for (b, st) in station_laws.iter().enumerate() {
        if let Some(st) = st {
            set_station_point_laws(&mut built, b, st)?;
        }
    }
    // a failed exact query surfaces as NaN forces and a Newton failure: report the query instead
    let exact_failure = |e: ModesError| -> ModesError {
        match exact_laws.iter().find_map(|l| l.failure()) {
            Some(source) => RunError::Query {
                what: "the exact law".into(),
                source,
            }
            .into(),
            None => e,
        }
    };
    let result = modes_at(scene, req, &mut built).map_err(exact_failure);
    let (result, rotor_info, spin, campbell) = result?;
    let file = ModesFile {
        scene: scene.name.clone(),
        at: req.at.name(),
        time_s: match req.at {
            At::Time(_) => Some(built.model.t),
            _ => None,
        },
        rotor: rotor_info,
        spin,
        problem: result.problem,
        dofs: result.dofs,
        constraint_rank: result.constraint_rank,
        massless: result.massless,
        frequencies_hz: result.modes.iter().map(|m| m.frequency_hz).collect(),
        damping_ratios: result.modes.iter().map(|m| m.damping_ratio).collect(),
        nodes: node_infos(scene, &built),
        modes: result.modes,
    };
    let written = write(out, &file, req.sweep.as_ref().map(|_| campbell.as_slice()))?;
    Ok(ModesSummary {
        file,
        campbell,
        written,
    })
}

/// The laws of [`SectionLaw::Exact`]: every mesh or `section_id` section of a body without stations
/// takes the source's `exact` law (its mass the analysed one); the others keep those of
/// [`modal_laws`]. Also returns the exact laws, whose failures `run_modes` reports.
fn exact_body_laws(
    scene: &ValidScene,
    sections: &RunOptions,
) -> Result<(Vec<BodyLaw>, Vec<Arc<ExactLaw>>), ModesError> {
    let mut laws = modal_laws(scene, sections)?;
    let source: Arc<dyn SectionSource> = Arc::from(open_source(sections)?);
    let mut exact = Vec::new();
    for (i, b) in scene.bodies.iter().enumerate() {
        if b.station_list().is_some() {
            continue;
        }
        let field = format!("bodies[{i}].section");
        let section = match (b.section_mesh(), &b.section.section_id) {
            (Some(mesh), _) => SectionRef::Mesh(mesh.map_err(|source| RunError::Mesh {
                field: format!("{field}.mesh"),
                source,
            })?),
            (None, Some(id)) => SectionRef::Id(id.clone()),
            (None, None) => continue,
        };
        let r = source.resolve(&section).map_err(|source| RunError::Query {
            what: field.clone(),
            source,
        })?;
        let law = Arc::new(ExactLaw::new(source.clone(), r.section_id));
        laws[i].law = law.clone();
        exact.push(law);
    }
    Ok((laws, exact))
}

/// The modes of a state, its rotor or momentum frame, and (with a sweep) the Campbell rows.
type StateModes = (Modes, Option<RotorInfo>, Option<SpinInfo>, Vec<CampbellRow>);

/// The state of `req.at`, its modes, its rotor and (with a sweep) the Campbell rows.
fn modes_at(
    scene: &ValidScene,
    req: &ModesRequest,
    built: &mut Built,
) -> Result<StateModes, ModesError> {
    let mut rot = Rotation::default();
    let mut rotor_info = None;
    let mut campbell = Vec::new();
    let opts = |rotation| ModalOptions {
        count: req.count,
        rotation,
    };
    let (result, spin): (Modes, Option<SpinInfo>) = match req.at {
        At::Reference => (modes(&built.model, &opts(rot))?, None),
        At::Static => {
            let mut sopts = StaticOptions {
                load_steps: scene.integrator.load_steps.unwrap_or(10),
                ..Default::default()
            };
            if let Some(nt) = scene.integrator.newton_tolerance {
                sopts.newton_tol = nt;
            }
            solve_static(&mut built.model, &sopts)?;
            (modes(&built.model, &opts(rot))?, None)
        }
        At::Time(t) => {
            run_to(scene, built, t)?;
            // the turning frame of the rotor, when the scene has one, at its rate at T
            let has_rotor = scene.joints.iter().any(|j| {
                j.kind == JointKind::DrivenRevolute && j.bodies.iter().any(|b| b == GROUND)
            });
            let mut spin = None;
            if has_rotor {
                let r = rotor(scene, built, None, t)?;
                rot = Rotation {
                    omega: r.dir * r.scene_rate,
                    point: r.point,
                };
                rotor_info = Some(RotorInfo {
                    joint: r.name.clone(),
                    rate_rad_s: r.scene_rate,
                    axis: [r.dir.x, r.dir.y, r.dir.z],
                    point: [r.point.x, r.point.y, r.point.z],
                });
            } else if let Some(frame) = momentum_frame(&built.model) {
                // no drive: the frame of the motion's own momentum (a free spin)
                rot = frame;
                spin = Some(SpinInfo {
                    omega_rad_s: [frame.omega.x, frame.omega.y, frame.omega.z],
                    point: [frame.point.x, frame.point.y, frame.point.z],
                });
            }
            (modes_in_motion(&built.model, &opts(rot))?, spin)
        }
        At::Steady => {
            let t_end = scene.integrator.t_end.unwrap_or(0.0);
            let r = rotor(
                scene,
                built,
                req.sweep.as_ref().map(|s| s.joint.as_str()),
                t_end,
            )?;
            check_gravity(scene, &r.dir)?;
            let rates = match &req.sweep {
                Some(s) => s.rates(),
                None => vec![r.scene_rate],
            };
            let mut prev = 0.0f64;
            let mut last = None;
            let len = crate::system::length_scale(&built.model);
            let mut lines: Vec<Option<Mode>> = Vec::new();
            let mut warm = WarmStart::default();
            for (k, &rate) in rates.iter().enumerate() {
                rot = Rotation {
                    omega: r.dir * rate,
                    point: r.point,
                };
                let steps = if k == 0 { 4 } else { 2 };
                solve_steady(
                    &mut built.model,
                    prev.abs(),
                    &rot,
                    &SteadyOptions {
                        steps,
                        ..Default::default()
                    },
                )?;
                prev = rate;
                let m = modes_warm(&built.model, &opts(rot), &mut warm)?;
                let t = track(&lines, &m.modes, len);
                let pick = |f: &dyn Fn(&Mode) -> f64| -> Vec<f64> {
                    t.iter()
                        .map(|x| x.map_or(f64::NAN, |(j, _)| f(&m.modes[j])))
                        .collect()
                };
                campbell.push((
                    rate,
                    pick(&|x| x.frequency_hz),
                    pick(&|x| x.damping_ratio),
                    t.iter()
                        .map(|x| x.map_or(f64::NAN, |(_, mac)| mac))
                        .collect(),
                ));
                lines = t
                    .iter()
                    .map(|x| x.map(|(j, _)| m.modes[j].clone()))
                    .collect();
                last = Some(m);
            }
            rotor_info = Some(RotorInfo {
                joint: r.name.clone(),
                rate_rad_s: prev,
                axis: [r.dir.x, r.dir.y, r.dir.z],
                point: [r.point.x, r.point.y, r.point.z],
            });
            (last.expect("at least one rate"), None)
        }
    };
    Ok((result, rotor_info, spin, campbell))
}

/// Runs the scene from its initial state to `t` (no outputs): the scene's scheme, step and step
/// control, as `dynamics-engine run` would. `t` must lie in `[0, integrator.t_end]`.
fn run_to(scene: &ValidScene, built: &mut Built, t: f64) -> Result<(), ModesError> {
    let spec = &scene.integrator;
    if spec.scheme == crate::state::Scheme::Static {
        return Err(SceneError::new(
            "--at",
            "t=T needs a time scheme (integrator.scheme 'eds' or 'eps'); use --at static",
        )
        .into());
    }
    let t_end = spec.t_end.unwrap_or(0.0);
    if !(0.0..=t_end).contains(&t) {
        return Err(SceneError::new(
            "--at",
            format!("t={t} is outside the scene's run [0, {t_end}] s (integrator.t_end)"),
        )
        .into());
    }
    if t <= built.model.t {
        return Ok(());
    }
    let dt0 = spec.dt.unwrap_or(t_end * 1e-5);
    let mut integ = Integrator::new(spec.scheme, t, dt0);
    if let Some(tol) = spec.tolerance {
        integ = integ.with_tolerance(tol);
    }
    if let Some(nt) = spec.newton_tolerance {
        integ.newton_tol = nt;
    }
    match simulate(&mut built.model, &integ, &mut |_| Ok(())) {
        Ok(_) => Ok(()),
        Err(e @ DynError::InvalidInput { .. }) => Err(e.into()),
        Err(source) => Err(ModesError::Run {
            t,
            stopped: built.model.t,
            source,
        }),
    }
}

fn write(
    out: &Path,
    file: &ModesFile,
    campbell: Option<&[CampbellRow]>,
) -> Result<Vec<PathBuf>, ModesError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| ModesError::Write { path, source }
    };
    std::fs::create_dir_all(out).map_err(io(out))?;
    let mut written = Vec::new();
    let path = out.join("modes.json");
    let text = serde_json::to_string_pretty(file).map_err(|source| ModesError::Json {
        path: path.clone(),
        source,
    })?;
    std::fs::write(&path, text + "\n").map_err(io(&path))?;
    written.push(path);
    let Some(rows) = campbell else {
        return Ok(written);
    };
    let count = rows.iter().map(|r| r.1.len()).max().unwrap_or(0);
    let path = out.join("campbell.csv");
    let mut w = csv::Writer::from_path(&path).map_err(|e| ModesError::Write {
        path: path.clone(),
        source: e.into(),
    })?;
    let mut header = vec!["rate_rad_s".to_string()];
    header.extend((1..=count).map(|k| format!("mode_{k}_hz")));
    header.extend((1..=count).map(|k| format!("mode_{k}_damping")));
    header.extend((1..=count).map(|k| format!("mode_{k}_mac")));
    let csv_err = |path: &Path| {
        let path = path.to_path_buf();
        move |e: csv::Error| ModesError::Write {
            path,
            source: e.into(),
        }
    };
    w.write_record(&header).map_err(csv_err(&path))?;
    for (rate, f, z, mac) in rows {
        // an empty cell: no mode on this line at this rate, or (MAC) no previous rate
        let cell = |v: Option<&f64>| {
            v.filter(|x| !x.is_nan())
                .map(|x| format!("{x:e}"))
                .unwrap_or_default()
        };
        let mut rec = vec![format!("{rate:e}")];
        rec.extend((0..count).map(|k| cell(f.get(k))));
        rec.extend((0..count).map(|k| cell(z.get(k))));
        rec.extend((0..count).map(|k| cell(mac.get(k))));
        w.write_record(&rec).map_err(csv_err(&path))?;
    }
    w.flush().map_err(io(&path))?;
    written.push(path);
    let png = out.join("campbell.png");
    let rates: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let per_mode: Vec<Vec<f64>> = (0..count)
        .map(|k| {
            rows.iter()
                .map(|r| r.1.get(k).copied().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let per_rev: Vec<Vec<f64>> = (1..=3)
        .map(|p| {
            rates
                .iter()
                .map(|w| p as f64 * w.abs() / (2.0 * std::f64::consts::PI))
                .collect()
        })
        .collect();
    let mut series: Vec<Series> = per_mode
        .iter()
        .enumerate()
        .map(|(k, y)| Series {
            label: format!("mode {}", k + 1),
            t: &rates,
            y,
        })
        .collect();
    series.extend(per_rev.iter().enumerate().map(|(p, y)| Series {
        label: format!("{}P", p + 1),
        t: &rates,
        y,
    }));
    let fig = Figure {
        title: format!("Campbell diagram {}", file.scene.as_deref().unwrap_or("")),
        x_label: "rotor rate (rad/s)".into(),
        y_label: "frequency (Hz)".into(),
        series,
    };
    draw(&png, &fig, 900, 600).map_err(ModesError::Figure)?;
    written.push(png);
    Ok(written)
}
