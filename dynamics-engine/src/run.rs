//! Run a validated scene: build the model, integrate (or solve statics), sample the sensors after
//! every accepted step, and write the outputs of architecture.md §4:
//! `timeseries.csv` (`t`, then the sensor columns; for statics `t` is the load factor 0 → 1),
//! `steps.csv` (per accepted step: `t, dt, newton_iterations, rejected, energy_total, work`),
//! `summary.json` and `figures/*.png`; the seed's named figures `figures/seed/*.png|csv`
//! (`output::seed_figures`), the surfaces over time and span `surfaces/*.png|csv` (`output::surfaces`) and
//! the 3-D recovery requests `recovery/*.csv|png` (`output::recovery`).
use crate::build::{build, Built};
use crate::cli::CliError;
use crate::model::{solve_static, Integrator, StaticOptions};
use crate::output::figures::{self, Figure, Series};
use crate::output::surfaces::{BodyStrains, StrainHistory};
use crate::output::{EnergySummary, Skipped, StatsAccumulator, Summary, TimeSeries};
use crate::progress::Progress;
use crate::scene::{CouplingMode, Scene, Scheme, SensorKind};
use crate::sensors::SensorSet;
use crate::step_control::{NewtonStarts, StepView};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// Options of a run that are not part of the scene.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Section service URL (unused by inline sections; recorded under `skipped`).
    pub service: Option<String>,
    /// Local section cache of the embedded source (no `--service`); default `.vamflex-cache`.
    pub cache_dir: Option<std::path::PathBuf>,
    /// Draw `figures/*.png`.
    pub figures: bool,
    /// Show a progress bar (only if stderr is a terminal).
    pub progress: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            service: None,
            cache_dir: None,
            figures: true,
            progress: false,
        }
    }
}

/// One accepted step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    pub t: f64,
    pub dt: f64,
    pub newton_iterations: usize,
    pub rejected: usize,
    /// Total mechanical energy (J).
    pub energy_total: f64,
    /// Driver work + external work since t = 0 (J).
    pub work: f64,
}

/// Everything a run produced. `failure` is set when the integration stopped early (the data
/// up to that point are kept).
#[derive(Debug, Clone)]
pub struct RunOutput {
    pub summary: Summary,
    pub series: TimeSeries,
    pub steps: Vec<StepRecord>,
    pub failure: Option<String>,
    /// Gauss-point strains of every beam at every accepted time (dynamic runs).
    pub strains: StrainHistory,
    /// The linear first pass of an `outer` coupling that ran more passes (linear-vs-nonlinear comparison).
    pub linear_pass: Option<Box<RunOutput>>,
    /// 1-D states sampled for the recovery requests.
    pub recovery_states: Vec<crate::recovery::RecoveryState>,
    /// Recovered 3-D fields (coupling, with a section source).
    pub recoveries: Vec<crate::recovery::RecoveryResult>,
    /// Coupled runs: the strain history of every pass and the sections' laws (`crate::coupling`).
    pub coupling: Option<crate::coupling::CouplingData>,
    /// Converged Newton unknowns per accepted step, when [`PassGrid::record`] asked for them.
    pub newton_starts: Option<Arc<NewtonStarts>>,
}

fn scheme_name(s: Scheme) -> &'static str {
    match s {
        Scheme::Eds => "eds",
        Scheme::Eps => "eps",
        Scheme::Static => "static",
    }
}

/// Work the run does not do, and why (architecture.md §5).
fn skipped(scene: &Scene, opts: &RunOptions) -> Vec<Skipped> {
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

/// What a coupling pass changes in a run (`crate::coupling`): the per-body laws, a final touch of the
/// built model (per-Gauss-point laws, law clock) and an observer of every accepted step.
#[derive(Default)]
pub struct PassHooks<'a> {
    pub laws: Option<Vec<crate::build::BodyLaw>>,
    #[allow(clippy::type_complexity)]
    pub configure: Option<Box<dyn FnOnce(&mut Built) -> Result<(), String> + 'a>>,
    #[allow(clippy::type_complexity)]
    pub on_step: Option<Box<dyn FnMut(&StepView) + 'a>>,
    /// The time grid and Newton starts of the run; dynamic runs only.
    pub grid: PassGrid,
}

/// The time grid of a run and where its Newton iterations start (the owned form of
/// `step_control::Replay`).
#[derive(Debug, Clone, Default)]
pub struct PassGrid {
    /// Step end times to replay instead of choosing steps (`step_control::simulate_on`).
    pub schedule: Option<Vec<f64>>,
    /// Newton starts from an earlier run on the same grid (`step_control::NewtonStarts`).
    pub starts: Option<Arc<NewtonStarts>>,
    /// Keep this run's converged unknowns in [`RunOutput::newton_starts`].
    pub record: bool,
}

/// Build and run a validated scene. Bad input (the core rejecting the model) is `BadInput`;
/// a failure during integration is reported in `RunOutput::failure`.
pub fn run_scene(scene: &Scene, opts: &RunOptions) -> Result<RunOutput, CliError> {
    run_scene_with(scene, opts, PassHooks::default())
}

/// [`run_scene`] with the laws and observers of a coupling pass.
pub fn run_scene_with(
    scene: &Scene,
    opts: &RunOptions,
    hooks: PassHooks,
) -> Result<RunOutput, CliError> {
    let start = Instant::now();
    let PassHooks {
        laws,
        configure,
        mut on_step,
        grid,
    } = hooks;
    let mut newton_starts = None;
    let mut built: Built = match laws {
        Some(l) => crate::build::build_with(scene, &l)?,
        None => build(scene)?,
    };
    if let Some(c) = configure {
        c(&mut built).map_err(CliError::Failed)?;
    }
    let sensors = SensorSet::new(scene, &built)?;
    let mut probe = crate::recovery::RecoveryProbe::new(scene, &built)?;
    let beam_ids: Vec<crate::model::BeamId> = built.beams.iter().map(|b| b.id).collect();
    let mut strains = StrainHistory {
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
    let mut series = TimeSeries::new(sensors.columns.clone());
    let mut stats = StatsAccumulator::new(sensors.columns.clone());
    let mut summary = Summary {
        scene: scene.name.clone(),
        scheme: scheme_name(scene.integrator.scheme).into(),
        passes: 1,
        skipped: skipped(scene, opts),
        ..Default::default()
    };
    let mut row = Vec::new();
    let mut steps = Vec::new();
    let mut failure = None;
    let spec = &scene.integrator;
    let model_len = scene.bodies.iter().map(|b| b.length()).fold(0.0, f64::max);

    if spec.scheme == Scheme::Static {
        let e0 = built.model.energies();
        sensors
            .sample(&built.model, &e0, &mut row)
            .map_err(CliError::Failed)?;
        series.push(0.0, row.clone());
        stats.push(0.0, &row);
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
                let e = built.model.energies();
                sensors
                    .sample(&built.model, &e, &mut row)
                    .map_err(CliError::Failed)?;
                series.push(1.0, row.clone());
                stats.push(1.0, &row);
            }
            Err(e) => failure = Some(e.to_string()),
        }
        let (p, a) = built.model.constraint_violation();
        summary.max_constraint_violation = Some((p / model_len.max(1e-300)).max(a));
    } else {
        let t_end = spec.t_end.unwrap_or(0.0);
        let dt0 = spec.dt.unwrap_or(t_end * 1e-5);
        let mut integ = Integrator::new(
            match spec.scheme {
                Scheme::Eps => crate::model::Scheme::Eps,
                _ => crate::model::Scheme::Eds,
            },
            t_end,
            dt0,
        );
        if let Some(tol) = spec.tolerance {
            integ = integ.with_tolerance(tol);
        }
        if let Some(nt) = spec.newton_tolerance {
            integ.newton_tol = nt;
        }
        let progress = if opts.progress {
            Progress::new(t_end, scene.name.as_deref().unwrap_or("run"))
        } else {
            Progress::hidden()
        };
        let interval = spec.output_interval.unwrap_or(0.0);
        let mut next_out = 0.0;
        let mut energy = EnergySummary::default();
        let mut last_balance: Option<f64> = None;
        let mut obs = |v: &StepView| -> Result<(), String> {
            if let Some(h) = on_step.as_mut() {
                h(v);
            }
            sensors.sample(v.model, &v.energies, &mut row)?;
            stats.push(v.t, &row);
            probe.observe(v.t, v.model)?;
            if strains.t.last().is_none_or(|&l| v.t > l) {
                strains.t.push(v.t);
                for (b, &id) in strains.bodies.iter_mut().zip(&beam_ids) {
                    b.e.push(
                        v.model
                            .beam_sections(id)
                            .iter()
                            .map(|s| std::array::from_fn(|c| s.strain[c]))
                            .collect(),
                    );
                }
            }
            let last = v.t >= t_end - 1e-12 * t_end.max(1.0);
            if v.step == 0 || last || interval == 0.0 || v.t >= next_out - 1e-9 * interval {
                series.push(v.t, row.clone());
                while next_out <= v.t + 1e-9 * interval.max(1e-300) && interval > 0.0 {
                    next_out += interval;
                }
            }
            let e = v.energies.total();
            let work = v.energies.driver_work + v.energies.external_work;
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
            if let Some(prev) = last_balance {
                energy.max_step_gain = energy.max_step_gain.max(bal - prev);
            }
            last_balance = Some(bal);
            if v.step > 0 {
                steps.push(crate::run::StepRecord {
                    t: v.t,
                    dt: v.dt,
                    newton_iterations: v.newton_iterations,
                    rejected: v.rejected,
                    energy_total: e,
                    work,
                });
            }
            progress.update(v.t, || format!("t = {:.4e} s, dt = {:.2e} s", v.t, v.dt));
            Ok(())
        };
        match crate::step_control::simulate_on(
            &mut built.model,
            &integ,
            crate::step_control::Replay {
                schedule: grid.schedule.as_deref(),
                starts: grid.starts.as_deref(),
                record: grid.record,
            },
            &mut obs,
        ) {
            Ok(st) => {
                newton_starts = st.starts.map(Arc::new);
                summary.steps = st.steps;
                summary.rejected_steps = st.rejected;
                summary.newton_iterations = st.newton_iterations;
                summary.newton_failures = st.newton_failures;
                summary.jacobians = st.jacobians;
                summary.dt_min = st.dt_min.is_finite().then_some(st.dt_min);
                summary.dt_max = (st.dt_max > 0.0).then_some(st.dt_max);
                summary.max_constraint_violation =
                    Some((st.max_violation.0 / model_len.max(1e-300)).max(st.max_violation.1));
            }
            Err(e) => {
                failure = Some(e.to_string());
                summary.steps = steps.len();
                summary.newton_iterations = steps.iter().map(|s| s.newton_iterations).sum();
            }
        }
        progress.finish();
        summary.energy = Some(energy);
    }
    summary.sensors = stats.finish();
    summary.wall_time_s = start.elapsed().as_secs_f64();
    Ok(RunOutput {
        summary,
        series,
        steps,
        failure,
        strains,
        linear_pass: None,
        recovery_states: probe.states,
        recoveries: Vec::new(),
        coupling: None,
        newton_starts,
    })
}

/// Run a scene and write its outputs into `dir` (created if needed). The outputs are written
/// even when the integration fails part-way; the failure is then returned as `Failed`.
pub fn run_to_dir(scene: &Scene, dir: &Path, opts: &RunOptions) -> Result<Summary, CliError> {
    let out = if crate::coupling::needs_coupling(scene) {
        crate::coupling::run_coupled(scene, opts)?
    } else {
        run_scene(scene, opts)?
    };
    let io = |e: std::io::Error| CliError::Failed(format!("writing {}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(io)?;
    out.series
        .write_csv(&dir.join("timeseries.csv"))
        .map_err(io)?;
    write_steps(&dir.join("steps.csv"), &out.steps).map_err(io)?;
    let mut summary = out.summary.clone();
    // PNG encoding is a tenth of a short job (0.2-0.3 s of the headline's 3 s): the sensor figures are
    // drawn on a second thread while this one writes the seed figures, surfaces and recovery outputs.
    let (extra, figs) = std::thread::scope(|sc| {
        let figs = opts
            .figures
            .then(|| sc.spawn(|| write_figures(&dir.join("figures"), scene, &out)));
        let extra = write_extra_outputs(dir, scene, &out, opts.figures, &mut summary);
        let figs = figs.map(|h| {
            h.join()
                .unwrap_or_else(|_| Err("drawing the figures panicked".into()))
        });
        (extra, figs)
    });
    extra.map_err(CliError::Failed)?;
    if let Some(figs) = figs {
        figs.map_err(CliError::Failed)?;
    } else {
        summary.skipped.push(Skipped {
            what: "figures".into(),
            why: "--no-figures".into(),
        });
    }
    summary.write(&dir.join("summary.json")).map_err(io)?;
    match out.failure {
        Some(f) => Err(CliError::Failed(format!(
            "run stopped at t = {}: {f} (partial outputs in {})",
            out.series.t.last().copied().unwrap_or(0.0),
            dir.display()
        ))),
        None => Ok(summary),
    }
}

/// The seed's named figures and their CSVs (`figures/seed/`), the surfaces over time and span
/// (`surfaces/`, with the linear first pass of an `outer` coupling) and the 3-D recovery outputs (`recovery/`),
/// with their key numbers in `summary`. Without figures, the CSVs are still written.
fn write_extra_outputs(
    dir: &Path,
    scene: &Scene,
    out: &RunOutput,
    figures: bool,
    summary: &mut Summary,
) -> Result<(), String> {
    use crate::output::{recovery as rec_out, seed_figures, surfaces};
    let name = scene.name.as_deref().unwrap_or("scene");
    let linear = out.linear_pass.as_deref();
    if figures {
        seed_figures::write(
            &dir.join("figures").join("seed"),
            name,
            &out.series,
            linear.map(|l| &l.series),
        )?;
    }
    if !out.strains.t.is_empty() {
        let mut report = serde_json::Map::new();
        let bars: Vec<(surfaces::BarSurfaces, bool)> = (0..out.strains.bodies.len())
            .map(|b| {
                let law: Option<std::sync::Arc<dyn vamflex_law::ConstitutiveLaw>> = out
                    .coupling
                    .as_ref()
                    .and_then(|c| c.laws.get(b).cloned().flatten())
                    .map(|l| l as std::sync::Arc<dyn vamflex_law::ConstitutiveLaw>);
                let s = surfaces::bar_surfaces(
                    &out.strains,
                    b,
                    law.as_ref(),
                    linear.map(|l| &l.strains),
                );
                (s, law.is_some())
            })
            .collect();
        // one thread per bar: the heat maps are most of the PNG work
        let surf_dir = dir.join("surfaces");
        std::thread::scope(|sc| {
            let jobs: Vec<_> = bars
                .iter()
                .map(|(s, _)| {
                    let surf_dir = &surf_dir;
                    sc.spawn(move || {
                        if figures {
                            surfaces::write(surf_dir, s, name).map(|_| ())
                        } else {
                            surfaces::write_csv(surf_dir, s).map(|_| ())
                        }
                    })
                })
                .collect();
            jobs.into_iter().try_for_each(|h| {
                h.join()
                    .unwrap_or_else(|_| Err("drawing the surfaces panicked".into()))
            })
        })?;
        for (s, has_law) in &bars {
            let peaks: serde_json::Map<String, serde_json::Value> = s
                .fields
                .iter()
                .map(|f| (f.name.clone(), serde_json::json!(surfaces::peak_abs(f))))
                .collect();
            report.insert(s.bar.clone(), serde_json::json!({ "peak_abs": peaks, "times": s.times.len(), "stations": s.stations.len() }));
            if !has_law {
                summary.skipped.push(Skipped {
                    what: format!("S_NL surfaces of body '{}'", s.bar),
                    why: "no closed-form nonlinear law for this section (inline 6x6 or a source without trapeze data)".into(),
                });
            }
        }
        summary.surfaces = Some(serde_json::Value::Object(report));
    }
    if !out.recoveries.is_empty() {
        let plots: Vec<String> = scene
            .recovery
            .iter()
            .map(|r| r.plot.clone().unwrap_or_else(|| "sigma11".into()))
            .collect();
        rec_out::write(&dir.join("recovery"), &out.recoveries, &plots, figures)?;
        let list: Vec<serde_json::Value> = out
            .recoveries
            .iter()
            .map(|r| {
                let res = r.output.resultants();
                let f = r.state.forces;
                let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let diff = (0..6).fold(0.0f64, |m, c| m.max((res[c] - f[c]).abs()));
                serde_json::json!({
                    "request": r.request, "body": r.body, "station": r.station, "t": r.state.time,
                    "section_id": r.section_id, "strains": r.state.strains, "engine_forces": f,
                    "stress_resultants": res,
                    "max_rel_diff": if scale > 0.0 { diff / scale } else { diff },
                })
            })
            .collect();
        summary.recovery = Some(serde_json::Value::Array(list));
    }
    Ok(())
}

fn write_steps(path: &Path, steps: &[StepRecord]) -> Result<(), std::io::Error> {
    let mut w = ::csv::Writer::from_path(path).map_err(std::io::Error::other)?;
    w.write_record([
        "t",
        "dt",
        "newton_iterations",
        "rejected",
        "energy_total",
        "work",
    ])
    .map_err(std::io::Error::other)?;
    for s in steps {
        w.write_record([
            s.t.to_string(),
            s.dt.to_string(),
            s.newton_iterations.to_string(),
            s.rejected.to_string(),
            s.energy_total.to_string(),
            s.work.to_string(),
        ])
        .map_err(std::io::Error::other)?;
    }
    w.flush()
}

/// Figure groups: single-column sensors of one kind share a figure (e.g. `phi_A`, `phi_D`);
/// multi-column sensors get one figure per unit (forces and moments apart, strains and curvatures
/// apart); plus the step size and energies of a dynamic run.
pub fn figure_groups(scene: &Scene) -> Vec<(String, String, String, Vec<String>)> {
    let mut groups: Vec<(String, String, String, Vec<String>)> = Vec::new();
    let unit = |k: SensorKind, comp: &str| -> &'static str {
        match k {
            SensorKind::PointDisplacement => "displacement [m]",
            SensorKind::PointRotation => "rotation [rad]",
            SensorKind::JointRotation => "relative rotation [rad]",
            SensorKind::SectionalForces if comp.starts_with('F') => "force [N]",
            SensorKind::SectionalForces => "moment [N m]",
            SensorKind::Strains if comp.starts_with('k') => "curvature [1/m]",
            SensorKind::Strains => "strain [-]",
            SensorKind::Energy => "energy [J]",
        }
    };
    let kind_file = |k: SensorKind| match k {
        SensorKind::PointDisplacement => "point_displacements",
        SensorKind::PointRotation => "point_rotations",
        SensorKind::JointRotation => "joint_rotations",
        SensorKind::SectionalForces => "sectional_forces",
        SensorKind::Strains => "strains",
        SensorKind::Energy => "energy",
    };
    for s in &scene.sensors {
        let cols = s.columns();
        let comps: Vec<&str> = s
            .selected()
            .iter()
            .map(|&i| s.kind.components()[i])
            .collect();
        if cols.len() == 1 {
            let file = kind_file(s.kind).to_string();
            match groups.iter_mut().find(|g| g.0 == file) {
                Some(g) => g.3.push(cols[0].clone()),
                None => groups.push((
                    file,
                    kind_file(s.kind).replace('_', " "),
                    unit(s.kind, comps[0]).into(),
                    vec![cols[0].clone()],
                )),
            }
        } else {
            for (c, comp) in cols.iter().zip(&comps) {
                let u = unit(s.kind, comp);
                let suffix = u.split(' ').next().unwrap_or("value");
                let file = format!("{}_{}", s.name, suffix);
                match groups.iter_mut().find(|g| g.0 == file) {
                    Some(g) => g.3.push(c.clone()),
                    None => groups.push((
                        file,
                        format!("{} ({})", s.name, suffix),
                        u.into(),
                        vec![c.clone()],
                    )),
                }
            }
        }
    }
    groups
}

fn write_figures(dir: &Path, scene: &Scene, out: &RunOutput) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let x_label = if scene.integrator.scheme == Scheme::Static {
        "load factor [-]"
    } else {
        "t [s]"
    };
    let cols: Vec<Vec<f64>> = (0..out.series.columns.len())
        .map(|k| out.series.values.iter().map(|r| r[k]).collect())
        .collect();
    for (file, title, ylabel, names) in figure_groups(scene) {
        let series: Vec<Series> = names
            .iter()
            .filter_map(|n| {
                out.series.column_index(n).map(|k| Series {
                    label: n.clone(),
                    t: &out.series.t,
                    y: &cols[k],
                })
            })
            .collect();
        figures::draw(
            &dir.join(format!("{file}.png")),
            &Figure {
                title: format!("{} — {title}", scene.name.as_deref().unwrap_or("scene")),
                x_label: x_label.into(),
                y_label: ylabel,
                series,
            },
            1000,
            600,
        )?;
    }
    if !out.steps.is_empty() {
        let t: Vec<f64> = out.steps.iter().map(|s| s.t).collect();
        let ldt: Vec<f64> = out.steps.iter().map(|s| s.dt.log10()).collect();
        figures::draw(
            &dir.join("step_size.png"),
            &Figure {
                title: format!(
                    "{} — accepted step size",
                    scene.name.as_deref().unwrap_or("scene")
                ),
                x_label: "t [s]".into(),
                y_label: "log10(dt / 1 s)".into(),
                series: vec![Series {
                    label: "log10 dt".into(),
                    t: &t,
                    y: &ldt,
                }],
            },
            1000,
            600,
        )?;
        let bal: Vec<f64> = out.steps.iter().map(|s| s.energy_total - s.work).collect();
        figures::draw(
            &dir.join("energy_balance.png"),
            &Figure {
                title: format!(
                    "{} — energy balance E − W (driver + external work)",
                    scene.name.as_deref().unwrap_or("scene")
                ),
                x_label: "t [s]".into(),
                y_label: "E − W [J]".into(),
                series: vec![Series {
                    label: "E - W".into(),
                    t: &t,
                    y: &bal,
                }],
            },
            1000,
            600,
        )?;
    }
    Ok(())
}
