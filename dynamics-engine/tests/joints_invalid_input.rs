//! Bad input gives an error naming the item, never a panic (the project's bad-input contract).
mod common;
use common::{dead_load, diagonal_law, load_steps, straight};
use dynamics_engine::*;
use nalgebra::{Matrix6, Vector3};

fn spec(name: &str, s: Vector3<f64>, e: Vector3<f64>, k: [f64; 6]) -> BeamSpec {
    BeamSpec {
        name: name.into(),
        geometry: straight(s, e, Vector3::y()),
        n_elements: 2,
        order: ElementOrder::Quadratic,
        law: diagonal_law(k),
        mass: Matrix6::identity(),
    }
}

fn msg(e: DynError) -> String {
    e.to_string()
}

/// A beam that must be rejected: name, start, end, stiffness diagonal, and what the message must name.
type BadBeam = (
    &'static str,
    Vector3<f64>,
    Vector3<f64>,
    [f64; 6],
    &'static [&'static str],
);

#[test]
fn bad_beams_are_rejected_with_their_name() {
    let k = [1.0; 6];
    let mut m = Model::new();
    let cases: [BadBeam; 3] = [
        ("zero", Vector3::x(), Vector3::x(), k, &["beam 'zero'"]),
        (
            "nan",
            Vector3::zeros(),
            Vector3::new(f64::NAN, 0.0, 0.0),
            k,
            &["beam 'nan'"],
        ),
        (
            "soft",
            Vector3::zeros(),
            Vector3::x(),
            [1.0, 1.0, -1.0, 1.0, 1.0, 1.0],
            &["beam 'soft'", "positive definite"],
        ),
    ];
    for (name, start, end, stiffness, needles) in cases {
        let s = msg(m.add_beam(spec(name, start, end, stiffness)).unwrap_err());
        for needle in needles {
            assert!(s.contains(needle), "{name}: {s}");
        }
    }
    let mut bad_mass = spec("mass", Vector3::zeros(), Vector3::x(), k);
    bad_mass.mass[(0, 0)] = -1.0;
    assert!(msg(m.add_beam(bad_mass).unwrap_err()).contains("beam 'mass'"));
    let mut par = spec("axis", Vector3::zeros(), Vector3::x(), k);
    par.geometry = BeamGeometry::Straight {
        start: Vector3::zeros(),
        end: Vector3::x(),
        e2: Vector3::x(),
    };
    assert!(msg(m.add_beam(par).unwrap_err()).contains("e2"));
    let mut none = spec("none", Vector3::zeros(), Vector3::x(), k);
    none.n_elements = 0;
    assert!(msg(m.add_beam(none).unwrap_err()).contains("n_elements"));
}

#[test]
fn bad_joints_loads_and_integrators_are_rejected() {
    let mut m = Model::new();
    let a = m
        .add_beam(spec("a", Vector3::zeros(), Vector3::x(), [1.0; 6]))
        .unwrap();
    let b = m
        .add_beam(spec(
            "b",
            Vector3::new(1.001, 0.0, 0.0),
            Vector3::new(2.0, 0.0, 0.0),
            [1.0; 6],
        ))
        .unwrap();
    let e = m
        .add_joint(JointSpec {
            name: "gap".into(),
            kind: JointKind::Spherical,
            a: Some(a.end),
            b: b.start,
        })
        .unwrap_err();
    let s = msg(e);
    assert!(
        s.contains("joint 'gap'") && s.contains("do not coincide"),
        "{s}"
    );
    let e = m
        .add_joint(JointSpec {
            name: "ghost".into(),
            kind: JointKind::Clamp,
            a: None,
            b: NodeId(999),
        })
        .unwrap_err();
    assert!(msg(e).contains("joint 'ghost'"));
    let e = m
        .add_joint(JointSpec {
            name: "axis0".into(),
            kind: JointKind::Revolute {
                axis: Vector3::zeros(),
            },
            a: None,
            b: a.start,
        })
        .unwrap_err();
    assert!(msg(e).contains("axis"));
    let e = m
        .add_load(dead_load(
            a.end,
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::zeros(),
        ))
        .unwrap_err();
    assert!(msg(e).contains("load"));
    let e = simulate(&mut m, &Integrator::eds(1.0, 0.0), &mut |_| Ok(())).unwrap_err();
    assert!(msg(e).contains("integrator.dt"));
    let e = simulate(
        &mut m,
        &Integrator::eds(1.0, 1e-3).with_tolerance(-1.0),
        &mut |_| Ok(()),
    )
    .unwrap_err();
    assert!(msg(e).contains("integrator.tolerance"));
    let e = solve_static(&mut m, &load_steps(0)).unwrap_err();
    assert!(msg(e).contains("load_steps"));
    // an observer error stops the run and is reported
    let e = simulate(&mut m, &Integrator::eps(1.0, 1e-3), &mut |_| {
        Err("disk full".into())
    })
    .unwrap_err();
    assert!(msg(e).contains("disk full"));
}
