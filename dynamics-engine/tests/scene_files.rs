//! The shipped scenes parse, validate, and carry the data their descriptions claim.
//! References: the seed's Tables 1 and 2 (four-bar bar properties and the square sections they
//! come from), docs/benchmark-problems.md §1.1–1.2 (geometry, joint axes, 2016 parameters).
use dynamics_engine::scene::{JointKind, Scheme, TimeFunction, ValidScene};
use std::path::Path;
use test_support::rel;

fn scene(name: &str) -> ValidScene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes")
        .join(name);
    let s = ValidScene::from_file(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
    s
}

#[test]
fn every_shipped_scene_is_valid_and_documented() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.to_string_lossy().ends_with("-sweep.json") {
            // a sweep file (docs/sweeps.md): every run it expands to is a valid scene
            if let Err(e) = dynamics_engine::sweep::ValidSweep::from_file(&p) {
                panic!("{}: {e}", p.display());
            }
        } else if p.extension().and_then(|x| x.to_str()) == Some("json") {
            let name = p.file_name().unwrap().to_str().unwrap().to_string();
            let s = scene(&name);
            assert!(
                s.description.as_deref().unwrap_or("").len() > 100,
                "{name}: no description"
            );
            n += 1;
        }
    }
    assert!(
        n >= 6,
        "expected the four-bar, 2016 and four verification scenes, found {n}"
    );
}

#[test]
fn four_bar_scene_has_the_seed_data() {
    let s = scene("four-bar.json");
    assert_eq!(s.integrator.scheme, Scheme::Eds);
    assert_eq!(s.integrator.t_end, Some(0.5));
    assert_eq!(s.integrator.tolerance, Some(1e-6));
    let els: Vec<usize> = s.bodies.iter().map(|b| b.elements).collect();
    assert_eq!(els, [2, 4, 2]);
    // Table 2 squares: side a, E, ν, ρ; Table 1: EA, EI, GJ, m. Shear k·G·A with k = 5/6,
    // rotary inertia ρ a⁴/12 (and twice that for the polar term).
    let table2 = [
        (0.26833, 555.55556e6, 3.2, 0.24e6, 0.28e6, 44.44444),
        (0.08485, 5555.55556e6, 1.6, 24e3, 28e3, 222.2222),
    ];
    for (bi, b) in s.bodies.iter().enumerate() {
        let (a, e, m, ei, gj, rho) = table2[if bi == 0 { 0 } else { 1 }];
        let k = b.section.stiffness.unwrap();
        let mm = b.section.mass.unwrap();
        let area: f64 = a * a;
        let g = e / (2.0 * (1.0 - 0.28));
        assert!(rel(k[0][0], 40e6) < 1e-12);
        assert!(
            rel(k[0][0], e * area) < 1e-4,
            "EA from Table 2 {} vs Table 1",
            e * area
        );
        assert!(rel(k[1][1], 5.0 / 6.0 * g * area) < 1e-5 && k[1][1] == k[2][2]);
        assert!(rel(k[3][3], gj) < 1e-12 && rel(k[4][4], ei) < 1e-12 && k[4][4] == k[5][5]);
        assert!(rel(mm[0][0], m) < 1e-12 && mm[0][0] == mm[1][1] && mm[1][1] == mm[2][2]);
        assert!(rel(mm[4][4], rho * a.powi(4) / 12.0) < 1e-5 && mm[4][4] == mm[5][5]);
        assert!(rel(mm[3][3], 2.0 * mm[4][4]) < 1e-5);
        // off-diagonal terms are zero (doubly symmetric, homogeneous squares)
        for i in 0..6 {
            for j in 0..6 {
                if i != j {
                    assert_eq!(k[i][j], 0.0);
                    assert_eq!(mm[i][j], 0.0);
                }
            }
        }
    }
    // joints: A driven at 20 rad/s about z; C tilted 5° about y (docs/benchmark-problems.md §1.1)
    let a = &s.joints[0];
    assert_eq!(a.kind, JointKind::DrivenRevolute);
    assert_eq!(
        a.phi,
        Some(TimeFunction::ConstantRate {
            rate: 20.0,
            phi0: 0.0
        })
    );
    let c = s.joints[2].axis.unwrap();
    let tilt = c[0].atan2(c[2]).to_degrees();
    assert!((tilt - 5.0).abs() < 1e-4 && c[1] == 0.0, "C axis {c:?}");
    let names: Vec<String> = s.columns();
    for want in [
        "phi_A", "phi_D", "z_B", "z_C", "root1_F1", "root1_M3", "mid2_F1", "mid2_M3",
    ] {
        assert!(names.iter().any(|n| n == want), "missing column {want}");
    }
}

#[test]
fn four_bar_2016_scene_has_the_benchmark_data() {
    // docs/benchmark-problems.md §1.2(b): 16 mm bars 1, 2 and an 8 mm bar 3; ω = −0.6 rad/s; T = 12 s; from rest
    let s = scene("four-bar-2016.json");
    let ea: Vec<f64> = s
        .bodies
        .iter()
        .map(|b| b.section.stiffness.unwrap()[0][0])
        .collect();
    assert_eq!(ea, [52.99e6, 52.99e6, 13.25e6]);
    // EA = E a² with E = 207 GPa (0.1 % from the rounding of the table)
    assert!((207e9 * 0.016f64.powi(2) - 52.99e6).abs() < 1e-3 * 52.99e6);
    assert_eq!(
        s.joints[0].phi,
        Some(TimeFunction::ConstantRate {
            rate: -0.6,
            phi0: 0.0
        })
    );
    assert_eq!(s.integrator.t_end, Some(12.0));
    assert!(s.initial_conditions.bodies.is_empty());
}
