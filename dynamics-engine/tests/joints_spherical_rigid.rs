//! Spherical and rigid joints: conservation laws of the EPS with constraints (docs/theory/beams-and-joints.md §4–§5) and the
//! constraint drift requirement (< 1e-10 relative to the bar length at the end of every step).
mod common;
use common::{joint, joint_test_beam as beam, kick};
use dynamics_engine::*;
use nalgebra::Vector3;

#[test]
fn spherical_pendulum_conserves_energy_and_vertical_momentum() {
    // Gravity along −z, pivot at the origin: the constraint force acts at the fixed pivot and gravity is
    // parallel to z, so the angular momentum about the z axis is a first integral; EPS-S conserves it
    // and the energy to the Newton tolerance.
    let mut m = Model::new();
    let b = beam(
        &mut m,
        "rod",
        Vector3::zeros(),
        Vector3::new(0.8, 0.0, -0.3),
        Vector3::y(),
    );
    m.add_joint(joint("ball", JointKind::Spherical, None, b.start))
        .unwrap();
    m.set_gravity(Vector3::new(0.0, 0.0, -9.81)).unwrap();
    m.set_rigid_velocity(
        &[],
        Vector3::zeros(),
        Vector3::zeros(),
        Vector3::new(0.5, -0.3, 3.0),
    )
    .unwrap();
    let e0 = m.energies().total();
    let lz0 = m.angular_momentum().z;
    let (mut de, mut dl, mut viol) = (0.0f64, 0.0f64, 0.0f64);
    let mut integ = Integrator::eps(2.0, 2e-3);
    integ.newton_tol = 1e-13;
    simulate(&mut m, &integ, &mut |v| {
        de = de.max((v.energies.total() - e0).abs() / e0.abs());
        dl = dl.max((v.model.angular_momentum().z - lz0).abs() / lz0.abs());
        viol = viol.max(v.model.constraint_violation().0 / 0.85);
        Ok(())
    })
    .unwrap();
    println!("spherical: max |dE|/E0 {de:.1e}, |dLz|/Lz {dl:.1e}, violation/L {viol:.1e}");
    assert!(de < 1e-10 && dl < 1e-10 && viol < 1e-10);
}

#[test]
fn rigid_joint_with_offset_keeps_relative_pose_and_free_body_invariants() {
    // Two beams joined rigidly with an offset of 0.1 m between the connected nodes, flying freely:
    // the relative position in a's body frame and the relative rotation stay constant, and the EPS
    // conserves energy and linear and angular momentum (docs/theory/time-integration.md §5.1; no external forces).
    let mut m = Model::new();
    let b1 = beam(
        &mut m,
        "a",
        Vector3::zeros(),
        Vector3::new(1.0, 0.0, 0.0),
        Vector3::y(),
    );
    let b2 = beam(
        &mut m,
        "b",
        Vector3::new(1.1, 0.0, 0.0),
        Vector3::new(1.1, 0.7, 0.2),
        Vector3::x(),
    );
    m.add_joint(joint("weld", JointKind::Rigid, Some(b1.end), b2.start))
        .unwrap();
    m.set_rigid_velocity(
        &[],
        Vector3::new(0.5, 0.0, 0.0),
        Vector3::new(0.1, 0.2, -0.3),
        Vector3::new(1.0, 2.0, 4.0),
    )
    .unwrap();
    // superpose a vibration of beam b so that the weld carries load
    kick(&mut m, b2.end, Vector3::new(0.0, 0.0, 1.0));
    let rel = |m: &Model| {
        let (qa, qb) = (m.triad(b1.end), m.triad(b2.start));
        (
            qa.transpose() * (m.position(b2.start) - m.position(b1.end)),
            qa.transpose() * qb,
        )
    };
    let (d0, r0) = rel(&m);
    let e0 = m.energies().total();
    let (p0, h0) = (m.linear_momentum(), m.angular_momentum());
    let (mut dd, mut dr, mut de, mut dp, mut dh) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut integ = Integrator::eps(1.0, 2e-3);
    integ.newton_tol = 1e-13;
    simulate(&mut m, &integ, &mut |v| {
        let (d, r) = rel(v.model);
        dd = dd.max((d - d0).norm());
        dr = dr.max((r - r0).norm());
        de = de.max((v.energies.total() - e0).abs() / e0);
        dp = dp.max((v.model.linear_momentum() - p0).norm() / p0.norm());
        dh = dh.max((v.model.angular_momentum() - h0).norm() / h0.norm());
        Ok(())
    })
    .unwrap();
    println!("rigid: offset drift {dd:.1e} m, rotation drift {dr:.1e}, dE {de:.1e}, dp {dp:.1e}, dL {dh:.1e}");
    assert!(dd < 1e-10 && dr < 1e-10);
    assert!(de < 1e-10 && dp < 1e-10 && dh < 1e-10);
}
