//! Free-flying, spinning, vibrating beam (docs/benchmark-problems.md §3, `run_beam.py free`): L = 1 along x,
//! C = diag(60, 40, 40, 1, 1.5, 1), m = 1, ρJ = (0.08, 0.05, 0.05) per length; initial spatial angular
//! velocity w(s) = (0.5, 1.0, 6.0 + 2 sin(π s)) and velocity w0 × X + (0, 0.3, s − 0.5)
//! (`common::free_beam`).
mod common;
use common::{free_beam, free_beam_with, EnergyWatch};
use dynamics_engine::*;
use nalgebra::{Matrix3, Matrix6, Vector3};

fn run_to(
    scheme: Scheme,
    dt: f64,
    t_end: f64,
    n_el: usize,
    order: ElementOrder,
) -> (Vec<Vector3<f64>>, Vec<Matrix3<f64>>, f64, f64) {
    let (mut m, nodes) = free_beam(n_el, order, true);
    let e0 = m.energies().total();
    let mut integ = Integrator::new(scheme, t_end, dt);
    integ.newton_tol = 1e-12;
    let st = simulate(&mut m, &integ, &mut |_| Ok(())).unwrap();
    // a Newton failure would silently halve the step and change the compared numbers
    assert_eq!(st.newton_failures, 0);
    let xs = nodes.iter().map(|&n| m.position(n)).collect();
    let qs = nodes.iter().map(|&n| m.triad(n)).collect();
    (xs, qs, e0, m.energies().total())
}

fn errs(
    a: &(Vec<Vector3<f64>>, Vec<Matrix3<f64>>, f64, f64),
    r: &(Vec<Vector3<f64>>, Vec<Matrix3<f64>>, f64, f64),
) -> (f64, f64) {
    let ex =
        a.0.iter()
            .zip(&r.0)
            .map(|(x, y)| (x - y).norm())
            .fold(0.0, f64::max);
    let er =
        a.1.iter()
            .zip(&r.1)
            .map(|(q, p)| nalgebra::Rotation3::from_matrix_unchecked(p.transpose() * q).angle())
            .fold(0.0, f64::max);
    (ex, er)
}

#[test]
fn free_beam_self_convergence_matches_prototype_and_design_order() {
    // Prototype table (docs/benchmark-problems.md §3): 3 linear elements, T = 0.5, errors vs the same scheme at T/1024.
    // rows: dt, EPS-S x, EPS-S rot, EDS x, EDS rot, EDS E_T/E0 - 1.
    let table = [
        (64.0, 2.85e-3, 8.39e-3, 3.21e-3, 3.46e-3, -6.21e-4),
        (128.0, 6.54e-4, 2.25e-3, 7.69e-4, 9.15e-4, -8.11e-5),
        (256.0, 1.58e-4, 5.67e-4, 1.86e-4, 2.33e-4, -1.02e-5),
        (512.0, 3.73e-5, 1.36e-4, 4.38e-5, 5.63e-5, -1.28e-6),
    ];
    let t = 0.5;
    let ref_eps = run_to(Scheme::Eps, t / 1024.0, t, 3, ElementOrder::Linear);
    let ref_eds = run_to(Scheme::Eds, t / 1024.0, t, 3, ElementOrder::Linear);
    let mut prev: Option<[f64; 4]> = None;
    for (n, px, pr, dx, dr, dde) in table {
        let a = run_to(Scheme::Eps, 1.0 / n, t, 3, ElementOrder::Linear);
        let b = run_to(Scheme::Eds, 1.0 / n, t, 3, ElementOrder::Linear);
        let (ax, ar) = errs(&a, &ref_eps);
        let (bx, br) = errs(&b, &ref_eds);
        let de = b.3 / b.2 - 1.0;
        println!(
            "dt 1/{n}: EPS x {ax:.3e} ({px:.2e}) rot {ar:.3e} ({pr:.2e}) | EDS x {bx:.3e} ({dx:.2e}) rot {br:.3e} ({dr:.2e}) E_T/E0-1 {de:.3e} ({dde:.2e})"
        );
        let cur = [ax, ar, bx, br];
        if let Some(p) = prev {
            let ord: Vec<f64> = (0..4).map(|i| (p[i] / cur[i]).log2()).collect();
            println!(
                "   measured orders EPS x {:.2} rot {:.2}, EDS x {:.2} rot {:.2}",
                ord[0], ord[1], ord[2], ord[3]
            );
            // design order 2 for both schemes (docs/theory/time-integration.md §5.3, §6.5); prototype measured 1.9-2.1
            for o in ord {
                assert!((1.8..2.3).contains(&o), "order {o}");
            }
        }
        prev = Some(cur);
        // same discretization as the prototype: agreement with its 3-digit table within 1 %
        for (mine, proto) in [(ax, px), (ar, pr), (bx, dx), (br, dr), (de, dde)] {
            assert!(
                (mine / proto - 1.0).abs() < 0.01,
                "{mine:e} vs prototype {proto:e}"
            );
        }
    }
}

/// Mass matrix with a mass-centre offset η (body frame): `M_vw = −m η~`, `J` about the reference line.
fn offset_mass(m: f64, eta: Vector3<f64>, j: Vector3<f64>) -> Matrix6<f64> {
    let mut mm = Matrix6::zeros();
    let s = Matrix3::new(0.0, -eta.z, eta.y, eta.z, 0.0, -eta.x, -eta.y, eta.x, 0.0);
    for r in 0..3 {
        mm[(r, r)] = m;
        mm[(3 + r, 3 + r)] = j[r];
        for c in 0..3 {
            mm[(r, 3 + c)] = -m * s[(r, c)];
            mm[(3 + r, c)] = m * s[(r, c)];
        }
    }
    // parallel-axis term so that M stays positive definite: J_ref = J_c − m η~ η~
    let jc = -s * s * m;
    for r in 0..3 {
        for c in 0..3 {
            mm[(3 + r, 3 + c)] += jc[(r, c)];
        }
    }
    mm
}

#[test]
fn eps_conserves_energy_and_momenta_over_1e4_steps() {
    // Conservation laws of the EPS (docs/theory/time-integration.md §5.1/§5.3): energy exact to the Newton tolerance and round-off,
    // linear and angular momentum exact for EPS-S. Requirement: relative energy drift < 1e-8 over 1e4 steps.
    let (mut m, _) = free_beam(2, ElementOrder::Quadratic, false);
    let e0 = m.energies().total();
    let (p0, h0) = (m.linear_momentum(), m.angular_momentum());
    let mut max_de = 0.0f64;
    let mut max_dp = 0.0f64;
    let mut max_dh = 0.0f64;
    let mut integ = Integrator::eps(50.0, 0.005);
    integ.newton_tol = 1e-12;
    let st = simulate(&mut m, &integ, &mut |v| {
        max_de = max_de.max((v.energies.total() - e0).abs() / e0);
        max_dp = max_dp.max((v.model.linear_momentum() - p0).norm() / p0.norm());
        max_dh = max_dh.max((v.model.angular_momentum() - h0).norm() / h0.norm());
        Ok(())
    })
    .unwrap();
    println!(
        "EPS {} steps, {} Newton its: max |E-E0|/E0 = {max_de:.2e}, |dp|/|p| = {max_dp:.2e}, |dL|/|L| = {max_dh:.2e}",
        st.steps, st.newton_iterations
    );
    assert_eq!(st.steps, 10_000);
    assert!(max_de < 1e-8);
    assert!(max_dp < 1e-10 && max_dh < 1e-10);
}

#[test]
fn eps_m_with_mass_offset_conserves_energy_and_eds_decays() {
    // Offset η = (0, 0.02, −0.01) as in docs/benchmark-problems.md §3 (`run_offset_and_tangent.py`, 50 steps of 0.01):
    // EPS-M energy to round-off (prototype 1.8e-15), EDS monotone.
    let build = || {
        let mass = offset_mass(
            1.0,
            Vector3::new(0.0, 0.02, -0.01),
            Vector3::new(0.08, 0.05, 0.05),
        );
        free_beam_with("offset", 3, ElementOrder::Linear, true, mass).0
    };
    for scheme in [Scheme::Eps, Scheme::Eds] {
        let mut m = build();
        let mut watch = EnergyWatch::new(m.energies().total(), 1e-14);
        let mut integ = Integrator::new(scheme, 0.5, 0.01);
        // energy is exact to the Newton tolerance; the velocity error is 2δ/Δt for an increment error δ
        integ.newton_tol = 1e-14;
        simulate(&mut m, &integ, &mut |v| {
            watch.observe(v.energies.total());
            Ok(())
        })
        .unwrap();
        let (max_de, monotone) = (watch.max_de, watch.monotone);
        println!("{scheme:?} with offset: max |E-E0|/E0 = {max_de:.2e}, monotone {monotone}");
        match scheme {
            Scheme::Eps => assert!(max_de < 1e-12),
            Scheme::Static => unreachable!(),
            Scheme::Eds => assert!(monotone && max_de > 0.0),
        }
    }
}

#[test]
fn eds_never_increases_energy_of_free_beam() {
    // EDS energy identity (docs/theory/time-integration.md §6.4): E_f − E_i = −½|ν_j − ν_i|²_M − ½|ε_j − ε_i|²_C ≤ 0 every step.
    let (mut m, _) = free_beam(2, ElementOrder::Quadratic, false);
    let e0 = m.energies().total();
    let mut prev = e0;
    let mut increases = 0;
    let st = simulate(&mut m, &Integrator::eds(5.0, 0.005), &mut |v| {
        let e = v.energies.total();
        if e > prev * (1.0 + 1e-13) {
            increases += 1;
        }
        prev = e;
        Ok(())
    })
    .unwrap();
    println!(
        "EDS {} steps: E_T/E0 - 1 = {:.3e}, increases {increases}",
        st.steps,
        prev / e0 - 1.0
    );
    assert_eq!(increases, 0);
    assert!(prev < e0);
}
