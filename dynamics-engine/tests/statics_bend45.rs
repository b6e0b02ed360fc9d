//! Bathe–Bolourchi 45° bend (docs/benchmark-problems.md §2.2): arc of radius 100 in through 45°, 1 in x 1 in
//! section, E = 1e7 psi, ν = 0: EA = 1e7 lb, kGA = 4.16667e6 lb, EI = GJ = 8.333e5 lb·in²; tip load
//! 600 lb normal to the plane of the arc. Published tip displacement (Bathe & Bolourchi, as quoted in
//! the OpenFAST BeamDyn r-test README and Kynema docs): in-plane along the initial tangent −23.5,
//! toward the centre −13.4, out of plane +53.4 (in); BeamDyn −23.7, −13.5, 53.4. Requirement: within 1 %.
use std::f64::consts::PI;

mod common;
use common::{dead_load, diagonal_law, load_steps, root_clamp};
use dynamics_engine::*;
use nalgebra::{Matrix6, Vector3};

#[test]
fn bathe_bolourchi_45_degree_bend() {
    let c = [1e7, 4.16667e6, 4.16667e6, 8.333e5, 8.333e5, 8.333e5];
    let law = diagonal_law(c);
    let mut m = Model::new();
    let b = m
        .add_beam(BeamSpec {
            name: "bend".into(),
            geometry: BeamGeometry::CircularArc {
                start: Vector3::zeros(),
                tangent: Vector3::x(),
                toward_center: Vector3::y(),
                radius: 100.0,
                angle: PI / 4.0,
            },
            n_elements: 8,
            order: ElementOrder::Cubic,
            law,
            mass: Matrix6::identity(),
        })
        .unwrap();
    m.add_joint(root_clamp(b.start)).unwrap();
    let tip0 = m.position(b.end);
    // Reference tip (100 sin 45°, 100 (1 − cos 45°), 0): geometry check, not a result.
    assert!((tip0 - Vector3::new(70.7107, 29.2893, 0.0)).norm() < 1e-3);
    m.add_load(dead_load(
        b.end,
        Vector3::new(0.0, 0.0, 600.0),
        Vector3::zeros(),
    ))
    .unwrap();
    let rep = solve_static(&mut m, &load_steps(6)).unwrap();
    let d = m.position(b.end) - tip0;
    // Bathe & Bolourchi (1979) and BeamDyn (Wang et al. 2015), both as quoted in docs/benchmark-problems.md §2.2.
    let bb = Vector3::new(-23.5, -13.4, 53.4);
    let beamdyn = Vector3::new(-23.7, -13.5, 53.4);
    println!("tip displacement {d:?}, Newton its {:?}", rep.iterations);
    // The published results themselves differ by up to 0.8 % per component (and Kynema's converged
    // LSFE gives 13.72 for the in-plane radial component), so the vector is compared to the 1979
    // value (relative to its norm) and each component to the BeamDyn value, both within 1 %.
    let rel_vec = (d - bb).norm() / bb.norm();
    println!("|d - d_BB|/|d_BB| = {rel_vec:.4}");
    assert!(rel_vec < 0.01);
    for i in 0..3 {
        let rel = (d[i] - beamdyn[i]).abs() / beamdyn[i].abs();
        println!(
            "component {i}: {:.4} vs BeamDyn {:.1} (rel. {rel:.4}), BB {:.1}",
            d[i], beamdyn[i], bb[i]
        );
        assert!(rel < 0.01, "component {i}: {} vs {}", d[i], beamdyn[i]);
    }
}
