//! Linear oscillator (docs/benchmark-problems.md §3, `run_spectral.py`): for linear problems the EDS is exactly
//! TDG-P1, with spectral radius |R(iΩΔt)|, R(z) = (1 + z/3)/(1 − 2z/3 + z²/6), third order at the step
//! ends; the EPS has spectral radius 1. The oscillator is a unit mass on a unit flexible joint to the
//! ground (Ω = 1 rad/s; the joint is exactly linear for pure translation).
use dynamics_engine::*;
use nalgebra::{Matrix3, Matrix6, Vector3};

fn oscillator() -> (Model, NodeId) {
    let mut m = Model::new();
    let n = m
        .add_node(NodeSpec {
            name: "mass".into(),
            position: Vector3::zeros(),
            triad: Matrix3::identity(),
            mass: Matrix6::identity(),
        })
        .unwrap();
    m.add_joint(JointSpec {
        name: "spring".into(),
        kind: JointKind::Flexible {
            k6: Matrix6::identity(),
        },
        a: None,
        b: n,
    })
    .unwrap();
    // x(t) = sin t
    m.set_velocity(n, Vector3::x(), Vector3::zeros()).unwrap();
    (m, n)
}

fn tdg_radius(wdt: f64) -> f64 {
    // |R(iy)| for R(z) = (1 + z/3)/(1 − 2z/3 + z²/6)
    let y = wdt;
    let num = (1.0 + y * y / 9.0).sqrt();
    let (re, im) = (1.0 - y * y / 6.0, -2.0 * y / 3.0);
    num / (re * re + im * im).sqrt()
}

#[test]
fn eds_is_tdg_p1_on_the_linear_oscillator() {
    // Spectral radius from the asymptotic energy decay per step, E_{n+1}/E_n → ρ².
    for (wdt, proto) in [
        (1.0, 0.9877296),
        (2.0, 0.8744746),
        (5.0, 0.4227437),
        (10.0, 0.2043978),
    ] {
        let (mut m, _) = oscillator();
        let mut e = Vec::new();
        let mut integ = Integrator::eds(80.0 * wdt, wdt);
        integ.newton_tol = 1e-12;
        let st = simulate(&mut m, &integ, &mut |v| {
            e.push(v.energies.total());
            Ok(())
        })
        .unwrap();
        assert_eq!(st.newton_failures, 0);
        // average over the last 20 steps (the amplification matrix is not normal); stop before
        // round-off for the strongly damped cases
        let n_end = if wdt >= 5.0 { 12 } else { e.len() - 1 };
        let rho = (e[n_end] / e[n_end - 10]).powf(1.0 / 20.0);
        println!(
            "Ωdt = {wdt}: measured ρ {rho:.7}, |R_TDG| {:.7}, prototype {proto}",
            tdg_radius(wdt)
        );
        assert!((rho - tdg_radius(wdt)).abs() < 2e-3 * tdg_radius(wdt));
        assert!((tdg_radius(wdt) - proto).abs() < 1e-6);
    }
}

#[test]
fn eds_third_order_and_eps_neutral_on_the_linear_oscillator() {
    let mut prev: Option<f64> = None;
    // prototype global errors at t = 1 for dt = 1/10 ... 1/80: 1.906e-5, 2.391e-6, 2.994e-7, 3.746e-8
    for n in [10usize, 20, 40, 80] {
        let (mut m, node) = oscillator();
        let mut integ = Integrator::eds(1.0, 1.0 / n as f64);
        integ.newton_tol = 1e-12;
        simulate(&mut m, &integ, &mut |_| Ok(())).unwrap();
        let (x, v) = (m.position(node).x, m.velocity(node).x);
        let err = ((x - 1f64.sin()).powi(2) + (v - 1f64.cos()).powi(2)).sqrt();
        let ord = prev.map(|p| (p / err).log2());
        // (the prototype's 1.906e-5 … 3.746e-8 differ from ours by a constant factor 1.37: another
        // error measure or initial state; the order is the checked property)
        println!("EDS dt = 1/{n}: state error at t = 1 {err:.3e}, order {ord:?}");
        if let Some(o) = ord {
            assert!((o - 3.0).abs() < 0.1, "order {o}");
        }
        prev = Some(err);
    }
    // EPS: |R| = 1, energy kept to the Newton tolerance over many periods at Ωdt = 1
    let (mut m, _) = oscillator();
    let e0 = m.energies().total();
    let mut integ = Integrator::eps(200.0, 1.0);
    integ.newton_tol = 1e-12;
    simulate(&mut m, &integ, &mut |_| Ok(())).unwrap();
    let de = (m.energies().total() - e0).abs() / e0;
    println!("EPS Ωdt = 1, 200 steps: |E - E0|/E0 = {de:.1e}");
    assert!(de < 1e-12);
}

/// The EDS states equal the TDG-P1 recursion (docs/theory/time-integration.md §6.1: y_f − y_i = Δt/2 A(y_j + y_f),
/// y_f − y_j = Δt/3 A(y_j + 2y_f)) solved independently as a 4x4 linear system.
#[test]
fn eds_states_equal_the_tdg_p1_recursion() {
    for n in [1usize, 2, 10] {
        let dt = 0.1;
        let (mut m, node) = oscillator();
        let mut integ = Integrator::eds(dt * n as f64, dt);
        integ.newton_tol = 1e-12;
        simulate(&mut m, &integ, &mut |_| Ok(())).unwrap();
        // TDG-P1 for x' = v, v' = -x: unknowns (yj, yf)
        let a = nalgebra::Matrix2::new(0.0, 1.0, -1.0, 0.0);
        let i2 = nalgebra::Matrix2::<f64>::identity();
        let mut big = nalgebra::Matrix4::<f64>::zeros();
        big.fixed_view_mut::<2, 2>(0, 0)
            .copy_from(&(-a * (dt / 2.0)));
        big.fixed_view_mut::<2, 2>(0, 2)
            .copy_from(&(i2 - a * (dt / 2.0)));
        big.fixed_view_mut::<2, 2>(2, 0)
            .copy_from(&(-i2 - a * (dt / 3.0)));
        big.fixed_view_mut::<2, 2>(2, 2)
            .copy_from(&(i2 - a * (2.0 * dt / 3.0)));
        let inv = big.try_inverse().unwrap();
        let mut y = nalgebra::Vector2::new(0.0, 1.0);
        for _ in 0..n {
            let s = inv * nalgebra::Vector4::new(y[0], y[1], 0.0, 0.0);
            y = nalgebra::Vector2::new(s[2], s[3]);
        }
        let (x, v) = (m.position(node).x, m.velocity(node).x);
        println!(
            "n {n}: ours x {x:.12e} v {v:.12e} | TDG x {:.12e} v {:.12e}",
            y[0], y[1]
        );
        assert!((x - y[0]).abs() < 1e-11 && (v - y[1]).abs() < 1e-11);
    }
}
