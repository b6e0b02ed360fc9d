//! The passes of a coupled run, one function per mode: [`Coupled::linear`] (one pass with `K6`),
//! [`Coupled::inline`] (one pass with the closed-form law, then a verification query) and
//! [`Coupled::outer`] (the fixed-point iteration over frozen secants); then the 3-D recovery and the report.
use super::super::error::RunError;
use super::super::pass::{run_scene_with, PassHooks};
use super::super::recovery::{recover_all, recovery_needs, RecoverySection};
use super::super::{RunOptions, RunOutput};
use super::history::{relative_change, History, MAX_TIME_SAMPLES};
use super::laws::{frozen_laws, predicted_correction, QueriedForces};
use super::report::{linear_vs_nonlinear, pass_record, CouplingReport};
use super::sources::{BodySection, StationSet};
use super::station_outer;
use super::CouplingData;
use crate::elements::TimedLaw;
use crate::integrators::Replay;
use crate::model::{BeamStations, V6};
use crate::output::Skipped;
use crate::scene::{BodyLaw, CouplingMode, ValidScene};
use crate::section_source::SectionSource;
use shared::matrix::vec6_from_na;
use shared::{LawModel, LawOutput};
use std::borrow::Cow;
use std::sync::Arc;
use std::time::Instant;
use vamflex_law::ConstitutiveLaw;
use vamflex_law::TrapezeLaw;

/// Per-Gauss-point laws of each body (`None`: the body's own law everywhere).
type PointLaws = Vec<Option<Vec<Arc<dyn TimedLaw>>>>;

mod pipeline;

/// A coupled run in progress: its sections and source, and what it has
/// recorded so far (the report, the work skipped, the strain history of every pass).
pub(super) struct Coupled<'a> {
    scene: &'a ValidScene,
    opts: &'a RunOptions,
    source: Arc<dyn SectionSource>,
    sections: Vec<BodySection>,
    report: CouplingReport,
    skipped: Vec<Skipped>,
    histories: Vec<History>,
    /// Per body: the stations' laws each Gauss point reads in the `inline` pass (`None`: the body's own).
    station_laws: Vec<Option<BeamStations>>,
    /// Per body: its resolved stations (`None`: a body with one section or inline stations only).
    stations: Vec<Option<StationSet>>,
}

impl<'a> Coupled<'a> {
    /// The resolved stations (`sources::resolve_stations`): their laws are the `inline` pass's point
    /// laws, their secants the `outer` passes'.
    pub fn set_stations(&mut self, stations: Vec<Option<StationSet>>) {
        if self.scene.coupling.mode == CouplingMode::Inline {
            self.station_laws = stations
                .iter()
                .map(|s| s.as_ref().map(|s| s.laws.clone()))
                .collect();
        }
        self.stations = stations;
    }

    /// Body `b`'s resolved stations, if any.
    fn station_set(&self, b: usize) -> Option<&StationSet> {
        self.stations.get(b).and_then(Option::as_ref)
    }

    pub fn new(
        scene: &'a ValidScene,
        opts: &'a RunOptions,
        source: Box<dyn SectionSource>,
        (sections, info): (Vec<BodySection>, Vec<serde_json::Value>),
        skipped: Vec<Skipped>,
    ) -> Self {
        let report = CouplingReport::new(
            scene.coupling.mode,
            scene.coupling.tolerance,
            source.as_ref(),
            info,
        );
        Coupled {
            scene,
            opts,
            source: Arc::from(source),
            sections,
            report,
            skipped,
            histories: Vec::new(),
            station_laws: Vec::new(),
            stations: Vec::new(),
        }
    }

    fn nb(&self) -> usize {
        self.sections.len()
    }

    /// Body `b`'s closed-form trapeze law, when its source provides one.
    fn trapeze(&self, b: usize) -> Option<Arc<TrapezeLaw>> {
        self.sections[b]
            .resolved
            .as_ref()
            .and_then(|r| r.trapeze.clone())
    }

    fn linear_laws(&self) -> Vec<BodyLaw> {
        self.sections.iter().map(|s| s.linear.clone()).collect()
    }

    /// Run one pass with the given laws and point laws and return its strain history; `replay` replays a
    /// time grid (`integrators::simulate_on`) with Newton starts from an earlier pass on it.
    fn pass(
        &self,
        laws: Vec<BodyLaw>,
        point_laws: PointLaws,
        replay: Replay,
    ) -> Result<(RunOutput, History), RunError> {
        run_pass(
            (self.scene, self.opts),
            self.station_laws.clone(),
            (laws, point_laws),
            replay,
            (false, None),
        )
    }

    /// Pass 1, the same in every mode but for its laws, on the `given` grid or under the scene's step
    /// control; `record` keeps its Newton starts for the passes after it.
    fn first_pass(
        &mut self,
        laws: Vec<BodyLaw>,
        given: Option<&[f64]>,
        record: bool,
    ) -> Result<(RunOutput, History), RunError> {
        let t0 = Instant::now();
        let (out, hist) = self.pass(
            laws,
            vec![None; self.nb()],
            Replay {
                schedule: given,
                record,
                ..Default::default()
            },
        )?;
        self.record_first_pass(&out, t0, given);
        Ok((out, hist))
    }

    /// Pass 1 in the report, begun at `t0` on the `given` grid or under step control.
    fn record_first_pass(&mut self, out: &RunOutput, t0: Instant, given: Option<&[f64]>) {
        let grid = if given.is_some() {
            "given"
        } else {
            "step_control"
        };
        self.report
            .passes
            .push(pass_record(1, out, t0, None, 0, grid));
    }

    /// `linear`: `S = K6`, one pass (exact).
    pub fn linear(&mut self, given: Option<&[f64]>) -> Result<RunOutput, RunError> {
        let (out, hist) = self.first_pass(self.linear_laws(), given, false)?;
        self.histories.push(hist);
        self.skipped.push(Skipped {
            what: "coupling passes after the first".into(),
            why: "coupling mode 'linear' uses the zero-strain stiffness: one pass is exact".into(),
        });
        Ok(out)
    }

    /// `inline`: the closed-form trapeze law is the beam's law, evaluated in every Newton iteration; one
    /// pass, then the source's forces at a sample of its states against that law.
    pub fn inline(&mut self, given: Option<&[f64]>) -> Result<RunOutput, RunError> {
        let laws = (0..self.nb())
            .map(|b| match self.trapeze(b) {
                Some(t) => BodyLaw {
                    law: t,
                    mass: self.sections[b].linear.mass,
                },
                None => self.sections[b].linear.clone(),
            })
            .collect();
        let (out, hist) = self.first_pass(laws, given, false)?;
        self.report.verification_max_rel_diff =
            Some(verify_inline(self.source.as_ref(), &self.sections, &hist)?);
        self.histories.push(hist);
        Ok(out)
    }

    /// `outer`: pass 1 with `K6`, then passes with the secants frozen at the previous pass's strains, on
    /// pass 1's grid, until the strain change falls under the tolerance or `max_iterations` passes ran.
    /// With a second core and the embedded source the passes run in a pipeline (`pipeline`), with the
    /// same results.
    pub fn outer(&mut self, given: Option<&[f64]>) -> Result<RunOutput, RunError> {
        if self.pipelines(given) {
            return self.outer_pipelined(given);
        }
        // passes 2+ start Newton from the previous pass's solution
        let (out1, hist1) = self.first_pass(self.linear_laws(), given, true)?;
        let nonlinear = self.select_nonlinear(&hist1)?;
        self.report.converged = !nonlinear.iter().any(|&x| x);
        self.histories.push(hist1);
        self.outer_from(out1, 1, None, &nonlinear, given)
    }

    /// The `outer` passes after pass `k`, whose output `out` (its Newton starts in it) and history (the
    /// last of `self.histories`) are given, one after the other; `out1` is pass 1's unless `out` is it.
    fn outer_from(
        &mut self,
        mut out: RunOutput,
        mut k: usize,
        out1: Option<RunOutput>,
        nonlinear: &[bool],
        given: Option<&[f64]>,
    ) -> Result<RunOutput, RunError> {
        let tol = self.scene.coupling.tolerance;
        let (grid, grid_name) = self.replay_grid(given);
        // Newton starts of the next pass: the previous pass's converged steps (on a replayed grid the
        // steps coincide; under free step control they rarely do and the predictor is used instead).
        // Taken, not shared, and handed to the pass that replays it: that pass frees the record's
        // factorizations as it passes them, and the rest with itself (not kept by the outputs).
        let mut starts = out.newton_starts.take();
        let out1 = out1.unwrap_or_else(|| out.clone());
        while out.failure.is_none()
            && nonlinear.iter().any(|&x| x)
            && k < self.scene.coupling.max_iterations
        {
            k += 1;
            let t0 = Instant::now();
            let prev = self.histories.last().expect("pass 1 is recorded");
            let (point_laws, queried) = self.frozen_point_laws(nonlinear, prev)?;
            let (mut o, h) = self.pass(
                self.linear_laws(),
                point_laws,
                Replay {
                    schedule: grid.as_deref(),
                    starts: starts.take().map(Cow::Owned),
                    record: true,
                    ..Default::default()
                },
            )?;
            starts = o.newton_starts.take();
            let change = relative_change(prev, &h);
            self.report
                .passes
                .push(pass_record(k, &o, t0, Some(&change), queried, grid_name));
            out = o;
            self.histories.push(h);
            if out.failure.is_some() {
                self.report.converged = false;
                break;
            }
            if change.worst < tol {
                self.report.converged = true;
                break;
            }
        }
        self.compare_with_linear(&out1, &mut out);
        Ok(out)
    }

    /// The grid passes 2, 3, … step on (pass 1's accepted times, `None` when they choose their own
    /// steps) and its name in the report.
    fn replay_grid(&self, given: Option<&[f64]>) -> (Option<Vec<f64>>, &'static str) {
        let replay = self.scene.integrator.tolerance.is_some() || given.is_some();
        let grid = replay.then(|| self.histories[0].t.iter().skip(1).copied().collect());
        (grid, if replay { "replay" } else { "step_control" })
    }

    /// After the `outer` passes: the linear pass against the final one, the time sampling of the secant
    /// queries, and the linear pass kept for the linear-versus-nonlinear figures and surfaces.
    fn compare_with_linear(&mut self, out1: &RunOutput, out: &mut RunOutput) {
        let h = &self.histories;
        if h.len() > 1 {
            let bodies: Vec<String> = self.scene.bodies.iter().map(|b| b.name.clone()).collect();
            self.report.linear_vs_nonlinear = Some(linear_vs_nonlinear(
                out1,
                &h[0],
                out,
                h.last().expect("several passes"),
                &bodies,
            ));
        }
        let n_t = h[0].t.len();
        if n_t > MAX_TIME_SAMPLES {
            self.skipped.push(Skipped {
                what: format!(
                    "secant queries at {MAX_TIME_SAMPLES} of {n_t} recorded times per Gauss point"
                ),
                why: "the frozen secant is interpolated linearly in time between samples".into(),
            });
        }
        if self.histories.len() > 1 {
            // the linear run, for the linear-versus-nonlinear figures and surfaces
            out.linear_pass = Some(Box::new(out1.clone()));
        }
    }

    /// The bodies whose predicted nonlinear correction over pass 1 reaches the tolerance (`outer`); the
    /// others keep `K6` and cause no queries.
    // body indices address the sections, the report and the flags alike
    #[allow(clippy::needless_range_loop)]
    fn select_nonlinear(&mut self, hist1: &History) -> Result<Vec<bool>, RunError> {
        let tol = self.scene.coupling.tolerance;
        let mut nonlinear = vec![false; self.nb()];
        for b in 0..self.nb() {
            if hist1.e.is_empty() {
                continue;
            }
            let c = if let Some(set) = self.station_set(b) {
                let length = self.scene.bodies[b].length();
                station_outer::predicted(set, self.source.as_ref(), hist1, b, length)?
            } else {
                let Some(r) = self.sections[b].resolved.as_ref() else {
                    continue;
                };
                self.body_correction(b, r, hist1)?
            };
            self.report.predicted_correction[b] = Some(c);
            if c < tol {
                self.skipped.push(Skipped {
                    what: format!("S_NL queries of body '{}'", self.scene.bodies[b].name),
                    why: format!(
                        "predicted nonlinear correction {c:.2e} (closed-form trapeze law over pass 1) is under the coupling tolerance {tol:.1e}: the bar stays linear"
                    ),
                });
            } else {
                nonlinear[b] = true;
            }
        }
        if !nonlinear.iter().any(|&x| x) {
            self.skipped.push(Skipped {
                what: "coupling passes after the first".into(),
                why: "no bar's predicted nonlinear correction reaches the tolerance".into(),
            });
        }
        Ok(nonlinear)
    }

    /// The predicted correction of body `b` with its one resolved section `r` over `hist1`.
    fn body_correction(
        &self,
        b: usize,
        r: &crate::section_source::ResolvedSection,
        hist1: &History,
    ) -> Result<f64, RunError> {
        Ok(match self.trapeze(b) {
            Some(t) => predicted_correction(|e| t.forces(e), &r.k6(), &hist1.e[b]),
            // the source serves no closed form (a service without /law trapeze data): predict with
            // its batched forces at a time sample of the history instead (counted as queries)
            None => {
                let q = QueriedForces::new(self.source.as_ref(), &r.section_id, hist1, b)?;
                predicted_correction(|e| q.forces(e), &r.k6(), &q.hist)
            }
        })
    }

    /// The `nonlinear` bodies of one resolved section each (no stations), grouped by section: bodies
    /// with identical sections share their secant queries. Groups and bodies in body order.
    fn section_groups(&self, nonlinear: &[bool]) -> Vec<(String, Vec<usize>)> {
        let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
        for b in (0..self.nb()).filter(|&b| nonlinear[b] && self.station_set(b).is_none()) {
            let id = &self.sections[b]
                .resolved
                .as_ref()
                .expect("nonlinear bodies are resolved")
                .section_id;
            match groups.iter_mut().find(|g| &g.0 == id) {
                Some(g) => g.1.push(b),
                None => groups.push((id.clone(), vec![b])),
            }
        }
        groups
    }

    /// The frozen point laws of the `nonlinear` bodies at the strains of `prev`, one batched query per
    /// section (bodies with identical sections share it); returns them and the number of states sent.
    fn frozen_point_laws(
        &self,
        nonlinear: &[bool],
        prev: &History,
    ) -> Result<(PointLaws, usize), RunError> {
        let mut point_laws: PointLaws = vec![None; self.nb()];
        let mut queried = 0;
        for b in (0..self.nb()).filter(|&b| nonlinear[b]) {
            if let Some(set) = self.station_set(b) {
                let length = self.scene.bodies[b].length();
                let (laws, n) = station_outer::frozen(set, self.source.as_ref(), prev, b, length)?;
                point_laws[b] = Some(laws);
                queried += n;
            }
        }
        let groups = self.section_groups(nonlinear);
        for (id, members) in &groups {
            let (laws, n) = frozen_laws(self.source.as_ref(), id, prev, members)?;
            for (&b, l) in members.iter().zip(laws) {
                point_laws[b] = Some(l);
            }
            queried += n;
        }
        Ok((point_laws, queried))
    }

    /// What each body's recovery reads.
    fn recovery_sections(&self) -> Vec<Option<RecoverySection>> {
        (0..self.nb())
            .map(|b| match self.station_set(b) {
                Some(set) => Some(RecoverySection::Stations(
                    set.laws.eta.iter().copied().zip(set.ids.clone()).collect(),
                )),
                None => self.sections[b]
                    .resolved
                    .as_ref()
                    .map(|r| RecoverySection::One(r.section_id.clone())),
            })
            .collect()
    }

    /// With a second core (`--threads 2`, the default on two cores), prepare the recoveries' sections and
    /// solvers (`SectionSource::prepare_recovery`) on a thread of `scope` while the passes run; join it
    /// before [`Coupled::recover`]. The recoveries' answers are the same as without it.
    pub fn prepare_recovery<'scope>(
        &self,
        scope: &'scope std::thread::Scope<'scope, '_>,
    ) -> Option<std::thread::ScopedJoinHandle<'scope, ()>> {
        if self.scene.recovery.is_empty() || crate::system::second_core::evaluation_threads() < 2 {
            return None;
        }
        let needs = recovery_needs(self.scene, &self.recovery_sections());
        let source = self.source.clone();
        Some(scope.spawn(move || {
            for (id, model) in needs {
                source.prepare_recovery(&id, model);
            }
        }))
    }

    /// The 3-D recovery requests of the scene, at the states the final pass sampled (none when it
    /// stopped early).
    pub fn recover(&mut self, out: &mut RunOutput) -> Result<(), RunError> {
        if self.scene.recovery.is_empty() {
            return Ok(());
        }
        if out.failure.is_none() {
            let ids = self.recovery_sections();
            out.recoveries =
                recover_all(self.scene, self.source.as_ref(), &ids, &out.recovery_states)?;
        } else {
            self.skipped.push(Skipped {
                what: "3-D recovery requests".into(),
                why: "the run stopped early".into(),
            });
        }
        Ok(())
    }

    /// The final pass's output with the report in `summary.coupling` and the pass histories in
    /// `RunOutput::coupling`.
    pub fn finish(mut self, mut out: RunOutput, start: Instant) -> Result<RunOutput, RunError> {
        self.report.counters = self.source.counters();
        out.summary.passes = self.report.passes.len();
        out.summary.wall_time_s = start.elapsed().as_secs_f64();
        out.summary.coupling = Some(serde_json::to_value(&self.report)?);
        out.coupling = Some(CouplingData {
            bodies: self.scene.bodies.iter().map(|b| b.name.clone()).collect(),
            laws: (0..self.nb()).map(|b| self.trapeze(b)).collect(),
            passes: self.histories,
        });
        out.summary.skipped = self.skipped;
        Ok(out)
    }
}

/// States sampled for the `inline` verification query, per bar.
pub const VERIFY_SAMPLES: usize = 500;

/// One pass of `scene` with the given body laws and point laws (`None`: the body's stations' laws if
/// any, else its own); `quiet` and `evaluation_threads` as in [`PassHooks`].
pub(super) fn run_pass(
    (scene, opts): (&ValidScene, &RunOptions),
    stations: Vec<Option<BeamStations>>,
    (laws, point_laws): (Vec<BodyLaw>, PointLaws),
    replay: Replay,
    (quiet, evaluation_threads): (bool, Option<usize>),
) -> Result<(RunOutput, History), RunError> {
    let out = run_scene_with(
        scene,
        opts,
        PassHooks {
            laws: Some(laws),
            configure: Some(Box::new(move |built| {
                for (b, pl) in point_laws.into_iter().enumerate() {
                    let id = built.beams[b].id;
                    if pl.is_some() {
                        built.model.set_point_laws(id, pl)?;
                    } else if let Some(Some(st)) = stations.get(b) {
                        super::set_station_point_laws(built, b, st)?;
                    }
                }
                Ok(())
            })),
            replay,
            quiet,
            evaluation_threads,
        },
    )?;
    let hist = History::of(&out.strains);
    Ok((out, hist))
}

/// `inline` verification: the source's forces at sampled states of the run against the law the engine
/// evaluated; returns the largest difference relative to the largest force component.
fn verify_inline(
    source: &dyn SectionSource,
    sections: &[BodySection],
    hist: &History,
) -> Result<f64, RunError> {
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
            .map_err(|source| RunError::Query {
                what: "verification query".into(),
                source,
            })?;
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
