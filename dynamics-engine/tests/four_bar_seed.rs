//! The seed's four-bar mechanism (`scenes/four-bar.json`, 1999 parameters, 2/4/2 cubic elements,
//! EDS, 0.5 s, step control 1e-6). References: the seed paper §4.1 (bar 1 turns at the imposed
//! Ω = 20 rad/s; bar 3 oscillates and never completes a turn; point C peaks at about 3 mm out of
//! plane; EPS forces carry high-frequency noise that the EDS removes).
mod common;
use common::shipped_scene as scene;
use dynamics_engine::output::TimeSeries;
use dynamics_engine::run::{run_scene, RunOptions, RunOutput};
use dynamics_engine::scene::{Scheme, ValidScene};
use std::path::{Path, PathBuf};

fn run(s: &ValidScene) -> RunOutput {
    let out = run_scene(s, &RunOptions::default()).unwrap();
    assert!(out.failure.is_none(), "run failed: {:?}", out.failure);
    out
}

fn col(ts: &TimeSeries, name: &str) -> Vec<f64> {
    ts.column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn four_bar_seed_kinematics_and_peak_out_of_plane_displacement() {
    let s = scene("four-bar.json");
    let out = run(&s);
    let ts = &out.series;
    let phi_a = col(ts, "phi_A");
    let phi_d = col(ts, "phi_D");
    // Bar 1 follows Ω t exactly: the drive is a constraint, satisfied to the Newton tolerance
    // (1e-10 relative to the model size); 1e-8 rad over 10 rad leaves a margin of round-off.
    for (t, p) in ts.t.iter().zip(&phi_a) {
        assert!(
            (p - 20.0 * t).abs() < 1e-8,
            "phi_A({t}) = {p}, expected {}",
            20.0 * t
        );
    }
    // Bar 3 never completes a turn (seed §4.1): its excursion stays below 2π, and it reverses
    // (oscillates) — its rotation rate changes sign at least twice in 0.5 s (the flat
    // configurations at t = 0.0785, 0.2356, 0.3927 s, docs/benchmark-problems.md §1.3).
    let (lo, hi) = phi_d
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    assert!(
        hi - lo < 2.0 * std::f64::consts::PI,
        "bar 3 range {lo}..{hi} rad"
    );
    let mut reversals = 0;
    let mut last_sign = 0.0;
    for w in phi_d.windows(2).zip(ts.t.windows(2)) {
        let rate = (w.0[1] - w.0[0]) / (w.1[1] - w.1[0]);
        // ignore numerically flat stretches
        if rate.abs() > 0.5 {
            let sg = rate.signum();
            if last_sign != 0.0 && sg != last_sign {
                reversals += 1;
            }
            last_sign = sg;
        }
    }
    assert!(reversals >= 2, "bar 3 reversed {reversals} times");
    // Out-of-plane displacement of C: the seed reports a 3 mm maximum (read off its Fig. 4).
    let z = out.summary.sensors["z_C"];
    let peak = z.max.abs().max(z.min.abs());
    eprintln!(
        "four-bar: peak |z_C| = {peak:.4e} m at t = {:.4} s; phi_D in [{lo:.3}, {hi:.3}] rad; {} steps, {} Newton, {:.2} s wall",
        if z.max.abs() >= z.min.abs() { z.t_max } else { z.t_min },
        out.summary.steps,
        out.summary.newton_iterations,
        out.summary.wall_time_s
    );
    // Tolerance: a value read from a figure, with our own choice of initial conditions and of the
    // shear/rotary data the seed does not give: ±35 % (2–4 mm).
    assert!(
        (1.95e-3..4.05e-3).contains(&peak),
        "peak |z_C| = {peak} m, seed: about 3 mm"
    );
    // The EDS never gains energy beyond the driver's work (docs/theory/time-integration.md §6.4); the tolerance
    // is the Newton tolerance times the energy scale.
    let e = out.summary.energy.as_ref().unwrap();
    assert!(
        e.max_step_gain <= 1e-6 * e.max.abs().max(1.0),
        "EDS step energy gain {}",
        e.max_step_gain
    );
}

/// High-frequency content of a uniformly sampled signal: RMS of the residual after a 3-point
/// binomial smoothing, `x_i − (x_{i−1} + 2x_i + x_{i+1})/4`, i.e. a discrete high-pass whose gain
/// is 1 at the Nyquist frequency and ~(ω dt/2)² at low frequency.
fn hf_rms(x: &[f64]) -> f64 {
    let n = x.len();
    let s: f64 = (1..n - 1)
        .map(|i| {
            let r = x[i] - 0.25 * (x[i - 1] + 2.0 * x[i] + x[i + 1]);
            r * r
        })
        .sum();
    (s / (n - 2) as f64).sqrt()
}

#[test]
fn four_bar_eps_forces_are_noisy_eds_forces_smooth() {
    // Seed §4.1 / Bauchau & Bottasso 1999: with the same steps, EPS forces show oscillations of
    // purely numerical origin; the EDS' high-frequency dissipation removes them. Both runs use
    // the same fixed step so that the sampled signals are comparable.
    let base = scene("four-bar.json");
    let mut runs = Vec::new();
    for scheme in [Scheme::Eps, Scheme::Eds] {
        let mut s = base.clone().into_scene();
        s.integrator.scheme = scheme;
        s.integrator.tolerance = None;
        s.integrator.dt = Some(1e-4);
        s.integrator.t_end = Some(0.12);
        runs.push(run(&ValidScene::new(s).unwrap()));
    }
    let f_eps = col(&runs[0].series, "root1_F1");
    let f_eds = col(&runs[1].series, "root1_F1");
    let (h_eps, h_eds) = (hf_rms(&f_eps), hf_rms(&f_eds));
    let range = f_eds.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
    eprintln!(
        "four-bar root1_F1 high-frequency RMS: EPS {h_eps:.4e} N, EDS {h_eds:.4e} N (ratio {:.1}); |F1| max {range:.4e} N",
        h_eps / h_eds
    );
    for c in [
        "root1_F2", "root1_F3", "root1_M1", "root1_M2", "root1_M3", "mid2_F1",
    ] {
        let (a, b) = (
            hf_rms(&col(&runs[0].series, c)),
            hf_rms(&col(&runs[1].series, c)),
        );
        eprintln!("  {c}: EPS {a:.3e}, EDS {b:.3e} (ratio {:.1})", a / b);
    }
    // The seed's observation, made a number: at least 10x more high-frequency content in EPS.
    assert!(h_eps > 10.0 * h_eds, "EPS {h_eps} vs EDS {h_eds}");
    if let Ok(dir) = std::env::var("VAMFLEX_FIGURE_DIR") {
        write_comparison(&PathBuf::from(dir), &runs[0], &runs[1]);
    } else {
        write_comparison(Path::new(env!("CARGO_TARGET_TMPDIR")), &runs[0], &runs[1]);
    }
}

fn high_pass(x: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; x.len()];
    for i in 1..x.len() - 1 {
        r[i] = x[i] - 0.25 * (x[i - 1] + 2.0 * x[i] + x[i + 1]);
    }
    r
}

fn write_comparison(dir: &Path, eps: &RunOutput, eds: &RunOutput) {
    use dynamics_engine::output::figures::{draw, Figure, Series};
    std::fs::create_dir_all(dir).unwrap();
    let a = col(&eps.series, "root1_F1");
    let b = col(&eds.series, "root1_F1");
    let eps_vs_eds = |file: &str, title: &str, y_label: &str, ya: &[f64], yb: &[f64]| {
        draw(
            &dir.join(file),
            &Figure {
                title: title.into(),
                x_label: "t [s]".into(),
                y_label: y_label.into(),
                series: vec![
                    Series {
                        label: "EPS".into(),
                        t: &eps.series.t,
                        y: ya,
                    },
                    Series {
                        label: "EDS".into(),
                        t: &eds.series.t,
                        y: yb,
                    },
                ],
            },
            1200,
            700,
        )
        .unwrap();
    };
    eps_vs_eds(
        "four-bar-eps-vs-eds-root1_F1.png",
        "four-bar: axial force at the root of bar 1, fixed dt = 1e-4 s",
        "root1_F1 [N]",
        &a,
        &b,
    );
    let (ha, hb) = (high_pass(&a), high_pass(&b));
    eprintln!(
        "high-pass extremes: EPS {:.3e}, EDS {:.3e}",
        ha.iter().fold(0.0f64, |m, x| m.max(x.abs())),
        hb.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    );
    let mut ts = dynamics_engine::output::TimeSeries::new(vec![
        "eps_root1_F1".into(),
        "eds_root1_F1".into(),
    ]);
    for (k, t) in eps.series.t.iter().enumerate() {
        ts.push(*t, vec![a[k], b.get(k).copied().unwrap_or(f64::NAN)]);
    }
    ts.write_csv(&dir.join("four-bar-eps-vs-eds-root1_F1.csv"))
        .unwrap();
    eps_vs_eds(
        "four-bar-eps-vs-eds-root1_F1-high-frequency.png",
        "four-bar root1_F1, high-frequency part x_i - (x_i-1 + 2x_i + x_i+1)/4",
        "high-pass root1_F1 [N]",
        &ha,
        &hb,
    );
}
