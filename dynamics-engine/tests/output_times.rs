//! Rows of `timeseries.csv` at requested times (docs/scene-format.md, `integrator.output_interval`) and point
//! sensors in moving frames (docs/scene-format.md, "Sensors in a moving frame"). References: the closed-form
//! small swing of the shipped pendulum (scenes/pendulum.json), the rows of the same run sampled at every
//! step, and a rigid spin (a stiff rod driven at a constant rate from the matching initial velocity), whose
//! tip does not move in the hub's frame.
mod common;
use common::shipped_scene;
use dynamics_engine::run::{run_scene, RunOptions, RunOutput};
use dynamics_engine::scene::ValidScene;
use serde_json::{json, Value};

fn run(v: &Value) -> RunOutput {
    let scene = ValidScene::from_json(&v.to_string()).unwrap();
    let out = run_scene(
        &scene,
        &RunOptions {
            figures: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(out.failure.is_none(), "{:?}", out.failure);
    out
}

/// Small-amplitude swing: φ(t) = (ω0/Ω) sin Ωt with Ω = 2π/T, T = 1.63857 s (the scene's closed form);
/// the tip (L = 1 m, hanging) is displaced by x = L sin φ.
fn phi(t: f64) -> f64 {
    let om = 2.0 * std::f64::consts::PI / 1.63857;
    0.01 / om * (om * t).sin()
}
fn tip_x(t: f64) -> f64 {
    phi(t).sin()
}

/// The pendulum with its sensors: the tip's `x` displacement and the rotation `r3` of its section (the swing
/// angle, the rod being stiff).
fn pendulum() -> Value {
    let mut s = serde_json::to_value(shipped_scene("pendulum.json").into_scene()).unwrap();
    s["sensors"] = json!([
        {"name": "tip", "type": "point_displacement", "body": "rod", "point": [0, -1.0, 0], "components": ["x"]},
        {"name": "rot", "type": "point_rotation", "body": "rod", "point": [0, -1.0, 0], "components": ["r3"]}
    ]);
    s
}

#[test]
fn step_control_rows_are_at_the_requested_times_and_follow_the_closed_form() {
    let mut every = pendulum();
    every["integrator"] = json!({"scheme": "eps", "t_end": 3.3, "dt": 1e-3, "tolerance": 1e-4});
    let mut sampled = every.clone();
    sampled["integrator"]["output_interval"] = json!(0.05);
    let a = run(&every);
    let b = run(&sampled);
    // the output changes nothing in the integration
    assert_eq!(a.steps.len(), b.steps.len());
    let h_max = a.steps.iter().map(|s| s.dt).fold(0.0, f64::max);
    let inside = b
        .series
        .t
        .iter()
        .filter(|t| !a.series.t.contains(t))
        .count();
    assert!(inside > 60, "only {inside} rows fall inside steps");
    let col = b.series.column_index("tip").unwrap();
    let rot = b.series.column_index("rot").unwrap();
    let (mut err_rows, mut err_steps) = (0.0f64, 0.0f64);
    let (mut rot_rows, mut rot_steps) = (0.0f64, 0.0f64);
    assert_eq!(b.series.len(), 67, "t = 0, 0.05, ..., 3.3");
    for (k, (&t, row)) in b.series.t.iter().zip(&b.series.values).enumerate() {
        let want = k as f64 * 0.05;
        assert!(
            t == want || (t - want).abs() <= 1e-9 * 0.05,
            "row {k} at t = {t}, not {want}"
        );
        err_rows = err_rows.max((row[col] - tip_x(t)).abs());
        rot_rows = rot_rows.max((row[rot] - phi(t)).abs());
    }
    let ca = a.series.column_index("tip").unwrap();
    for (&t, row) in a.series.t.iter().zip(&a.series.values) {
        err_steps = err_steps.max((row[ca] - tip_x(t)).abs());
        rot_steps = rot_steps.max((row[ca + 1] - phi(t)).abs());
    }
    let amp = 0.01 / (2.0 * std::f64::consts::PI / 1.63857);
    eprintln!(
        "pendulum, tolerance 1e-4: {} steps up to {h_max:.3} s; |tip_x − closed form| ≤ {err_steps:.2e} m at the steps, \
         {err_rows:.2e} m at the rows (amplitude {amp:.2e} m)",
        a.steps.len()
    );
    eprintln!(
        "pendulum: |r3 − φ| ≤ {rot_steps:.2e} rad at the steps, {rot_rows:.2e} rad at the rows"
    );
    // interpolation adds less than the scheme's own error at the step ends
    assert!(err_rows <= 1.5 * err_steps, "{err_rows:e} vs {err_steps:e}");
    assert!(rot_rows <= 1.5 * rot_steps, "{rot_rows:e} vs {rot_steps:e}");
    assert!(err_rows < 1e-2 * amp);
}

#[test]
fn fixed_steps_that_divide_the_interval_give_the_step_rows_bit_for_bit() {
    let mut every = pendulum();
    every["integrator"]["t_end"] = json!(0.5);
    let mut sampled = every.clone();
    sampled["integrator"]["output_interval"] = json!(0.01);
    let a = run(&every);
    let b = run(&sampled);
    assert_eq!(b.series.len(), 51);
    for (k, (&t, row)) in b.series.t.iter().zip(&b.series.values).enumerate() {
        assert_eq!(t, a.series.t[10 * k], "row {k}");
        assert_eq!(row, &a.series.values[10 * k], "row {k}");
    }
}

/// A stiff rod hanging from the origin, driven about z at 2 rad/s from the matching initial spin.
fn rigid_spin() -> Value {
    let mut s = pendulum();
    s["loads"] = json!([]);
    s["joints"][0]["type"] = json!("driven_revolute");
    s["joints"][0]["phi"] = json!({"kind": "constant_rate", "rate": 2.0});
    s["initial_conditions"]["bodies"][0]["angular_velocity"] = json!([0, 0, 2.0]);
    s["integrator"] = json!({"scheme": "eps", "t_end": 1.0, "dt": 1e-3, "output_interval": 0.01});
    s["sensors"] = json!([
        {"name": "tip", "type": "point_displacement", "body": "rod", "point": [0, -1.0, 0]},
        {"name": "tip_hub", "type": "point_displacement", "body": "rod", "point": [0, -1.0, 0],
         "frame": {"joint": "O"}},
        {"name": "tip_root", "type": "point_displacement", "body": "rod", "point": [0, -1.0, 0],
         "frame": {"body": "rod", "point": [0, 0, 0]}},
        {"name": "rot_hub", "type": "point_rotation", "body": "rod", "point": [0, -1.0, 0],
         "frame": {"joint": "O"}},
        {"name": "rot", "type": "point_rotation", "body": "rod", "point": [0, -1.0, 0]}
    ]);
    s
}

#[test]
fn a_rigidly_spinning_tip_does_not_move_in_the_hub_frame() {
    let out = run(&rigid_spin());
    let col = |c: &str| out.series.column(c).unwrap();
    let big = |c: &str| col(c).iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut global = 0.0f64;
    for (x, y) in col("tip_x").iter().zip(col("tip_y")) {
        global = global.max((x * x + y * y).sqrt());
    }
    // the hub-frame tip moves only by the elastic deflection: along the rod (frame axis 1) the centrifugal
    // stretch ρΩ²L³/(3EA) = 1.33e-9 m (EA = 1e9 N), which the rod, started unstretched, overshoots to twice
    // that; across it and in rotation, the transient of that start, far below the 2 rad of the spin
    let stretch = 4.0 / 3e9;
    let hub = ["tip_hub_x", "tip_hub_y", "tip_hub_z"].map(big);
    let rot_hub = ["rot_hub_r1", "rot_hub_r2", "rot_hub_r3"].map(big);
    eprintln!("rigid spin: global tip displacement up to {global:.3} m, in the hub frame {hub:?} m, rotation {rot_hub:?} rad");
    assert!(global > 1.0, "the rod turns by 2 rad ({global} m)");
    assert!(
        (big("rot_r3") - 2.0).abs() < 1e-9,
        "global rotation reaches 2 rad"
    );
    assert!(
        hub[0] > 1.5 * stretch && hub[0] < 2.1 * stretch,
        "axial tip displacement in the hub frame {:e} m, static stretch {stretch:e} m",
        hub[0]
    );
    assert!(hub[1] < 0.5 * stretch && hub[2] < 0.5 * stretch, "{hub:?}");
    for v in rot_hub {
        assert!(v < 1e-7, "rotation in the hub frame {v:e} rad");
    }
    // the joint's frame is the frame of the rod's root node
    for c in ["x", "y", "z"] {
        assert_eq!(col(&format!("tip_hub_{c}")), col(&format!("tip_root_{c}")));
    }
}
