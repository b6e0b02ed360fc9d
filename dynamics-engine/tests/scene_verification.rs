//! The shipped verification scenes (`scenes/*.json`) run through the scene → model → sensor path
//! and are checked against closed forms and published values (references in each test).
mod common;
use common::shipped_scene as scene;
use dynamics_engine::run::{run_scene, RunOptions, RunOutput};
use dynamics_engine::scene::ValidScene;

fn run(s: &ValidScene) -> RunOutput {
    let out = run_scene(
        s,
        &RunOptions {
            figures: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(out.failure.is_none(), "run failed: {:?}", out.failure);
    out
}

fn last(out: &RunOutput, col: &str) -> f64 {
    *out.series.column(col).unwrap().last().unwrap()
}

#[test]
fn rollup_scene_closes_the_circle() {
    // M = 2π EI/L bends the cantilever into a full circle: the tip returns to the root, tip
    // displacement (−L, 0, 0) (Simo & Vu-Quoc 1986; docs/benchmark-problems.md §2.1). Cubic elements interpolate
    // the circle with an error O(h⁴); the issue asks for 1e-6 relative with enough elements.
    let out = run(&scene("cantilever-rollup.json"));
    let l = 10.0;
    let (ux, uy, uz) = (
        last(&out, "tip_x"),
        last(&out, "tip_y"),
        last(&out, "tip_z"),
    );
    eprintln!("roll-up tip displacement ({ux:.9}, {uy:.3e}, {uz:.3e}) m");
    assert!((ux + l).abs() < 1e-6 * l, "ux = {ux}");
    assert!(
        uy.abs() < 1e-6 * l && uz.abs() < 1e-9 * l,
        "uy = {uy}, uz = {uz}"
    );
    // mid-span on the circle of radius L/(2π), half-way round: (0, 2R, 0) − (L/2, 0, 0)
    let r = l / (2.0 * std::f64::consts::PI);
    let (mx, my) = (last(&out, "mid_x"), last(&out, "mid_y"));
    assert!(
        (mx + l / 2.0).abs() < 1e-6 * l && (my - 2.0 * r).abs() < 1e-6 * l,
        "mid ({mx}, {my})"
    );
}

#[test]
fn bathe_bolourchi_scene_matches_the_published_tip_displacement() {
    // Published tip displacement for 600 lb (Bathe & Bolourchi 1979, via OpenFAST r-test / Kynema,
    // docs/benchmark-problems.md §2.2), in the scene's axes: (−23.5, −13.4, 53.4) in; the issue asks for 1 %.
    let out = run(&scene("bathe-bolourchi.json"));
    let inch = 0.0254;
    let u = [
        last(&out, "tip_x"),
        last(&out, "tip_y"),
        last(&out, "tip_z"),
    ];
    let reference = [-23.5 * inch, -13.4 * inch, 53.4 * inch];
    let norm = reference.iter().map(|x| x * x).sum::<f64>().sqrt();
    eprintln!(
        "Bathe-Bolourchi tip displacement ({:.2}, {:.2}, {:.2}) in",
        u[0] / inch,
        u[1] / inch,
        u[2] / inch
    );
    for k in 0..3 {
        // 1 % of the displacement magnitude per component (the published values have 3 digits)
        assert!(
            (u[k] - reference[k]).abs() < 0.01 * norm,
            "component {k}: {} vs {}",
            u[k],
            reference[k]
        );
    }
}

#[test]
fn pendulum_scene_has_the_closed_form_period() {
    // Small-amplitude period of a uniform rod pivoted at one end, including the sections' rotary
    // inertia: T = 2π sqrt(I_O / (m L g L/2)), I_O = m L³/3 + ρI33 L (scene description).
    let s = scene("pendulum.json");
    let out = run(&s);
    let (m, l, g, ri): (f64, f64, f64, f64) = (1.0, 1.0, 9.81, 1e-6);
    let t_exact =
        2.0 * std::f64::consts::PI * ((m * l * l * l / 3.0 + ri * l) / (m * g * l / 2.0)).sqrt();
    // period from the upward zero crossings of phi_O (linear interpolation between samples)
    let phi = out.series.column("phi_O").unwrap();
    let t = &out.series.t;
    let mut crossings = Vec::new();
    for i in 1..phi.len() {
        if phi[i - 1] < 0.0 && phi[i] >= 0.0 {
            crossings.push(t[i - 1] + (t[i] - t[i - 1]) * (-phi[i - 1]) / (phi[i] - phi[i - 1]));
        }
    }
    assert!(
        crossings.len() >= 2,
        "need two upward crossings, got {crossings:?}"
    );
    let period = crossings[1] - crossings[0];
    eprintln!("pendulum period {period:.7} s, closed form {t_exact:.7} s");
    // EPS (trapezoidal-like) period error ≈ (ω dt)²/12 = 1.2e-6; linear interpolation of the
    // crossing ≈ (ω dt)² θ0-level; the beam's flexibility (EI = 1e6) shifts T by < 1e-6.
    assert!(
        (period - t_exact).abs() < 2e-5 * t_exact,
        "period {period} vs {t_exact}"
    );
    // constraint violations at the end of every step below 1e-10 of the bar length
    assert!(out.summary.max_constraint_violation.unwrap() < 1e-10);
    // EPS: energy conserved (no driver; gravity is in the total)
    let e = out.summary.energy.as_ref().unwrap();
    assert!((e.max - e.min).abs() < 1e-8 * (e.max.abs() + e.initial.abs()).max(1e-3));
}

#[test]
fn free_spinning_beam_scene_conserves_energy_over_ten_thousand_steps() {
    // No loads, no joints: EPS conserves the total energy to the Newton tolerance; the issue's
    // bound is a relative drift below 1e-8 over 1e4 steps.
    let out = run(&scene("free-spinning-beam.json"));
    assert_eq!(out.summary.steps, 10_000);
    let e = out.summary.energy.as_ref().unwrap();
    let drift = (e.max - e.min) / e.initial;
    eprintln!("free spinning beam: energy drift {drift:.3e} over 1e4 steps");
    assert!(drift < 1e-8, "drift {drift}");
}

#[test]
fn every_joint_kind_builds_and_an_eps_chain_conserves_energy() {
    // A chain hung from the ground with each joint kind once (clamp, rigid, spherical, flexible,
    // revolute, driven revolute held at φ = 0) falling under gravity. Reference: conservation of
    // T + V_strain + V_gravity under EPS (docs/theory/time-integration.md §5.3) — joints do no work (§4) and a
    // drive held at constant φ does none either. Tolerance: the Newton tolerance 1e-12 times 100
    // steps, relative to the energy exchanged.
    let d = |v: [f64; 6]| {
        let mut m = vec![vec![0.0; 6]; 6];
        for i in 0..6 {
            m[i][i] = v[i];
        }
        serde_json::json!(m)
    };
    let sec = serde_json::json!({"stiffness": d([1e5, 4e4, 4e4, 50.0, 80.0, 80.0]), "mass": d([1.0, 1.0, 1.0, 2e-3, 1e-3, 1e-3])});
    let bodies: Vec<serde_json::Value> = (0..6)
        .map(|k| {
            let x0 = 0.5 * k as f64;
            serde_json::json!({"name": format!("b{k}"), "points": [[x0, 0, 0], [x0 + 0.5, 0, 0]],
                "elements": 1, "order": 2, "e2": [0, 1, 0], "section": sec})
        })
        .collect();
    let p = |k: usize| serde_json::json!([0.5 * k as f64, 0, 0]);
    let scene = serde_json::json!({
        "name": "joint chain",
        "bodies": bodies,
        "joints": [
            {"name": "J0", "type": "clamp", "bodies": ["ground", "b0"], "point": p(0)},
            {"name": "J1", "type": "rigid", "bodies": ["b0", "b1"], "point": p(1)},
            {"name": "J2", "type": "spherical", "bodies": ["b1", "b2"], "point": p(2)},
            {"name": "J3", "type": "flexible", "bodies": ["b2", "b3"], "point": p(3),
             "stiffness": d([1e5, 1e5, 1e5, 20.0, 20.0, 20.0])},
            {"name": "J4", "type": "revolute", "bodies": ["b3", "b4"], "point": p(4), "axis": [0, 0, 1]},
            {"name": "J5", "type": "driven_revolute", "bodies": ["b4", "b5"], "point": p(5), "axis": [0, 1, 0],
             "phi": {"kind": "constant_rate", "rate": 0.0}}
        ],
        "loads": [{"type": "gravity", "g": [0, -9.81, 0]}],
        "integrator": {"scheme": "eps", "t_end": 0.1, "dt": 1e-3, "newton_tolerance": 1e-12},
        "sensors": [{"name": "phi4", "type": "joint_rotation", "joint": "J4"},
                    {"name": "phi5", "type": "joint_rotation", "joint": "J5"},
                    {"name": "energy", "type": "energy"}]
    });
    let s = ValidScene::from_json(&scene.to_string()).unwrap();
    let out = run(&s);
    let e = out.summary.energy.as_ref().unwrap();
    let exchanged = out.summary.sensors["energy_kinetic"].max;
    assert!(
        exchanged > 1e-3,
        "the chain must move (kinetic energy {exchanged} J)"
    );
    let drift = (e.max - e.min) / exchanged;
    eprintln!("joint chain: kinetic energy up to {exchanged:.4e} J, total energy spread {drift:.2e} of it");
    assert!(drift < 1e-8, "energy spread {drift:e}");
    // the held drive keeps φ5 = 0 (constraint to the Newton tolerance)
    let phi5 = out.series.column("phi5").unwrap();
    assert!(
        phi5.iter().all(|p| p.abs() < 1e-9),
        "phi5 {:?}",
        phi5.last()
    );
    assert!(out.summary.max_constraint_violation.unwrap() < 1e-9);
}
