//! A run's grid, Newton starts and Gauss-point strains handed to a run that follows it while it is still
//! running: the `outer` coupling passes in a pipeline (`crate::run::coupling`), pass k + 1 a few steps
//! behind pass k on the other core (docs/theory/coupling.md §3).
//!
//! The publishing run records a step's Newton start when it accepts the step, each factorization when it
//! first iterates on it, and (the caller, through [`StepFeed::publish_row`]) the strains of the accepted
//! state after that. A follower asks for everything up to a time `t` and waits until a row at or after `t`
//! is published (or the feed has ended), so it reads exactly the records a finished run would hand it:
//! all steps that start before `t` and all factorizations first used at or before it.
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard};

use super::replay::{CarriedFactor, NewtonStarts, StartStep};

/// How a [`StepFeed`] ended, if it has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FeedEnd {
    /// The publishing run goes on.
    #[default]
    Open,
    /// The publishing run reached its end time: nothing more will be published.
    Finished,
    /// The publishing run failed, or its follower is no longer wanted: a follower stops at its next
    /// step ([`crate::model::DynError::FeedAbandoned`]).
    Abandoned,
}

/// The Gauss-point strains of one accepted state of the publishing run, as its caller records them:
/// `strains[body][point]` = `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]` in section axes at time `t` (s).
#[derive(Debug, Clone)]
pub struct StrainRow {
    pub t: f64,
    pub strains: Vec<Vec<[f64; 6]>>,
}

/// What one run publishes for the run that follows it (module docs). Shared by the two threads.
#[derive(Debug, Default)]
pub struct StepFeed {
    state: Mutex<FeedState>,
    changed: Condvar,
    /// The follower gave up on its own (a record it cannot follow step by step): its run must be
    /// made again on the finished record.
    follower_stopped: AtomicBool,
}

#[derive(Debug, Default)]
pub(super) struct FeedState {
    pub starts: NewtonStarts,
    pub rows: Vec<StrainRow>,
    pub end: FeedEnd,
}

impl FeedState {
    /// Time of the last published row (−∞ before the first).
    pub fn last_t(&self) -> f64 {
        self.rows.last().map_or(f64::NEG_INFINITY, |r| r.t)
    }
}

impl StepFeed {
    pub fn new() -> Self {
        Self::default()
    }

    fn lock(&self) -> MutexGuard<'_, FeedState> {
        // a panic while holding the lock leaves consistent data (each publication is one push)
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub(super) fn publish_factor(&self, f: CarriedFactor) {
        self.lock().starts.push_factor(f);
    }

    pub(super) fn publish_step(&self, s: StartStep) {
        self.lock().starts.push_step(s);
    }

    /// Publishes the strains of an accepted state (times strictly increasing) and wakes the follower.
    pub fn publish_row(&self, row: StrainRow) {
        self.lock().rows.push(row);
        self.changed.notify_all();
    }

    /// The publishing run reached its end time.
    pub fn finish(&self) {
        let mut st = self.lock();
        if st.end == FeedEnd::Open {
            st.end = FeedEnd::Finished;
        }
        drop(st);
        self.changed.notify_all();
    }

    /// The publishing run failed, or the follower is not wanted any more: the follower stops.
    pub fn abandon(&self) {
        self.lock().end = FeedEnd::Abandoned;
        self.changed.notify_all();
    }

    pub fn end(&self) -> FeedEnd {
        self.lock().end
    }

    /// Whether the follower gave up on its own (`crate::model::DynError::FeedAbandoned` without an
    /// abandoned feed): its run is not the one a finished record gives.
    pub fn follower_stopped(&self) -> bool {
        self.follower_stopped.load(Ordering::Acquire)
    }

    pub(super) fn stop_following(&self) {
        self.follower_stopped.store(true, Ordering::Release);
    }

    /// Frees what was published (the follower has ended; its factorizations may be large). The end
    /// stays.
    pub fn release(&self) {
        let mut st = self.lock();
        st.starts = NewtonStarts::default();
        st.rows = Vec::new();
    }

    /// Waits until `ready(time of the last row)` holds or the feed has ended, and returns the state.
    pub(super) fn wait(&self, ready: impl Fn(f64) -> bool) -> MutexGuard<'_, FeedState> {
        let mut st = self.lock();
        while st.end == FeedEnd::Open && !ready(st.last_t()) {
            st = self.changed.wait(st).unwrap_or_else(|p| p.into_inner());
        }
        st
    }

    /// Copies the rows from index `from` on into `out`, first waiting until a row at or after `t` is
    /// published or the feed has ended; returns how the feed stands.
    pub fn rows_through(&self, t: f64, from: usize, out: &mut Vec<StrainRow>) -> FeedEnd {
        let st = self.wait(|last| last >= t);
        if let Some(rows) = st.rows.get(from..) {
            out.extend_from_slice(rows);
        }
        st.end
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    fn row(t: f64) -> StrainRow {
        StrainRow {
            t,
            strains: vec![vec![[t; 6]]],
        }
    }

    /// A follower asking for time t gets every row up to the first one at or after t, however the two
    /// threads interleave, and is released by the end of the feed when no such row comes.
    #[test]
    fn a_follower_waits_for_the_row_it_needs_and_is_released_at_the_end() {
        let feed = Arc::new(StepFeed::new());
        let publisher = {
            let feed = feed.clone();
            std::thread::spawn(move || {
                for k in 0..50 {
                    feed.publish_row(row(k as f64 * 0.1));
                    if k % 7 == 0 {
                        std::thread::yield_now();
                    }
                }
                feed.finish();
            })
        };
        let mut got = Vec::new();
        for k in 0..50 {
            let t = k as f64 * 0.1;
            let from = got.len();
            let end = feed.rows_through(t, from, &mut got);
            assert!(got.last().unwrap().t >= t, "row for t = {t} (end {end:?})");
        }
        publisher.join().unwrap();
        assert_eq!(got.len(), 50);
        assert!(got.windows(2).all(|w| w[1].t > w[0].t));
        // past the last row: the finished feed answers at once
        assert_eq!(feed.rows_through(99.0, 50, &mut got), FeedEnd::Finished);
        assert_eq!(got.len(), 50);
    }

    /// Abandoning wakes a follower that waits for a row that will never come.
    #[test]
    fn abandoning_releases_a_waiting_follower() {
        let feed = Arc::new(StepFeed::new());
        feed.publish_row(row(0.0));
        let waiter = {
            let feed = feed.clone();
            std::thread::spawn(move || {
                let mut out = Vec::new();
                feed.rows_through(1.0, 0, &mut out)
            })
        };
        std::thread::sleep(std::time::Duration::from_millis(20));
        feed.abandon();
        assert_eq!(waiter.join().unwrap(), FeedEnd::Abandoned);
        // a later finish does not undo the abandonment
        feed.finish();
        assert_eq!(feed.end(), FeedEnd::Abandoned);
    }
}
