//! Stress tests of numerical stability. The long ones are `#[ignore]`d;
//! run them with
//!     cargo test -p dynamics-engine --release --test stress_dynamics -- --ignored --nocapture
//! References: conservation laws (EPS: total energy minus the work of the loads and drivers is
//! constant, docs/theory/time-integration.md §5.3; EDS: it never increases, §6.4) and a fine-step reference
//! solution for the low modes.
use dynamics_engine::run::{run_scene, RunOptions, RunOutput};
use dynamics_engine::scene::{Scene, Scheme, ValidScene};
use serde_json::{json, Value};
use std::path::Path;

/// Deterministic generator (SplitMix64) so the sweep is reproducible without extra crates.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
    fn log_uniform(&mut self, lo_exp: f64, hi_exp: f64) -> f64 {
        10f64.powf(self.uniform(lo_exp, hi_exp))
    }
    fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
                self.uniform(-1.0, 1.0),
            ];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if n > 0.1 && n <= 1.0 {
                return [v[0] / n, v[1] / n, v[2] / n];
            }
        }
    }
}

fn diag(v: [f64; 6]) -> Value {
    let mut m = vec![vec![0.0; 6]; 6];
    for i in 0..6 {
        m[i][i] = v[i];
    }
    json!(m)
}

fn run(scene: &Value) -> RunOutput {
    let s = ValidScene::from_json(&scene.to_string()).unwrap();
    run_scene(
        &s,
        &RunOptions {
            figures: false,
            ..Default::default()
        },
    )
    .unwrap()
}

/// A free beam with random properties (axial-to-bending stiffness ratio EA L²/EI over six
/// decades, bending anisotropy ×10, mass ×100), a random initial spin and velocity, and a random
/// constant dead force at the tip.
fn random_free_beam(rng: &mut Rng, scheme: &str) -> (Value, f64) {
    let l = rng.uniform(0.5, 2.0);
    let ei = rng.log_uniform(0.0, 3.0);
    let ratio = rng.log_uniform(0.0, 6.0);
    let ea = ratio * ei / (l * l);
    let ei3 = ei * rng.log_uniform(-1.0, 1.0);
    let m = rng.log_uniform(-1.0, 1.0);
    // rotary inertia of a solid section with the same radius of gyration, r² = EI/EA
    let ri = m * ei / ea;
    let ri3 = m * ei3 / ea;
    let k = diag([ea, 0.4 * ea, 0.4 * ea, 0.8 * ei.min(ei3), ei, ei3]);
    let mm = diag([m, m, m, ri + ri3, ri, ri3]);
    // first free-free bending frequency 22.4 sqrt(EI/(m L⁴)) of the softer direction
    let w1 = 22.4 * (ei.min(ei3) / (m * l.powi(4))).sqrt();
    let dt = 2.0 * std::f64::consts::PI / w1 / 25.0;
    let spin = rng.uniform(0.0, 2.0) * w1;
    let w = rng.unit();
    let f = rng.log_uniform(-2.0, 0.0) * ei / (l * l);
    let fd = rng.unit();
    let scene = json!({
        "name": "random free beam",
        "bodies": [{"name": "b", "points": [[0, 0, 0], [l, 0, 0]], "elements": 2, "order": 2,
                    "e2": [0, 1, 0], "section": {"stiffness": k, "mass": mm}}],
        "loads": [{"type": "nodal_load", "body": "b", "point": [l, 0, 0],
                   "force": [f * fd[0], f * fd[1], f * fd[2]]}],
        "initial_conditions": {"bodies": [{"body": "b", "about": [l / 2.0, 0, 0],
            "angular_velocity": [spin * w[0], spin * w[1], spin * w[2]],
            "velocity": [0.1 * spin * l * w[1], 0.0, 0.0]}]},
        "integrator": {"scheme": scheme, "t_end": 25.0 * dt, "dt": dt},
        "sensors": [{"name": "energy", "type": "energy"}]
    });
    (scene, ratio)
}

/// Largest departure of the balance E − W from its initial value `initial` over the accepted steps of
/// `out`, relative to the energy scale `scale` (the quantity the EPS conserves, docs/theory/time-integration.md).
fn balance_drift(out: &RunOutput, initial: f64, scale: f64) -> f64 {
    let bal: Vec<f64> = out.steps.iter().map(|s| s.energy_total - s.work).collect();
    bal.iter().map(|b| (b - initial).abs()).fold(0.0, f64::max) / scale
}

#[test]
fn random_sweep_eps_conserves_and_eds_never_gains_energy() {
    let mut rng = Rng(20261215);
    let n = 100;
    let mut worst_eps: f64 = 0.0;
    let mut worst_eds: f64 = 0.0;
    let mut failures = Vec::new();
    for i in 0..n {
        let state = rng.0;
        for scheme in ["eps", "eds"] {
            let mut r = Rng(state);
            let (scene, ratio) = random_free_beam(&mut r, scheme);
            let out = run(&scene);
            if let Some(f) = &out.failure {
                failures.push(format!("scene {i} ({scheme}, EA L²/EI = {ratio:.2e}): {f}"));
                continue;
            }
            let e = out.summary.energy.clone().unwrap();
            // energy scale: the largest of the initial energy and the work of the load
            let scale = e.max.abs().max(e.external_work.abs()).max(1e-300);
            let drift = balance_drift(&out, e.initial, scale);
            if scheme == "eps" {
                worst_eps = worst_eps.max(drift);
                // EPS: E − W constant to the Newton tolerance (1e-10 on the corrections);
                // 1e-8 relative over the run is the bound.
                assert!(
                    drift < 1e-8,
                    "scene {i} EPS drift {drift:e} (EA L²/EI = {ratio:.2e})"
                );
            } else {
                let gain = e.max_step_gain / scale;
                worst_eds = worst_eds.max(gain);
                // EDS: no step may increase E − W beyond Newton-tolerance round-off.
                assert!(
                    gain < 1e-9,
                    "scene {i} EDS gained {gain:e} in one step (EA L²/EI = {ratio:.2e})"
                );
            }
        }
        rng.next();
    }
    eprintln!(
        "random sweep: {n} scenes x 2 schemes; worst EPS drift {worst_eps:.2e}, worst EDS step gain {worst_eds:.2e}; {} failures",
        failures.len()
    );
    assert!(failures.is_empty(), "runs that failed: {failures:#?}");
}

/// A cantilever (clamped, 4 quadratic elements) under a suddenly applied tip force: it vibrates
/// about the static deflection, mostly in its first bending mode. The axial and shear modes
/// are 300-1000x faster; EDS steps 40x larger than the shortest axial period must stay bounded
/// and reproduce the first-mode response of a fine-step run.
fn cantilever(dt: f64, scheme: &str) -> Value {
    json!({
        "name": "cantilever step load",
        "bodies": [{"name": "b", "points": [[0, 0, 0], [1, 0, 0]], "elements": 4, "order": 2, "e2": [0, 1, 0],
            "section": {"stiffness": diag([1e6, 4e5, 4e5, 0.8, 1.0, 1.0]), "mass": diag([1.0, 1.0, 1.0, 2e-6, 1e-6, 1e-6])}}],
        "joints": [{"name": "root", "type": "clamp", "bodies": ["ground", "b"], "point": [0, 0, 0]}],
        "loads": [{"type": "nodal_load", "body": "b", "point": [1, 0, 0], "force": [0, 0.03, 0]}],
        "integrator": {"scheme": scheme, "t_end": 3.6, "dt": dt},
        "sensors": [{"name": "tip", "type": "point_displacement", "body": "b", "point": [1, 0, 0], "components": ["y"]}]
    })
}

#[test]
fn eds_with_steps_far_above_the_highest_period_is_bounded_and_accurate_on_the_first_mode() {
    // First bending mode of a cantilever: ω1 = 1.8751² sqrt(EI/(m L⁴)) = 3.516 rad/s, T1 = 1.787 s.
    // Axial: ω = (π/2) sqrt(EA/m)/L = 1571 rad/s, T = 4.0e-3 s (and higher for the mesh modes).
    // Static tip deflection F L³/(3 EI) = 0.01 m: the motion oscillates between 0 and ~0.02 m.
    let coarse = run(&cantilever(0.02, "eds"));
    let fine = run(&cantilever(0.001, "eds"));
    assert!(
        coarse.failure.is_none() && fine.failure.is_none(),
        "{:?} {:?}",
        coarse.failure,
        fine.failure
    );
    let yc = coarse.series.column("tip").unwrap();
    let yf = fine.series.column("tip").unwrap();
    let amp = yf.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
    // bounded: never beyond the fine run's extreme by more than 5 %
    let maxc = yc.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
    assert!(
        maxc.is_finite() && maxc < 1.05 * amp,
        "coarse max {maxc}, fine max {amp}"
    );
    // accurate on the first mode: compare at the coarse times (every 20th fine sample).
    // EDS phase error at ω1 dt = 0.07 is ~(ω dt)²/12 per radian ≈ 4e-4: over 2 periods
    // (12.6 rad) ≈ 5e-3 rad, i.e. ~0.5 % of the amplitude; bound 3 % of the amplitude.
    let mut err: f64 = 0.0;
    for (k, &t) in coarse.series.t.iter().enumerate() {
        let j = (t / 0.001).round() as usize;
        if j < yf.len() {
            err = err.max((yc[k] - yf[j]).abs());
        }
    }
    eprintln!("large EDS steps: max tip error {err:.3e} m vs amplitude {amp:.3e} m");
    assert!(
        err < 0.03 * amp,
        "coarse vs fine max error {err} (amplitude {amp})"
    );
}

fn four_bar(scheme: Scheme, t_end: f64) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/four-bar.json");
    let mut s = Scene::from_file(&p).unwrap();
    s.integrator.scheme = scheme;
    s.integrator.t_end = Some(t_end);
    s.integrator.output_interval = Some(1e-3);
    s
}

fn check_long_run(scheme: Scheme) {
    let mut s = four_bar(scheme, 50.0);
    if scheme == Scheme::Eps {
        // EPS keeps the high-frequency content the EDS removes, so its step controller at 1e-6
        // takes ~8e4 steps per simulated second (measured over 0.1 s): 50 s would be 4e6 steps.
        // Fixed dt = 1e-4 s (5e5 steps, ~20 min CPU in release) tests the same stability claims.
        s.integrator.tolerance = None;
        s.integrator.dt = Some(1e-4);
    }
    let out = run_scene(
        &ValidScene::new(s).unwrap(),
        &RunOptions {
            figures: false,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(out.failure.is_none(), "{:?}", out.failure);
    let sm = &out.summary;
    eprintln!(
        "four-bar 50 s {:?}: {} steps ({} rejected), dt {:?}..{:?}, {} Newton, {:.1} s wall, max constraint violation {:?}, energy {:?}",
        scheme, sm.steps, sm.rejected_steps, sm.dt_min, sm.dt_max, sm.newton_iterations, sm.wall_time_s,
        sm.max_constraint_violation, sm.energy
    );
    for (name, st) in &sm.sensors {
        assert_eq!(st.non_finite, 0, "{name} has non-finite samples");
    }
    // no step-size collapse: the smallest accepted step stays above 1e-9 s (the 0.5 s run's
    // smallest steps are ~1e-6 s)
    assert!(sm.dt_min.unwrap() > 1e-9, "dt_min {:?}", sm.dt_min);
    // constraint drift bounded: end-of-step violations stay at the Newton tolerance level
    assert!(sm.max_constraint_violation.unwrap() < 1e-8);
    let e = sm.energy.as_ref().unwrap();
    let scale = e.max.abs().max(e.driver_work.abs());
    match scheme {
        // EPS: E − W_driver constant to the Newton tolerance over the whole run
        Scheme::Eps => {
            let drift = balance_drift(&out, e.initial, scale);
            assert!(drift < 1e-6, "EPS balance drift {drift}");
        }
        // EDS: E − W_driver never increases
        _ => assert!(
            e.max_step_gain <= 1e-9 * scale,
            "EDS step gain {}",
            e.max_step_gain
        ),
    }
}

#[test]
#[ignore = "long: four-bar 50 s EDS (cargo test --release --test stress_dynamics -- --ignored)"]
fn stress_four_bar_50s_eds() {
    check_long_run(Scheme::Eds);
}

#[test]
#[ignore = "long: four-bar 50 s EPS (cargo test --release --test stress_dynamics -- --ignored)"]
fn stress_four_bar_50s_eps() {
    check_long_run(Scheme::Eps);
}
