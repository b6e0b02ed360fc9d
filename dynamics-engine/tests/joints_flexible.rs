//! Flexible joint (seed eqs. (13)–(14)): linear static response against `u = C⁻¹ [F; M]`, and the
//! conservation laws of the EPS / decay of the EDS with the joint's "mid" force.
mod common;
use common::{dead_load, diag6, joint, joint_test_beam, kick};
use dynamics_engine::*;
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

#[test]
fn flexible_joint_static_response_is_c_inverse_times_load() {
    // Node b hangs on a ground flexible joint with diagonal stiffness; a small dead force F and moment M
    // on b give u = F/k_u and rotation θ = M/k_r (linear theory). The loads are small enough
    // that the second-order terms of the model (relative size F²/(k_u M) = 1e-8 and θ/2 = 1e-6) (the ½ u × F moment of the force acting at the joint
    // midpoint, and the frame rotation by θ/2) stay below 1e-5 relative.
    let k = [1e4, 2e4, 3e4, 100.0, 200.0, 300.0];
    let mut m = Model::new();
    let b = m
        .add_node(NodeSpec {
            name: "b".into(),
            position: Vector3::new(0.3, 0.2, 0.1),
            triad: Matrix3::identity(),
            mass: Matrix6::identity(),
        })
        .unwrap();
    m.add_joint(JointSpec {
        name: "bushing".into(),
        kind: JointKind::Flexible { k6: diag6(k) },
        a: None,
        b,
    })
    .unwrap();
    let f = Vector3::new(1.0, 2.0, 3.0) * 1e-4;
    let mo = Vector3::new(1.0, 2.0, 3.0) * 1e-4;
    m.add_load(dead_load(b, f, mo)).unwrap();
    // tiny displacements: the absolute Newton tolerance must be far below them
    solve_static(
        &mut m,
        &StaticOptions {
            load_steps: 1,
            newton_tol: 1e-16,
            max_newton: 30,
        },
    )
    .unwrap();
    let u = m.position(b) - Vector3::new(0.3, 0.2, 0.1);
    // rotation vector from the Cayley parameters (an acos-based log loses ~1e-10 rad at this size)
    let r = dynamics_engine::math::rotation::cay_inv(&m.triad(b));
    let th = r * (2.0 * (r.norm() / 2.0).atan() / r.norm());
    for i in 0..3 {
        let (ue, te) = (f[i] / k[i], mo[i] / k[3 + i]);
        println!(
            "axis {i}: u {:.6e} (exact {ue:.6e}), θ {:.6e} (exact {te:.6e})",
            u[i], th[i]
        );
    }
    for i in 0..3 {
        let (ue, te) = (f[i] / k[i], mo[i] / k[3 + i]);
        assert!((u[i] / ue - 1.0).abs() < 1e-5);
        assert!((th[i] / te - 1.0).abs() < 1e-5);
    }
}

#[test]
fn flexible_joint_between_free_beams_conserves_eps_invariants() {
    let mk = |m: &mut Model, name: &str, s: Vector3<f64>, e: Vector3<f64>| {
        joint_test_beam(m, name, s, e, Vector3::z())
    };
    for scheme in [Scheme::Eps, Scheme::Eds] {
        let mut m = Model::new();
        let b1 = mk(&mut m, "a", Vector3::zeros(), Vector3::new(0.8, 0.0, 0.0));
        let b2 = mk(
            &mut m,
            "b",
            Vector3::new(0.8, 0.0, 0.0),
            Vector3::new(0.8, 0.6, 0.0),
        );
        let mut c = Matrix6::from_diagonal(&Vector6::new(500.0, 400.0, 300.0, 5.0, 4.0, 3.0));
        c[(0, 4)] = 10.0; // displacement-rotation coupling
        c[(4, 0)] = 10.0;
        m.add_joint(joint(
            "hinge",
            JointKind::Flexible { k6: c },
            Some(b1.end),
            b2.start,
        ))
        .unwrap();
        m.set_rigid_velocity(
            &[],
            Vector3::zeros(),
            Vector3::new(0.2, 0.0, 0.1),
            Vector3::new(0.3, 1.0, 3.0),
        )
        .unwrap();
        kick(&mut m, b2.end, Vector3::new(0.0, 0.0, 2.0));
        let e0 = m.energies().total();
        let (p0, h0) = (m.linear_momentum(), m.angular_momentum());
        let (mut de, mut dp, mut dh, mut maxs, mut prev, mut mono) =
            (0.0f64, 0.0f64, 0.0f64, 0.0f64, e0, true);
        let mut integ = Integrator::new(scheme, 1.0, 2e-3);
        integ.newton_tol = 1e-13;
        simulate(&mut m, &integ, &mut |v| {
            let e = v.energies.total();
            de = de.max((e - e0).abs() / e0);
            dp = dp.max((v.model.linear_momentum() - p0).norm() / p0.norm());
            dh = dh.max((v.model.angular_momentum() - h0).norm() / h0.norm());
            maxs = maxs.max(v.energies.strain);
            mono &= e <= prev * (1.0 + 1e-13);
            prev = e;
            Ok(())
        })
        .unwrap();
        println!("{scheme:?}: dE {de:.1e}, dp {dp:.1e}, dL {dh:.1e}, max strain energy {maxs:.3e} J, monotone {mono}");
        assert!(maxs > 1e-3 * e0, "the joint and beams deform");
        match scheme {
            Scheme::Eps => assert!(de < 1e-10 && dp < 1e-10 && dh < 1e-10),
            Scheme::Static => unreachable!(),
            Scheme::Eds => assert!(mono),
        }
    }
}
