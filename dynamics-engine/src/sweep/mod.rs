//! Parameter sweeps (docs/sweeps.md): a base scene and parameters written into it at JSON pointers,
//! expanded into runs ([`spec`]: parse, check, expand into a [`ValidSweep`]), each run written to its own
//! folder all or nothing and skipped when it already holds the same scene ([`store`]), the table of the
//! runs' metrics ([`table`]) and its plots ([`plots`]), and the scripts of a Slurm job array ([`slurm`]).
//!
//! Above [`crate::run`]: a run of a sweep is [`crate::run::run_to_dir`] on an expanded scene.
pub mod plots;
pub mod slurm;
pub mod spec;
pub mod store;
pub mod table;

pub use spec::{RunSpec, SweepError, SweepFile, ValidSweep};
pub use store::{Outcome, RunRecord, StoreError};
pub use table::{Row, Status};

use crate::run::{needs_coupling, RunOptions};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// The entries a sweep folder may hold; a folder holding anything else is refused before anything is
/// written, so a mistyped `--out` never mixes a sweep into a user's files.
pub const SWEEP_ENTRIES: [&str; 8] = [
    "sweep.json",
    "runs",
    "sweep.csv",
    "plots",
    "sweep.sbatch",
    "collect.sbatch",
    "submit.sh",
    "slurm",
];

/// The frozen sweep file in a sweep folder: the sweep as given, its scene inline.
pub const SWEEP_JSON: &str = "sweep.json";

/// A failure of a sweep command that is not a fault of one run.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// The sweep folder cannot be used (bad input: the CLI exits 2).
    #[error("--out {}: {why}", .dir.display())]
    Refused { dir: PathBuf, why: String },
    /// The sweep folder already holds another sweep and this process may not replace it.
    #[error("{}: holds another sweep than {}; give a new --out, or run the whole sweep without --index to replace it", .path.display(), .sweep.display())]
    OtherSweep { path: PathBuf, sweep: PathBuf },
    /// The folder's `sweep.json` cannot be read as a sweep.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Plot(#[from] plots::PlotError),
}

impl FolderError {
    /// Bad input rather than a failure while working.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            FolderError::Refused { .. } | FolderError::OtherSweep { .. } | FolderError::Sweep(_)
        )
    }
}

/// Refuse an `out` that is not absent, an empty folder or a sweep folder.
pub fn check_folder(out: &Path) -> Result<(), FolderError> {
    let refuse = |why: String| FolderError::Refused {
        dir: out.to_path_buf(),
        why,
    };
    let meta = match std::fs::symlink_metadata(out) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(refuse(e.to_string())),
    };
    if !meta.is_dir() {
        return Err(refuse("is not a folder".into()));
    }
    for entry in std::fs::read_dir(out).map_err(|e| refuse(e.to_string()))? {
        let name = entry.map_err(|e| refuse(e.to_string()))?.file_name();
        if !SWEEP_ENTRIES.iter().any(|k| name == *k) {
            return Err(refuse(format!(
                "holds '{}', which a sweep does not write; give a new or empty folder",
                name.to_string_lossy()
            )));
        }
    }
    Ok(())
}

/// Write `out/sweep.json` for `sweep` (read from `source`). An identical file is left alone; a different
/// one is replaced when `replace`, else refused ([`FolderError::OtherSweep`]). A new file appears whole
/// or not at all, and without `replace` never over a file another process wrote meanwhile.
pub fn freeze(
    out: &Path,
    sweep: &ValidSweep,
    source: &Path,
    replace: bool,
) -> Result<PathBuf, FolderError> {
    let path = out.join(SWEEP_JSON);
    let text = serde_json::to_string_pretty(&sweep.file).expect("a sweep file serialises") + "\n";
    match std::fs::read_to_string(&path) {
        Ok(old) if old == text => return Ok(path),
        Ok(_) if !replace => {
            return Err(FolderError::OtherSweep {
                path,
                sweep: source.to_path_buf(),
            })
        }
        _ => {}
    }
    std::fs::create_dir_all(out).map_err(store::io_at(out))?;
    if replace {
        crate::output::atomic::write_atomic(&path, text.as_bytes()).map_err(store::io_at(&path))?;
        return Ok(path);
    }
    // written beside, then linked in: the link fails if the name exists, so a file another task wrote
    // first is never replaced
    let tmp = out.join(format!(".{SWEEP_JSON}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, &text).map_err(store::io_at(&tmp))?;
    let linked = std::fs::hard_link(&tmp, &path);
    let _ = std::fs::remove_file(&tmp);
    match linked {
        Ok(()) => Ok(path),
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            match std::fs::read_to_string(&path) {
                Ok(old) if old == text => Ok(path),
                _ => Err(FolderError::OtherSweep {
                    path,
                    sweep: source.to_path_buf(),
                }),
            }
        }
        Err(e) => Err(store::io_at(&path)(e).into()),
    }
}

/// Read the sweep frozen in a sweep folder.
pub fn load_folder(out: &Path) -> Result<ValidSweep, FolderError> {
    Ok(ValidSweep::from_file(&out.join(SWEEP_JSON))?)
}

/// How a sweep runs.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Options of every run (service, limits, cache, figures); `progress` is ignored.
    pub run: RunOptions,
    /// Runs at a time (threads), at least 1.
    pub jobs: usize,
}

/// Run the runs `indices` of `sweep` into `out`, `opts.jobs` at a time, calling `report` after each
/// (from the worker that ran it). Returns the outcomes in index order. Runs with sections from the
/// embedded library (no service) share its cache folder, which one process opens once at a time: those
/// runs take turns.
pub fn run_indices(
    out: &Path,
    sweep: &ValidSweep,
    indices: &[usize],
    opts: &SweepOptions,
    report: &(dyn Fn(&RunSpec, &Outcome) + Sync),
) -> Result<Vec<Outcome>, FolderError> {
    let mut run_opts = opts.run.clone();
    run_opts.progress = false;
    let next = AtomicUsize::new(0);
    let cache_turn = Mutex::new(());
    let results: Mutex<Vec<(usize, Result<Outcome, StoreError>)>> = Mutex::new(vec![]);
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.clamp(1, indices.len().max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = indices.get(k) else { break };
                let run = &sweep.runs[i];
                let _turn = (run_opts.service.is_none() && needs_coupling(&run.scene))
                    .then(|| cache_turn.lock().unwrap_or_else(|p| p.into_inner()));
                let r = store::execute(out, sweep, run, &run_opts);
                if let Ok(o) = &r {
                    report(run, o);
                }
                results
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .push((k, r));
            });
        }
    });
    let mut results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    results.sort_by_key(|(k, _)| *k);
    results
        .into_iter()
        .map(|(_, r)| r.map_err(FolderError::from))
        .collect()
}

/// The table of a sweep folder: `sweep.csv` and the plots written from whatever runs have finished.
#[derive(Debug, Clone)]
pub struct Collected {
    pub rows: Vec<Row>,
    pub plots: Vec<PathBuf>,
}

impl Collected {
    /// Indices of the runs with `status`.
    pub fn with_status(&self, status: Status) -> Vec<usize> {
        self.rows
            .iter()
            .filter(|r| r.status == status)
            .map(|r| r.index)
            .collect()
    }
}

/// Write `out/sweep.csv` and `out/plots/` for `sweep` from the run folders in `out`.
pub fn collect(out: &Path, sweep: &ValidSweep) -> Result<Collected, FolderError> {
    let rows = table::rows(out, sweep);
    table::write_csv(out, sweep, &rows)?;
    let plots = plots::write_plots(out, sweep, &rows)?;
    Ok(Collected { rows, plots })
}
