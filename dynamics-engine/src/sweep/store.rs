//! The run store of a sweep folder (docs/sweeps.md, "Folder"): `DIR/runs/NNNN/` holds one run's
//! expanded `scene.json`, its `run.json` (index, hash, parameters, status, error), its outputs in
//! `output/` and, for a failed run, `FAILED`. A run folder is written beside its place
//! (`runs/.NNNN.partial-PID-NANOS`) and renamed into it once complete, so `runs/NNNN/` is either a
//! complete record or absent, and a process working on run I touches no other run's folder.
use super::spec::{RunSpec, ValidSweep};
use crate::output::atomic::{swap_in, unique_sibling};
use crate::output::staging::FAILED;
use crate::run::{run_to_dir, RunOptions};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The record of a finished run (`runs/NNNN/run.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub index: usize,
    /// [`crate::sweep::spec::run_hash`] of the scene the run ran.
    pub hash: String,
    pub engine_version: String,
    pub parameters: BTreeMap<String, serde_json::Value>,
    /// `ok` or `failed`.
    pub status: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    pub wall_time_s: f64,
}

impl RunRecord {
    pub fn ok(&self) -> bool {
        self.status == "ok"
    }
}

/// An I/O failure of the sweep folder.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", .path.display())]
pub struct StoreError {
    pub path: PathBuf,
    pub source: std::io::Error,
}

pub(crate) fn io_at(path: &Path) -> impl Fn(std::io::Error) -> StoreError + '_ {
    move |source| StoreError {
        path: path.to_path_buf(),
        source,
    }
}

/// `DIR/runs/NNNN` (four digits at least).
pub fn run_dir(out: &Path, index: usize) -> PathBuf {
    out.join("runs").join(format!("{index:04}"))
}

/// The record in `dir/run.json`, if there is a readable one.
pub fn read_record(dir: &Path) -> Option<RunRecord> {
    let text = std::fs::read_to_string(dir.join("run.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// What [`execute`] did with a run.
#[derive(Debug, Clone)]
pub enum Outcome {
    /// The run folder already held a successful run of the same scene.
    Skipped(RunRecord),
    /// The run ran (successfully or not) and its folder was replaced.
    Ran(RunRecord),
}

impl Outcome {
    pub fn record(&self) -> &RunRecord {
        match self {
            Outcome::Skipped(r) | Outcome::Ran(r) => r,
        }
    }
}

/// Run `run` of `sweep` into `DIR/runs/NNNN` unless that folder holds a successful run with the same
/// hash (module doc). A run that fails is recorded (`status: failed`, `FAILED`), not returned as an error:
/// the error is only for a folder that cannot be written.
pub fn execute(
    out: &Path,
    sweep: &ValidSweep,
    run: &RunSpec,
    opts: &RunOptions,
) -> Result<Outcome, StoreError> {
    let target = run_dir(out, run.index);
    if let Some(r) = read_record(&target) {
        if r.hash == run.hash && r.ok() {
            return Ok(Outcome::Skipped(r));
        }
    }
    let runs = out.join("runs");
    std::fs::create_dir_all(&runs).map_err(io_at(&runs))?;
    let tmp = unique_sibling(&target, "partial");
    std::fs::create_dir(&tmp).map_err(io_at(&tmp))?;
    let result = (|| {
        let scene_text =
            serde_json::to_string_pretty(&run.scene_json).expect("a JSON value serialises");
        std::fs::write(tmp.join("scene.json"), scene_text + "\n")
            .map_err(io_at(&tmp.join("scene.json")))?;
        let started = std::time::Instant::now();
        let ran = run_to_dir(&run.scene, &tmp.join("output"), opts);
        // the error names the folder the run will have once it is renamed into place
        let error = ran.err().map(|e| {
            e.to_string()
                .replace(['\n', '\r'], " ")
                .replace(&*tmp.to_string_lossy(), &target.to_string_lossy())
        });
        if let Some(e) = &error {
            std::fs::write(tmp.join(FAILED), format!("{e}\n")).map_err(io_at(&tmp.join(FAILED)))?;
        }
        let record = RunRecord {
            index: run.index,
            hash: run.hash.clone(),
            engine_version: env!("CARGO_PKG_VERSION").to_string(),
            parameters: sweep
                .parameters
                .iter()
                .zip(&run.values)
                .map(|(p, v)| (p.name.clone(), v.clone()))
                .collect(),
            status: if error.is_some() { "failed" } else { "ok" }.to_string(),
            error,
            wall_time_s: started.elapsed().as_secs_f64(),
        };
        let json = serde_json::to_string_pretty(&record).expect("a record serialises");
        std::fs::write(tmp.join("run.json"), json + "\n").map_err(io_at(&tmp.join("run.json")))?;
        swap_in(&tmp, &target, &unique_sibling(&target, "old")).map_err(io_at(&target))?;
        Ok(record)
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result.map(Outcome::Ran)
}
