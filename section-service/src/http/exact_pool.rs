//! The `exact` work of `/stiffness`: single flight per state and a bounded pool (docs/http-api.md,
//! "Limits").
//!
//! - Single flight: a state being evaluated is registered under its full strain key
//!   ([`crate::cache::strain_key`]: section, model, outputs, the strains' bits); a request that needs the
//!   same state waits for that evaluation instead of starting another, and takes its serialized result.
//!   If the evaluation does not deliver (its request was cancelled or failed), the waiters claim the state
//!   again, so that one request's deadline or disconnect never fails another's.
//! - Pool: at most `workers` batches are evaluated at once and at most `queue` more wait for a worker;
//!   beyond that a batch is refused at once (503 with `Retry-After`), before any work.
use axum::body::Bytes;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::{watch, OwnedSemaphorePermit, Semaphore};

/// The result of one state, once its evaluation delivers it.
pub type Flight = watch::Receiver<Option<Bytes>>;

/// What a request is to do for one state: evaluate it (and publish through the sender) or wait.
pub enum Claim {
    Lead(watch::Sender<Option<Bytes>>),
    Follow(Flight),
}

pub struct ExactWork {
    flights: Mutex<HashMap<Box<[u8]>, Flight>>,
    running: Arc<Semaphore>,
    admitted: AtomicUsize,
    max_admitted: usize,
    /// States a request took from another request's evaluation instead of evaluating them.
    pub joined: AtomicU64,
    /// Batches refused because the pool and its queue were full.
    pub rejected: AtomicU64,
    /// Evaluations stopped by their deadline or by their client going away.
    pub cancelled: AtomicU64,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl ExactWork {
    pub fn new(workers: usize, queue: usize) -> Self {
        let workers = workers.max(1);
        ExactWork {
            flights: Mutex::default(),
            running: Arc::new(Semaphore::new(workers)),
            admitted: AtomicUsize::new(0),
            max_admitted: workers + queue,
            joined: AtomicU64::new(0),
            rejected: AtomicU64::new(0),
            cancelled: AtomicU64::new(0),
        }
    }

    /// Claim every key at once: `Lead` for the keys nobody evaluates (now registered as this request's),
    /// `Follow` for the others. The returned guard unregisters the led keys when dropped.
    pub fn claim(self: &Arc<Self>, keys: Vec<Box<[u8]>>) -> (Vec<Claim>, LeadGuard) {
        let mut flights = lock(&self.flights);
        let mut led = Vec::new();
        let claims = keys
            .into_iter()
            .map(|k| match flights.get(&k) {
                Some(rx) => Claim::Follow(rx.clone()),
                None => {
                    let (tx, rx) = watch::channel(None);
                    flights.insert(k.clone(), rx);
                    led.push(k);
                    Claim::Lead(tx)
                }
            })
            .collect();
        (
            claims,
            LeadGuard {
                work: self.clone(),
                keys: led,
            },
        )
    }

    /// Admission to the pool: `None` when `workers + queue` batches are already admitted.
    pub fn admit(self: &Arc<Self>) -> Option<Admission> {
        let prev = self.admitted.fetch_add(1, Ordering::AcqRel);
        if prev >= self.max_admitted {
            self.admitted.fetch_sub(1, Ordering::AcqRel);
            self.rejected.fetch_add(1, Ordering::Relaxed);
            return None;
        }
        Some(Admission { work: self.clone() })
    }

    /// States registered as being evaluated (for tests and metrics).
    pub fn in_flight(&self) -> usize {
        lock(&self.flights).len()
    }
}

/// Unregisters the keys a request leads when dropped: after it published their results, or when it
/// failed or was cancelled (its waiters then see the sender gone and claim the states again).
pub struct LeadGuard {
    work: Arc<ExactWork>,
    keys: Vec<Box<[u8]>>,
}

impl Drop for LeadGuard {
    fn drop(&mut self) {
        let mut flights = lock(&self.work.flights);
        for k in &self.keys {
            flights.remove(k);
        }
    }
}

/// A batch admitted to the pool (running or queued); frees its place when dropped.
pub struct Admission {
    work: Arc<ExactWork>,
}

impl Admission {
    /// Wait for a worker. The permit is owned so that it moves with the blocking task and is released
    /// when the CPU work actually stops, not when the request gives up.
    pub async fn worker(&self) -> OwnedSemaphorePermit {
        self.work
            .running
            .clone()
            .acquire_owned()
            .await
            .expect("the pool's semaphore is never closed")
    }
}

impl Drop for Admission {
    fn drop(&mut self) {
        self.work.admitted.fetch_sub(1, Ordering::AcqRel);
    }
}
