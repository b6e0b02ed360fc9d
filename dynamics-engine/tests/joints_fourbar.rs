//! The seed's flexible four-bar through the core API (geometry and joints of docs/benchmark-problems.md §1.1,
//! 1999 bar properties of §1.2(a); GA and rotary inertia are our choice, see `bar`). The scene file,
//! sensors and figures are built by the scene layer; this test checks the mechanism-level facts the
//! core must deliver: the crank follows the drive exactly, constraints hold to 1e-10 of the bar
//! length, bar 3 never completes a turn, and the out-of-plane motion of C is millimetre-sized.
use std::sync::Arc;

use dynamics_engine::*;
use nalgebra::{Matrix6, Vector3, Vector6};
use vamflex_law::LinearLaw;

/// Bar section: EA = 40 MN, GA = EA/2.6 (isotropic, ν = 0.3, shear factor 1), EI, GJ from the table;
/// rotary inertia per length ρI = m EI/EA (solid section), ρJ = 2ρI.
fn bar(ei: f64, gj: f64, m: f64) -> (Arc<LinearLaw>, Matrix6<f64>) {
    let ea = 40e6;
    let ga = ea / 2.6;
    let ri = m * ei / ea;
    (
        Arc::new(LinearLaw {
            k6: Matrix6::from_diagonal(&Vector6::new(ea, ga, ga, gj, ei, ei)),
        }),
        Matrix6::from_diagonal(&Vector6::new(m, m, m, 2.0 * ri, ri, ri)),
    )
}

pub fn four_bar() -> (Model, [NodeId; 2], [JointId; 4]) {
    let mut md = Model::new();
    let mk = |md: &mut Model,
              name: &str,
              s: Vector3<f64>,
              e: Vector3<f64>,
              e2: Vector3<f64>,
              n: usize,
              p: (f64, f64, f64)| {
        let (law, mass) = bar(p.0, p.1, p.2);
        md.add_beam(BeamSpec {
            name: name.into(),
            geometry: BeamGeometry::Straight {
                start: s,
                end: e,
                e2,
            },
            n_elements: n,
            order: ElementOrder::Quadratic,
            law,
            mass,
        })
        .unwrap()
    };
    let (a, b, c, d) = (
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(0.0, 0.12, 0.0),
        Vector3::new(0.24, 0.12, 0.0),
        Vector3::new(0.24, 0.0, 0.0),
    );
    let b1 = mk(
        &mut md,
        "bar1",
        a,
        b,
        -Vector3::x(),
        2,
        (0.24e6, 0.28e6, 3.2),
    );
    let b2 = mk(&mut md, "bar2", b, c, Vector3::y(), 4, (24e3, 28e3, 1.6));
    let b3 = mk(&mut md, "bar3", c, d, Vector3::x(), 2, (24e3, 28e3, 1.6));
    let z = Vector3::z();
    let t5 = 5f64.to_radians();
    let ja = md
        .add_joint(JointSpec {
            name: "A".into(),
            kind: JointKind::DrivenRevolute {
                axis: z,
                phi: Arc::new(|t| 20.0 * t),
            },
            a: None,
            b: b1.start,
        })
        .unwrap();
    let mut revolute = |name: &str, axis: Vector3<f64>, a: Option<NodeId>, b: NodeId| {
        md.add_joint(JointSpec {
            name: name.into(),
            kind: JointKind::Revolute { axis },
            a,
            b,
        })
        .unwrap()
    };
    let jb = revolute("B", z, Some(b1.end), b2.start);
    let jc = revolute(
        "C",
        Vector3::new(t5.sin(), 0.0, t5.cos()),
        Some(b2.end),
        b3.start,
    );
    let jd = revolute("D", z, None, b3.end);
    (md, [b1.end, b2.end], [ja, jb, jc, jd])
}

const T_SHORT: f64 = 0.01;

fn run(scheme: Scheme, tol: Option<f64>, dt0: f64, t_end: f64) -> (SimStats, f64, f64, f64, f64) {
    let (mut m, [_, c], [ja, _, _, jd]) = four_bar();
    let mut integ = Integrator::new(scheme, t_end, dt0);
    integ.tolerance = tol;
    integ.dt_max = 1e-3;
    let mut zc_max = 0.0f64;
    let mut phi_d = (0.0f64, 0.0f64);
    let mut crank_err = 0.0f64;
    let t0 = std::time::Instant::now();
    let st = simulate(&mut m, &integ, &mut |v| {
        zc_max = zc_max.max(v.model.position(c).z.abs());
        let pd = v.model.joint_rotation(jd).unwrap();
        phi_d = (phi_d.0.min(pd), phi_d.1.max(pd));
        crank_err = crank_err.max((v.model.joint_rotation(ja).unwrap() - 20.0 * v.t).abs());
        Ok(())
    })
    .unwrap();
    println!(
        "{scheme:?} tol {tol:?}: {} steps ({} rejected), {} Newton its, dt [{:.2e}, {:.2e}], |z_C|max = {:.3} mm, phi_D in [{:.3}, {:.3}], crank err {:.1e}, violation {:?}, wall {:.2} s",
        st.steps, st.rejected, st.newton_iterations, st.dt_min, st.dt_max, zc_max * 1e3, phi_d.0, phi_d.1, crank_err, st.max_violation,
        t0.elapsed().as_secs_f64()
    );
    (st, zc_max, phi_d.0, phi_d.1, crank_err)
}

#[test]
fn four_bar_short_run_mechanism_facts() {
    // First 10 ms from rest (the violent start), EDS, step control 1e-6; the full 0.5 s run is the
    // ignored test below.
    let (st, zc, pmin, pmax, crank) = run(Scheme::Eds, Some(1e-6), 1e-5, T_SHORT);
    assert!(crank < 1e-9, "crank follows φ = 20 t");
    assert!(st.max_violation.0 < 1e-10 * 0.12 && st.max_violation.1 < 1e-10);
    assert!(pmax - pmin < 2.0 * std::f64::consts::PI);
    assert!(
        zc > 1e-5 && zc < 2e-2,
        "out-of-plane displacement of C is millimetre-sized: {zc}"
    );
}

#[test]
#[ignore = "full 0.5 s seed run; `cargo test -p dynamics-engine --test joints_fourbar -- --ignored --nocapture`"]
fn four_bar_seed_run() {
    run(Scheme::Eds, Some(1e-6), 1e-5, 0.5);
}
