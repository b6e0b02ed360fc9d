//! The sweep's table (`DIR/sweep.csv`, docs/sweeps.md): one row per run in index order, built from the
//! run folders that hold a run of the sweep's current scene; the others are `missing`.
use super::spec::{cell, ValidSweep};
use super::store::{io_at, read_record, run_dir, StoreError};
use crate::output::staging::FAILED;
use std::path::Path;

/// The state of one run in the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    Ok,
    Failed,
    /// No folder, or one that holds a run of another scene (a changed sweep) or no readable record.
    Missing,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Failed => "failed",
            Status::Missing => "missing",
        }
    }
}

/// One row of `sweep.csv`.
#[derive(Debug, Clone)]
pub struct Row {
    pub index: usize,
    pub status: Status,
    /// One number per metric of the sweep; `None` when the run did not finish or its summary has no
    /// number there.
    pub metrics: Vec<Option<f64>>,
    pub error: Option<String>,
}

/// Read the state of every run of `sweep` from `out`.
pub fn rows(out: &Path, sweep: &ValidSweep) -> Vec<Row> {
    sweep
        .runs
        .iter()
        .map(|run| {
            let dir = run_dir(out, run.index);
            let missing = Row {
                index: run.index,
                status: Status::Missing,
                metrics: vec![None; sweep.metrics.len()],
                error: None,
            };
            let Some(rec) = read_record(&dir).filter(|r| r.hash == run.hash) else {
                return missing;
            };
            if !rec.ok() {
                let error = rec.error.clone().or_else(|| {
                    std::fs::read_to_string(dir.join(FAILED))
                        .ok()
                        .map(|s| s.trim_end().to_string())
                });
                return Row {
                    status: Status::Failed,
                    error,
                    ..missing
                };
            }
            let summary = std::fs::read_to_string(dir.join("output").join("summary.json"))
                .ok()
                .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
            match summary {
                Some(s) => Row {
                    status: Status::Ok,
                    metrics: sweep.metrics.iter().map(|m| m.value(&s)).collect(),
                    ..missing
                },
                None => Row {
                    status: Status::Failed,
                    error: Some("output/summary.json is missing or unreadable".into()),
                    ..missing
                },
            }
        })
        .collect()
}

/// Write `out/sweep.csv`: `index, status`, each parameter, each metric, `error`; numbers in Rust's
/// shortest round-trip form, an empty cell where there is no number. Replaced atomically.
pub fn write_csv(out: &Path, sweep: &ValidSweep, rows: &[Row]) -> Result<(), StoreError> {
    let path = out.join("sweep.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["index".to_string(), "status".to_string()];
    header.extend(sweep.parameters.iter().map(|p| p.name.clone()));
    header.extend(sweep.metrics.iter().map(|m| m.name.clone()));
    header.push("error".into());
    let csv_err = |e: csv::Error| io_at(&path)(std::io::Error::other(e));
    w.write_record(&header).map_err(csv_err)?;
    for (row, run) in rows.iter().zip(&sweep.runs) {
        let mut rec = vec![row.index.to_string(), row.status.as_str().to_string()];
        rec.extend(run.values.iter().map(cell));
        rec.extend(
            row.metrics
                .iter()
                .map(|m| m.map(|x| x.to_string()).unwrap_or_default()),
        );
        rec.push(row.error.clone().unwrap_or_default());
        w.write_record(&rec).map_err(csv_err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| io_at(&path)(std::io::Error::other(e.to_string())))?;
    crate::output::atomic::write_atomic(&path, &bytes).map_err(io_at(&path))
}
