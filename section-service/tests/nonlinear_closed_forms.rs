//! The trapeze model against the closed forms of `docs/theory/nonlinear-laws.md` §3.4 (isotropic, ν = 0, where the
//! architecture says the model reproduces them exactly) and the eq. (5) coefficients of `docs/theory/nonlinear-laws.md` §2
//! for ν ≠ 0.
mod nonlinear_common;
use nalgebra::Vector6;
use nonlinear_common::*;
use section_service::nonlinear::trapeze_law;
use vamflex_law::{ConstitutiveLaw, TrapezeLaw};

const E: f64 = 2.0e11;

/// M1 at twist κ with F1 = 0 (free axial shortening), γ11 found by Newton on F1.
fn free_twist_moment(law: &TrapezeLaw, k: f64) -> f64 {
    let mut e = Vector6::new(0.0, 0.0, 0.0, k, 0.0, 0.0);
    for _ in 0..20 {
        let s = law.state(&e);
        e[0] -= s.forces[0] / s.tangent[(0, 0)];
    }
    law.forces(&e)[3]
}

/// Cubic twist coefficient c3 of M1 = GJκ + c3κ³ + O(κ⁵), by Richardson on (M1 − GJκ)/κ³ at κ and κ/2.
fn cubic_twist(law: &TrapezeLaw, k: f64, free: bool) -> f64 {
    let gj = law.k6()[(3, 3)];
    let c = |k: f64| {
        let m = if free {
            free_twist_moment(law, k)
        } else {
            law.forces(&Vector6::new(0.0, 0.0, 0.0, k, 0.0, 0.0))[3]
        };
        (m - gj * k) / (k * k * k)
    };
    (4.0 * c(k / 2.0) - c(k)) / 3.0
}

#[test]
fn torsion_under_axial_force_is_gj_plus_t_ip_over_a() {
    // docs/theory/nonlinear-laws.md §3.4: K44 = GJ + T·Ip/A with T = EAγ11; the odd part in γ11 of K44 isolates the
    // T-linear term exactly. Rectangle 0.3 × 0.1: Ip = bt(b² + t²)/12 (integrated exactly by Q8 + 3x3 Gauss).
    let (b, t) = (0.3, 0.1);
    let law = trapeze_law(&rect_section(b, t, 12, 4, iso(E, 0.0))).unwrap();
    let (a, ip) = (b * t, b * t * (b * b + t * t) / 12.0);
    let g = 1e-3;
    let tension = E * a * g;
    let k44 = |g: f64| law.tangent(&Vector6::new(g, 0.0, 0.0, 0.0, 0.0, 0.0))[(3, 3)];
    let slope = (k44(g) - k44(-g)) / 2.0;
    println!(
        "K44(T) − GJ = {slope:.6e}, T·Ip/A = {:.6e}",
        tension * ip / a
    );
    assert!(rel(slope, tension * ip / a) < 1e-9);
    // and at zero strain K44 is the linear GJ (embedding)
    assert_eq!(k44(0.0), law.k6()[(3, 3)]);
}

#[test]
fn axial_force_from_twist_is_half_e_ip_kappa_squared() {
    // §3.4: F1 = EAγ11 + ½E·Ip·κ1² (at γ11 = 0 the model gives exactly ½E·Ip·κ1²).
    let (b, t) = (0.3, 0.1);
    let law = trapeze_law(&rect_section(b, t, 12, 4, iso(E, 0.0))).unwrap();
    let ip = b * t * (b * b + t * t) / 12.0;
    let k = 0.05;
    let f1 = law.forces(&Vector6::new(0.0, 0.0, 0.0, k, 0.0, 0.0))[0];
    println!("F1 = {f1:.6e}, ½E·Ip·κ1² = {:.6e}", 0.5 * E * ip * k * k);
    assert!(rel(f1, 0.5 * E * ip * k * k) < 1e-9);
}

#[test]
fn buckley_thin_strip_cubic_twist() {
    // §3.4 thin strip b × t (t/b = 0.05): c3 = E(b⁵t + bt⁵)/360 (free; → EA b⁴/360) and ½E·I_rr with
    // I_rr = (b⁵t + bt⁵)/80 + b³t³/72 (γ11 held at 0; → E t b⁵/160). ν = 0: exact in the model.
    let (b, t) = (1.0, 0.05);
    let law = trapeze_law(&rect_section(b, t, 40, 2, iso(E, 0.0))).unwrap();
    let free = cubic_twist(&law, 1e-3, true);
    let c3 = E * (b.powi(5) * t + b * t.powi(5)) / 360.0;
    let held = cubic_twist(&law, 1e-3, false);
    let irr = (b.powi(5) * t + b * t.powi(5)) / 80.0 + b.powi(3) * t.powi(3) / 72.0;
    println!(
        "strip: c3 free {free:.8e} vs {c3:.8e} (EA b⁴/360 = {:.8e}); held {held:.8e} vs ½E·I_rr {:.8e} (E t b⁵/160 = {:.8e})",
        E * b * t * b.powi(4) / 360.0,
        0.5 * E * irr,
        E * t * b.powi(5) / 160.0
    );
    assert!(rel(free, c3) < 1e-6);
    assert!(rel(held, 0.5 * E * irr) < 1e-6);
    // thin-strip forms agree to O((t/b)²)
    assert!(rel(free, E * b * t * b.powi(4) / 360.0) < 1e-2);
    assert!(rel(held, E * t * b.powi(5) / 160.0) < 1e-2);
}

#[test]
fn rectangle_cubic_twist() {
    // §3.4: rectangle (here a square a = 0.2), c3 = E(b⁵t + bt⁵)/360 = E a⁶/180 at ν = 0.
    let a: f64 = 0.2;
    let law = trapeze_law(&rect_section(a, a, 6, 6, iso(E, 0.0))).unwrap();
    let c3 = cubic_twist(&law, 1e-3, true);
    println!(
        "square: c3 {c3:.8e} vs E a⁶/180 = {:.8e}",
        E * a.powi(6) / 180.0
    );
    assert!(rel(c3, E * a.powi(6) / 180.0) < 1e-6);
}

#[test]
fn solid_circle_and_thin_tube_cubic_twist() {
    // §3.4: annulus c3 = ½E[π(Ro⁶ − Ri⁶)/3 − π(Ro² + Ri²)²(Ro² − Ri²)/4] → πER⁶/24 for a solid circle (Ri → 0)
    // and → 0 for a thin tube. The mesh's arcs are isoparametric (area error O(Δφ⁴)): tolerance 1e-4.
    let annulus = |ro: f64, ri: f64| {
        let pi = std::f64::consts::PI;
        0.5 * E
            * (pi * (ro.powi(6) - ri.powi(6)) / 3.0
                - pi * (ro * ro + ri * ri).powi(2) * (ro * ro - ri * ri) / 4.0)
    };
    let r = 0.1;
    // nearly solid: Ri = R/50; the hole lowers c3 by ≈ 3(Ri/R)² = 1.2e-3 relative (expand the annulus form)
    let law = trapeze_law(&tube_section(r, r / 50.0, 48, 8, iso(E, 0.0))).unwrap();
    let c3 = cubic_twist(&law, 1e-3, true);
    let solid = std::f64::consts::PI * E * r.powi(6) / 24.0;
    println!(
        "circle: c3 {c3:.8e}, annulus form {:.8e}, πER⁶/24 = {solid:.8e}",
        annulus(r, r / 50.0)
    );
    assert!(rel(c3, annulus(r, r / 50.0)) < 1e-4);
    assert!(rel(c3, solid) < 3.0 * (1.0f64 / 50.0).powi(2) + 1e-4);
    // thin tube t/R = 0.02: c3 is O((t/R)²) of ½E·I_rr (zero in the thin limit)
    let law = trapeze_law(&tube_section(r, 0.98 * r, 64, 2, iso(E, 0.0))).unwrap();
    let c3 = cubic_twist(&law, 1e-3, true);
    let held = cubic_twist(&law, 1e-3, false);
    println!(
        "thin tube: c3 {c3:.6e} (annulus form {:.6e}), ½E·I_rr ≈ {held:.6e}",
        annulus(r, 0.98 * r)
    );
    assert!(c3.abs() < 1e-3 * held);
    assert!((c3 - annulus(r, 0.98 * r)).abs() < 1e-3 * annulus(r, 0.98 * r).abs() + 1e-6 * held);
}

#[test]
fn seed_eq5_matrices_for_an_isotropic_square() {
    // docs/theory/nonlinear-laws.md: for an isotropic square the γ11κ2² and γ11κ1² coefficients of the cubic energy are
    // (3/2 − ν)·E·I22 and ½·E·Ip − 2ν·GJ (at ν = 0: 3/2·E·I22 and ½·E·Ip); coefficient of γ11κ2² = 3·A[2][2]
    // with A = M[0] the γ11 matrix (fully symmetric split, `TrapezeLaw::cubic_matrices`).
    let a: f64 = 0.2;
    let (i22, ip) = (a.powi(4) / 12.0, a.powi(4) / 6.0);
    for nu in [0.0, 0.3, -0.28] {
        let law = trapeze_law(&rect_section(a, a, 8, 8, iso(E, nu))).unwrap();
        let m = law.cubic_matrices();
        let gj = law.k6()[(3, 3)];
        let names = ["A (γ11)", "B (κ1)", "C (κ2)", "D (κ3)"];
        println!("ν = {nu}:");
        for (n, mi) in names.iter().zip(m.iter()) {
            println!("  {n} = {mi:.6e}");
        }
        let c_g22 = 3.0 * m[0][(2, 2)];
        let c_g33 = 3.0 * m[0][(3, 3)];
        let c_g11 = 3.0 * m[0][(1, 1)];
        let (e22, e11) = ((1.5 - nu) * E * i22, 0.5 * E * ip - 2.0 * nu * gj);
        println!("  γ11κ2²: {c_g22:.8e} vs {e22:.8e}; γ11κ3²: {c_g33:.8e}; γ11κ1²: {c_g11:.8e} vs {e11:.8e}");
        assert!(rel(c_g22, e22) < 1e-6);
        assert!(rel(c_g33, e22) < 1e-6);
        assert!(rel(c_g11, e11) < 1e-6);
        // γ11³ coefficient: ½EA from Green–Lagrange (½γ11² in Γ11), independent of ν for a uniform stretch
        // only when ν = 0 (otherwise Poisson contraction adds terms): check the ν = 0 case.
        if nu == 0.0 {
            assert!(rel(m[0][(0, 0)], 0.5 * E * a * a) < 1e-9);
        }
    }
}

#[test]
fn quad16_sections_give_the_exact_trapeze_terms() {
    // The trapeze model on a bicubic (Quad16) mesh: the same §3.4 closed forms as the Q8 tests above,
    // K44(T) − GJ = T·Ip/A and F1 = ½E·Ip·κ1² at γ11 = 0 (Ip = bt(b² + t²)/12, integrated exactly by
    // the 4x4 Gauss rule), 1e-9 relative.
    use section_service::analyze;
    use section_service::mesh::{rectangle, ElementKind};
    use shared::api::SectionOptions;
    let (b, t) = (0.3, 0.1);
    let mesh = rectangle(b, t, 6, 2, ElementKind::Quad16, "m", iso(E, 0.0)).unwrap();
    let law = trapeze_law(&analyze(&mesh, &SectionOptions::default()).unwrap()).unwrap();
    let (a, ip) = (b * t, b * t * (b * b + t * t) / 12.0);
    let g = 1e-3;
    let k44 = |g: f64| law.tangent(&Vector6::new(g, 0.0, 0.0, 0.0, 0.0, 0.0))[(3, 3)];
    let slope = (k44(g) - k44(-g)) / 2.0;
    assert!(rel(slope, E * a * g * ip / a) < 1e-9, "{slope}");
    let k = 0.05;
    let f1 = law.forces(&Vector6::new(0.0, 0.0, 0.0, k, 0.0, 0.0))[0];
    assert!(rel(f1, 0.5 * E * ip * k * k) < 1e-9, "{f1}");
}
