//! The exact solve of initially curved and twisted sections (`curvature: exact`,
//! `docs/theory/section-analysis.md` §2.13) on sections with a stiffness contrast: a stiff orthotropic
//! skin one cell thick on a soft isotropic core, the case where the straight beam is a poor
//! preconditioner for the curved one. References the code does not produce: the in-plane rotation of
//! the section (its 6x6 turns as `Q K Qᵀ`) and the second-order expansion about the straight beam, a
//! separate code path that the exact classical stiffness must approach at third order in `k`.

mod common;
use common::*;
use nalgebra::{Matrix4, Matrix6};
use shared::{InitialCurvature, Mesh};
use std::collections::BTreeMap;

fn exact() -> shared::api::SectionOptions {
    shared::api::SectionOptions {
        curvature: shared::api::CurvatureSolve::Exact,
    }
}

fn with_k(mesh: &Mesh, k: [f64; 3]) -> Mesh {
    let mut m = mesh.clone();
    m.initial_curvature = Some(InitialCurvature {
        k1: k[0],
        k2: k[1],
        k3: k[2],
    });
    m
}

/// 0.2 x 0.1, 10x6 Q8: the outer ring of cells the BECAS ply (layer angle 30°), the core isotropic
/// with `E = 480 / contrast` (the ply's `E1` is 480).
fn skin_core(contrast: f64) -> Mesh {
    let mut mats = BTreeMap::new();
    mats.insert("skin".to_string(), becas_s3_ply(1.5));
    mats.insert("core".to_string(), iso(480.0 / contrast, 0.3, 0.1));
    rect_with(0.2, 0.1, 10, 6, Kind::Q8, mats, &|x, y| {
        if y.abs() > 0.035 || x.abs() > 0.085 {
            ("skin".to_string(), 0.0, 30.0)
        } else {
            ("core".to_string(), 0.0, 0.0)
        }
    })
}

fn max_rel4(x: &Matrix4<f64>, y: &Matrix4<f64>) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            m = m.max((x[(i, j)] - y[(i, j)]).abs() / (x[(i, i)] * x[(j, j)]).sqrt());
        }
    }
    m
}

fn max_rel6(x: &Matrix6<f64>, y: &Matrix6<f64>) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..6 {
        for j in 0..6 {
            m = m.max((x[(i, j)] - y[(i, j)]).abs() / (x[(i, i)] * x[(j, j)]).sqrt());
        }
    }
    m
}

/// The largest difference, relative to the diagonal, between the exact 6x6 of `base` turned by 35°
/// about `x1` (nodes, layer angle, and `(k2, k3)` with them) and `Q K Qᵀ` of the unturned one; and
/// the largest relative difference of the unturned 6x6 from the straight one.
fn rotation_defect(base: &Mesh, k: [f64; 3]) -> (f64, f64) {
    let phi: f64 = 35.0;
    let (s, c) = phi.to_radians().sin_cos();
    let mut rot = base.clone();
    for p in &mut rot.nodes {
        *p = [c * p[0] - s * p[1], s * p[0] + c * p[1]];
    }
    for e in &mut rot.elements {
        e.theta1_deg += phi;
    }
    let a = section_service::analyze(&with_k(base, k), &exact()).unwrap();
    let b = section_service::analyze(
        &with_k(&rot, [k[0], c * k[1] - s * k[2], s * k[1] + c * k[2]]),
        &exact(),
    )
    .unwrap();
    let mut q6 = Matrix6::zeros();
    for o in [0, 3] {
        q6[(o, o)] = 1.0;
        q6[(o + 1, o + 1)] = c;
        q6[(o + 1, o + 2)] = -s;
        q6[(o + 2, o + 1)] = s;
        q6[(o + 2, o + 2)] = c;
    }
    let straight = section_service::analyze(base, &exact()).unwrap();
    (
        max_rel6(&(q6 * k6(&a) * q6.transpose()), &k6(&b)),
        max_rel6(&k6(&a), &k6(&straight)),
    )
}

/// Contrast 1e2, `Σ|x k|` = 0.65 of the metric limit: the exact analysis answers (no
/// `curved_warping_not_converged`), and turning the mesh by 35° about `x1` turns its whole 6x6 as
/// `Q K Qᵀ`; the pins and the factorization order of the turned mesh differ, so a solve stopped
/// short of convergence would not pass.
#[test]
fn a_stiff_skin_on_a_soft_core_gets_an_exact_6x6_that_turns_with_the_section() {
    let (d, from_straight) = rotation_defect(&skin_core(1e2), [1.6, 3.0, -5.0]);
    assert!(d < 1e-8, "{d:e}");
    // the curvature is large enough to matter: the exact 6x6 is far from the straight one
    assert!(from_straight > 1e-2);
}

/// Contrast 1e4 to 1e6, `Σ|x k|` = 0.91 of the metric limit: the regime where the iterative solve of
/// the shear rows stalled (1e4) or was refused for its reactions (1e5, 1e6; the unit tests of
/// section-service/src/curved_shear.rs, on a finer mesh); the direct solve answers, and the 6x6 turns
/// with the section as at contrast 1e2.
#[test]
fn a_core_up_to_1e6_softer_near_the_metric_limit_gets_an_exact_6x6_that_turns_with_the_section() {
    for contrast in [1e4, 1e5, 1e6] {
        let (d, from_straight) = rotation_defect(&skin_core(contrast), [2.24, 4.2, -7.0]);
        eprintln!("contrast {contrast:e}: rotation defect {d:e}, from straight {from_straight:e}");
        assert!(d < 1e-8, "contrast {contrast:e}: {d:e}");
        assert!(from_straight > 1e-2);
    }
}

/// Contrast 1e4: the exact classical stiffness (the direct bordered solve on the curved
/// factorization) and the default second-order expansion agree to second order in `k`: on the ladder
/// `s·(0.8, 1.5, −2.5)` the largest difference relative to the diagonal falls at least 8x per halving
/// (measured 16x: here the fourth-order term dominates, and it is large, 0.07 of the diagonal at
/// `s = 0.25`, because the soft core's warping answers the curvature far more than the skin's).
#[test]
fn the_exact_classical_stiffness_of_a_contrast_section_agrees_with_the_expansion_to_second_order() {
    let base = skin_core(1e4);
    let dir = [0.8, 1.5, -2.5];
    let mut diffs = Vec::new();
    for s in [1.0, 0.5, 0.25] {
        let sec = analyze_default(&with_k(&base, dir.map(|v| s * v)));
        let exact = sec.curved_classical().unwrap().unwrap().stiffness;
        diffs.push(max_rel4(&exact, &a4(&sec)));
    }
    assert!(diffs[0] > 1e-5, "{diffs:?}");
    for p in diffs.windows(2) {
        let r = p[0] / p[1];
        assert!(r > 7.0, "difference ratio {r}: {diffs:?}");
    }
}
