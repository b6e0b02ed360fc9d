//! One pass: build the model of a valid scene with the given laws, integrate it (or solve the statics),
//! and sample the sensors, the Gauss-point strains, the energies and the 3-D recovery states after every
//! accepted step. `timeseries.csv` rows are at the scene's `output_interval` (every step when 0; the
//! first and last always): at `k·interval` exactly, a step's own row when the step ends there (to 1e-9 of the
//! interval, as a fixed step that divides the interval does), else a row interpolated inside the step that
//! crosses it (`SensorSet::sample_between`); for statics the time column is the load factor 0 → 1.
use super::error::RunError;
use super::progress::Progress;
use super::recovery::RecoveryProbe;
use super::sensors::{NodeStates, SensorSet};
use super::{RunOptions, RunOutput};
use crate::integrators::{
    simulate_on, solve_static, Integrator, NewtonStarts, Replay, StaticOptions, StepFeed, StepView,
    StrainRow,
};
use crate::model::BeamId;
use crate::output::surfaces::{BodyStrains, StrainHistory};
use crate::output::{EnergySummary, Skipped, StatsAccumulator, StepRecord, Summary, TimeSeries};
use crate::scene::{build, build_with, BodyLaw, Built, CouplingMode, Scheme, ValidScene};
use std::time::Instant;

/// What a coupling pass changes in a run (`super::coupling`): the per-body laws, a final touch of the
/// built model (per-Gauss-point laws), and the time grid and Newton starts to replay (dynamic
/// runs only).
#[derive(Default)]
pub struct PassHooks<'a> {
    pub laws: Option<Vec<BodyLaw>>,
    pub configure: Option<Configure<'a>>,
    /// With `replay.publish`, every accepted state's Gauss-point strains are published there too
    /// (after the integrator has published the step), and the feed is finished or abandoned when the
    /// integration ends.
    pub replay: Replay<'a>,
    /// No progress display and no step callback: a pass running behind another one (the `outer`
    /// pipeline), which reports them.
    pub quiet: bool,
    /// The Jacobian evaluation's threads (`Integrator::evaluation_threads`; `None`: the process default).
    pub evaluation_threads: Option<usize>,
}

/// A last change to the built model before the pass runs.
pub type Configure<'a> = Box<dyn FnOnce(&mut Built) -> Result<(), RunError> + 'a>;

/// Build and run a scene with its inline sections. Bad input (the core rejecting the model) is an error;
/// a failure during integration is reported in `RunOutput::failure`.
pub fn run_scene(scene: &ValidScene, opts: &RunOptions) -> Result<RunOutput, RunError> {
    run_scene_with(scene, opts, PassHooks::default())
}

/// [`run_scene`] with the laws and time grid of a coupling pass.
pub fn run_scene_with(
    scene: &ValidScene,
    opts: &RunOptions,
    hooks: PassHooks,
) -> Result<RunOutput, RunError> {
    let start = Instant::now();
    let PassHooks {
        laws,
        configure,
        replay,
        quiet,
        evaluation_threads,
    } = hooks;
    let mut built: Built = match laws {
        Some(l) => build_with(scene, &l)?,
        None => build(scene)?,
    };
    if let Some(c) = configure {
        c(&mut built)?;
    }
    let mut rec = Recorder::new(scene, &built)?;
    rec.publish = replay.publish;
    let mut summary = Summary {
        scene: scene.name.clone(),
        scheme: scene.integrator.scheme.name().into(),
        passes: 1,
        skipped: skipped(scene, opts),
        ..Default::default()
    };
    let model_len = scene.bodies.iter().map(|b| b.length()).fold(0.0, f64::max);
    let mut newton_starts = None;
    let failure = if scene.integrator.scheme == Scheme::Static {
        run_static(scene, &mut built, &mut rec, &mut summary, model_len)?
    } else {
        let (failure, starts) = run_dynamic(
            scene,
            (opts, quiet, evaluation_threads),
            &mut built,
            replay,
            &mut rec,
            &mut summary,
            model_len,
        );
        newton_starts = starts;
        failure
    };
    summary.sensors = rec.stats.finish();
    summary.wall_time_s = start.elapsed().as_secs_f64();
    Ok(RunOutput {
        summary,
        series: rec.series,
        steps: rec.steps,
        failure,
        strains: rec.strains,
        linear_pass: None,
        recovery_states: rec.probe.finish(),
        recoveries: Vec::new(),
        coupling: None,
        newton_starts,
    })
}

/// Work the run does not do, and why (ARCHITECTURE.md §6).
fn skipped(scene: &ValidScene, opts: &RunOptions) -> Vec<Skipped> {
    let mut out = Vec::new();
    if scene.coupling.mode == CouplingMode::Linear {
        out.push(Skipped {
            what: "coupling passes after the first".into(),
            why: "coupling mode 'linear' uses the zero-strain stiffness: one pass is exact".into(),
        });
    }
    out.push(Skipped {
        what: match &opts.service {
            Some(url) => format!("section analysis and service queries ({url})"),
            None => "section analysis (in-process solver and its cache)".into(),
        },
        why: "every section is given inline (6x6 stiffness and mass); nothing to analyse".into(),
    });
    out
}

/// The static solve: the sensors at load factor 0 and, when it converges, at 1. Returns the failure of
/// the solve, if any.
fn run_static(
    scene: &ValidScene,
    built: &mut Built,
    rec: &mut Recorder,
    summary: &mut Summary,
    model_len: f64,
) -> Result<Option<String>, RunError> {
    let spec = &scene.integrator;
    let mut failure = None;
    rec.sample_static(built, 0.0)?;
    let mut sopts = StaticOptions {
        load_steps: spec.load_steps.unwrap_or(10),
        ..Default::default()
    };
    if let Some(nt) = spec.newton_tolerance {
        sopts.newton_tol = nt;
    }
    match solve_static(&mut built.model, &sopts) {
        Ok(rep) => {
            summary.steps = rep.iterations.len();
            summary.newton_iterations = rep.iterations.iter().sum();
            rec.sample_static(built, 1.0)?;
        }
        Err(e) => failure = Some(e.to_string()),
    }
    let (p, a) = built.model.constraint_violation();
    summary.max_constraint_violation = Some((p / model_len.max(1e-300)).max(a));
    Ok(failure)
}

/// The time integration under the scene's step control (or on `replay`'s grid), observed by `rec`.
/// Returns the failure of the integration, if any, and the recorded Newton starts.
fn run_dynamic(
    scene: &ValidScene,
    (opts, quiet, threads): (&RunOptions, bool, Option<usize>),
    built: &mut Built,
    replay: Replay,
    rec: &mut Recorder,
    summary: &mut Summary,
    model_len: f64,
) -> (Option<String>, Option<NewtonStarts>) {
    let spec = &scene.integrator;
    let t_end = spec.t_end.unwrap_or(0.0);
    let dt0 = spec.dt.unwrap_or(t_end * 1e-5);
    let mut integ = Integrator::new(spec.scheme, t_end, dt0);
    if let Some(tol) = spec.tolerance {
        integ = integ.with_tolerance(tol);
    }
    if let Some(nt) = spec.newton_tolerance {
        integ.newton_tol = nt;
    }
    integ.evaluation_threads = threads;
    let on_step = opts.on_step.as_ref().filter(|_| !quiet);
    let progress = if opts.progress && !quiet {
        Progress::new(t_end, scene.name.as_deref().unwrap_or("run"))
    } else {
        Progress::hidden()
    };
    rec.start_dynamic(t_end, spec.output_interval.unwrap_or(0.0));
    let mut obs = |v: &StepView| -> Result<(), String> {
        rec.observe(v)?;
        progress.update(v.t, || format!("t = {:.4e} s, dt = {:.2e} s", v.t, v.dt));
        if let Some(cb) = on_step {
            (cb.0)(v.t, t_end)?;
        }
        Ok(())
    };
    let mut failure = None;
    let mut newton_starts = None;
    let publish = replay.publish;
    let result = simulate_on(&mut built.model, &integ, replay, &mut obs);
    if let Some(feed) = publish {
        match &result {
            Ok(_) => feed.finish(),
            Err(_) => feed.abandon(),
        }
    }
    match result {
        Ok(st) => {
            newton_starts = st.starts;
            summary.steps = st.steps;
            summary.rejected_steps = st.rejected;
            summary.newton_iterations = st.newton_iterations;
            summary.newton_failures = st.newton_failures;
            summary.jacobians = st.jacobians;
            summary.jacobian_refreshes = st.refreshes;
            summary.dt_min = st.dt_min.is_finite().then_some(st.dt_min);
            summary.dt_max = (st.dt_max > 0.0).then_some(st.dt_max);
            summary.max_constraint_violation =
                Some((st.max_violation.0 / model_len.max(1e-300)).max(st.max_violation.1));
        }
        Err(e) => {
            failure = Some(e.to_string());
            summary.steps = rec.steps.len();
            summary.newton_iterations = rec.steps.iter().map(|s| s.newton_iterations).sum();
        }
    }
    progress.finish();
    summary.energy = Some(rec.energy.clone());
    (failure, newton_starts)
}

/// What a pass records of every accepted state: sensor rows (all for the statistics, those at the output
/// times for the series), the recovery states, the Gauss-point strains, the energies and the steps.
struct Recorder<'a> {
    /// Where the strains of every accepted state are published too (`PassHooks::replay`).
    publish: Option<&'a StepFeed>,
    sensors: SensorSet,
    probe: RecoveryProbe,
    beam_ids: Vec<BeamId>,
    row: Vec<f64>,
    series: TimeSeries,
    stats: StatsAccumulator,
    strains: StrainHistory,
    steps: Vec<StepRecord>,
    energy: EnergySummary,
    /// `E − W` after the previous step.
    last_balance: Option<f64>,
    t_end: f64,
    /// Output interval of the series (0: every step) and the index `k` of the next output time `k·interval`.
    interval: f64,
    next_out: u64,
    /// With an output interval: the previous accepted state's time, point-sensor node states and row.
    prev: Option<(f64, NodeStates, Vec<f64>)>,
    /// Scratch row of the interpolated samples.
    between: Vec<f64>,
}

impl<'a> Recorder<'a> {
    fn new(scene: &ValidScene, built: &Built) -> Result<Self, RunError> {
        let sensors = SensorSet::new(scene, built)?;
        let probe = RecoveryProbe::new(scene, built)?;
        let beam_ids: Vec<BeamId> = built.beams.iter().map(|b| b.id).collect();
        let strains = StrainHistory {
            t: Vec::new(),
            bodies: scene
                .bodies
                .iter()
                .zip(&beam_ids)
                .map(|(b, &id)| BodyStrains {
                    name: b.name.clone(),
                    stations: built.model.beam_sections(id).iter().map(|s| s.s).collect(),
                    e: Vec::new(),
                })
                .collect(),
        };
        Ok(Recorder {
            publish: None,
            series: TimeSeries::new(sensors.columns.clone()),
            stats: StatsAccumulator::new(sensors.columns.clone()),
            sensors,
            probe,
            beam_ids,
            row: Vec::new(),
            strains,
            steps: Vec::new(),
            energy: EnergySummary::default(),
            last_balance: None,
            t_end: 0.0,
            interval: 0.0,
            next_out: 0,
            prev: None,
            between: Vec::new(),
        })
    }

    /// A static state at load factor `lambda`: one row of the series and the statistics.
    fn sample_static(&mut self, built: &Built, lambda: f64) -> Result<(), RunError> {
        let e = built.model.energies();
        self.sensors
            .sample(&built.model, &e, &mut self.row)
            .map_err(RunError::Sample)?;
        self.series.push(lambda, self.row.clone());
        self.stats.push(lambda, &self.row);
        Ok(())
    }

    fn start_dynamic(&mut self, t_end: f64, interval: f64) {
        self.t_end = t_end;
        self.interval = interval;
        self.next_out = 0;
        self.prev = None;
    }

    /// An accepted dynamic state (step 0 is the initial state).
    fn observe(&mut self, v: &StepView) -> Result<(), String> {
        self.sensors.sample(v.model, &v.energies, &mut self.row)?;
        self.stats.push(v.t, &self.row);
        self.probe.observe(v.t, v.model)?;
        self.record_strains(v);
        self.record_output_row(v);
        self.record_energy_and_step(v);
        Ok(())
    }

    fn record_strains(&mut self, v: &StepView) {
        if self.strains.t.last().is_none_or(|&l| v.t > l) {
            self.strains.t.push(v.t);
            for (b, &id) in self.strains.bodies.iter_mut().zip(&self.beam_ids) {
                b.e.push(
                    v.model
                        .beam_sections(id)
                        .iter()
                        .map(|s| std::array::from_fn(|c| s.strain[c]))
                        .collect(),
                );
            }
            if let Some(feed) = self.publish {
                feed.publish_row(StrainRow {
                    t: v.t,
                    strains: self
                        .strains
                        .bodies
                        .iter()
                        .map(|b| b.e.last().cloned().unwrap_or_default())
                        .collect(),
                });
            }
        }
    }

    /// The rows of the series: the first and last states, and those at the output times (module docs).
    fn record_output_row(&mut self, v: &StepView) {
        let (t_end, interval) = (self.t_end, self.interval);
        let last = v.t >= t_end - 1e-12 * t_end.max(1.0);
        if v.step == 0 || interval == 0.0 {
            self.series.push(v.t, self.row.clone());
        } else {
            let tol = 1e-9 * interval;
            let mut at_step = false;
            loop {
                let tk = self.next_out as f64 * interval;
                if tk > v.t + tol {
                    break;
                }
                if tk >= v.t - tol {
                    self.series.push(v.t, self.row.clone());
                    at_step = true;
                } else if let Some((t0, a, row0)) = &self.prev {
                    let b = self.sensors.node_states(v.model);
                    self.sensors.sample_between(
                        (*t0, a, row0),
                        (v.t, &b, &self.row),
                        tk,
                        &mut self.between,
                    );
                    self.series.push(tk, self.between.clone());
                }
                self.next_out += 1;
            }
            if last && !at_step {
                self.series.push(v.t, self.row.clone());
            }
        }
        if interval > 0.0 {
            if v.step == 0 {
                self.next_out = 1;
            }
            self.prev = Some((v.t, self.sensors.node_states(v.model), self.row.clone()));
        }
    }

    /// The energy summary (extremes, largest one-step gain of `E − W`) and the step record.
    fn record_energy_and_step(&mut self, v: &StepView) {
        let energy = &mut self.energy;
        let e = v.energies.total();
        let work = v.energies.driver_work + v.energies.external_work + v.energies.damper_work;
        let bal = e - work;
        if v.step == 0 {
            energy.initial = e;
            energy.min = e;
            energy.max = e;
        }
        energy.min = energy.min.min(e);
        energy.max = energy.max.max(e);
        energy.last = e;
        energy.driver_work = v.energies.driver_work;
        energy.external_work = v.energies.external_work;
        if let Some(prev) = self.last_balance {
            energy.max_step_gain = energy.max_step_gain.max(bal - prev);
        }
        self.last_balance = Some(bal);
        if v.step > 0 {
            self.steps.push(StepRecord {
                t: v.t,
                dt: v.dt,
                newton_iterations: v.newton_iterations,
                rejected: v.rejected,
                energy_total: e,
                work,
            });
        }
    }
}
