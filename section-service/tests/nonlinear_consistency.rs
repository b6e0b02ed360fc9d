//! Consistency of the three laws (docs/theory/nonlinear-laws.md): f = ∂u/∂e and K = ∂f/∂e by central differences,
//! S_NL(e)·e = f(e), symmetry of K and S_NL, S_NL(0) = K6, on an isotropic (ν = 0.3) and on an anisotropic,
//! off-origin section; and invariance of the energy under a change of the mesh origin.
mod nonlinear_common;
use nalgebra::{Matrix6, Vector6};
use nonlinear_common::*;
use section_service::nonlinear::{energy, evaluate, exact_solver};
use section_service::{analyze, Section};
use shared::api::SectionOptions;
use shared::matrix::{mat6_to_na, vec6_from_na, vec6_to_na};
use shared::{LawModel, LawOutput};

const ALL: [LawOutput; 3] = [LawOutput::Forces, LawOutput::Tangent, LawOutput::Secant];

fn eval(
    section: &Section,
    model: LawModel,
    e: &Vector6<f64>,
) -> (Vector6<f64>, Matrix6<f64>, Matrix6<f64>) {
    let r = evaluate(section, model, &[vec6_from_na(e)], &ALL)
        .unwrap()
        .remove(0);
    (
        vec6_to_na(&r.forces.unwrap()),
        mat6_to_na(&r.tangent.unwrap()),
        mat6_to_na(&r.secant.unwrap()),
    )
}

/// `fd_tol` is relative to each entry; `floor` relative to the natural stiffness scale sqrt(K6_ii K6_jj)
/// (the exact model's differences of two Newton solves reach round-off there).
fn check_model(section: &Section, model: LawModel, e: &Vector6<f64>, fd_tol: f64, floor: f64) {
    let (f, k, s) = eval(section, model, e);
    let k6 = mat6_to_na(&section.properties.timoshenko_stiffness);
    // central differences, step 1e-4 of each component's scale
    let scale = e.amax();
    for i in 0..6 {
        let h = 1e-4 * e[i].abs().max(1e-2 * scale);
        let mut ep = *e;
        let mut em = *e;
        ep[i] += h;
        em[i] -= h;
        let du = (energy(section, model, &ep).unwrap() - energy(section, model, &em).unwrap())
            / (2.0 * h);
        let (fp, _, _) = eval(section, model, &ep);
        let (fm, _, _) = eval(section, model, &em);
        // forces: compare with the size of the force vector in the same units (rows mix N and N·m: use
        // the work-conjugate scale |f_i| + |K e|_i)
        let fs = (k6 * e).abs()[i] + f.abs()[i] + 1e-12 * f.amax();
        assert!(
            (du - f[i]).abs() < fd_tol * fs,
            "{model:?} f[{i}]: fd {du:e} vs {:e}",
            f[i]
        );
        let dk = (fp - fm) / (2.0 * h);
        for j in 0..6 {
            let natural = (k6[(i, i)] * k6[(j, j)]).sqrt();
            let ks = k6[(j, i)].abs() + k[(j, i)].abs();
            assert!(
                (dk[j] - k[(j, i)]).abs() < fd_tol * ks + floor * natural,
                "{model:?} K[{j},{i}]: fd {:e} vs {:e}",
                dk[j],
                k[(j, i)]
            );
        }
    }
    let se = s * e;
    for i in 0..6 {
        assert!(
            (se[i] - f[i]).abs() < 1e-9 * ((k6 * e).abs()[i] + f.abs()[i]),
            "{model:?} S·e = f row {i}"
        );
    }
    assert!(sym_defect(&k) < 1e-10, "{model:?} K symmetric");
    assert!(sym_defect(&s) < 1e-10, "{model:?} S symmetric");
    let (_, k0, s0) = eval(section, model, &Vector6::zeros());
    assert!((s0 - k6).amax() < 1e-9 * k6.amax(), "{model:?} S(0) = K6");
    assert!((k0 - k6).amax() < 1e-9 * k6.amax(), "{model:?} K(0) = K6");
}

/// [`check_model`] for every model at `e`, each at the tolerances its evaluation allows.
fn check_all_models(section: &Section, e: &Vector6<f64>) {
    for model in [LawModel::Linear, LawModel::Trapeze] {
        check_model(section, model, e, 1e-6, 1e-12);
    }
    // exact: Newton to 1e-10 relative residual; differences of two solves limit the FD check
    check_model(section, LawModel::Exact, e, 1e-5, 1e-9);
}

#[test]
fn isotropic_section_all_models() {
    let section = rect_section(0.2, 0.1, 4, 2, iso(2.0e11, 0.3));
    let r = 0.5 * (0.2f64.powi(2) + 0.1f64.powi(2)).sqrt();
    let e = mixed_direction(r, 1) * 2e-3;
    check_all_models(&section, &e);
}

#[test]
fn anisotropic_off_origin_section_all_models() {
    let section = anisotropic_section();
    let k6 = mat6_to_na(&section.properties.timoshenko_stiffness);
    // the section is coupled: K6 has sizeable off-diagonal terms
    assert!(k6[(0, 3)].abs() > 1e-3 * (k6[(0, 0)] * k6[(3, 3)]).sqrt());
    let radius = section_radius(&section);
    let e = mixed_direction(radius, 5) * 2e-3;
    check_all_models(&section, &e);
}

#[test]
fn exact_reports_iterations_and_fails_clearly() {
    let section = rect_section(0.2, 0.1, 4, 2, iso(2.0e11, 0.3));
    let solver = exact_solver(&section).unwrap();
    let st = solver
        .solve(&Vector6::new(1e-3, 0.0, 0.0, 0.05, 0.02, 0.0), None, true)
        .unwrap();
    println!(
        "exact: {} Newton iterations, residual {:.2e}",
        st.iterations, st.residual
    );
    assert!(st.iterations >= 1 && st.iterations < 10);
    assert!(st.residual < 1e-7);
    // out-of-range input is refused before any solve, naming the state
    let err = evaluate(
        &section,
        LawModel::Exact,
        &[[0.0, 0.0, 0.0, 1e3, 0.0, 0.0]],
        &ALL,
    )
    .unwrap_err();
    assert_eq!(err.info().field.as_deref(), Some("strains[0][3]"));
    let err = evaluate(
        &section,
        LawModel::Trapeze,
        &[[0.0; 6], [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]],
        &ALL,
    )
    .unwrap_err();
    assert_eq!(err.info().field.as_deref(), Some("strains[1][0]"));
    assert_eq!(err.info().code, "not_finite");
}

#[test]
fn energy_is_independent_of_the_mesh_origin() {
    // Same physical state about another origin: nodes moved by s, strains by −K×s (helical kinematics).
    // References: the linear law transforms exactly (K_P = T K_O Tᵀ); the exact problem is invariant by
    // construction; trapeze by its shear-completed pseudo-strains (docs/theory/nonlinear-laws.md).
    let mesh = rect_mesh(0.2, 0.1, 4, 2, anisotropic());
    let (s2, s3) = (0.05, -0.03);
    let a = analyze(&mesh, &SectionOptions::default()).unwrap();
    let b = analyze(&shifted(&mesh, s2, s3), &SectionOptions::default()).unwrap();
    let e = mixed_direction(0.15, 9) * 2e-3;
    let eb = strains_after_shift(&e, s2, s3);
    for (model, tol) in [
        (LawModel::Linear, 1e-9),
        (LawModel::Trapeze, 1e-9),
        (LawModel::Exact, 1e-8),
    ] {
        let ua = energy(&a, model, &e).unwrap();
        let ub = energy(&b, model, &eb).unwrap();
        // compare the nonlinear parts separately too (they are ~1e-3 of the total)
        let la = energy(&a, LawModel::Linear, &e).unwrap();
        let lb = energy(&b, LawModel::Linear, &eb).unwrap();
        println!(
            "{model:?}: u {ua:.12e} vs {ub:.12e}; nonlinear part {:.6e} vs {:.6e}",
            ua - la,
            ub - lb
        );
        assert!(rel(ub, ua) < tol, "{model:?}");
        if model != LawModel::Linear {
            assert!(
                ((ub - lb) - (ua - la)).abs() < 1e-6 * (ua - la).abs(),
                "{model:?} nonlinear part"
            );
        }
    }
}
