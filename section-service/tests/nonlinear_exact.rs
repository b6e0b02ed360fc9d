//! `exact` against `trapeze` and the closed forms (docs/theory/nonlinear-laws.md): at small strain the forces differ by
//! O(|e|³) (the nonlinear correction itself is O(|e|²)), the cubic energy of `trapeze` is that of `exact`,
//! and `exact` reproduces the thin-strip closed forms up to the O((t/b)²) the architecture states.
mod nonlinear_common;
use nalgebra::Vector6;
use nonlinear_common::*;
use section_service::nonlinear::error_estimate;
use section_service::nonlinear::{exact_solver, trapeze_law};
use section_service::Section;
use vamflex_law::ConstitutiveLaw;

fn forces_exact(section: &Section, e: &Vector6<f64>) -> Vector6<f64> {
    exact_solver(section)
        .unwrap()
        .solve(e, None, false)
        .unwrap()
        .forces
}

/// Work-weighted norm of a force difference: |Δf·ê| with ê the unit dimensionless direction is too lenient;
/// use each row divided by the linear stiffness row scale so that forces and moments are comparable.
fn scaled_norm(section: &Section, f: &Vector6<f64>) -> f64 {
    let k6 = shared::matrix::mat6_to_na(&section.properties.timoshenko_stiffness);
    let r = section_radius(section);
    (0..6)
        .map(|i| {
            let s = if i >= 3 { k6[(i, i)] / r } else { k6[(i, i)] };
            (f[i] / s).powi(2)
        })
        .sum::<f64>()
        .sqrt()
}

fn measured_orders(section: &Section, dir: &Vector6<f64>, label: &str) -> (f64, f64) {
    let law = trapeze_law(section).unwrap();
    let k6 = law.k6();
    let amps = [4e-3, 2e-3, 1e-3];
    let mut errs = Vec::new();
    let mut nls = Vec::new();
    for a in amps {
        let e = dir * a;
        let fe = forces_exact(section, &e);
        let ft = law.forces(&e);
        let err = scaled_norm(section, &(ft - fe));
        let nl = scaled_norm(section, &(fe - k6 * e));
        let raw_err = (ft - fe).norm();
        let est = error_estimate(&law, &e);
        println!(
            "{label}: amplitude {a:.0e}: |f_trap − f_exact| {err:.3e} (scaled), |f_exact − K6e| {nl:.3e} (scaled); \
             raw |Δf| {raw_err:.3e} vs error estimate {est:.3e} (ratio {:.2})",
            est / raw_err
        );
        // the estimate must not under-estimate, nor be uselessly pessimistic (calibration stated in trapeze.rs)
        assert!(
            est >= raw_err && est < 100.0 * raw_err,
            "{label}: estimate {est:e} vs error {raw_err:e}"
        );
        errs.push(err);
        nls.push(nl);
    }
    let order = |v: &[f64]| ((v[0] / v[1]).log2() + (v[1] / v[2]).log2()) / 2.0;
    let (p_err, p_nl) = (order(&errs), order(&nls));
    println!("{label}: measured order of trapeze error {p_err:.3} (theory 3), of the nonlinear correction {p_nl:.3} (theory 2)");
    (p_err, p_nl)
}

#[test]
fn trapeze_approaches_exact_at_third_order() {
    // ν = 0.3 square (warping from Poisson and torsion, so dT ≠ 0), classical directions (2γ12 = 2γ13 = 0).
    let a = 0.2;
    let section = rect_section(a, a, 6, 6, iso(2.0e11, 0.3));
    let r = a / 2f64.sqrt();
    for (seed, label) in [(1u64, "mixed classical 1"), (2, "mixed classical 2")] {
        let mut d = mixed_direction(r, seed);
        d[1] = 0.0;
        d[2] = 0.0;
        let (p_err, p_nl) = measured_orders(&section, &d, label);
        assert!((p_err - 3.0).abs() < 0.15, "{label}: order {p_err}");
        assert!((p_nl - 2.0).abs() < 0.1, "{label}: order {p_nl}");
    }
    // pure twist + extension, the trapeze mechanism
    let d = Vector6::new(1.0, 0.0, 0.0, 1.0 / r, 0.0, 0.0);
    let (p_err, _) = measured_orders(&section, &d, "extension-twist");
    assert!((p_err - 3.0).abs() < 0.15);
    // all six strains (transverse shears included) on the anisotropic, off-origin section
    let section = anisotropic_section();
    let d = mixed_direction(0.15, 8);
    let (p_err, p_nl) = measured_orders(&section, &d, "anisotropic, all six strains");
    assert!((p_err - 3.0).abs() < 0.15);
    assert!((p_nl - 2.0).abs() < 0.1);
}

#[test]
fn exact_fails_with_a_clear_error_when_newton_does_not_converge() {
    // One Newton iteration cannot reach 1e-10 at a moderately large strain: the solver must say so.
    let section = rect_section(0.2, 0.1, 4, 2, iso(2.0e11, 0.3));
    let mut solver = section_service::nonlinear::ExactSolver::new(&section).unwrap();
    solver.options.max_iterations = 1;
    let err = solver
        .solve(&Vector6::new(0.01, 0.0, 0.0, 1.0, 0.5, 0.0), None, false)
        .unwrap_err();
    println!("{err}");
    assert_eq!(err.info().code, "exact_not_converged");
    assert!(err.info().message.contains("did not converge"));
}

#[test]
fn trapeze_cubic_energy_is_the_exact_one() {
    // Odd part of the energy along ±s·d: (u(s d) − u(−s d))/2 = u3 s³ + O(s⁵). Both models at s and s/2,
    // Richardson-eliminated; the cubic coefficients must agree (dT is built for that), anisotropic section.
    let section = anisotropic_section();
    let law = trapeze_law(&section).unwrap();
    let solver = exact_solver(&section).unwrap();
    let mut d = mixed_direction(0.15, 3);
    d[1] = 0.0;
    d[2] = 0.0;
    let odd_exact = |s: f64| {
        (solver.solve(&(d * s), None, false).unwrap().energy
            - solver.solve(&(-d * s), None, false).unwrap().energy)
            / (2.0 * s * s * s)
    };
    let odd_trap = |s: f64| (law.energy(&(d * s)) - law.energy(&(-d * s))) / (2.0 * s * s * s);
    let s = 4e-3;
    let ce = (4.0 * odd_exact(s / 2.0) - odd_exact(s)) / 3.0;
    let ct = (4.0 * odd_trap(s / 2.0) - odd_trap(s)) / 3.0;
    println!("cubic coefficient along d: exact {ce:.8e}, trapeze {ct:.8e}");
    assert!(rel(ct, ce) < 1e-4);
}

#[test]
fn exact_reproduces_the_thin_strip_closed_forms() {
    // docs/theory/nonlinear-laws.md §3.4 / docs/theory/nonlinear-laws.md: exact differs from the thin-strip closed forms by
    // O((t/b)²): ~1 % in the twist stiffening (held γ11 = 0: ½E·I_rr) at t/b = 0.05. Tolerance 3 %.
    // And exact gives GJ + T·Ip/A (the cubic γ11κ1² term, exact in both models at ν = 0): tolerance 1e-4.
    let (b, t, e_mod) = (1.0, 0.05, 1.0e9);
    let section = rect_section(b, t, 40, 2, iso(e_mod, 0.0));
    let solver = exact_solver(&section).unwrap();
    let gj = solver
        .solve(&Vector6::zeros(), None, true)
        .unwrap()
        .tangent
        .unwrap()[(3, 3)];
    let irr = (b.powi(5) * t + b * t.powi(5)) / 80.0 + b.powi(3) * t.powi(3) / 72.0;
    let m1 = |k: f64| {
        solver
            .solve(&Vector6::new(0.0, 0.0, 0.0, k, 0.0, 0.0), None, false)
            .unwrap()
            .forces[3]
    };
    let c = |k: f64| (m1(k) - gj * k) / k.powi(3);
    let k = 4e-2;
    let held = (4.0 * c(k / 2.0) - c(k)) / 3.0;
    println!(
        "exact strip: held c3 {held:.6e} vs ½E·I_rr {:.6e} (rel {:.3e})",
        0.5 * e_mod * irr,
        rel(held, 0.5 * e_mod * irr)
    );
    assert!(rel(held, 0.5 * e_mod * irr) < 3e-2);
    assert_k44_gains_t_ip_over_a(&solver, b, t, e_mod, "exact strip");
}

/// The trapeze term of a `b × t` strip (modulus `e_mod`, ν = 0) under `exact`: the torsional tangent
/// grows with the tension `T = E·A·γ11` as `dK44/dT = Ip/A`, `Ip = bt(b² + t²)/12`, measured by a central
/// difference at γ11 = ±1e-4; tolerance 1e-4 relative.
fn assert_k44_gains_t_ip_over_a(
    solver: &section_service::nonlinear::ExactSolver,
    b: f64,
    t: f64,
    e_mod: f64,
    what: &str,
) {
    let k44 = |g: f64| {
        solver
            .solve(&Vector6::new(g, 0.0, 0.0, 0.0, 0.0, 0.0), None, true)
            .unwrap()
            .tangent
            .unwrap()[(3, 3)]
    };
    let g = 1e-4;
    let slope = (k44(g) - k44(-g)) / 2.0;
    let (a, ip) = (b * t, b * t * (b * b + t * t) / 12.0);
    let tension = e_mod * a * g;
    println!(
        "{what}: K44(T) − GJ {slope:.6e} vs T·Ip/A {:.6e}",
        tension * ip / a
    );
    assert!(rel(slope, tension * ip / a) < 1e-4, "{what}");
}

#[test]
fn exact_on_quad16_gives_gj_plus_t_ip_over_a() {
    // The `exact` law on a bicubic (Quad16) strip: K44(T) − GJ = T·Ip/A with Ip = bt(b² + t²)/12 (the
    // cubic γ11κ1² term, exact at ν = 0 whatever the element, as in the Q8 test above); tolerance 1e-4.
    use section_service::mesh::{rectangle, ElementKind};
    let (b, t, e_mod) = (1.0, 0.05, 1.0e9);
    let mesh = rectangle(b, t, 14, 1, ElementKind::Quad16, "m", iso(e_mod, 0.0)).unwrap();
    let section = section_service::analyze(&mesh, &shared::api::SectionOptions::default()).unwrap();
    let solver = exact_solver(&section).unwrap();
    assert_k44_gains_t_ip_over_a(&solver, b, t, e_mod, "exact Q16 strip");
}
