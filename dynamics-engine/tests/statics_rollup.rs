//! Static benchmarks: cantilever roll-up under a tip moment (closed form, docs/benchmark-problems.md §2.1, Simo & Vu-Quoc
//! 1986) and the Bathe–Bolourchi 45° bend (published tip displacement, docs/benchmark-problems.md §2.2).
use std::f64::consts::PI;

mod common;
use common::{dead_load, diagonal_law, load_steps, root_clamp, straight};
use dynamics_engine::*;
use nalgebra::{Matrix6, Vector3};

/// Cantilever of length L along x, clamped at the root, dead tip moment M about z; returns the tip position.
fn rollup(n_el: usize, order: ElementOrder, factor: f64, steps: usize) -> (Vector3<f64>, f64, f64) {
    let (l, ei) = (10.0, 2.0);
    let mut m = Model::new();
    let b = m
        .add_beam(BeamSpec {
            name: "cantilever".into(),
            geometry: straight(Vector3::zeros(), Vector3::new(l, 0.0, 0.0), Vector3::y()),
            n_elements: n_el,
            order,
            law: diagonal_law([1e4, 1e4, 1e4, 1.5, ei, ei]),
            mass: Matrix6::identity(),
        })
        .unwrap();
    m.add_joint(root_clamp(b.start)).unwrap();
    let mz = factor * 2.0 * PI * ei / l;
    m.add_load(dead_load(
        b.end,
        Vector3::zeros(),
        Vector3::new(0.0, 0.0, mz),
    ))
    .unwrap();
    solve_static(&mut m, &load_steps(steps)).unwrap();
    (m.position(b.end), mz, ei)
}

#[test]
fn full_circle_rollup_returns_tip_to_root() {
    // M = 2πEI/L bends the beam into a full circle: the tip returns to the root (closed form,
    // docs/benchmark-problems.md §2.1). Requirement: 1e-6 relative to L with enough elements.
    for (n, order) in [(16, ElementOrder::Cubic), (32, ElementOrder::Quadratic)] {
        let (tip, _, _) = rollup(n, order, 1.0, 8);
        let err = tip.norm() / 10.0;
        println!("{n} {order:?} elements: |tip - root|/L = {err:e}");
        assert!(err < 1e-6, "{order:?} x{n}: {err:e}");
    }
}

#[test]
fn partial_rollups_match_closed_form() {
    // Tip of a cantilever under end moment M: x = (EI/M) sin(ML/EI), y = (EI/M)(1 − cos(ML/EI))
    // (constant curvature M/EI; docs/benchmark-problems.md §2.1). 8 cubic elements, tolerance 1e-6 L.
    for f in [0.25, 0.5, 0.75] {
        let (tip, mz, ei) = rollup(8, ElementOrder::Cubic, f, 4);
        let a = mz * 10.0 / ei;
        let exact = Vector3::new(ei / mz * a.sin(), ei / mz * (1.0 - a.cos()), 0.0);
        let err = (tip - exact).norm() / 10.0;
        println!("factor {f}: tip {tip:?} exact {exact:?} err/L {err:e}");
        assert!(err < 1e-6);
    }
}
