//! Time functions (docs/scene-format.md, "Time functions"): values and derivatives against closed forms
//! written out here, derivatives against central differences of the values, and a crank driven by the
//! half-cosine ramp and held (scenes/crank-cosine-ramp.json): its joint angle follows φ(t) to the Newton
//! tolerance and, under EPS, its energy changes by the drive's work step by step.
mod common;
use common::shipped_scene;
use dynamics_engine::run::{run_scene, RunOptions};
use dynamics_engine::scene::{Interpolation, Scene, Segment, TimeFunction, ValidScene};
use std::f64::consts::PI;

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol * want.abs().max(1.0),
        "{what}: got {got}, want {want} (tolerance {tol})"
    );
}

/// Compare `f` with closed forms `(f, f', f'')` at `ts`.
fn against(what: &str, f: &TimeFunction, ts: &[f64], exact: impl Fn(f64) -> [f64; 3]) {
    for &t in ts {
        let got = f.eval(t);
        let want = exact(t);
        for k in 0..3 {
            close(&format!("{what} d{k} at t = {t}"), got[k], want[k], 1e-12);
        }
        close(
            &format!("{what} value() at t = {t}"),
            f.value(t),
            want[0],
            1e-12,
        );
    }
}

/// Central differences of the value and of the rate against the analytic rate and acceleration
/// (O(h²) with h = 1e-5: ~1e-9 of the function's scale).
fn finite_differences(what: &str, f: &TimeFunction, ts: &[f64], tol: f64) {
    let h = 1e-5;
    for &t in ts {
        let d1 = (f.value(t + h) - f.value(t - h)) / (2.0 * h);
        let d2 = (f.rate(t + h) - f.rate(t - h)) / (2.0 * h);
        close(&format!("{what} rate at {t}"), f.rate(t), d1, tol);
        close(
            &format!("{what} acceleration at {t}"),
            f.acceleration(t),
            d2,
            tol,
        );
    }
}

fn cosine_ramp() -> TimeFunction {
    TimeFunction::CosineRamp {
        target: -PI,
        duration: 2.0,
        initial: 0.0,
    }
}

#[test]
fn cosine_ramp_is_the_issues_crank_drive_and_holds() {
    // φ(t) = −(π/2)(1 − cos(πt/T)), T = 2 s, then −π
    let tt = 2.0;
    let f = cosine_ramp();
    against("cosine_ramp", &f, &[0.1, 0.5, 1.0, 1.7, 1.999], |t| {
        let k = PI / tt;
        [
            -(PI / 2.0) * (1.0 - (k * t).cos()),
            -(PI / 2.0) * k * (k * t).sin(),
            -(PI / 2.0) * k * k * (k * t).cos(),
        ]
    });
    against("cosine_ramp held", &f, &[2.0, 3.0, 100.0], |_| {
        [-PI, 0.0, 0.0]
    });
    against("cosine_ramp before", &f, &[-1.0], |_| [0.0, 0.0, 0.0]);
    finite_differences("cosine_ramp", &f, &[0.3, 1.0, 1.9], 1e-8);
}

#[test]
fn harmonic_is_the_sine_with_offset_and_phase() {
    let f = TimeFunction::Harmonic {
        amplitude: 0.3,
        frequency: 1.5,
        phase: 0.4,
        offset: -0.2,
    };
    let w = 2.0 * PI * 1.5;
    against("harmonic", &f, &[0.0, 0.13, 0.7, 2.2], |t| {
        [
            -0.2 + 0.3 * (w * t + 0.4).sin(),
            0.3 * w * (w * t + 0.4).cos(),
            -0.3 * w * w * (w * t + 0.4).sin(),
        ]
    });
    finite_differences("harmonic", &f, &[0.05, 0.6, 1.3], 1e-8);
}

#[test]
fn hermite_table_with_slopes_reproduces_a_cubic_and_without_a_quadratic() {
    // Hermite interpolation with exact slopes is exact for cubics (non-uniform knots)
    let p = |t: f64| {
        [
            1.0 + 2.0 * t - t * t + 0.5 * t * t * t,
            2.0 - 2.0 * t + 1.5 * t * t,
            -2.0 + 3.0 * t,
        ]
    };
    let times = vec![0.0, 0.4, 1.0, 1.3, 2.5];
    let f = TimeFunction::Table {
        values: times.iter().map(|&t| p(t)[0]).collect(),
        derivatives: Some(times.iter().map(|&t| p(t)[1]).collect()),
        times: times.clone(),
        interpolation: Interpolation::CubicHermite,
    };
    against("table with slopes", &f, &[0.1, 0.4, 0.77, 1.2, 2.4999], p);
    // without slopes: the three-point slope is exact for a quadratic at the inner knots, so the
    // intervals between inner knots reproduce it
    let q = |t: f64| [3.0 - t + 0.7 * t * t, -1.0 + 1.4 * t, 1.4];
    let g = TimeFunction::Table {
        values: times.iter().map(|&t| q(t)[0]).collect(),
        derivatives: None,
        times,
        interpolation: Interpolation::CubicHermite,
    };
    against("table, estimated slopes", &g, &[0.45, 0.9, 1.1, 1.25], q);
    // outside the knots: the end values, held
    against("table before", &g, &[-1.0], |_| [3.0, 0.0, 0.0]);
    against("table after", &g, &[3.0], |_| [q(2.5)[0], 0.0, 0.0]);
    finite_differences("table", &f, &[0.2, 0.7, 1.9], 1e-7);
}

#[test]
fn linear_table_is_the_broken_line() {
    let f = TimeFunction::Table {
        times: vec![0.0, 1.0, 3.0],
        values: vec![0.0, 2.0, 1.0],
        derivatives: None,
        interpolation: Interpolation::Linear,
    };
    against("linear table", &f, &[0.25, 1.0, 2.0], |t| {
        if t < 1.0 {
            [2.0 * t, 2.0, 0.0]
        } else {
            [2.0 - 0.5 * (t - 1.0), -0.5, 0.0]
        }
    });
}

#[test]
fn piecewise_and_delay_run_their_parts_on_local_clocks() {
    // a cosine ramp to −π over 2 s, then from t = 3 a harmonic wobble about −π
    let f = TimeFunction::Piecewise {
        segments: vec![
            Segment {
                start: 0.0,
                function: cosine_ramp(),
            },
            Segment {
                start: 3.0,
                function: TimeFunction::Harmonic {
                    amplitude: 0.1,
                    frequency: 1.0,
                    phase: 0.0,
                    offset: -PI,
                },
            },
        ],
    };
    let ramp = cosine_ramp();
    for t in [0.5, 1.5, 2.5, 2.999] {
        assert_eq!(f.eval(t), ramp.eval(t), "segment 0 at {t}");
    }
    let w = 2.0 * PI;
    against("piecewise segment 1", &f, &[3.0, 3.2, 4.9], |t| {
        let s = t - 3.0;
        [
            -PI + 0.1 * (w * s).sin(),
            0.1 * w * (w * s).cos(),
            -0.1 * w * w * (w * s).sin(),
        ]
    });
    let d = TimeFunction::Delay {
        delay: 0.5,
        function: Box::new(TimeFunction::ConstantRate {
            rate: 2.0,
            phi0: 1.0,
        }),
    };
    against("delay before", &d, &[0.0, 0.49], |_| [1.0, 0.0, 0.0]);
    against("delay after", &d, &[0.5, 1.5], |t| {
        [1.0 + 2.0 * (t - 0.5), 2.0, 0.0]
    });
}

#[test]
fn smooth_ramp_derivatives_match_its_closed_form_and_differences() {
    // docs/benchmark-problems.md §2.4: phi and its rate are continuous at t = T_s; rate reaches w_s
    let f = TimeFunction::SmoothRamp {
        rate: 4.0,
        ramp_time: 15.0,
    };
    let eps = 1e-9;
    assert!((f.value(15.0 - eps) - f.value(15.0 + eps)).abs() < 1e-7);
    close("rate at T", f.rate(15.0 - eps), 4.0, 1e-7);
    against("smooth_ramp", &f, &[3.0, 7.5], |t| {
        let w = 2.0 * PI / 15.0;
        [
            4.0 / 15.0 * (0.5 * t * t + ((w * t).cos() - 1.0) / (w * w)),
            4.0 / 15.0 * (t - (w * t).sin() / w),
            4.0 / 15.0 * (1.0 - (w * t).cos()),
        ]
    });
    finite_differences("smooth_ramp", &f, &[3.0, 9.0, 20.0], 1e-7);
    finite_differences(
        "ramp",
        &TimeFunction::Ramp { t_rise: 2.0 },
        &[0.5, 1.5, 3.0],
        1e-8,
    );
    finite_differences(
        "triangle",
        &TimeFunction::Triangle {
            t_peak: 1.0,
            t_end: 3.0,
        },
        &[0.5, 2.0, 4.0],
        1e-8,
    );
}

#[test]
fn scene_time_functions_round_trip_through_json() {
    // what a scene writes (a sweep's expanded scene) parses back to the same function
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/crank-cosine-ramp.json"),
    )
    .unwrap();
    let mut scene = Scene::from_json(&text).unwrap();
    scene.joints[0].phi = Some(TimeFunction::Delay {
        delay: 0.25,
        function: Box::new(TimeFunction::Piecewise {
            segments: vec![Segment {
                start: 0.0,
                function: TimeFunction::Table {
                    times: vec![0.0, 1.0],
                    values: vec![0.0, 1.0],
                    derivatives: Some(vec![0.0, 0.0]),
                    interpolation: Interpolation::CubicHermite,
                },
            }],
        }),
    });
    let again = Scene::from_json(&serde_json::to_string(&scene).unwrap()).unwrap();
    assert_eq!(again, scene);
    ValidScene::new(again).unwrap();
}

#[test]
fn crank_follows_the_cosine_ramp_and_its_energy_changes_by_the_drive_work() {
    let scene = shipped_scene("crank-cosine-ramp.json");
    let out = run_scene(
        &scene,
        &RunOptions {
            figures: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(out.failure.is_none(), "{:?}", out.failure);
    let t = out.series.t.clone();
    let phi = out.series.column("phi_O").unwrap();
    let tt = 1.0;
    let mut worst = 0.0f64;
    for (t, phi) in t.iter().zip(&phi) {
        let want = if *t < tt {
            -(PI / 2.0) * (1.0 - (PI * t / tt).cos())
        } else {
            -PI
        };
        worst = worst.max((phi - want).abs());
    }
    eprintln!("crank: |φ − φ(t)| ≤ {worst:.2e} rad over {} rows", t.len());
    assert!(worst < 1e-9, "joint angle off the drive by {worst:e} rad");
    assert_eq!(*t.last().unwrap(), 1.5);
    // E − W_drive constant step by step (EPS, Newton tolerance 1e-12)
    let mut prev = out.summary.energy.as_ref().unwrap().initial;
    let mut gap = 0.0f64;
    let mut w_max = 0.0f64;
    for s in &out.steps {
        let bal = s.energy_total - s.work;
        gap = gap.max((bal - prev).abs());
        prev = bal;
        w_max = w_max.max(s.work.abs());
    }
    eprintln!("crank: drive work up to {w_max:.4} J, largest step change of E − W {gap:.2e} J");
    assert!(
        w_max > 0.5,
        "the drive does work against gravity ({w_max} J)"
    );
    assert!(
        gap < 1e-9 * w_max,
        "energy balance off by {gap:e} J in a step"
    );
}
