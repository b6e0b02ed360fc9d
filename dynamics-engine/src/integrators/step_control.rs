//! Time integration driver: fixed steps or automatic step-size control from a local error estimate
//! with accept/reject (docs/theory/step-control.md §8.2).
//!
//! Error estimate (docs/theory/step-control.md §8.1, "cheap version", no extra solve): per node
//! `e = Δt²/12 (ā_n − ā_{n−1}) · Δt_n/((Δt_n + Δt_{n−1})/2)` with the mean accelerations
//! `ā_n = (v_{n+1} − v_n)/Δt_n`, applied to the position and to the three directors `d_c = Q e_c`
//! (ḋ_c = ω × d_c); the rotation error is `½ Σ_c d_c × e_{d_c}`. For the EDS this is the conservative
//! Zienkiewicz–Xie bound (the schemes note it over-estimates by 1.3–3.7x). The norm
//! `η = sqrt(mean_k[|e_x|²/(atol_x + rtol|Δx_k|)² + |e_rot|²/(atol_r + rtol|r_k|)²]/2)` uses
//! `rtol = atol_r = tolerance`, `atol_x = tolerance · L` (L: model length scale); multipliers are
//! excluded. Accept if η ≤ 1, else redo with Δt·max(0.2, 0.9 η^{−1/3}) (docs/theory/step-control.md §8.2). After an
//! accepted step the new Δt = Δt·clamp(0.9 η_n^{−0.23} (η_{n−1}/η_n)^{0.13}, 0.2, 1.25), and a
//! factor within [0.8, 1.2] keeps Δt (deviations from §8.2's I controller with growth limit 2 that
//! halve the rejected attempts and factorizations on the four-bar; see the constants and
//! docs/notes/solver-performance.md). No increase right after a rejection; Δt/2 after a Newton failure.
//! Newton starts from the scheme's predictor plus the last accepted step's predictor error scaled to
//! the new step (`correct_predictor`); a replayed step starts from the recorded solution plus this run's
//! difference from the recorded run, extrapolated from its last two steps (`correct_replayed_start`).
//! The very first step has no ā_{n−1} and is accepted with the given
//! initial Δt (choose it small).
use std::borrow::Cow;

use super::feed::{FeedEnd, StepFeed};
use super::increment::{commit, end_states, initial_guess};
use super::replay::{CarriedFactor, NewtonStarts};
use crate::math::{M3, V3, V6};
use crate::model::{DynError, Energies, Model};
use crate::state::{Ctx, Scheme};
use crate::system::{
    length_scale, make_ctx, solve, JacobianRefreshes, NewtonOpts, System,
    REPLAY_KEPT_FACTORIZATIONS, REPLAY_STALE_DT, STALE_DT,
};

/// How [`simulate_on`] chooses its steps and Newton starts.
#[derive(Debug, Clone, Default)]
pub struct Replay<'a> {
    /// Step end times to step to exactly (ascending), instead of the integrator's own step choice.
    pub schedule: Option<&'a [f64]>,
    /// Converged unknowns of an earlier run on the same grid, used as Newton starts where a step
    /// matches one of them (same start time and Δt). Given owned, the run frees the recorded
    /// factorizations it has passed (`NewtonStarts::release_passed`): the same steps, Newton starts
    /// and carried factorizations as borrowed, in less memory.
    pub starts: Option<Cow<'a, NewtonStarts>>,
    /// Record this run's converged unknowns into [`SimStats::starts`](SimStats::starts).
    pub record: bool,
    /// Follow a recorded run while it is still running (coupling passes in a pipeline): its grid
    /// (when `schedule` is `None`) and its Newton starts are read from this feed as it publishes them,
    /// each step once the followed run has committed it. `starts` is then ignored.
    pub follow: Option<&'a StepFeed>,
    /// Publish this run's grid and Newton starts into this feed as it goes (with `record`), for a
    /// run that follows it.
    pub publish: Option<&'a StepFeed>,
}

/// Integrator settings.
#[derive(Debug, Clone, Copy)]
pub struct Integrator {
    pub scheme: Scheme,
    /// End time (s); the run starts at the model's current time.
    pub t_end: f64,
    /// Initial (or fixed) time step (s).
    pub dt0: f64,
    /// Step-control target; None = fixed steps of `dt0`.
    pub tolerance: Option<f64>,
    /// Newton tolerance on the estimated error of the iterate (translations relative to the model
    /// size, rotations in rad). [`NEWTON_TOL_DEFAULT`] (1e-10) with fixed steps and with EPS;
    /// [`Self::with_tolerance`] ties it to the step-control target for EDS ([`newton_tol_for`]: a
    /// hundredth of it, not below 1e-10), so assign it after that call to override. The energy
    /// statements of the schemes hold to this tolerance (`system::newton`): runs that check energy to
    /// round-off set it. Too small a value (below round-off of the increments) makes Newton fail; a
    /// failed step is retried at Δt/2 (fixed steps: as sub-steps that end on the same grid point),
    /// counted in `SimStats::newton_failures` and listed in `SimStats::failures`.
    pub newton_tol: f64,
    pub max_newton: usize,
    /// Smallest step before the run stops with `StepCollapse`.
    pub dt_min: f64,
    /// Largest step under step control.
    pub dt_max: f64,
    /// Threads of the system's Jacobian evaluation (1 or 2; `None`: the process default,
    /// `crate::set_evaluation_threads`). The results do not depend on it.
    pub evaluation_threads: Option<usize>,
}

impl Integrator {
    /// Fixed-step EPS.
    pub fn eps(t_end: f64, dt: f64) -> Self {
        Self::new(Scheme::Eps, t_end, dt)
    }
    /// Fixed-step EDS.
    pub fn eds(t_end: f64, dt: f64) -> Self {
        Self::new(Scheme::Eds, t_end, dt)
    }
    pub fn new(scheme: Scheme, t_end: f64, dt0: f64) -> Self {
        Integrator {
            scheme,
            t_end,
            dt0,
            tolerance: None,
            newton_tol: NEWTON_TOL_DEFAULT,
            // chord iterations are cheap next to a refresh (system/newton.rs), so allow slow contraction
            max_newton: 20,
            dt_min: 1e-12,
            dt_max: f64::INFINITY,
            evaluation_threads: None,
        }
    }
    /// Enables step control with the given target; for EDS it also sets `newton_tol` to
    /// [`newton_tol_for`] it. EPS keeps [`NEWTON_TOL_DEFAULT`]: it has no numerical dissipation, and a
    /// Newton error ε of the increments is a velocity error of about 2ε/Δt in the alternating (Nyquist)
    /// mode, which EPS carries undamped from step to step and EDS removes (docs/theory/time-integration.md
    /// §6; measured in docs/notes/engine-speed.md, "The Newton tolerance under step control").
    pub fn with_tolerance(mut self, tol: f64) -> Self {
        self.tolerance = Some(tol);
        if self.scheme == Scheme::Eds {
            self.newton_tol = newton_tol_for(tol);
        }
        self
    }
    fn validate(&self, t0: f64) -> Result<(), DynError> {
        let bad = |f: &str, w: &str| Err(DynError::input(format!("integrator.{f}"), w));
        if self.scheme == Scheme::Static {
            return bad(
                "scheme",
                "a time scheme (eds or eps); statics is `solve_static`",
            );
        }
        if !self.t_end.is_finite() || self.t_end < t0 {
            return bad("t_end", "must be finite and not before the current time");
        }
        if !(self.dt0.is_finite() && self.dt0 > 0.0) {
            return bad("dt", "must be positive");
        }
        if let Some(t) = self.tolerance {
            if !(t.is_finite() && t > 0.0) {
                return bad("tolerance", "must be positive");
            }
        }
        if !(self.newton_tol.is_finite() && self.newton_tol > 0.0) {
            return bad("newton_tol", "must be positive");
        }
        if self.max_newton == 0 {
            return bad("max_newton", "must be at least 1");
        }
        Ok(())
    }
}

/// What the observer sees after every accepted step (and once at the start with `step == 0`).
pub struct StepView<'a> {
    pub t: f64,
    /// Step just taken (0 at the start).
    pub dt: f64,
    pub step: usize,
    /// Newton iterations of this step.
    pub newton_iterations: usize,
    /// Rejected attempts before this step was accepted.
    pub rejected: usize,
    /// The model at time t (positions, triads, velocities, sections, joints: see `Model` accessors).
    pub model: &'a Model,
    pub energies: Energies,
}

/// Statistics of a run.
#[derive(Debug, Clone, Default)]
pub struct SimStats {
    pub steps: usize,
    pub rejected: usize,
    pub newton_iterations: usize,
    pub newton_failures: usize,
    pub dt_min: f64,
    pub dt_max: f64,
    /// Largest constraint violation at the end of any step: (position, m; orientation rows).
    pub max_violation: (f64, f64),
    /// Jacobian evaluations and numeric LU factorizations (each Jacobian is factored once).
    pub jacobians: usize,
    pub factorizations: usize,
    /// Why the iteration matrix was rebuilt: one count per Jacobian, by reason (sums to `jacobians`).
    pub refreshes: JacobianRefreshes,
    /// Every failed Newton solve, in order (also counted in `newton_failures`). Step control retries
    /// it at Δt/2; fixed steps complete the failed step by sub-steps of half its size (recursively)
    /// that end on the same grid point t0 + k·dt, then continue with dt.
    pub failures: Vec<NewtonFailure>,
    /// This run's converged unknowns per accepted step, when [`Replay::record`] asked for them.
    pub starts: Option<NewtonStarts>,
}

/// One failed Newton solve: start time and size of the attempted step, and the reason.
#[derive(Debug, Clone)]
pub struct NewtonFailure {
    pub t: f64,
    pub dt: f64,
    pub why: String,
}

/// Per-node mean accelerations of an increment: position and the three directors.
fn mean_acc(model: &Model, ends: &[(V3, M3, V6)], dt: f64) -> Vec<[V3; 4]> {
    model
        .nodes
        .iter()
        .zip(ends)
        .map(|(n, (_, qf, nuf))| {
            let vi = n.q * n.nu.fixed_rows::<3>(0);
            let wi = n.q * n.nu.fixed_rows::<3>(3);
            let vf = qf * nuf.fixed_rows::<3>(0);
            let wf = qf * nuf.fixed_rows::<3>(3);
            let mut a = [(vf - vi) / dt, V3::zeros(), V3::zeros(), V3::zeros()];
            for c in 0..3 {
                let di = n.q.column(c).into_owned();
                let df = qf.column(c).into_owned();
                a[c + 1] = (wf.cross(&df) - wi.cross(&di)) / dt;
            }
            a
        })
        .collect()
}

/// Runs the model from its current time to `integ.t_end`, calling `observer` at the start and after
/// every accepted step. The observer may stop the run by returning an error.
pub fn simulate(
    model: &mut Model,
    integ: &Integrator,
    observer: &mut dyn FnMut(&StepView) -> Result<(), String>,
) -> Result<SimStats, DynError> {
    simulate_on(model, integ, Replay::default(), observer)
}

/// [`simulate`] on a given time grid (`replay.schedule`: ascending step end times; the run steps exactly to
/// each of them after the model's current time, then to `t_end`) and/or from given Newton starts
/// (`replay.starts`, [`NewtonStarts`]). With a grid, the step-size control's accept/reject and step choice
/// are off: the grid replaces them (coupling mode `outer` replays pass 1's accepted grid so that
/// successive passes differ only through their laws, `crate::coupling`). A Newton failure still halves the
/// step towards the next grid time (the grid is then refined there; counted in `newton_failures`).
pub fn simulate_on(
    model: &mut Model,
    integ: &Integrator,
    replay: Replay,
    observer: &mut dyn FnMut(&StepView) -> Result<(), String>,
) -> Result<SimStats, DynError> {
    let mut run = Stepper::new(model, integ, replay)?;
    observer(&StepView {
        t: model.t,
        dt: 0.0,
        step: 0,
        newton_iterations: 0,
        rejected: 0,
        model,
        energies: model.energies(),
    })
    .map_err(DynError::Observer)?;
    while model.t < integ.t_end - run.t_eps {
        run.follow_grid(model)?;
        let h = run.step_size(model);
        if h < integ.dt_min {
            return Err(DynError::StepCollapse { t: model.t, dt: h });
        }
        run.follow_through(model.t + h)?;
        let ctx = run.increment(model, h);
        model.clock_point_laws(ctx.law_times());
        let it = match run.solve(model, &ctx) {
            Ok(it) => it,
            Err(why) => {
                run.newton_failed(model, h, why)?;
                continue;
            }
        };
        run.stats.newton_iterations += it;
        let Some(control) = run.control(model, &ctx, h) else {
            continue;
        };
        run.accept(model, &ctx, h);
        observer(&StepView {
            t: model.t,
            dt: h,
            step: run.stats.steps,
            newton_iterations: it,
            rejected: run.rejected_now,
            model,
            energies: model.energies(),
        })
        .map_err(DynError::Observer)?;
        run.next_dt(model, h, control);
    }
    Ok(run.finish())
}

/// The step-size controller's verdict on an accepted step: the proposed factor for the next Δt, this
/// step's mean accelerations and normalized error (when the error was estimated).
struct Control {
    factor: f64,
    acc: Option<Vec<[V3; 4]>>,
    eta: Option<f64>,
}

/// The state of one [`simulate_on`] run between steps.
struct Stepper<'a> {
    integ: &'a Integrator,
    replay: Replay<'a>,
    /// The step end times to step to: `replay.schedule`, or the followed run's accepted times as it
    /// publishes them (`replay.follow` without a schedule); None under the integrator's own choice.
    grid: Option<Cow<'a, [f64]>>,
    /// What has been taken from `replay.follow`: recorded steps and factorizations, rows.
    followed: (usize, usize),
    followed_rows: usize,
    /// Step-control target (None with fixed steps or a replayed grid).
    tolerance: Option<f64>,
    scheme: Scheme,
    sys: System,
    len: f64,
    nopts: NewtonOpts,
    stats: SimStats,
    recorded: Option<NewtonStarts>,
    start_cursor: usize,
    /// Next index into `replay.starts`' carried factorizations.
    carry_cursor: usize,
    /// The Δt and factorization count of the last factorization recorded (`CarriedFactor`).
    carry_key: (u64, usize),
    /// Next index into the replayed grid.
    next_k: usize,
    u: Vec<f64>,
    rhs: Vec<f64>,
    /// The predictor's start of the current attempt (multipliers scaled as in `u`).
    u_pred: Vec<f64>,
    /// The predictor's defect of the last accepted step, `u − u_pred` (multipliers physical), its
    /// step size and the size of the step before it; empty before the first accepted step.
    defect: Vec<f64>,
    defect_h: f64,
    defect_hp: f64,
    /// Size of the last accepted step (0 before the first).
    last_h: f64,
    /// The current attempt started from a replayed solution (`replay.starts`), which was `u_replayed`.
    replayed: bool,
    u_replayed: Vec<f64>,
    /// How far the last two accepted replayed steps converged from their replayed starts, `u − u_replayed`
    /// (multipliers physical; `[0]` the last step): this pass's difference from the recorded one, which
    /// `correct_replayed_start` extrapolates. Empty when those steps were not replayed.
    replay_defect: [Vec<f64>; 2],
    /// The step to try next.
    dt: f64,
    prev_acc: Option<(Vec<[V3; 4]>, f64)>,
    rejected_now: usize,
    eta_prev: Option<f64>,
    no_increase: bool,
    t_eps: f64,
    /// Fixed steps: the start time and the index of the end of the current step of the grid
    /// t0 + k·dt0 (a failed step is completed by sub-steps that land on it).
    t0: f64,
    k_grid: u64,
    /// A grid point reached to within this counts as reached (round-off of t, never a real step).
    grid_eps: f64,
}

impl<'a> Stepper<'a> {
    fn new(model: &Model, integ: &'a Integrator, replay: Replay<'a>) -> Result<Self, DynError> {
        integ.validate(model.t)?;
        let schedule = replay.schedule;
        let grid = match (schedule, replay.follow) {
            (Some(s), _) => Some(Cow::Borrowed(s)),
            (None, Some(_)) => Some(Cow::Owned(Vec::new())),
            (None, None) => None,
        };
        if let Some(s) = schedule {
            if s.iter().any(|t| !t.is_finite()) || s.windows(2).any(|w| w[1] <= w[0]) {
                return Err(DynError::input(
                    "schedule",
                    "step times must be finite and strictly increasing",
                ));
            }
        }
        // step control is replaced by the grid when one is given
        let tolerance = if grid.is_some() {
            None
        } else {
            integ.tolerance
        };
        let scheme = integ.scheme;
        let mut sys = System::new(model, scheme)?;
        if let Some(n) = integ.evaluation_threads {
            sys = sys.with_threads(n);
        }
        // a replayed pass starts every step near its converged state: wider Δt bands and kept
        // factorizations (`system::REPLAY_STALE_DT`)
        let mut replay = replay;
        if replay.follow.is_some() {
            replay.starts = Some(Cow::Owned(NewtonStarts::default()));
        }
        let replaying = replay.starts.is_some();
        let recorded = (replay.record || replay.publish.is_some()).then(NewtonStarts::default);
        if replaying {
            sys.keep_factorizations(REPLAY_KEPT_FACTORIZATIONS);
        }
        let len = length_scale(model);
        Ok(Stepper {
            integ,
            replay,
            grid,
            followed: (0, 0),
            followed_rows: 0,
            tolerance,
            scheme,
            sys,
            len,
            nopts: NewtonOpts {
                tol: integ.newton_tol,
                max_iter: integ.max_newton,
                len_ref: len,
                chord: true,
                stale_dt: if replaying { REPLAY_STALE_DT } else { STALE_DT },
            },
            stats: SimStats {
                dt_min: f64::INFINITY,
                ..Default::default()
            },
            recorded,
            start_cursor: 0,
            carry_cursor: 0,
            carry_key: (0, 0),
            next_k: 0,
            u: Vec::new(),
            rhs: Vec::new(),
            u_pred: Vec::new(),
            defect: Vec::new(),
            defect_h: 0.0,
            defect_hp: 0.0,
            last_h: 0.0,
            replayed: false,
            u_replayed: Vec::new(),
            replay_defect: [Vec::new(), Vec::new()],
            dt: integ.dt0,
            prev_acc: None,
            rejected_now: 0,
            eta_prev: None,
            no_increase: false,
            t_eps: 1e-12 * integ.t_end.abs().max(1.0),
            t0: model.t,
            k_grid: 1,
            grid_eps: 1e-6 * integ.dt0,
        })
    }

    /// The size of the next attempt: to the next grid time (replayed grid), to the next point of the
    /// fixed grid, or the controller's Δt; never past `t_end`.
    fn step_size(&mut self, model: &Model) -> f64 {
        let integ = self.integ;
        let dt = self.dt;
        let mut h = dt.min(integ.dt_max);
        if let Some(s) = self.grid.as_deref() {
            while self.next_k < s.len() && s[self.next_k] <= model.t + self.t_eps {
                self.next_k += 1;
            }
            let target = s.get(self.next_k).copied().unwrap_or(integ.t_end);
            h = if self.rejected_now > 0 {
                dt.min(target - model.t)
            } else {
                target - model.t
            };
        } else if integ.tolerance.is_none() {
            // Every full step ends on the grid point itself, not at t + dt0: a sum of many dt0 drifts off
            // the grid and would end the run with a sliver step.
            while self.t0 + self.k_grid as f64 * integ.dt0 <= model.t + self.grid_eps {
                self.k_grid += 1;
            }
            let t_next = (self.t0 + self.k_grid as f64 * integ.dt0).min(integ.t_end);
            h = if dt >= integ.dt0 {
                t_next - model.t
            } else {
                h.min(t_next - model.t)
            };
        }
        if model.t + h > integ.t_end - self.t_eps {
            h = integ.t_end - model.t;
        }
        h
    }

    /// The increment of a step of size `h`, with the multiplier scale of a reusable factorization.
    fn increment(&mut self, model: &Model, h: f64) -> Ctx {
        let mut ctx = make_ctx(model, self.scheme, model.t, h, 1.0);
        let band = self.nopts.stale_dt;
        let t = model.t + self.t_eps;
        if let Some(Cow::Owned(st)) = &mut self.replay.starts {
            st.release_passed(t);
        }
        if let (false, Some(st)) = (self.sys.serves(h, band), self.replay.starts.as_deref()) {
            if let Some(f) = st.carried_factor(&mut self.carry_cursor, t, h, band) {
                if let (true, Some(lu)) = (f.n == self.sys.n, &f.lu) {
                    self.sys.install(lu, f.dt, f.sigma, band);
                }
            }
        }
        if self.sys.recall(h, self.nopts.stale_dt) {
            ctx = ctx.with_sigma(self.sys.factored_sigma);
        }
        ctx
    }

    /// Newton from the predictor (or the replayed start) of the increment.
    fn solve(&mut self, model: &Model, ctx: &Ctx) -> Result<usize, String> {
        initial_guess(model, &self.sys, ctx, &mut self.u);
        self.u_pred.clear();
        self.u_pred.extend_from_slice(&self.u);
        let mut replayed = false;
        if let Some(st) = self.replay.starts.as_deref() {
            replayed = st.apply(&mut self.start_cursor, ctx, self.sys.n_node, &mut self.u);
        }
        self.replayed = replayed;
        if replayed {
            self.u_replayed.clear();
            self.u_replayed.extend_from_slice(&self.u);
            let (d, d_prev) = (&self.replay_defect[0], &self.replay_defect[1]);
            if d.len() == self.u.len() {
                let d_prev = (d_prev.len() == d.len()).then_some(d_prev.as_slice());
                correct_replayed_start(&mut self.u, d, d_prev, self.sys.n_node, ctx, self.last_h);
            }
        }
        if !replayed && self.defect.len() == self.u.len() {
            correct_predictor(
                &mut self.u,
                &self.defect,
                self.sys.n_node,
                ctx,
                (self.defect_h, self.defect_hp),
            );
        }
        let r = solve(
            &mut self.sys,
            model,
            ctx,
            &mut self.u,
            &self.nopts,
            &mut self.rhs,
        );
        // a recorded run keeps every factorization it iterated on, for the next pass to carry
        let key = (self.sys.factored_dt.to_bits(), self.sys.n_factorizations);
        if let (true, Some(rec)) = (
            self.sys.factored && key != self.carry_key,
            self.recorded.as_mut(),
        ) {
            self.carry_key = key;
            let f = CarriedFactor {
                t_i: ctx.t_i,
                dt: self.sys.factored_dt,
                sigma: self.sys.factored_sigma,
                n: self.sys.n,
                lu: Some(self.sys.snapshot()),
            };
            if let Some(feed) = self.replay.publish {
                feed.publish_factor(f.clone());
            }
            rec.push_factor(f);
        }
        r
    }

    /// Following a run without a schedule of its own: waits until the followed run has accepted a
    /// step past the current time (or has ended) and takes its new step times as the grid.
    fn follow_grid(&mut self, model: &Model) -> Result<(), DynError> {
        if self.replay.follow.is_none() || self.replay.schedule.is_some() {
            return Ok(());
        }
        let after = model.t + self.t_eps;
        self.follow(|last| last > after)
    }

    /// Following a run: waits until it has published the state at `t_f` or later (or has ended), and
    /// takes what it recorded so far, so that a step ending at `t_f` reads what the finished run would
    /// give it (the feed's module docs).
    fn follow_through(&mut self, t_f: f64) -> Result<(), DynError> {
        if self.replay.follow.is_none() {
            return Ok(());
        }
        let until = t_f - self.t_eps;
        self.follow(|last| last >= until)
    }

    fn follow(&mut self, ready: impl Fn(f64) -> bool) -> Result<(), DynError> {
        let Some(feed) = self.replay.follow else {
            return Ok(());
        };
        let mut st = feed.wait(ready);
        if st.end == FeedEnd::Abandoned {
            return Err(DynError::FeedAbandoned("the followed run was abandoned"));
        }
        let starts = self
            .replay
            .starts
            .get_or_insert_with(|| Cow::Owned(NewtonStarts::default()))
            .to_mut();
        if starts.take_from(&mut st.starts, &mut self.followed) {
            feed.stop_following();
            // a finished record that stopped keeping factorizations answers "none" past its last one,
            // which a record still growing cannot tell yet: not followed (the caller runs it again
            // on the finished record)
            return Err(DynError::FeedAbandoned(
                "the followed run stopped recording its factorizations",
            ));
        }
        if let (Some(Cow::Owned(g)), None) = (&mut self.grid, self.replay.schedule) {
            // the rows start with the initial state, which is not a step end
            let from = self.followed_rows.max(1);
            if let Some(rows) = st.rows.get(from..) {
                g.extend(rows.iter().map(|r| r.t));
            }
        }
        self.followed_rows = st.rows.len();
        Ok(())
    }

    /// Logs a failed Newton solve of a step of size `h` and halves the step, or gives up below the
    /// floor (fixed steps are cut at most 10 times, dt0/1024; a replayed grid down to dt_min).
    fn newton_failed(&mut self, model: &Model, h: f64, why: String) -> Result<(), DynError> {
        let integ = self.integ;
        self.stats.newton_failures += 1;
        self.stats.newton_iterations += integ.max_newton;
        self.stats.failures.push(NewtonFailure {
            t: model.t,
            dt: h,
            why: why.clone(),
        });
        let floor = match (integ.tolerance, &self.grid) {
            (None, None) => integ.dt_min.max(integ.dt0 / 1024.0),
            _ => integ.dt_min,
        };
        if h * 0.5 < floor {
            return Err(DynError::NewtonFailed { t: model.t, why });
        }
        self.dt = h * 0.5;
        self.rejected_now += 1;
        self.no_increase = true;
        Ok(())
    }

    /// Under step control, the error estimate of the converged step: None rejects it (and sets the
    /// Δt of the retry), otherwise the verdict for the next Δt.
    fn control(&mut self, model: &Model, ctx: &Ctx, h: f64) -> Option<Control> {
        let mut control = Control {
            factor: 1.0,
            acc: None,
            eta: None,
        };
        if let Some(tol) = self.tolerance {
            let ends = end_states(model, ctx, &self.u);
            let acc = mean_acc(model, &ends, h);
            if let Some((pa, hp)) = &self.prev_acc {
                let eta = error_norm(model, self.scheme, &self.u, &acc, pa, h, *hp, tol, self.len);
                if eta > 1.0 {
                    self.dt = h * (SAFETY * eta.powf(-1.0 / 3.0)).max(0.2);
                    self.rejected_now += 1;
                    self.no_increase = true;
                    return None;
                }
                let e = eta.max(1e-12);
                control.factor = next_factor(e, self.eta_prev);
                control.eta = Some(e);
            }
            control.acc = Some(acc);
        }
        Some(control)
    }

    /// Moves the model to the end of the accepted step and updates the statistics.
    fn accept(&mut self, model: &mut Model, ctx: &Ctx, h: f64) {
        commit(model, &self.sys, ctx, &self.u);
        let n_node = self.sys.n_node;
        self.replay_defect.swap(0, 1);
        let [d, d_prev] = &mut self.replay_defect;
        if self.replayed {
            physical_difference(&self.u, &self.u_replayed, n_node, ctx.lam_scale, d);
        } else {
            d.clear();
            d_prev.clear();
        }
        physical_difference(
            &self.u,
            &self.u_pred,
            n_node,
            ctx.lam_scale,
            &mut self.defect,
        );
        self.defect_hp = if self.last_h > 0.0 { self.last_h } else { h };
        self.defect_h = h;
        self.last_h = h;
        if let Some(r) = self.recorded.as_mut() {
            r.push(ctx, self.sys.n_node, &self.u);
            // before the observer, which publishes the state's strains: a follower woken by them
            // finds the step's start
            if let (Some(feed), Some(s)) = (self.replay.publish, r.last_step()) {
                feed.publish_step(s.clone());
            }
        }
        let stats = &mut self.stats;
        stats.steps += 1;
        stats.rejected += self.rejected_now;
        stats.dt_min = stats.dt_min.min(h);
        stats.dt_max = stats.dt_max.max(h);
        let v = model.constraint_violation();
        stats.max_violation.0 = stats.max_violation.0.max(v.0);
        stats.max_violation.1 = stats.max_violation.1.max(v.1);
        stats.jacobians = self.sys.n_jacobians;
        stats.factorizations = self.sys.n_factorizations;
        stats.refreshes = self.sys.refreshes;
    }

    /// The Δt after an accepted step of size `h`: the controller's, or back to dt0 once a fixed grid
    /// point is reached (after sub-steps of a failed step).
    fn next_dt(&mut self, model: &Model, h: f64, control: Control) {
        let integ = self.integ;
        self.rejected_now = 0;
        if control.eta.is_some() {
            self.eta_prev = control.eta;
        }
        if let Some(acc) = control.acc {
            self.prev_acc = Some((acc, h));
            let mut factor = control.factor;
            if self.no_increase {
                factor = factor.min(1.0);
            }
            self.dt = h * factor;
        } else if integ.tolerance.is_none() && self.grid.is_none() {
            let t_next = self.t0 + self.k_grid as f64 * integ.dt0;
            if model.t >= t_next - self.grid_eps.max(self.t_eps) {
                self.k_grid += 1;
                self.dt = integ.dt0;
            }
        }
        self.no_increase = false;
    }

    fn finish(mut self) -> SimStats {
        if self.stats.dt_min == f64::INFINITY {
            self.stats.dt_min = 0.0;
        }
        self.stats.starts = self.recorded;
        self.stats
    }
}

/// Adds the previous accepted step's predictor defect, scaled to this step, to the predictor's start
/// `u`. For a smooth motion the defect of the predictors (EDS and EPS: position and rotation increments
/// from the start velocity and the previous step's mean acceleration) is `C Δt² (Δt + Δt_prev) ẍ̇` to
/// leading order, the same `C` for both EDS stages, so the defect measured on a step of size `hd`
/// (after one of size `hdp`) is scaled by `h² (h + hd) / (hd² (hd + hdp))`; the multipliers start from
/// the previous λ, whose defect is `Δt λ̇`, scaled by `h / hd`.
fn correct_predictor(
    u: &mut [f64],
    defect: &[f64],
    n_node: usize,
    ctx: &Ctx,
    (hd, hdp): (f64, f64),
) {
    let h = ctx.dt;
    let s_node = h * h * (h + hd) / (hd * hd * (hd + hdp));
    let s_mult = h / hd;
    for (i, (ui, di)) in u.iter_mut().zip(defect).enumerate() {
        if i < n_node {
            *ui += s_node * di;
        } else {
            *ui += s_mult * di / ctx.lam_scale;
        }
    }
}

/// `out = a − b` with the multipliers made physical: node entries (the first `n_node`) as they are, the
/// multiplier entries of the scaled unknowns times `lam_scale`.
fn physical_difference(a: &[f64], b: &[f64], n_node: usize, lam_scale: f64, out: &mut Vec<f64>) {
    out.clear();
    out.extend(a.iter().zip(b).enumerate().map(|(i, (a, b))| {
        if i < n_node {
            a - b
        } else {
            (a - b) * lam_scale
        }
    }));
}

/// Adds this pass's difference from the recorded one, extrapolated to this step, to a replayed start
/// `u`. `d` is `u − u_replayed` of the last accepted step (size `h1`), `d_prev` that of the step before
/// it (None: not replayed, then `d` is used as it is). The difference between two coupling passes
/// changes smoothly in time (their laws differ by a smooth strain field), so the linear extrapolation
/// `d + (d − d_prev)·h/h1` to the step of size `h` is exact for a difference linear in time (unequal
/// steps). The multipliers of `d` are physical, those of `u` scaled by `ctx.lam_scale`.
fn correct_replayed_start(
    u: &mut [f64],
    d: &[f64],
    d_prev: Option<&[f64]>,
    n_node: usize,
    ctx: &Ctx,
    h1: f64,
) {
    let r = if h1 > 0.0 { ctx.dt / h1 } else { 0.0 };
    for (i, (ui, di)) in u.iter_mut().zip(d).enumerate() {
        let e = d_prev.map_or(*di, |dp| di + (di - dp[i]) * r);
        if i < n_node {
            *ui += e;
        } else {
            *ui += e / ctx.lam_scale;
        }
    }
}

/// The Newton tolerance of EDS under step control, as a fraction of the step-control target: Newton
/// stops when the estimated error of its iterate (the same measure as the local error, translations
/// relative to the model length, rotations in rad) is `NEWTON_TOL_STEP_FRACTION · tolerance`, the κ·tol stopping
/// criterion of simplified Newton in stiff ODE codes (Hairer & Wanner, Solving ODEs II, §IV.8, κ ~
/// 1e-2 … 1e-1). With EDS the error estimate of a step built from iterates that far from the converged
/// state moves by less than that fraction of the acceptance threshold. Chosen at matched error of the
/// four-bar's peak over tolerance ladders, where that movement was measured too
/// (docs/notes/engine-speed.md, "The Newton tolerance under step control").
pub const NEWTON_TOL_STEP_FRACTION: f64 = 1e-2;
/// The default Newton tolerance of fixed steps and the floor of the step-control rule: the rule never
/// asks for a tighter tolerance than fixed steps use, only a looser one.
pub const NEWTON_TOL_DEFAULT: f64 = 1e-10;

/// The EDS Newton tolerance tied to a step-control target `tol`: `max(NEWTON_TOL_STEP_FRACTION · tol,
/// NEWTON_TOL_DEFAULT)`.
pub fn newton_tol_for(tol: f64) -> f64 {
    (NEWTON_TOL_STEP_FRACTION * tol).max(NEWTON_TOL_DEFAULT)
}

/// Safety factor of the step-size update (docs/theory/step-control.md §8.2).
const SAFETY: f64 = 0.9;
/// Step-size growth limit per accepted step. Schemes §8.2 recommends 2; on beam models the estimate
/// grows much faster than Δt³ when Δt grows (the high modes enter it), so large increases are mostly
/// rejected (docs/notes/solver-performance.md).
const GROWTH_MAX: f64 = 1.25;
/// Proposed step changes within [HOLD_LOW, HOLD_HIGH] keep Δt: an unchanged Δt lets Newton reuse its
/// factorization (`newton::STALE_DT`), and the estimate is noisy at the 20 % level anyway.
const HOLD_LOW: f64 = 0.8;
const HOLD_HIGH: f64 = 1.2;
/// PI controller exponents, Gustafsson's form `Δt_new = Δt·s·η_n^{−α}·(η_{n−1}/η_n)^β` with his
/// values for order p, α = 0.7/(p+1) and β = 0.4/(p+1) (p = 2); β damps the accept/reject oscillation
/// of the pure I controller `s·η^{−1/3}`. Chosen at matched error of the four-bar's peak over a
/// tolerance ladder against 0.25/0.1 (and against a step ceiling after rejections, which was removed):
/// docs/notes/engine-speed.md, "Step control at matched error".
const PI_ALPHA: f64 = 0.7 / 3.0;
const PI_BETA: f64 = 0.4 / 3.0;

/// Step-size factor after an accepted step with normalized error `eta` (> 0), the previous
/// accepted step's `eta_prev`.
fn next_factor(eta: f64, eta_prev: Option<f64>) -> f64 {
    let pi = eta_prev.map_or(1.0, |ep| (ep / eta).powf(PI_BETA));
    let f = (SAFETY * eta.powf(-PI_ALPHA) * pi).clamp(0.2, GROWTH_MAX);
    if (HOLD_LOW..=HOLD_HIGH).contains(&f) {
        1.0
    } else {
        f
    }
}

/// Normalized local error η of the increment (module doc): Zienkiewicz–Xie from the mean
/// accelerations of this step (`acc`, Δt = `h`) and the previous one (`pa`, Δt = `hp`).
#[allow(clippy::too_many_arguments)]
fn error_norm(
    model: &Model,
    mode: Scheme,
    u: &[f64],
    acc: &[[V3; 4]],
    pa: &[[V3; 4]],
    h: f64,
    hp: f64,
    tol: f64,
    len: f64,
) -> f64 {
    let scale = h / ((h + hp) * 0.5) * h * h / 12.0;
    let nd = mode.node_dofs();
    let mut sum = 0.0;
    for (k, (an, ap)) in acc.iter().zip(pa).enumerate() {
        let ex = (an[0] - ap[0]) * scale;
        let mut er = V3::zeros();
        let q = &model.nodes[k].q;
        for c in 0..3 {
            let ed = (an[c + 1] - ap[c + 1]) * scale;
            er += q.column(c).cross(&ed) * 0.5;
        }
        let s = &u[k * nd..(k + 1) * nd];
        let (dxn, rn) = if mode == Scheme::Eds {
            (
                (V3::new(s[0], s[1], s[2]) + V3::new(s[6], s[7], s[8])).norm(),
                (V3::new(s[3], s[4], s[5]) + V3::new(s[9], s[10], s[11])).norm(),
            )
        } else {
            (
                V3::new(s[0], s[1], s[2]).norm(),
                V3::new(s[3], s[4], s[5]).norm(),
            )
        };
        let sx = tol * len + tol * dxn;
        let sr = tol + tol * rn;
        sum += ex.norm_squared() / (sx * sx) + er.norm_squared() / (sr * sr);
    }
    (sum / (2.0 * model.nodes.len().max(1) as f64)).sqrt()
}

#[cfg(test)]
mod tests {
    //! Fixed steps and Newton failures: a failed fixed step is completed by logged sub-steps that
    //! end on the same grid point, so the output grid `t0 + k·dt` is kept.
    use super::*;
    use crate::model::fixtures::unit_beam;
    use nalgebra::Vector6;

    fn spinning_beam() -> Model {
        let (mut m, _) = unit_beam(
            Vector6::new(600.0, 400.0, 400.0, 10.0, 15.0, 10.0),
            Vector6::new(1.0, 1.0, 1.0, 0.08, 0.05, 0.05),
        );
        m.set_rigid_velocity(
            &[],
            V3::zeros(),
            V3::new(0.3, 0.0, 0.0),
            V3::new(1.0, 4.0, 6.0),
        )
        .unwrap();
        m
    }

    #[test]
    fn failed_fixed_steps_are_completed_on_the_grid_and_logged() {
        let dt = 0.05;
        let t_end = 0.5;
        // With few Newton iterations allowed, some full steps fail and their halves converge.
        let mut seen_failure = false;
        for max_newton in 2..=6 {
            let mut m = spinning_beam();
            let mut integ = Integrator::eds(t_end, dt);
            integ.max_newton = max_newton;
            integ.newton_tol = 1e-10;
            let mut times = Vec::new();
            let res = simulate(&mut m, &integ, &mut |v| {
                times.push(v.t);
                Ok(())
            });
            let Ok(st) = res else { continue };
            assert_eq!(st.failures.len(), st.newton_failures);
            // every grid point k·dt is an accepted step end (to round-off of the time sum)
            for k in 1..=10 {
                let tk = k as f64 * dt;
                assert!(
                    times.iter().any(|t| (t - tk).abs() < 1e-12),
                    "max_newton {max_newton}: grid point {tk} missing in {times:?}"
                );
            }
            if st.newton_failures > 0 {
                seen_failure = true;
                // the failed steps were split: more accepted steps than grid intervals
                assert!(st.steps > 10, "{} steps", st.steps);
                for f in &st.failures {
                    assert!(f.dt <= dt * (1.0 + 1e-12) && !f.why.is_empty());
                }
                println!(
                    "max_newton {max_newton}: {} failures, {} steps, first: {:?}",
                    st.newton_failures, st.steps, st.failures[0]
                );
            } else {
                assert_eq!(st.steps, 10);
            }
        }
        assert!(seen_failure, "no configuration produced a Newton failure");
    }

    /// A pinned flexible pendulum swinging at large amplitude (a revolute joint, so multipliers are
    /// part of the unknowns), with the axial/bending stiffness scaled by `k`.
    fn pendulum(k: f64) -> (Model, crate::model::NodeId) {
        use crate::model::{JointKind, JointSpec};
        let (mut m, b) = unit_beam(
            Vector6::new(1e5, 4e4, 4e4, 50.0, 80.0, 80.0) * k,
            Vector6::new(1.0, 1.0, 1.0, 1e-3, 1e-3, 1e-3),
        );
        m.add_joint(JointSpec {
            name: "pin".into(),
            kind: JointKind::Revolute { axis: V3::z() },
            a: None,
            b: b.start,
        })
        .unwrap();
        m.set_gravity(V3::new(0.0, -9.81, 0.0)).unwrap();
        (m, b.end)
    }

    /// The scheme's own increment of a step `t → t + h` for a translating node (Q = I, no spin) with
    /// velocity `v(t)`: EPS `Δx = h (v_i + v_f)/2`; EDS (no jump for a smooth motion) `Δx^ij = h (v_i −
    /// v_f)/6`, `Δx^jf = h (v_i + 2 v_f)/3`; then one multiplier `λ(t_f)`, scaled by `ls`.
    fn scheme_increment(
        scheme: Scheme,
        v: &dyn Fn(f64) -> V3,
        lam: &dyn Fn(f64) -> f64,
        t: f64,
        h: f64,
        ls: f64,
    ) -> Vec<f64> {
        let (vi, vf) = (v(t), v(t + h));
        let mut u = match scheme {
            Scheme::Eps => [((vi + vf) * (h / 2.0)).as_slice(), &[0.0; 3]].concat(),
            _ => [
                ((vi - vf) * (h / 6.0)).as_slice(),
                &[0.0; 3],
                ((vi + vf * 2.0) * (h / 3.0)).as_slice(),
                &[0.0; 3],
            ]
            .concat(),
        };
        u.push(lam(t + h) / ls);
        u
    }

    /// The predictor's start at `t` for step `h`, the previous step having been `hp` (node state from
    /// the closed-form motion: velocity `v(t)`, mean acceleration of the previous step), then λ(t).
    fn predictor_start(
        scheme: Scheme,
        v: &dyn Fn(f64) -> V3,
        lam: &dyn Fn(f64) -> f64,
        t: f64,
        h: f64,
        hp: f64,
        ls: f64,
    ) -> Vec<f64> {
        let a = (v(t) - v(t - hp)) / hp;
        let node = crate::state::Node {
            name: "n".into(),
            x: V3::zeros(),
            q: M3::identity(),
            nu: V6::new(v(t).x, v(t).y, v(t).z, 0.0, 0.0, 0.0),
            acc: V6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0),
            mass: crate::math::M6::identity(),
        };
        let mut u = vec![0.0; scheme.node_dofs()];
        match scheme {
            Scheme::Eps => super::super::eps::predict(&node, h, &mut u),
            _ => super::super::eds::predict(&node, h, &mut u),
        }
        u.push(lam(t) / ls);
        u
    }

    #[test]
    fn corrected_predictor_is_exact_for_a_quadratic_velocity() {
        // Closed form: v(t) = v0 + a0 t + ½ j t² (constant jerk j), λ(t) linear. The predictors'
        // defect against the schemes' own increments is then exactly C h² (h + h_prev) j (EPS C = ¼,
        // EDS C = −1/12 and ⅓ for the two stages) and λ's is h λ', so the previous step's defect,
        // scaled to the new step, makes the start exact, with unequal step sizes.
        let v = |t: f64| {
            V3::new(0.3, -1.2, 0.5)
                + V3::new(4.0, 2.0, -3.0) * t
                + V3::new(50.0, -80.0, 30.0) * (0.5 * t * t)
        };
        let lam = |t: f64| 120.0 - 900.0 * t;
        let (t_prev, hpp, hp, h) = (0.2, 1.3e-3, 1.0e-3, 0.8e-3);
        let t = t_prev + hp;
        for scheme in [Scheme::Eps, Scheme::Eds] {
            let n_node = scheme.node_dofs();
            let (ls_prev, ls) = (3.0, 5.0);
            // the accepted step t_prev → t: its predictor defect, multipliers physical
            let exact_prev = scheme_increment(scheme, &v, &lam, t_prev, hp, ls_prev);
            let pred_prev = predictor_start(scheme, &v, &lam, t_prev, hp, hpp, ls_prev);
            let defect: Vec<f64> = exact_prev
                .iter()
                .zip(&pred_prev)
                .enumerate()
                .map(|(i, (a, b))| if i < n_node { a - b } else { (a - b) * ls_prev })
                .collect();
            let exact = scheme_increment(scheme, &v, &lam, t, h, ls);
            let mut u = predictor_start(scheme, &v, &lam, t, h, hp, ls);
            // largest error of the node increments, and of the multiplier
            let err = |u: &[f64]| {
                let node = u[..n_node]
                    .iter()
                    .zip(&exact)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                (node, (u[n_node] - exact[n_node]).abs())
            };
            let before = err(&u);
            let ctx = Ctx {
                scheme,
                t_i: t,
                t_f: t + h,
                dt: h,
                sigma: ls * h,
                lam_scale: ls,
                load_factor: 1.0,
            };
            correct_predictor(&mut u, &defect, n_node, &ctx, (hp, hpp));
            let after = err(&u);
            println!(
                "{scheme:?}: start error node {:.3e} -> {:.3e}, multiplier {:.3e} -> {:.3e}",
                before.0, after.0, before.1, after.1
            );
            // uncorrected: |C| h² (h + hp) |j| ~ 1e-8 m in position, h λ'/ls = 0.14 in the multiplier
            assert!(before.0 > 5e-9 && before.1 > 0.1, "{before:?}");
            assert!(
                after.0 < 1e-15 && after.1 < 1e-12,
                "{scheme:?}: corrected start off by {after:?}"
            );
        }
    }

    #[test]
    fn corrected_replayed_start_is_exact_for_a_pass_difference_linear_in_time() {
        // Closed form: the recorded pass converged to w(t) per unknown and this pass to w(t) + δ(t),
        // δ linear in the step's end time; unequal steps, another multiplier scale in every step.
        let n_node = 3;
        let w = |t: f64| vec![0.4 * t.sin(), -2.0 + t * t, 1.5 * t, 80.0 * t.cos()];
        let delta = |t: f64| {
            vec![
                1e-3 + 0.2 * t,
                -4e-4 + 0.05 * t,
                2e-3 - 0.3 * t,
                5.0 - 40.0 * t,
            ]
        };
        let (ends, ls) = ([0.1, 0.1012, 0.1020, 0.10295], [2.0, 3.0, 7.0]);
        // u of step k (ending at ends[k + 1]) with its multiplier scaled by ls[k]
        let scaled = |v: Vec<f64>, k: usize| -> Vec<f64> {
            v.iter()
                .enumerate()
                .map(|(i, x)| if i < n_node { *x } else { x / ls[k] })
                .collect()
        };
        let step = |k: usize| {
            let t = ends[k + 1];
            let rec = scaled(w(t), k);
            let conv: Vec<f64> = w(t).iter().zip(delta(t)).map(|(a, b)| a + b).collect();
            (rec, scaled(conv, k))
        };
        let defect = |k: usize| -> Vec<f64> {
            let (rec, conv) = step(k);
            conv.iter()
                .zip(&rec)
                .enumerate()
                .map(|(i, (a, b))| if i < n_node { a - b } else { (a - b) * ls[k] })
                .collect()
        };
        let (d_prev, d) = (defect(0), defect(1));
        let (h1, h) = (ends[2] - ends[1], ends[3] - ends[2]);
        let ctx = Ctx {
            scheme: Scheme::Eds,
            t_i: ends[2],
            t_f: ends[3],
            dt: h,
            sigma: ls[2] * h,
            lam_scale: ls[2],
            load_factor: 1.0,
        };
        let (rec, exact) = step(2);
        let err = |u: &[f64]| -> f64 {
            u.iter()
                .zip(&exact)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        // the plain replayed start is off by the whole difference δ
        assert!(err(&rec) > 1e-3, "{}", err(&rec));
        let mut u = rec.clone();
        correct_replayed_start(&mut u, &d, Some(&d_prev), n_node, &ctx, h1);
        assert!(err(&u) < 1e-14, "extrapolated start off by {}", err(&u));
        // with one replayed step before it, the last difference alone: off by δ'·h
        let mut u = rec.clone();
        correct_replayed_start(&mut u, &d, None, n_node, &ctx, h1);
        let off = (40.0 * h / ls[2]).max(0.3 * h);
        assert!((err(&u) - off).abs() < 1e-12, "{} vs {off}", err(&u));
    }

    #[test]
    fn jacobian_refreshes_by_reason_add_up_to_the_jacobians() {
        // Step control on the pendulum changes Δt by more than STALE_DT at times, so the run has
        // Δt-driven refreshes besides the first one; every Jacobian is counted under one reason.
        let integ = Integrator::eds(0.4, 1e-3).with_tolerance(1e-5);
        let (mut m, _) = pendulum(1.0);
        let st = simulate(&mut m, &integ, &mut |_| Ok(())).unwrap();
        let r = st.refreshes;
        println!("{} Jacobians: {r:?}", st.jacobians);
        assert_eq!(r.total(), st.jacobians);
        assert_eq!(st.jacobians, st.factorizations);
        assert_eq!(r.initial, 1);
        assert!(r.dt_change > 0, "{r:?}");
        assert_eq!(r.full_newton, 0);
        // Fixed steps never change Δt: after the first matrix only the iteration itself refreshes.
        let (mut m, _) = pendulum(1.0);
        let st = simulate(&mut m, &Integrator::eds(0.1, 1e-3), &mut |_| Ok(())).unwrap();
        let r = st.refreshes;
        assert_eq!(r.total(), st.jacobians);
        assert_eq!((r.initial, r.dt_change), (1, 0), "{r:?}");
    }

    #[test]
    fn newton_tolerance_tied_to_the_step_control_target_keeps_the_accuracy() {
        // The pendulum under step control with the tied Newton tolerance (a hundredth of the target)
        // against the same runs with the fixed-step default 1e-10, both measured against a fixed-step
        // run at Δt = 1e-4 s, Newton 1e-12 (its error is far below the step-controlled ones). The
        // looser Newton must not make a run less accurate beyond the scatter of the error at one
        // tolerance: on the four-bar that error moves by up to 2.4x between targets 10 % apart
        // (docs/notes/engine-speed.md, "The Newton tolerance under step control"), hence the factor 2.
        let t_end = 0.3;
        let tip_at_end = |integ: &Integrator| {
            let (mut m, tip) = pendulum(1.0);
            let st = simulate(&mut m, integ, &mut |_| Ok(())).unwrap();
            assert_eq!(st.newton_failures, 0);
            (m.position(tip), st)
        };
        let mut fine = Integrator::eds(t_end, 1e-4);
        fine.newton_tol = 1e-12;
        let (x_ref, _) = tip_at_end(&fine);
        for tol in [1e-4, 1e-5, 1e-6] {
            let tied = Integrator::eds(t_end, 1e-4).with_tolerance(tol);
            assert_eq!(tied.newton_tol, (tol * 1e-2).max(1e-10));
            // EPS keeps the fixed-step tolerance (see `with_tolerance`)
            let eps = Integrator::eps(t_end, 1e-4).with_tolerance(tol);
            assert_eq!(eps.newton_tol, NEWTON_TOL_DEFAULT);
            let mut tight = tied;
            tight.newton_tol = NEWTON_TOL_DEFAULT;
            let (x_tied, st_tied) = tip_at_end(&tied);
            let (x_tight, st_tight) = tip_at_end(&tight);
            let (e_tied, e_tight) = ((x_tied - x_ref).norm(), (x_tight - x_ref).norm());
            println!(
                "tol {tol:e}: tip error {e_tied:.3e} m (Newton {:e}) vs {e_tight:.3e} m (1e-10); \
                 iterations {} vs {}, steps {} vs {}",
                tied.newton_tol,
                st_tied.newton_iterations,
                st_tight.newton_iterations,
                st_tied.steps,
                st_tight.steps
            );
            assert!(
                e_tied <= 2.0 * e_tight,
                "tol {tol:e}: {e_tied:e} vs {e_tight:e}"
            );
            assert!(st_tied.newton_iterations < st_tight.newton_iterations);
        }
    }

    #[test]
    fn newton_starts_replay_a_grid_and_converge_to_the_same_steps() {
        // The Newton tolerance of the fixed-step default, not the one tied to the target: the
        // assertions below are about convergence to that tolerance.
        let mut integ = Integrator::eds(0.4, 1e-3).with_tolerance(1e-5);
        integ.newton_tol = NEWTON_TOL_DEFAULT;
        let (mut m1, tip) = pendulum(1.0);
        let mut grid = Vec::new();
        let st1 = simulate_on(
            &mut m1,
            &integ,
            Replay {
                record: true,
                ..Replay::default()
            },
            &mut |v| {
                if v.step > 0 {
                    grid.push(v.t);
                }
                Ok(())
            },
        )
        .unwrap();
        let starts = st1.starts.expect("recorded");
        assert_eq!(starts.len(), st1.steps);
        let run = |k: f64, starts: Option<&NewtonStarts>| {
            let (mut m, _) = pendulum(k);
            let mut early_max = 0;
            let st = simulate_on(
                &mut m,
                &integ,
                Replay {
                    schedule: Some(&grid),
                    starts: starts.map(Cow::Borrowed),
                    record: false,
                    ..Default::default()
                },
                &mut |v| {
                    if v.step > 0 && v.step <= 20 {
                        early_max = early_max.max(v.newton_iterations);
                    }
                    Ok(())
                },
            )
            .unwrap();
            (st, m.position(tip), early_max)
        };
        // Same law from its own converged steps: every start already satisfies R = 0 to the Newton
        // tolerance, so a step needs the one correction that confirms it plus at most one more (a wrong
        // multiplier scale or a start matched to the wrong step would need the predictor's 5-10). Later
        // steps start further off: the replay's states drift from the recorded ones by the per-step
        // Newton tolerance, amplified by the swinging pendulum.
        let (st_same, x_same, early_same) = run(1.0, Some(&starts));
        let (st_same_pred, _, early_pred) = run(1.0, None);
        println!(
            "same law: {} iterations from the recorded starts, {} from the predictor, {} steps; \
             most in steps 1-20: {early_same} vs {early_pred}",
            st_same.newton_iterations, st_same_pred.newton_iterations, st_same.steps
        );
        assert_eq!(st_same.steps, st1.steps);
        assert!(
            early_same <= 2,
            "{early_same} iterations in an early replayed step"
        );
        assert!(2 * st_same.newton_iterations < st_same_pred.newton_iterations);
        let x1 = m1.position(tip);
        assert!((x_same - x1).norm() < 1e-7, "{x_same} vs {x1}");
        // A law 0.1 % stiffer (the size of a late `outer` pass change on the four-bar): the replay from
        // the earlier run's steps converges to the run started from the predictor, to the Newton
        // tolerance (1e-10 per step, accumulated over the steps), with fewer iterations.
        let (st_pred, x_pred, _) = run(1.001, None);
        let (st_warm, x_warm, _) = run(1.001, Some(&starts));
        let d = (x_warm - x_pred).norm();
        println!(
            "stiffer law: {} vs {} iterations, {} vs {} Jacobians, tip difference {d:.1e} m",
            st_warm.newton_iterations,
            st_pred.newton_iterations,
            st_warm.jacobians,
            st_pred.jacobians
        );
        assert!(d < 1e-7, "warm-started replay differs by {d:e} m");
        assert!(st_warm.newton_iterations < st_pred.newton_iterations);
        // the replayed pass's wider Δt band and kept factorizations (`system::REPLAY_STALE_DT`) spare
        // refreshes without moving the steps beyond the tolerance above
        assert!(st_warm.jacobians < st_pred.jacobians);
    }

    /// A run that follows a recorded run while it runs (`Replay::follow`, the `outer` pipeline) steps as
    /// the replay of the finished record does: the same grid (taken from the feed), Newton starts and
    /// carried factorizations, so the same iterations, Jacobians and final state to the bit. Oracle: the
    /// serial replay, `schedule` and `starts` from the finished run. Then the same follower is stopped
    /// by abandoning its feed.
    #[test]
    fn a_follower_steps_as_the_replay_of_the_finished_record() {
        use super::super::feed::{StepFeed, StrainRow};
        let integ = Integrator::eds(0.3, 1e-3).with_tolerance(1e-5);
        let feed = StepFeed::new();
        let publish_rows = |feed: &StepFeed, v: &StepView| {
            feed.publish_row(StrainRow {
                t: v.t,
                strains: Vec::new(),
            });
        };
        // the pendulum with a 0.1 % stiffer law, run to the end under `replay`: its statistics and tip
        let stiffer = |replay: Replay| {
            let (mut m, tip) = pendulum(1.001);
            let st = simulate_on(&mut m, &integ, replay, &mut |_| Ok(())).unwrap();
            (st, m.position(tip))
        };
        let (followed, (st_follow, x_follow)) = std::thread::scope(|sc| {
            let recorder = sc.spawn(|| {
                let (mut m, _) = pendulum(1.0);
                let mut grid = Vec::new();
                let st = simulate_on(
                    &mut m,
                    &integ,
                    Replay {
                        record: true,
                        publish: Some(&feed),
                        ..Default::default()
                    },
                    &mut |v| {
                        if v.step > 0 {
                            grid.push(v.t);
                        }
                        publish_rows(&feed, v);
                        Ok(())
                    },
                )
                .unwrap();
                feed.finish();
                (st, grid)
            });
            let follower = stiffer(Replay {
                follow: Some(&feed),
                ..Default::default()
            });
            (recorder.join().unwrap(), follower)
        });
        let (st1, grid) = followed;
        let starts = st1.starts.expect("recorded");
        let (st_serial, x) = stiffer(Replay {
            schedule: Some(&grid),
            starts: Some(Cow::Owned(starts)),
            ..Default::default()
        });
        assert_eq!(st_follow.steps, grid.len());
        assert_eq!(st_follow.steps, st_serial.steps);
        assert_eq!(st_follow.newton_iterations, st_serial.newton_iterations);
        assert_eq!(st_follow.jacobians, st_serial.jacobians);
        assert!(
            (0..3).all(|i| x_follow[i].to_bits() == x[i].to_bits()),
            "{x_follow} vs {x}"
        );
        // the replay is not the predictor's run: the starts were used
        let (st_plain, _) = stiffer(Replay {
            schedule: Some(&grid),
            ..Default::default()
        });
        assert!(st_follow.newton_iterations < st_plain.newton_iterations);

        // a follower whose feed is abandoned after a few steps stops with `FeedAbandoned`
        let feed = StepFeed::new();
        let (mut m, _) = pendulum(1.0);
        let err = std::thread::scope(|sc| {
            sc.spawn(|| {
                for k in 0..5 {
                    feed.publish_row(StrainRow {
                        t: k as f64 * 1e-3,
                        strains: Vec::new(),
                    });
                }
                feed.abandon();
            });
            simulate_on(
                &mut m,
                &integ,
                Replay {
                    follow: Some(&feed),
                    ..Default::default()
                },
                &mut |_| Ok(()),
            )
        });
        assert!(
            matches!(err, Err(DynError::FeedAbandoned(_))),
            "{:?}",
            err.map(|s| s.steps)
        );
    }
}
