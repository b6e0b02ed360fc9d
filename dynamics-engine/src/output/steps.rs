//! `steps.csv`: one row per accepted step, `t, dt, newton_iterations, rejected, energy_total, work`.
use std::path::Path;

/// One accepted step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    pub t: f64,
    pub dt: f64,
    pub newton_iterations: usize,
    pub rejected: usize,
    /// Total mechanical energy (J).
    pub energy_total: f64,
    /// Driver work + external work + joint-damper work (≤ 0) since t = 0 (J).
    pub work: f64,
}

/// Write `steps` as `steps.csv` (numbers in Rust's shortest round-trip form).
pub fn write_steps(path: &Path, steps: &[StepRecord]) -> Result<(), std::io::Error> {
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
