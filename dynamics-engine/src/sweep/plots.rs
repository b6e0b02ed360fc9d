//! PNG plots of the sweep (docs/sweeps.md): for every metric and every parameter whose values are all
//! numbers, `DIR/plots/METRIC_vs_PARAMETER.png`, the metric against the parameter with one curve per
//! combination of the other parameters' values (the runs that finished with a number).
use super::spec::{cell, ValidSweep};
use super::table::{Row, Status};
use crate::output::figures::{axes, legend, range, register_font, PALETTE};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A plot that could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("plot {}: {message}", .path.display())]
pub struct PlotError {
    pub path: PathBuf,
    pub message: String,
}

/// A file-name part for a metric or parameter name: letters, digits, `-`, `.` and `_` kept, anything
/// else `_` (`/sensors/z_C/max` → `sensors_z_C_max`).
pub fn file_part(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '.' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    s.trim_matches('_').to_string()
}

/// Draw every plot (module doc) into `out/plots/`; returns the files written.
pub fn write_plots(
    out: &Path,
    sweep: &ValidSweep,
    rows: &[Row],
) -> Result<Vec<PathBuf>, PlotError> {
    let dir = out.join("plots");
    let fail = |path: &Path, message: String| PlotError {
        path: path.to_path_buf(),
        message,
    };
    std::fs::create_dir_all(&dir).map_err(|e| fail(&dir, e.to_string()))?;
    register_font().map_err(|m| fail(&dir, m))?;
    let mut written = vec![];
    for (pi, p) in sweep.parameters.iter().enumerate() {
        let xs: Option<Vec<f64>> = sweep.runs.iter().map(|r| r.values[pi].as_f64()).collect();
        let Some(xs) = xs else { continue };
        for (mi, m) in sweep.metrics.iter().enumerate() {
            // curves keyed by the other parameters' values, in the order of the runs
            let mut curves: BTreeMap<usize, (String, Vec<(f64, f64)>)> = BTreeMap::new();
            let mut keys: Vec<String> = vec![];
            for (row, run) in rows.iter().zip(&sweep.runs) {
                let (Status::Ok, Some(y)) = (row.status, row.metrics[mi]) else {
                    continue;
                };
                if !y.is_finite() {
                    continue;
                }
                let label = sweep
                    .parameters
                    .iter()
                    .zip(&run.values)
                    .enumerate()
                    .filter(|(k, _)| *k != pi)
                    .map(|(_, (q, v))| format!("{}={}", q.name, cell(v)))
                    .collect::<Vec<_>>()
                    .join(", ");
                let k = keys.iter().position(|l| *l == label).unwrap_or_else(|| {
                    keys.push(label.clone());
                    keys.len() - 1
                });
                curves
                    .entry(k)
                    .or_insert_with(|| (label, vec![]))
                    .1
                    .push((xs[run.index], y));
            }
            let path = dir.join(format!(
                "{}_vs_{}.png",
                file_part(&m.name),
                file_part(&p.name)
            ));
            draw(&path, &m.name, &p.name, curves.into_values().collect())
                .map_err(|e| fail(&path, e))?;
            written.push(path);
        }
    }
    Ok(written)
}

fn draw(
    path: &Path,
    metric: &str,
    param: &str,
    mut curves: Vec<(String, Vec<(f64, f64)>)>,
) -> Result<(), String> {
    for (_, pts) in &mut curves {
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let all = || curves.iter().flat_map(|(_, p)| p.iter());
    let x = range(all().map(|p| p.0));
    let y = range(all().map(|p| p.1));
    let e = |x: &dyn std::fmt::Display| x.to_string();
    let root = BitMapBackend::new(path, (800, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = axes(
        &root,
        &format!("{metric} against {param}"),
        (param, metric),
        x,
        y,
    )
    .map_err(|x| e(&x))?;
    let labelled = curves.len() > 1 && curves.iter().all(|(l, _)| !l.is_empty());
    for (k, (label, pts)) in curves.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let series = chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(1)))
            .map_err(|x| e(&x))?;
        if labelled {
            series.label(label.as_str()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        }
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(|x| e(&x))?;
    }
    if labelled {
        legend(&mut chart).map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
