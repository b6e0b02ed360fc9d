//! `dynamics-engine bench`: the four-bar time-against-error table.
//!
//! Runs the scene (EDS, 0.5 s) with step-control targets 1e-3 … 1e-7 and with fixed steps, and
//! reports wall time, accepted steps, Newton iterations, the peak out-of-plane displacement of C
//! (`max |z_C|`) and its error against a converged reference of our own: the same scene at step
//! control 1e-8 (the last digit of which is checked by comparing with the 1e-7 run).
//! Build with `--release`: `cargo run --release -p dynamics-engine -- bench --out bench/dynamics-four-bar.md`.
use crate::cli::{load_scene, CliError};
use dynamics_engine::run::{run_scene, RunOptions};
use dynamics_engine::scene::ValidScene;
use std::fmt::Write as _;
use std::path::Path;

/// One row of the table.
#[derive(Debug, Clone)]
pub struct BenchRow {
    pub label: String,
    pub wall_s: f64,
    pub steps: usize,
    pub rejected: usize,
    pub newton: usize,
    pub peak_z_c: f64,
    pub failure: Option<String>,
}

/// Run `scene` with the given step control (`tolerance`) or fixed step (`dt`).
pub fn bench_one(
    scene: &ValidScene,
    label: &str,
    tolerance: Option<f64>,
    dt: Option<f64>,
) -> Result<BenchRow, CliError> {
    let mut sc = scene.clone().into_scene();
    sc.integrator.tolerance = tolerance;
    if dt.is_some() {
        sc.integrator.dt = dt;
    }
    sc.integrator.output_interval = Some(sc.integrator.t_end.unwrap_or(1.0));
    let out = run_scene(&ValidScene::new(sc)?, &RunOptions::default())?;
    let z = out.summary.sensors.get("z_C");
    let peak = z.map(|s| s.max.abs().max(s.min.abs())).unwrap_or(f64::NAN);
    Ok(BenchRow {
        label: label.into(),
        wall_s: out.summary.wall_time_s,
        steps: out.summary.steps,
        rejected: out.summary.rejected_steps,
        newton: out.summary.newton_iterations,
        peak_z_c: peak,
        failure: out.failure,
    })
}

/// The full table as Markdown.
pub fn run(scene_path: &Path, out: Option<&Path>, quick: bool) -> Result<(), CliError> {
    let scene = load_scene(scene_path)?;
    let (tols, dts, ref_tol): (Vec<f64>, Vec<f64>, f64) = if quick {
        (vec![1e-3, 1e-4], vec![1e-4], 1e-5)
    } else {
        (
            vec![1e-3, 1e-4, 1e-5, 1e-6, 1e-7],
            vec![1e-4, 5e-5, 2.5e-5],
            1e-8,
        )
    };
    shared::cli_output::eprint_line(&format!(
        "bench: reference run at tolerance {ref_tol:e} ..."
    ));
    let reference = bench_one(
        &scene,
        &format!("reference, tolerance {ref_tol:e}"),
        Some(ref_tol),
        None,
    )?;
    let mut rows = Vec::new();
    for &t in &tols {
        shared::cli_output::eprint_line(&format!("bench: tolerance {t:e} ..."));
        rows.push(bench_one(
            &scene,
            &format!("step control {t:e}"),
            Some(t),
            None,
        )?);
    }
    for &dt in &dts {
        shared::cli_output::eprint_line(&format!("bench: fixed dt {dt:e} ..."));
        rows.push(bench_one(
            &scene,
            &format!("fixed dt {dt:e} s"),
            None,
            Some(dt),
        )?);
    }
    let mut md = String::new();
    let _ = writeln!(
        md,
        "### Four-bar (`{}`), {} 0.5 s: time against error\n",
        scene_path.display(),
        scene.integrator.scheme.label()
    );
    let _ = writeln!(
        md,
        "Reference: {} → peak |z_C| = {:.6e} m ({} steps, {:.2} s wall{}).\n",
        reference.label,
        reference.peak_z_c,
        reference.steps,
        reference.wall_s,
        reference
            .failure
            .as_deref()
            .map(|f| format!(", FAILED: {f}"))
            .unwrap_or_default()
    );
    let _ = writeln!(
        md,
        "| run | wall [s] | steps | rejected | Newton iterations | peak abs z_C [m] | error vs reference [m] | relative error |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let err = (r.peak_z_c - reference.peak_z_c).abs();
        let _ = writeln!(
            md,
            "| {} | {:.3} | {} | {} | {} | {:.6e} | {:.2e} | {:.2e} |{}",
            r.label,
            r.wall_s,
            r.steps,
            r.rejected,
            r.newton,
            r.peak_z_c,
            err,
            err / reference.peak_z_c.abs(),
            r.failure
                .as_deref()
                .map(|f| format!(" failed: {f}"))
                .unwrap_or_default()
        );
    }
    if !quick {
        // Mesh refinement at the scene's tolerance: the same peak under finer meshes and another
        // element order says whether 2/4/2 cubic is converged in space.
        let tol = scene.integrator.tolerance.unwrap_or(1e-6);
        let _ = writeln!(
            md,
            "\nMesh refinement at step control {tol:e} (peak |z_C| against the 2/4/2 cubic reference run above):\n"
        );
        let _ = writeln!(md, "| elements (bar 1/2/3) | order | wall [s] | steps | Newton iterations | peak abs z_C [m] | difference [m] |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|");
        for (ne, order) in [
            ([2, 4, 2], 3),
            ([4, 8, 4], 3),
            ([2, 4, 2], 2),
            ([4, 8, 4], 2),
            ([8, 16, 8], 2),
        ] {
            let mut sc = scene.clone().into_scene();
            for (b, n) in sc.bodies.iter_mut().zip(ne) {
                b.elements = n;
                b.order = order;
            }
            let sc = ValidScene::new(sc)?;
            shared::cli_output::eprint_line(&format!("bench: mesh {ne:?} order {order} ..."));
            let r = bench_one(&sc, "mesh", Some(tol), None)?;
            let _ = writeln!(
                md,
                "| {}/{}/{} | {} | {:.3} | {} | {} | {:.6e} | {:.2e} |{}",
                ne[0],
                ne[1],
                ne[2],
                order,
                r.wall_s,
                r.steps,
                r.newton,
                r.peak_z_c,
                (r.peak_z_c - reference.peak_z_c).abs(),
                r.failure
                    .as_deref()
                    .map(|f| format!(" failed: {f}"))
                    .unwrap_or_default()
            );
        }
    }
    match out {
        Some(p) => std::fs::write(p, &md).map_err(|source| CliError::Write {
            path: p.to_path_buf(),
            source,
        })?,
        None => shared::cli_output::print_stdout(&md).map_err(CliError::Stdout)?,
    }
    Ok(())
}
