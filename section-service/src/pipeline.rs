//! One task run beside the calling thread: the two-core pipeline of a single analysis (`analysis`).
//!
//! The task is handed to rayon's global pool and delivers one result. Whoever needs the result first and
//! finds the task not yet started runs it on its own thread, so:
//! - there is never more than one thread per analysis waiting for work of that analysis: the caller only
//!   blocks while a pool thread is actually running the task;
//! - nothing oversubscribes: the extra thread is one of rayon's fixed pool threads. When the pool is busy
//!   (the service analysing many sections at once, law batches, a caller that is itself a pool thread),
//!   the task is simply run by the caller, in the same order as the sequential code;
//! - the result is the same bits either way (the task is the same code on the same data).
//!
//! The job must be `'static` (it may outlive a caller that ran it itself: the pool later finds it
//! taken and does nothing), so it owns its inputs (copies or `Arc`s). In `analysis` the results are
//! the factorization plan and `C`, `M`, `L`; in `saddle`, the factor of a split section's `w1` block.
use std::sync::{Arc, Condvar, Mutex, MutexGuard};

/// CPU time of all threads of this process in ns (sum of the first fields of
/// `/proc/self/task/*/schedstat`), Linux only.
/// Both threads of a pipelined analysis count, so benches report the CPU an analysis really costs.
pub fn process_cpu_ns() -> Option<u64> {
    let mut total = 0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        total += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(total)
}

type Job<B> = Box<dyn FnOnce() -> B + Send>;

struct Inner<B> {
    job: Option<Job<B>>,
    result: Option<B>,
    /// The job panicked on a pool thread.
    failed: bool,
}

struct Shared<B> {
    inner: Mutex<Inner<B>>,
    done: Condvar,
}

impl<B> Shared<B> {
    fn lock(&self) -> MutexGuard<'_, Inner<B>> {
        // a poisoned lock only means another thread panicked while holding it; the data stays consistent
        // (every critical section is a plain field assignment)
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// A task that runs beside the caller (module doc); `B` is its result.
pub struct Beside<B> {
    shared: Arc<Shared<B>>,
}

impl<B: Send + 'static> Beside<B> {
    /// Hand `job` to the pool when `parallel`, else keep it for the caller (who then runs it, in place,
    /// in `result`).
    pub fn start(parallel: bool, job: impl FnOnce() -> B + Send + 'static) -> Self {
        let shared = Arc::new(Shared {
            inner: Mutex::new(Inner {
                job: Some(Box::new(job)),
                result: None,
                failed: false,
            }),
            done: Condvar::new(),
        });
        if parallel {
            let s = shared.clone();
            rayon::spawn(move || {
                let Some(job) = s.lock().job.take() else {
                    return; // the caller already ran it
                };
                let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(job));
                let mut g = s.lock();
                match out {
                    Ok(b) => g.result = Some(b),
                    Err(_) => g.failed = true,
                }
                drop(g);
                s.done.notify_all();
            });
        }
        Beside { shared }
    }

    /// The result: runs the job here if nobody has started it, else waits for the pool thread.
    pub fn result(self) -> B {
        let job = self.shared.lock().job.take();
        if let Some(job) = job {
            return job();
        }
        let mut g = self.shared.lock();
        loop {
            if let Some(b) = g.result.take() {
                return b;
            }
            assert!(!g.failed, "the analysis' helper task panicked");
            g = self.shared.done.wait(g).unwrap_or_else(|e| e.into_inner());
        }
    }
}

/// Whether an analysis with `ndof` unknowns should hand work to a second thread: only when the pool has
/// one, and only when the handed-over work (tens of microseconds and up) is far above the hand-over cost
/// (a few microseconds to wake a pool thread).
pub fn worth_a_second_thread(ndof: usize) -> bool {
    ndof >= PARALLEL_MIN_DOFS && rayon::current_num_threads() > 1
}

/// Below this size (a 5 x 5 Q8 mesh has 288 dofs) one analysis stays on one thread.
pub const PARALLEL_MIN_DOFS: usize = 300;

#[cfg(test)]
mod tests {
    use super::*;

    /// The result arrives whether the job runs on the pool or on the caller (same value: the job is
    /// deterministic), and a job taken by the caller is not run twice.
    #[test]
    fn the_result_arrives_on_either_thread_and_the_job_runs_once() {
        use std::sync::atomic::{AtomicUsize, Ordering};
        for parallel in [false, true] {
            let runs = Arc::new(AtomicUsize::new(0));
            let r = runs.clone();
            let t = Beside::start(parallel, move || {
                r.fetch_add(1, Ordering::SeqCst);
                (1..=10u64).product::<u64>()
            });
            assert_eq!(t.result(), 3_628_800); // 10!
                                               // give a late pool thread the chance to (wrongly) run it again
            std::thread::sleep(std::time::Duration::from_millis(5));
            assert_eq!(runs.load(Ordering::SeqCst), 1);
        }
    }
}
