//! The `outer` passes in a pipeline (docs/theory/coupling.md §3): pass k + 1 runs on the other core a few
//! steps behind pass k, reading its grid, Newton starts and strains as pass k publishes them
//! (`integrators::StepFeed`), its frozen secants queried sample by sample (`laws::SecantStream`). Every
//! pass computes what it computes in the serial order, bit for bit: it reads a step of the pass before
//! only once that pass has committed it. At most two passes run at a time: pass k + 2 starts when pass
//! k has ended and its change did not stop the iteration; a pass that turns out not to be wanted is
//! stopped and discarded.
//!
//! Pass 2 starts beside pass 1 before pass 1's prediction has chosen the nonlinear bodies: it assumes
//! every resolved body is one. Pass k + 2 is held back until pass k + 1 has ended when the changes so far
//! predict that pass k + 1 converges (it would be discarded). When pass 1's prediction disagrees with the
//! guess, or a finished pass is one its follower cannot follow to the end (`followable`: more than
//! `MAX_TIME_SAMPLES` recorded times, or a record that stopped keeping factorizations), the follower is
//! discarded and the iteration goes on in series from the finished pass, whose record is whole then.
//! Otherwise the finished pass's own record is dropped: its follower has taken the copy it needs.
use super::{run_pass, Coupled, PointLaws};
use crate::integrators::{FeedEnd, Replay, StepFeed};
use crate::model::DynError;
use crate::run::coupling::history::{relative_change, History, MAX_TIME_SAMPLES};
use crate::run::coupling::laws::SecantStream;
use crate::run::coupling::report::pass_record;
use crate::run::error::RunError;
use crate::run::RunOutput;
use crate::scene::{build_with, Scheme};
use std::sync::Arc;
use std::thread::ScopedJoinHandle;
use std::time::Instant;

type PassResult = Result<(RunOutput, History), RunError>;

/// A pass 2+ running on its own thread: its number, thread, start and the stream of its laws.
struct Running<'s> {
    k: usize,
    thread: ScopedJoinHandle<'s, PassResult>,
    t0: Instant,
    stream: Arc<SecantStream>,
}

/// Abandons a feed its publishing pass left open (an error before the integration, or a panic), so that
/// the pass following it stops instead of waiting.
struct EndFeed<'f>(&'f StepFeed);

impl Drop for EndFeed<'_> {
    fn drop(&mut self) {
        if self.0.end() == FeedEnd::Open {
            self.0.abandon();
        }
    }
}

/// The pass's result; a panic of the pass stops every follower and is resumed here.
fn joined(thread: ScopedJoinHandle<'_, PassResult>, feeds: &[Arc<StepFeed>]) -> PassResult {
    thread.join().unwrap_or_else(|panic| {
        feeds.iter().for_each(|f| f.abandon());
        std::panic::resume_unwind(panic)
    })
}

/// Stops the pass following `feed` and waits for it; its result is not wanted.
fn discard(feed: &StepFeed, pass: Option<Running<'_>>, feeds: &[Arc<StepFeed>]) {
    if let Some(p) = pass {
        feed.abandon();
        let _ = joined(p.thread, feeds);
    }
    feed.release();
}

/// Whether a pass can follow the pass of history `hist` and output `out` to its end and read what it
/// would read from the finished pass: at most `MAX_TIME_SAMPLES` recorded times (more would be thinned)
/// and a record that kept all its factorizations (`NewtonStarts::is_cut`).
fn followable(hist: Option<&History>, out: &RunOutput) -> bool {
    hist.is_some_and(|h| h.t.len() <= MAX_TIME_SAMPLES)
        && out.newton_starts.as_ref().is_none_or(|r| !r.is_cut())
}

impl<'a> Coupled<'a> {
    /// Whether the `outer` passes run in a pipeline: a replayed grid, a second core for the evaluation
    /// (`--threads`), the embedded source (a service would answer one request per step and pass), no
    /// step callback (it would see two passes' times), no stations (their secants are queried per
    /// station, `station_outer`) and at least one resolved body.
    pub(super) fn pipelines(&self, given: Option<&[f64]>) -> bool {
        let scene = self.scene;
        (scene.integrator.tolerance.is_some() || given.is_some())
            && scene.integrator.scheme != Scheme::Static
            && scene.coupling.max_iterations >= 2
            && crate::system::evaluation_threads() >= 2
            && self.opts.service.is_none()
            && self.opts.on_step.is_none()
            && self.stations.iter().all(Option::is_none)
            && self.sections.iter().any(|s| s.resolved.is_some())
    }

    /// [`Coupled::outer`] in a pipeline (module docs).
    pub(super) fn outer_pipelined(&mut self, given: Option<&[f64]>) -> Result<RunOutput, RunError> {
        let nb = self.nb();
        let (tol, max) = (
            self.scene.coupling.tolerance,
            self.scene.coupling.max_iterations,
        );
        // pass 2 assumes every resolved body nonlinear (checked against pass 1's prediction)
        let guess: Vec<bool> = self.sections.iter().map(|s| s.resolved.is_some()).collect();
        let groups = self.section_groups(&guess);
        let laws = self.linear_laws();
        let points: Vec<usize> = {
            let built = build_with(self.scene, &laws)?;
            built
                .beams
                .iter()
                .map(|b| built.model.beam_sections(b.id).len())
                .collect()
        };
        // feeds[k]: what pass k publishes, made as the passes start (`max_iterations` is not bounded)
        let mut feeds: Vec<Arc<StepFeed>> = vec![Arc::new(StepFeed::new())];
        let feed = |feeds: &mut Vec<Arc<StepFeed>>, k: usize| {
            while feeds.len() <= k {
                feeds.push(Arc::new(StepFeed::new()));
            }
            feeds[k].clone()
        };
        let (scene, opts, source) = (self.scene, self.opts, self.source.clone());
        let streamed = |feed: Arc<StepFeed>| -> (Arc<SecantStream>, PointLaws) {
            let (stream, per_group) = SecantStream::new(source.clone(), feed, &groups, &points);
            let mut point_laws: PointLaws = vec![None; nb];
            for ((_, bodies), body_laws) in groups.iter().zip(per_group) {
                for (&b, l) in bodies.iter().zip(body_laws) {
                    point_laws[b] = Some(l);
                }
            }
            (stream, point_laws)
        };
        std::thread::scope(|sc| {
            // pass k on a thread of its own, publishing into `publish`; passes 2+ follow the feed of
            // pass k − 1 (pass 2 takes its grid from it, later passes are given pass 1's)
            let spawn = |k: usize,
                         point_laws: PointLaws,
                         grid: Option<Vec<f64>>,
                         follow: Option<Arc<StepFeed>>,
                         publish: Arc<StepFeed>| {
                let laws = laws.clone();
                sc.spawn(move || {
                    let _end = EndFeed(&publish);
                    let replay = Replay {
                        schedule: if k == 1 { given } else { grid.as_deref() },
                        record: true,
                        follow: follow.as_deref(),
                        publish: Some(&publish),
                        ..Default::default()
                    };
                    run_pass(
                        (scene, opts),
                        Vec::new(),
                        (laws, point_laws),
                        replay,
                        (k >= 2, Some(1)),
                    )
                })
            };
            let follower = |k: usize, grid: Option<Vec<f64>>, feeds: &mut Vec<Arc<StepFeed>>| {
                let (follow, publish) = (feed(feeds, k - 1), feed(feeds, k));
                let (stream, point_laws) = streamed(follow.clone());
                Running {
                    k,
                    t0: Instant::now(),
                    thread: spawn(k, point_laws, grid, Some(follow), publish),
                    stream,
                }
            };
            let t0 = Instant::now();
            let first = spawn(1, vec![None; nb], None, None, feed(&mut feeds, 1));
            let second = Some(follower(2, None, &mut feeds));
            let (out1, hist1) = match joined(first, &feeds) {
                Ok(v) => v,
                Err(e) => {
                    discard(&feeds[1], second, &feeds);
                    return Err(e);
                }
            };
            self.record_first_pass(&out1, t0, given);
            let nonlinear = match self.select_nonlinear(&hist1) {
                Ok(n) => n,
                Err(e) => {
                    discard(&feeds[1], second, &feeds);
                    return Err(e);
                }
            };
            self.report.converged = !nonlinear.iter().any(|&x| x);
            self.histories.push(hist1);
            if out1.failure.is_some()
                || !nonlinear.iter().any(|&x| x)
                || nonlinear != guess
                || !followable(self.histories.last(), &out1)
            {
                discard(&feeds[1], second, &feeds);
                return self.outer_from(out1, 1, None, &nonlinear, given);
            }
            let (grid, grid_name) = self.replay_grid(given);
            // pass 1 for the comparison with the final pass
            let mut linear = out1.clone();
            linear.newton_starts = None;
            // pass 2 follows pass 1 to the end: its own copy of pass 1's record is the one it needs
            drop(out1);
            let mut running = second;
            let mut next = (max >= 3).then(|| follower(3, grid.clone(), &mut feeds));
            while let Some(pass) = running.take() {
                let k = pass.k;
                let result = joined(pass.thread, &feeds);
                let queried = pass.stream.finish();
                // what pass k − 1 published has been read
                feeds[k - 1].release();
                let (result, queried) = match (result, queried) {
                    (Ok(r), Ok(q)) => (r, q),
                    (Err(e), _) | (_, Err(e)) => {
                        discard(&feeds[k], next, &feeds);
                        return Err(e);
                    }
                };
                let Some(queried) = queried.filter(|_| !feeds[k - 1].follower_stopped()) else {
                    // `followable` said pass k could follow pass k − 1 to the end
                    discard(&feeds[k], next, &feeds);
                    return Err(
                        DynError::FeedAbandoned("a pipelined pass stopped following").into(),
                    );
                };
                let (mut out, h) = result;
                let prev = self.histories.last().expect("pass 1 is recorded");
                let change = relative_change(prev, &h);
                self.report.passes.push(pass_record(
                    k,
                    &out,
                    pass.t0,
                    Some(&change),
                    queried,
                    grid_name,
                ));
                self.histories.push(h);
                if out.failure.is_some() || change.worst < tol || k >= max {
                    if out.failure.is_some() {
                        self.report.converged = false;
                    } else if change.worst < tol {
                        self.report.converged = true;
                    }
                    discard(&feeds[k], next, &feeds);
                    out.newton_starts = None;
                    self.compare_with_linear(&linear, &mut out);
                    return Ok(out);
                }
                if !followable(self.histories.last(), &out) {
                    // pass k + 1 cannot follow pass k to the end: in series from here
                    discard(&feeds[k], next, &feeds);
                    return self.outer_from(out, k, Some(linear), &nonlinear, given);
                }
                // pass k + 1 follows pass k to the end: its own copy of pass k's record is the one it
                // needs, so this one is dropped with `out`
                // a pass held back (below) starts now, behind a finished pass
                running = next
                    .take()
                    .or_else(|| (k < max).then(|| follower(k + 1, grid.clone(), &mut feeds)));
                // pass k + 2 would be discarded if pass k + 1 converges, which the changes so far
                // predict when they contract to under the tolerance (`c_{k+1} ≈ c_k² / c_{k−1}`); it
                // is then held back rather than run beside pass k + 1
                let last_two = &self.report.passes[self.report.passes.len() - 2..];
                let predicted = match (last_two[0].change, last_two[1].change) {
                    (Some(c0), Some(c1)) if c0 > 0.0 => c1 * c1 / c0,
                    _ => f64::INFINITY,
                };
                next = (k + 2 <= max && predicted >= tol)
                    .then(|| follower(k + 2, grid.clone(), &mut feeds));
            }
            unreachable!("the loop returns at pass max_iterations at the latest")
        })
    }
}
