//! The 3-D fields of the nonlinear sectional laws (`docs/theory/recovery.md` §4–5): a thin strip under tension
//! and twist against the closed forms of the trapeze effect, the resultants of each field against its law's
//! own forces, and the limits of the models.
mod common;
mod nonlinear_common;
use common::*;
use section_service::nonlinear::{exact_solver, trapeze_law};
use section_service::recover;
use shared::recovery::{RecoverInput, RecoverOutput, RecoveryModel};
use std::time::Instant;
use vamflex_law::ConstitutiveLaw;

/// Strip `b × t` (t/b = 0.05), steel-like E with ν = 0 so that the axial stress is E times the axial
/// Green–Lagrange strain with no Poisson coupling.
const B: f64 = 0.1;
const T: f64 = 0.005;
const E: f64 = 2.0e11;

fn strip() -> section_service::Section {
    analyze_default(&rect(B, T, 40, 4, Kind::Q8, iso(E, 0.0, 7800.0)))
}

fn exact_at(s: &section_service::Section, e: [f64; 6]) -> RecoverOutput {
    field_at(s, e, RecoveryModel::Exact)
}

fn field_at(s: &section_service::Section, e: [f64; 6], model: RecoveryModel) -> RecoverOutput {
    recover(
        s,
        &RecoverInput {
            model,
            strains: Some(e),
            ..Default::default()
        },
    )
    .unwrap_or_else(|err| panic!("{err}"))
}

#[test]
fn strip_under_tension_and_twist_follows_the_trapeze_closed_forms() {
    let s = strip();
    let (g11, k1) = (1.0e-3, 1.0);
    let out = exact_at(&s, [g11, 0.0, 0.0, k1, 0.0, 0.0]);
    assert_eq!(out.model, RecoveryModel::Exact);
    // The field's resultants F = ∫t, M = ∫ y × t are the exact law's forces (envelope theorem; the
    // converged Newton residual 1e-10 bounds the gap): 1e-6 of the largest force component in its unit.
    let r = out.resultants();
    let f = out.forces;
    for i in 0..6 {
        let scale = if i < 3 { f[0].abs() } else { f[3].abs() };
        assert!(
            (r[i] - f[i]).abs() < 1e-6 * scale,
            "resultant {i}: {} vs law {}",
            r[i],
            f[i]
        );
    }
    // Axial stress: S11 = E·E11 with E11 = γ11 + ½γ11² + ½κ1²((x2 + w2)² + (x3 + w3)²) exactly for ν = 0
    // (kinematics of the helical state with κ = κ1 e1); the in-plane warping is second order, so the
    // leading-order closed form E(γ11 + ½κ1² r²) holds to the size of ½κ1²·2r·|w| (asserted 1e-3 of the
    // peak stress). At the strip's axis the twist adds nothing; at its edges the helix stretches.
    let peak = E * (g11 + 0.5 * k1 * k1 * (B * B / 4.0));
    for el in &out.elements {
        for p in &el.gauss_points {
            let [x2, x3] = p.position;
            let w = p.warping.unwrap();
            let y2 = x2 + w[1];
            let y3 = x3 + w[2];
            let e11 = g11 + 0.5 * g11 * g11 + 0.5 * k1 * k1 * (y2 * y2 + y3 * y3);
            assert!((p.stress_beam[0] - E * e11).abs() < 1e-9 * peak);
            let lead = E * (g11 + 0.5 * k1 * k1 * (x2 * x2 + x3 * x3));
            assert!(
                (p.stress_beam[0] - lead).abs() < 1e-3 * peak,
                "{x2}: {} vs {lead}",
                p.stress_beam[0]
            );
        }
    }
    // Torque: M1 = (GJ + T·Ip/A) κ1 + c3 κ1³ (docs/theory/nonlinear-laws.md §3.4) with the axial force T = F1 of
    // the field, GJ the linear analysis', Ip/A = (b² + t²)/12, c3 = ½E(I_rr − Ip²/A) for the rectangle
    // (I_rr = (b⁵t + bt⁵)/80 + b³t³/72). The exact model departs from this thin-strip closed form by
    // O((t/b)²) on its nonlinear terms (about 1–2 % at t/b = 0.05, the nonlinear-laws page); the three terms
    // are of similar size here, so the whole torque within 1 %.
    let gj = k6(&s)[(3, 3)];
    let a = B * T;
    let ip = a * (B * B + T * T) / 12.0;
    let irr = (B.powi(5) * T + B * T.powi(5)) / 80.0 + B.powi(3) * T.powi(3) / 72.0;
    let c3 = 0.5 * E * (irr - ip * ip / a);
    let m1 = (gj + r[0] * ip / a) * k1 + c3 * k1.powi(3);
    println!(
        "M1 field {:.6e}, closed form {m1:.6e} (GJκ1 {:.3e}, T·Ip/A·κ1 {:.3e}, c3κ1³ {:.3e})",
        r[3],
        gj * k1,
        r[0] * ip / a * k1,
        c3 * k1.powi(3)
    );
    assert!(
        (r[3] - m1).abs() < 1e-2 * m1,
        "M1 {} vs closed form {m1}",
        r[3]
    );
    // And the linear recovery of the same strains misses the trapeze torque: its M1 is GJκ1 only.
    let lin = recover(
        &s,
        &RecoverInput {
            strains: Some([g11, 0.0, 0.0, k1, 0.0, 0.0]),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(lin.model, RecoveryModel::Linear);
    assert!((lin.resultants()[3] - gj * k1).abs() < 1e-6 * gj * k1);
}

#[test]
fn exact_field_of_a_shear_and_bending_state_integrates_to_the_law() {
    // A general state (all six strains) on an asymmetric composite section: the Timoshenko correction of
    // the law (K6 − H_NL)·e carries the shear forces, and the resultants of the whole field still equal
    // the law's forces to the size of that correction times the warping (second order: measured 6e-5
    // on M1), asserted 5e-4 of the largest force (the exact terms alone are to 1e-6, as
    // the strip shows; the forces F1..F3 are to round-off).
    // The anisotropic, off-origin section of the nonlinear-law tests, at the largest amplitude they use.
    let s = nonlinear_common::anisotropic_section();
    let d = nonlinear_common::mixed_direction(0.15, 8) * 4e-3;
    let e: [f64; 6] = std::array::from_fn(|i| d[i]);
    let out = exact_at(&s, e);
    let r = out.resultants();
    let f = out.forces;
    let fmax = f[..3].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mmax = f[3..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for i in 0..6 {
        let scale = if i < 3 { fmax } else { mmax };
        println!(
            "{i}: field {:.6e} law {:.6e} ({:.1e})",
            r[i],
            f[i],
            (r[i] - f[i]) / scale
        );
        assert!(
            (r[i] - f[i]).abs() < 5e-4 * scale,
            "resultant {i}: {} vs {}",
            r[i],
            f[i]
        );
    }
    // The law's forces are the exact law's (the same solve as `stiffness --model exact`).
    let solver = exact_solver(&s).unwrap();
    let st = solver
        .solve(&nalgebra::Vector6::from(e), None, false)
        .unwrap();
    for (a, b) in st.forces.iter().zip(&f) {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0));
    }
}

#[test]
fn exact_recovery_refuses_what_it_does_not_model() {
    let s = strip();
    let err = |input: RecoverInput| recover(&s, &input).unwrap_err().info().clone();
    let e = err(RecoverInput {
        model: RecoveryModel::Exact,
        forces: Some([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ..Default::default()
    });
    assert_eq!(
        (e.code.as_str(), e.field.as_deref()),
        ("exact_needs_strains", Some("forces"))
    );
    let e = err(RecoverInput {
        model: RecoveryModel::Exact,
        strains: Some([0.0; 6]),
        strain_derivatives: Some([0.0; 6]),
        ..Default::default()
    });
    assert_eq!(e.field.as_deref(), Some("strain_derivatives"));
    // Beyond the laws' strain range: the same range error as the linear recovery, naming the component.
    let e = err(RecoverInput {
        model: RecoveryModel::Exact,
        strains: Some([0.0, 0.0, 0.0, 1e6, 0.0, 0.0]),
        ..Default::default()
    });
    assert_eq!(e.field.as_deref(), Some("strains[3]"));
}

#[test]
fn exact_recovery_time_on_the_seed_mesh() {
    // Not a benchmark (BENCHMARKS.md has the measured figure): prints the time of one recovery after the
    // exact solver of the section is built, so a regression is visible in the test log.
    let s = analyze_default(&rect(
        0.26833,
        0.26833,
        10,
        10,
        Kind::Q8,
        iso(555.55556e6, -0.28, 44.44444),
    ));
    let e = [1e-3, 1e-4, -1e-4, 0.5, 0.05, -0.02];
    let _ = exact_at(&s, e);
    let t0 = Instant::now();
    let out = exact_at(&s, e);
    println!(
        "exact recovery, seed mesh 10x10 Q8: {:.2} ms",
        t0.elapsed().as_secs_f64() * 1e3
    );
    assert_eq!(out.elements.len(), 100);
}

/// `a − b` component by component.
fn minus(a: [f64; 6], b: [f64; 6]) -> [f64; 6] {
    std::array::from_fn(|i| a[i] - b[i])
}

#[test]
fn trapeze_field_of_a_strip_under_tension_and_twist_follows_the_closed_forms() {
    // ν = 0 strip: the trapeze law is the closed form of docs/theory/nonlinear-laws.md §3.4 to round-off, and
    // its field is σ11 = E(γ11 + ½γ11²) + ½Eκ1² r² (the pseudo-strain modes ½ and ½r² have no warping
    // response without Poisson coupling), i.e. the mean axial stress plus ½Eκ1²(x2² + x3² − Ip/A) across the
    // width. Everything here is polynomial and integrated exactly by the Q8 rule, so 1e-9 leaves room for
    // round-off only.
    let s = strip();
    let (g11, k1) = (1.0e-3, 1.0);
    let e = [g11, 0.0, 0.0, k1, 0.0, 0.0];
    let out = field_at(&s, e, RecoveryModel::Trapeze);
    assert_eq!(out.model, RecoveryModel::Trapeze);
    assert!(out.elements[0].gauss_points[0].warping.is_none());
    let a = B * T;
    let ip_a = (B * B + T * T) / 12.0;
    let (mut f1_axial, mut area) = (0.0, 0.0);
    for p in out.elements.iter().flat_map(|el| &el.gauss_points) {
        f1_axial += p.weight.unwrap() * p.stress_beam[0];
        area += p.weight.unwrap();
    }
    assert!((area - a).abs() < 1e-12 * a);
    let mean = f1_axial / a;
    let mean_expected = E * (g11 + 0.5 * g11 * g11) + 0.5 * E * k1 * k1 * ip_a;
    assert!((mean - mean_expected).abs() < 1e-9 * mean_expected);
    let peak = E * (g11 + 0.5 * k1 * k1 * (B * B / 4.0));
    for el in &out.elements {
        for p in el.gauss_points.iter().chain(&el.nodes) {
            let [x2, x3] = p.position;
            let across = 0.5 * E * k1 * k1 * (x2 * x2 + x3 * x3 - ip_a);
            assert!(
                (p.stress_beam[0] - mean - across).abs() < 1e-9 * peak,
                "σ11 at ({x2}, {x3}): {} vs {}",
                p.stress_beam[0],
                mean + across
            );
            // the only other stresses are the linear torsion shears
            for i in 1..4 {
                assert!(p.stress_beam[i].abs() < 1e-9 * peak);
            }
        }
    }
    // Resultants = the trapeze law's forces (the law is the integral of the field plus the cubic correction,
    // reported apart): to round-off.
    let law = trapeze_law(&s).unwrap();
    let f = law.forces(&nalgebra::Vector6::from(e));
    let r = out.resultants();
    for i in 0..6 {
        let scale = if i < 3 { f[0].abs() } else { f[3].abs() };
        assert!(
            (r[i] - f[i]).abs() < 1e-9 * scale && (out.forces[i] - f[i]).abs() <= 1e-12 * scale,
            "resultant {i}: {} vs law {}",
            r[i],
            f[i]
        );
    }
    // Torque: M1 = (GJ + T·Ip/A) κ1 + c3 κ1³ with T = ∫σ11 dA (the axial stress the helices carry) and
    // c3 = ½E(I_rr − Ip²/A), exact integrals of the rectangle; the field alone (without the cubic correction).
    let field = minus(r, out.correction_forces.unwrap());
    let gj = k6(&s)[(3, 3)];
    let irr = (B.powi(5) * T + B * T.powi(5)) / 80.0 + B.powi(3) * T.powi(3) / 72.0;
    let c3 = 0.5 * E * (irr - a * ip_a * ip_a);
    let m1 = (gj + f1_axial * ip_a) * k1 + c3 * k1.powi(3);
    println!(
        "trapeze strip: M1 field {:.9e}, closed form {m1:.9e}, law {:.9e}, correction {:.3e}",
        field[3],
        f[3],
        out.correction_forces.unwrap()[3]
    );
    assert!(
        (field[3] - m1).abs() < 1e-9 * m1,
        "M1 {} vs closed form {m1}",
        field[3]
    );
}

#[test]
fn trapeze_field_of_a_general_state_integrates_to_the_law() {
    // All six strains on the anisotropic, off-origin section: the field's resultants (∫t, ∫x × t) are
    // K6e + P_cᵀBε_NL + Jᵀn of the law exactly (its ½ε̂ᵀŜε̂ is the energy of the ε̂ field and the warping
    // responses are orthogonal to the stress of that field), so with the cubic correction's forces they are
    // the law's forces to round-off: 1e-9 of the largest force (moment) component.
    let s = nonlinear_common::anisotropic_section();
    let d = nonlinear_common::mixed_direction(0.15, 8) * 4e-3;
    let e: [f64; 6] = std::array::from_fn(|i| d[i]);
    let out = field_at(&s, e, RecoveryModel::Trapeze);
    let law = trapeze_law(&s).unwrap();
    let f = law.forces(&d);
    let r = out.resultants();
    let corr = out.correction_forces.unwrap();
    let fmax = f.as_slice()[..3].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mmax = f.as_slice()[3..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let nonlinear = law.nonlinear_forces(&d);
    for i in 0..6 {
        let scale = if i < 3 { fmax } else { mmax };
        println!(
            "{i}: resultant {:.9e} law {:.9e} ({:.1e}); nonlinear part {:.3e}, cubic correction {:.3e}",
            r[i],
            f[i],
            (r[i] - f[i]) / scale,
            nonlinear[i],
            corr[i]
        );
        assert!(
            (r[i] - f[i]).abs() < 1e-9 * scale,
            "resultant {i}: {} vs {}",
            r[i],
            f[i]
        );
    }
    // The nonlinear part is really in the field: the linear field's resultants miss it.
    let lin = recover(
        &s,
        &RecoverInput {
            strains: Some(e),
            ..Default::default()
        },
    )
    .unwrap()
    .resultants();
    let missed = (0..6)
        .map(|i| (lin[i] - f[i]).abs() / if i < 3 { fmax } else { mmax })
        .fold(0.0, f64::max);
    assert!(
        missed > 1e-4,
        "the state is too small to test anything ({missed:.1e})"
    );
}

#[test]
fn trapeze_recovery_refuses_what_it_does_not_model() {
    let s = strip();
    let err = |input: RecoverInput| recover(&s, &input).unwrap_err().info().clone();
    let trapeze = |strains: Option<[f64; 6]>, forces: Option<[f64; 6]>| RecoverInput {
        model: RecoveryModel::Trapeze,
        strains,
        forces,
        ..Default::default()
    };
    let e = err(trapeze(None, Some([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])));
    assert_eq!(
        (e.code.as_str(), e.field.as_deref()),
        ("trapeze_needs_strains", Some("forces"))
    );
    let e = err(RecoverInput {
        strain_derivatives: Some([0.0; 6]),
        ..trapeze(Some([0.0; 6]), None)
    });
    assert_eq!(e.field.as_deref(), Some("strain_derivatives"));
    // Beyond the laws' range (κ1 ρ = 10 > 0.5 on this strip): the range error naming the component, for
    // every model; a non-finite component is named too.
    for model in [
        RecoveryModel::Linear,
        RecoveryModel::Exact,
        RecoveryModel::Trapeze,
    ] {
        let e = err(RecoverInput {
            model,
            strains: Some([0.0, 0.0, 0.0, 200.0, 0.0, 0.0]),
            ..Default::default()
        });
        assert_eq!(e.field.as_deref(), Some("strains[3]"), "{model:?}: {e:?}");
        assert_eq!(e.code, "strain_out_of_range", "{}", e.message);
        let e = err(RecoverInput {
            model,
            strains: Some([0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0]),
            ..Default::default()
        });
        assert_eq!(e.field.as_deref(), Some("strains[1]"), "{model:?}: {e:?}");
    }
}
