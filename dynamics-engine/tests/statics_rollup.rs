//! Static benchmarks: cantilever roll-up under a tip moment (closed form, dynamics.md §2.1, Simo & Vu-Quoc
//! 1986) and the Bathe–Bolourchi 45° bend (published tip displacement, dynamics.md §2.2).
use std::f64::consts::PI;
use std::sync::Arc;

use dynamics_engine::*;
use nalgebra::{Matrix6, Vector3, Vector6};
use vamflex_law::LinearLaw;

fn law(c: [f64; 6]) -> Arc<LinearLaw> {
    Arc::new(LinearLaw {
        k6: Matrix6::from_diagonal(&Vector6::from_column_slice(&c)),
    })
}

/// Cantilever of length L along x, clamped at the root, dead tip moment M about z; returns the tip position.
fn rollup(n_el: usize, order: ElementOrder, factor: f64, steps: usize) -> (Vector3<f64>, f64, f64) {
    let (l, ei) = (10.0, 2.0);
    let mut m = Model::new();
    let b = m
        .add_beam(BeamSpec {
            name: "cantilever".into(),
            geometry: BeamGeometry::Straight {
                start: Vector3::zeros(),
                end: Vector3::new(l, 0.0, 0.0),
                e2: Vector3::y(),
            },
            n_elements: n_el,
            order,
            law: law([1e4, 1e4, 1e4, 1.5, ei, ei]),
            mass: Matrix6::identity(),
        })
        .unwrap();
    m.add_joint(JointSpec {
        name: "root".into(),
        kind: JointKind::Clamp,
        a: None,
        b: b.start,
    })
    .unwrap();
    let mz = factor * 2.0 * PI * ei / l;
    m.add_load(LoadSpec {
        node: b.end,
        force: Vector3::zeros(),
        moment: Vector3::new(0.0, 0.0, mz),
        follower_moment: Vector3::zeros(),
        scale: None,
    })
    .unwrap();
    solve_static(
        &mut m,
        &StaticOptions {
            load_steps: steps,
            ..Default::default()
        },
    )
    .unwrap();
    (m.position(b.end), mz, ei)
}

#[test]
fn full_circle_rollup_returns_tip_to_root() {
    // M = 2πEI/L bends the beam into a full circle: the tip returns to the root (closed form,
    // dynamics.md §2.1). Requirement: 1e-6 relative to L with enough elements.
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
    // (constant curvature M/EI; dynamics.md §2.1). 8 cubic elements, tolerance 1e-6 L.
    for f in [0.25, 0.5, 0.75] {
        let (tip, mz, ei) = rollup(8, ElementOrder::Cubic, f, 4);
        let a = mz * 10.0 / ei;
        let exact = Vector3::new(ei / mz * a.sin(), ei / mz * (1.0 - a.cos()), 0.0);
        let err = (tip - exact).norm() / 10.0;
        println!("factor {f}: tip {tip:?} exact {exact:?} err/L {err:e}");
        assert!(err < 1e-6);
    }
}
