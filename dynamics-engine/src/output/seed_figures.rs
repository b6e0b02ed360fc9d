//! The seed paper's time-history figures of the four-bar (Figs. 3–8), by the sensor names of
//! docs/cli.md (`phi_A`, `phi_D`, `rot_mid2_r3`, `z_B`, `z_C`, `root1_F1..M3`, `mid2_F1..M3`): one PNG
//! and one CSV (`t`, then the figure's columns) per figure in `figures/seed/`. A figure is drawn when the
//! scene has at least one of its columns.
//!
//! - Fig. 3: relative rotations at A and D and the rotation of the mid-point of bar 2 (rad). The mid-point's
//!   sensor is a rotation vector, which wraps at ±π; its x3 component is unwrapped in time (a jump of more
//!   than π between samples is a wrap, not motion), which for the nearly planar motion is the absolute
//!   in-plane rotation the seed plots.
//! - Fig. 4: out-of-plane displacements of B and C (m).
//! - Figs. 5–8: forces and moments at the root of bar 1 and at mid-span of bar 2, in local (section) axes.
//!
//! With the linear first pass of an `outer` coupling, each figure also carries the linear curves
//! (`NAME (linear)`) and the CSV the linear columns (`NAME_linear`, interpolated linearly onto the final
//! pass's times): the seed's linear-versus-nonlinear comparison.
use super::csv::TimeSeries;
use super::figures::{self, Figure, Series};
use std::path::{Path, PathBuf};

/// `(file stem, title, y label, columns)` of the seed's Figs. 3–8.
pub const SEED_FIGURES: [(&str, &str, &str, &[&str]); 6] = [
    (
        "fig03_rotations",
        "Fig. 3: rotations at A, D and mid-point of bar 2",
        "rotation [rad]",
        &["phi_A", "phi_D", "rot_mid2_r3"],
    ),
    (
        "fig04_out_of_plane_displacements",
        "Fig. 4: out-of-plane displacements at B and C",
        "displacement [m]",
        &["z_B", "z_C"],
    ),
    (
        "fig05_root1_forces",
        "Fig. 5: forces at the root of bar 1 (local axes)",
        "force [N]",
        &["root1_F1", "root1_F2", "root1_F3"],
    ),
    (
        "fig06_root1_moments",
        "Fig. 6: moments at the root of bar 1 (local axes)",
        "moment [N m]",
        &["root1_M1", "root1_M2", "root1_M3"],
    ),
    (
        "fig07_mid2_forces",
        "Fig. 7: forces at mid-span of bar 2 (local axes)",
        "force [N]",
        &["mid2_F1", "mid2_F2", "mid2_F3"],
    ),
    (
        "fig08_mid2_moments",
        "Fig. 8: moments at mid-span of bar 2 (local axes)",
        "moment [N m]",
        &["mid2_M1", "mid2_M2", "mid2_M3"],
    ),
];

/// Columns that are rotation-vector components and are unwrapped for display.
const UNWRAP: [&str; 1] = ["rot_mid2_r3"];

/// Remove the 2π jumps of an angle history (a step of more than π is taken as a wrap).
pub fn unwrap(v: &[f64]) -> Vec<f64> {
    let tau = 2.0 * std::f64::consts::PI;
    let mut out = Vec::with_capacity(v.len());
    let mut offset = 0.0;
    for (i, &x) in v.iter().enumerate() {
        if i > 0 && v[i - 1].is_finite() && x.is_finite() {
            let d = x - v[i - 1];
            if d > std::f64::consts::PI {
                offset -= tau;
            } else if d < -std::f64::consts::PI {
                offset += tau;
            }
        }
        out.push(x + offset);
    }
    out
}

fn column(ts: &TimeSeries, name: &str) -> Option<Vec<f64>> {
    let k = ts.column_index(name)?;
    let v: Vec<f64> = ts.values.iter().map(|r| r[k]).collect();
    Some(if UNWRAP.contains(&name) {
        unwrap(&v)
    } else {
        v
    })
}

/// Linear interpolation of `(t, y)` at `x` (clamped).
fn interp(t: &[f64], y: &[f64], x: f64) -> f64 {
    let k = t.partition_point(|&s| s < x);
    if k == 0 {
        return y[0];
    }
    if k >= t.len() {
        return y[t.len() - 1];
    }
    let w = if t[k] > t[k - 1] {
        (x - t[k - 1]) / (t[k] - t[k - 1])
    } else {
        1.0
    };
    y[k - 1] * (1.0 - w) + y[k] * w
}

/// Write the seed figures present in `ts` (and the `linear` comparison) into `dir`; returns the files.
pub fn write(
    dir: &Path,
    scene_name: &str,
    ts: &TimeSeries,
    linear: Option<&TimeSeries>,
) -> Result<Vec<PathBuf>, String> {
    let mut files = Vec::new();
    for (stem, title, ylabel, cols) in SEED_FIGURES {
        let present: Vec<(&str, Vec<f64>)> = cols
            .iter()
            .filter_map(|c| column(ts, c).map(|v| (*c, v)))
            .collect();
        if present.is_empty() {
            continue;
        }
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let lin: Vec<(&str, Vec<f64>)> = match linear {
            Some(l) => present
                .iter()
                .filter_map(|(c, _)| column(l, c).map(|v| (*c, v)))
                .collect(),
            None => Vec::new(),
        };
        let label = |c: &str| {
            if UNWRAP.contains(&c) {
                format!("{c} (unwrapped)")
            } else {
                c.to_string()
            }
        };
        let mut series: Vec<Series> = present
            .iter()
            .map(|(c, v)| Series {
                label: label(c),
                t: &ts.t,
                y: v,
            })
            .collect();
        let lt = linear.map(|l| l.t.as_slice()).unwrap_or(&[]);
        series.extend(lin.iter().map(|(c, v)| Series {
            label: format!("{} (linear)", label(c)),
            t: lt,
            y: v,
        }));
        let png = dir.join(format!("{stem}.png"));
        figures::draw(
            &png,
            &Figure {
                title: format!("{scene_name} — {title}"),
                x_label: "t [s]".into(),
                y_label: ylabel.into(),
                series,
            },
            1000,
            600,
        )?;
        files.push(png);
        let csv_path = dir.join(format!("{stem}.csv"));
        let io = |e: &dyn std::fmt::Display| format!("{}: {e}", csv_path.display());
        let mut w = ::csv::Writer::from_path(&csv_path).map_err(|e| io(&e))?;
        let mut head = vec!["t".to_string()];
        head.extend(present.iter().map(|(c, _)| c.to_string()));
        head.extend(lin.iter().map(|(c, _)| format!("{c}_linear")));
        w.write_record(&head).map_err(|e| io(&e))?;
        for (k, t) in ts.t.iter().enumerate() {
            let mut row = vec![t.to_string()];
            row.extend(present.iter().map(|(_, v)| v[k].to_string()));
            row.extend(lin.iter().map(|(_, v)| interp(lt, v, *t).to_string()));
            w.write_record(&row).map_err(|e| io(&e))?;
        }
        w.flush().map_err(|e| io(&e))?;
        files.push(csv_path);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_removes_the_wraps_of_a_steady_rotation() {
        // θ(t) = 3t over t ∈ [0, 10] wrapped into (−π, π]; the unwrapped history is 3t again
        let t: Vec<f64> = (0..=1000).map(|i| i as f64 * 0.01).collect();
        let pi = std::f64::consts::PI;
        let wrapped: Vec<f64> = t
            .iter()
            .map(|&t| (3.0 * t + pi).rem_euclid(2.0 * pi) - pi)
            .collect();
        let u = unwrap(&wrapped);
        for (x, y) in t.iter().zip(&u) {
            assert!((3.0 * x - y).abs() < 1e-9, "{x}: {y}");
        }
    }
}
