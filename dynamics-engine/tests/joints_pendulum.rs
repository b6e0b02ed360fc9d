//! Joints: stiff pendulum period, constraint drift, and the flexible double pendulum of
//! docs/benchmark-problems.md §3 (`run_constraints.py`) with its energy and driver-work numbers.
use std::f64::consts::PI;
use std::sync::Arc;

mod common;
use common::{diag6, diagonal_law as law, joint, straight};
use dynamics_engine::*;
use nalgebra::Vector3;

/// A revolute joint about the global z axis (the pendulums swing in the x–y plane).
fn about_z() -> JointKind {
    JointKind::Revolute { axis: Vector3::z() }
}

#[test]
fn stiff_pendulum_small_amplitude_period() {
    // Compound pendulum: T0 = 2π sqrt(I_O/(m g d)), I_O = ρA L³/3 + ρJ3 L, d = L/2, plus the
    // small-amplitude correction T = T0 (1 + θ0²/16). The quadratic elements' lumped masses are
    // Simpson weights, which integrate r² exactly, so the closed form applies to the discrete model.
    let (l, rho_a, rho_j3, g) = (1.0, 2.0, 1e-3, 9.81);
    let mut m = Model::new();
    let b = m
        .add_beam(BeamSpec {
            name: "pendulum".into(),
            geometry: straight(Vector3::zeros(), Vector3::new(0.0, -l, 0.0), Vector3::x()),
            n_elements: 2,
            order: ElementOrder::Quadratic,
            law: law([1e8, 5e7, 5e7, 1e6, 1e6, 1e6]),
            mass: diag6([rho_a, rho_a, rho_a, 1e-3, 1e-3, rho_j3]),
        })
        .unwrap();
    let pin = m.add_joint(joint("pin", about_z(), None, b.start)).unwrap();
    m.set_gravity(Vector3::new(0.0, -g, 0.0)).unwrap();
    let th0 = 0.02;
    // start at the bottom with the angular velocity of amplitude θ0: ω0 = θ0 Ω
    let i_o = rho_a * l.powi(3) / 3.0 + rho_j3 * l;
    let omega = (rho_a * l * g * l / 2.0 / i_o).sqrt();
    m.set_rigid_velocity(
        &[],
        Vector3::zeros(),
        Vector3::zeros(),
        Vector3::new(0.0, 0.0, th0 * omega),
    )
    .unwrap();
    let t_exact = 2.0 * PI / omega * (1.0 + th0 * th0 / 16.0);
    let mut crossings: Vec<f64> = Vec::new();
    let mut last = (0.0f64, 0.0f64);
    let mut max_viol = 0.0f64;
    let st = simulate(&mut m, &Integrator::eps(2.2 * t_exact, 1e-3), &mut |v| {
        let phi = v.model.joint_rotation(pin).unwrap();
        if v.step > 0 && last.1 > 0.0 && phi <= 0.0 {
            // downward zero crossings, linear interpolation
            crossings.push(last.0 + (v.t - last.0) * last.1 / (last.1 - phi));
        }
        last = (v.t, phi);
        let (p, a) = v.model.constraint_violation();
        max_viol = max_viol.max(p / l).max(a);
        Ok(())
    })
    .unwrap();
    assert!(crossings.len() >= 2, "{crossings:?}");
    let period = crossings[1] - crossings[0];
    let rel = (period - t_exact).abs() / t_exact;
    println!(
        "period {period:.7} s vs closed form {t_exact:.7} s (rel {rel:.1e}); {} steps; max violation {max_viol:.1e}",
        st.steps
    );
    // EPS period error (ωΔt)²/12 ≈ 1e-6 and the zero-crossing interpolation error are far below 1e-4.
    assert!(rel < 1e-4);
    assert!(max_viol < 1e-10);
}

/// The flexible double pendulum of docs/benchmark-problems.md §3: two beams of L = 0.6 along x, 2 linear elements each,
/// EA 200, GA 100, GJ 1, EI 1.5/1, ρJ (0.02, 0.01, 0.01), m = 1, gravity −9.81 along y; revolute to
/// ground at the root (axis z), revolute between the beams with its axis tilted 30° about the beam axis.
fn double_pendulum(driven: bool) -> (Model, Vec<JointId>) {
    let mut m = Model::new();
    let mk = |m: &mut Model, name: &str, x0: f64| {
        m.add_beam(BeamSpec {
            name: name.into(),
            geometry: straight(
                Vector3::new(x0, 0.0, 0.0),
                Vector3::new(x0 + 0.6, 0.0, 0.0),
                Vector3::y(),
            ),
            n_elements: 2,
            order: ElementOrder::Linear,
            law: law([200.0, 100.0, 100.0, 1.0, 1.5, 1.0]),
            mass: diag6([1.0, 1.0, 1.0, 0.02, 0.01, 0.01]),
        })
        .unwrap()
    };
    let b1 = mk(&mut m, "beam1", 0.0);
    let b2 = mk(&mut m, "beam2", 0.6);
    m.set_gravity(Vector3::new(0.0, -9.81, 0.0)).unwrap();
    // Free case: both joints passive. Driven case: the elbow is driven, φ̇ ramping linearly to
    // 4 rad/s over 0.3 s and then constant. (docs/benchmark-problems.md §3 does not say which joint is driven nor the ramp
    // shape; neither the root nor the elbow reading, linear or cosine ramp, reproduces its E_T = 0.2145,
    // so only the balance itself is asserted for the driven case.)
    let j1 = m
        .add_joint(joint("root", about_z(), None, b1.start))
        .unwrap();
    let a = 30f64.to_radians();
    let axis = Vector3::new(0.0, -a.sin(), a.cos());
    let kind = if driven {
        JointKind::DrivenRevolute {
            axis,
            phi: Arc::new(|t: f64| {
                if t < 0.3 {
                    4.0 / 0.3 * t * t / 2.0
                } else {
                    0.6 + 4.0 * (t - 0.3)
                }
            }),
        }
    } else {
        JointKind::Revolute { axis }
    };
    let j2 = m
        .add_joint(JointSpec {
            name: "elbow".into(),
            kind,
            a: Some(b1.end),
            b: b2.start,
        })
        .unwrap();
    if !driven {
        m.set_rigid_velocity(
            &[],
            Vector3::zeros(),
            Vector3::zeros(),
            Vector3::new(0.0, 0.0, 1.5),
        )
        .unwrap();
    }
    (m, vec![j1, j2])
}

#[test]
fn double_pendulum_free_reproduces_prototype() {
    // docs/benchmark-problems.md §3: E0 = 0.681750; EPS |ΔE| per step ≤ 7.1e-15 (prototype); EDS E_T = 0.675525,
    // monotone; |C| ≤ 1.5e-16 at the step ends. Our requirement: violation < 1e-10 (relative to L).
    for scheme in [Scheme::Eps, Scheme::Eds] {
        let (mut m, _) = double_pendulum(false);
        let e0 = m.energies().total();
        assert!((e0 - 0.681750).abs() < 5e-7, "E0 = {e0}");
        let mut prev = e0;
        let mut max_step_de = 0.0f64;
        let mut monotone = true;
        let mut max_viol = 0.0f64;
        let mut integ = Integrator::new(scheme, 0.6, 0.01);
        integ.newton_tol = 1e-12;
        simulate(&mut m, &integ, &mut |v| {
            let e = v.energies.total();
            max_step_de = max_step_de.max((e - prev).abs());
            monotone &= e <= prev + 1e-14;
            prev = e;
            let (p, a) = v.model.constraint_violation();
            max_viol = max_viol.max(p / 0.6).max(a);
            Ok(())
        })
        .unwrap();
        println!("{scheme:?}: E_T = {prev:.6}, max |ΔE| per step {max_step_de:.1e}, monotone {monotone}, max violation {max_viol:.1e}");
        assert!(max_viol < 1e-10);
        match scheme {
            Scheme::Eps => assert!(max_step_de < 1e-12),
            Scheme::Static => unreachable!(),
            Scheme::Eds => {
                assert!(monotone);
                // prototype E_T = 0.675525 (6 digits)
                assert!((prev - 0.675525).abs() < 2e-6, "E_T = {prev}");
            }
        }
    }
}

#[test]
fn driven_double_pendulum_energy_balance_closes() {
    // Energy balance E_f − E_i = λ·E_t per step (docs/theory/beams-and-joints.md §4): EPS closes it to the Newton tolerance
    // (prototype: 7.6e-15 per step); the EDS never gains more than the driver work (docs/theory/time-integration.md §6.4).
    for scheme in [Scheme::Eps, Scheme::Eds] {
        let (mut m, j) = double_pendulum(true);
        let mut prev_e = m.energies().total();
        let mut prev_w = 0.0;
        let mut max_gap = 0.0f64;
        let mut max_viol = 0.0f64;
        let mut integ = Integrator::new(scheme, 0.6, 0.01);
        integ.newton_tol = 1e-12;
        simulate(&mut m, &integ, &mut |v| {
            let e = v.energies.total();
            let w = v.energies.driver_work;
            if v.step > 0 {
                let gap = (e - prev_e) - (w - prev_w);
                match scheme {
                    Scheme::Eps => max_gap = max_gap.max(gap.abs()),
                    Scheme::Static => unreachable!(),
                    Scheme::Eds => max_gap = max_gap.max(gap),
                }
            }
            prev_e = e;
            prev_w = w;
            let (p, a) = v.model.constraint_violation();
            max_viol = max_viol.max(p / 0.6).max(a);
            Ok(())
        })
        .unwrap();
        let phi = m.joint_rotation(j[1]).unwrap();
        println!(
            "{scheme:?} driven: E_T = {prev_e:.6}, W_driver = {prev_w:.6}, max per-step gap {max_gap:.1e}, φ_elbow(T) = {phi:.6}, violation {max_viol:.1e}"
        );
        assert!(max_viol < 1e-10);
        // φ(0.6) = 0.6 + 4·0.3 = 1.8 rad exactly (the drive is a constraint)
        assert!((phi - 1.8).abs() < 1e-9);
        match scheme {
            Scheme::Eps => {
                assert!(max_gap < 1e-11);
                assert!(prev_w.abs() > 0.1, "the drive does work");
            }
            Scheme::Static => unreachable!(),
            Scheme::Eds => {
                // EDS: energy change never exceeds the driver work (docs/theory/time-integration.md §6.4)
                assert!(max_gap <= 1e-13);
                assert!(prev_e < prev_w);
            }
        }
    }
}
