//! Step-size control (docs/theory/step-control.md §8.2) on the free-flying beam of docs/benchmark-problems.md §3: the global
//! error must fall as the target falls, the step count must follow the controller's design
//! (local error ∝ Δt³ ⇒ steps ∝ tol^(−1/3)), and energy stays conserved (EPS) / decaying (EDS) with
//! variable steps.
mod common;
use dynamics_engine::*;
use nalgebra::Vector3;

/// The free beam of docs/benchmark-problems.md §3: 3 linear elements, w0 the uniform part of the angular velocity.
fn free_beam() -> (Model, Vec<NodeId>) {
    common::free_beam(3, ElementOrder::Linear, true)
}

fn run(integ: &Integrator) -> (Vec<Vector3<f64>>, SimStats, f64, bool) {
    let (mut m, nodes) = free_beam();
    let mut watch = common::EnergyWatch::new(m.energies().total(), 1e-13);
    let st = simulate(&mut m, integ, &mut |v| {
        watch.observe(v.energies.total());
        Ok(())
    })
    .unwrap();
    (
        nodes.iter().map(|&n| m.position(n)).collect(),
        st,
        watch.max_de,
        watch.monotone,
    )
}

#[test]
fn step_control_error_and_step_count_follow_the_target() {
    for scheme in [Scheme::Eps, Scheme::Eds] {
        let mut fine = Integrator::new(scheme, 0.5, 1.0 / 4096.0);
        fine.newton_tol = 1e-12;
        let (xr, _, _, _) = run(&fine);
        let mut rows = Vec::new();
        for tol in [1e-3, 1e-4, 1e-5] {
            let mut integ = Integrator::new(scheme, 0.5, 1e-3).with_tolerance(tol);
            integ.newton_tol = 1e-12;
            let (x, st, de, mono) = run(&integ);
            let err = x
                .iter()
                .zip(&xr)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            println!(
                "{scheme:?} tol {tol:e}: {} steps, {} rejected, dt [{:.2e}, {:.2e}], max nodal error {err:.2e}, max |E-E0|/E0 {de:.1e}",
                st.steps, st.rejected, st.dt_min, st.dt_max
            );
            match scheme {
                Scheme::Eps => assert!(de < 1e-9),
                Scheme::Static => unreachable!(),
                Scheme::Eds => assert!(mono),
            }
            rows.push((st.steps as f64, err));
        }
        for w in rows.windows(2) {
            let (s0, e0) = w[0];
            let (s1, e1) = w[1];
            // 10x smaller target: steps x 10^(1/3) = 2.15 by design; error x 10^(-2/3) = 0.22 for a
            // second-order scheme with steps ∝ tol^(-1/3)
            let sr = s1 / s0;
            println!("   steps ratio {sr:.2}, error ratio {:.3}", e1 / e0);
            assert!((1.6..3.0).contains(&sr), "steps ratio {sr}");
            assert!(e1 / e0 < 0.5, "error ratio {}", e1 / e0);
        }
    }
}
