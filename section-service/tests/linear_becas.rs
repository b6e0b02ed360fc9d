//! BECAS / ANBA4 mesh-exact references (`docs/theory/section-analysis.md` §4.1–4.2) on the same meshes.
mod common;
use common::*;

#[test]
fn becas_s1_square_q4() {
    // BECAS user guide S1 (GXBeam test/section.jl): 0.1 square, E = 100, ν = 0.2, 10x10 Q4, 4 digits.
    let mesh = rect(0.1, 0.1, 10, 10, Kind::Q4, iso(100.0, 0.2, 1.0));
    let s = analyze_default(&mesh);
    let k = k6(&s);
    println!("{k:.6e}");
    assert_becas_diagonal(
        &k,
        [3.4899e-1, 3.4899e-1, 1.0, 8.3384e-4, 8.3384e-4, 5.9084e-4],
        5,
        "",
    );
}

/// The BECAS diagonal `K11..K66` of `k` against `want` to `digits` significant digits, the entries
/// named `{label}Kii` in the failure message.
fn assert_becas_diagonal(k: &nalgebra::Matrix6<f64>, want: [f64; 6], digits: i32, label: &str) {
    for (i, want) in (1..=6).zip(want) {
        assert_sig(becas(k, i, i), want, digits, &format!("{label}K{i}{i}"));
    }
}

fn becas_mesh_two(w: f64, left: shared::Material, right: shared::Material) -> shared::Mesh {
    let mut mats = std::collections::BTreeMap::new();
    mats.insert("left".to_string(), left);
    mats.insert("right".to_string(), right);
    rect_with(w, w, 10, 10, Kind::Q4, mats, &|x, _| {
        (if x < 0.0 { "left" } else { "right" }.to_string(), 0.0, 0.0)
    })
}

fn s3_material() -> shared::Material {
    // BECAS S3 orthotropic (docs/theory/section-analysis.md §4.2)
    becas_s3_ply(1.0)
}

fn s3(theta: f64) -> nalgebra::Matrix6<f64> {
    let mut mats = std::collections::BTreeMap::new();
    mats.insert("ply".to_string(), s3_material());
    // BECAS/GXBeam fibre angle θ: e1 = cosθ x1 + sinθ x_local, x_local = x2 here: VABS θ1 = 0, θ3 = θ.
    let mesh = rect_with(0.1, 0.1, 10, 10, Kind::Q4, mats, &|_, _| {
        ("ply".to_string(), 0.0, theta)
    });
    k6(&analyze_default(&mesh))
}

#[test]
fn becas_s1_centres_and_zero_couplings() {
    // S1: sc = tc = (0, 0); a doubly symmetric isotropic square has a diagonal 6x6.
    let mesh = rect(0.1, 0.1, 10, 10, Kind::Q4, iso(100.0, 0.2, 1.0));
    let s = analyze_default(&mesh);
    let k = k6(&s);
    for i in 0..6 {
        for j in 0..6 {
            if i != j {
                assert!(k[(i, j)].abs() < 1e-12 * k[(i, i)].abs().max(k[(j, j)].abs()));
            }
        }
    }
    for c in [
        s.properties.shear_center,
        s.properties.tension_center,
        s.properties.mass_center,
    ] {
        assert!(c[0].abs() < 1e-14 && c[1].abs() < 1e-14);
    }
}

#[test]
fn becas_s2_two_materials() {
    // S2 (GXBeam test/section.jl): left half iso1 (E = 100, ν = 0.2), right half E = 10 (iso1/10, same ν;
    // GXBeam notes the guide's ν of iso2 is a misprint). References have 3 significant digits.
    let k6m = k6(&analyze_default(&becas_mesh_two(
        0.1,
        iso(100.0, 0.2, 1.0),
        iso(10.0, 0.2, 1.0),
    )));
    println!("{k6m:.4e}");
    for (i, j, want) in [
        (1, 1, 1.28e-1),
        (2, 2, 1.92e-1),
        (3, 3, 5.50e-1),
        (4, 4, 4.59e-4),
        (5, 5, 4.59e-4),
        (6, 6, 2.77e-4),
        (2, 6, -3.93e-3),
        (3, 5, 1.13e-2),
    ] {
        assert_sig(becas(&k6m, i, j), want, 3, &format!("S2 K{i}{j}"));
    }
}

#[test]
fn becas_s3_orthotropic_0_and_90_deg() {
    // S3 θ = 0° with 4 significant digits, θ = 90° with 5 as published.
    for (theta, want, digits, label) in [
        (
            0.0,
            [5.039e-1, 4.201e-1, 4.800, 4.001e-3, 4.001e-3, 7.737e-4],
            4,
            "S3(0) ",
        ),
        (
            90.0,
            [5.0202e-1, 5.0406e-1, 1.2, 1.0004e-3, 1.0002e-3, 8.5081e-4],
            5,
            "S3(90) ",
        ),
    ] {
        assert_becas_diagonal(&s3(theta), want, digits, label);
    }
}

/// BECAS S3 at θ = 22.5° (docs/theory/section-analysis.md §4.2), 4 significant digits: (i, j, K_ij) at BECAS
/// indices, with the couplings K13 (Fx–Fz: shear–extension) and K46 (Mx–Mz: bending–twist).
const S3_22_5_DEG: [(usize, usize, f64); 8] = [
    (1, 1, 7.598e-1),
    (2, 2, 4.129e-1),
    (3, 3, 3.435),
    (4, 4, 2.489e-3),
    (5, 5, 2.274e-3),
    (6, 6, 9.499e-4),
    (1, 3, 7.387e-1),
    (4, 6, -4.613e-4),
];

#[test]
fn becas_s3_orthotropic_22_5_deg() {
    // S3 θ = 22.5°, 4 significant digits, including the couplings K13 (Fx–Fz: shear–extension) and
    // K46 (Mx–Mz: bending–twist) whose signs pin down the ply-angle convention.
    let k = s3(22.5);
    println!("{k:.4e}");
    for (i, j, want) in S3_22_5_DEG {
        assert_sig(becas(&k, i, j), want, 4, &format!("S3(22.5) K{i}{j}"));
    }
}

/// The S3 ply turned by the fibre angle θ about x3 (`e1 = cosθ x1 + sinθ x2`), as a general anisotropic
/// stiffness in the beam axes: the orthotropic compliance is inverted and the fourth-order tensor rotated
/// component by component, `C'_ijkl = a_mi a_nj a_pk a_ql C_mnpq` with `a_mi = e_m · x_i`, independently
/// of the library's ply-rotation code. Returns the 21 upper-triangle entries, Voigt order
/// `[11, 22, 33, 23, 13, 12]` with engineering shears (the `Anisotropic` wire format).
fn s3_rotated_anisotropic(theta_deg: f64) -> Vec<f64> {
    let (e1, e2, e3, g12, g13, g23, nu12, nu13, nu23) =
        (480.0, 120.0, 120.0, 60.0, 50.0, 60.0, 0.19, 0.26, 0.19);
    let mut s = nalgebra::Matrix6::<f64>::zeros();
    s[(0, 0)] = 1.0 / e1;
    s[(1, 1)] = 1.0 / e2;
    s[(2, 2)] = 1.0 / e3;
    s[(0, 1)] = -nu12 / e1;
    s[(0, 2)] = -nu13 / e1;
    s[(1, 2)] = -nu23 / e2;
    s[(3, 3)] = 1.0 / g23;
    s[(4, 4)] = 1.0 / g13;
    s[(5, 5)] = 1.0 / g12;
    let s = nalgebra::Matrix6::from_fn(|i, j| s[(i.min(j), i.max(j))]);
    let c = s.try_inverse().unwrap();
    let voigt = |i: usize, j: usize| match (i.min(j), i.max(j)) {
        (0, 0) => 0,
        (1, 1) => 1,
        (2, 2) => 2,
        (1, 2) => 3,
        (0, 2) => 4,
        _ => 5,
    };
    let (co, si) = (theta_deg.to_radians().cos(), theta_deg.to_radians().sin());
    let a = [[co, si, 0.0], [-si, co, 0.0], [0.0, 0.0, 1.0]];
    let rotated = |i: usize, j: usize, k: usize, l: usize| {
        let mut sum = 0.0;
        for m in 0..3 {
            for n in 0..3 {
                for p in 0..3 {
                    for q in 0..3 {
                        sum +=
                            a[m][i] * a[n][j] * a[p][k] * a[q][l] * c[(voigt(m, n), voigt(p, q))];
                    }
                }
            }
        }
        sum
    };
    let pairs = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)];
    let mut upper = Vec::new();
    for (row, &(i, j)) in pairs.iter().enumerate() {
        for &(k, l) in &pairs[row..] {
            upper.push(rotated(i, j, k, l));
        }
    }
    upper
}

#[test]
fn becas_s3_22_5_deg_as_a_general_anisotropic_material() {
    // The general anisotropic input path against the same BECAS S3 θ = 22.5° values (4 significant
    // digits), with the ply rotation done outside the library (`s3_rotated_anisotropic`) and element
    // angles 0; and equal to the orthotropic input with θ3 = 22.5° to round-off (1e-12 of the diagonal
    // scale: both describe the same material).
    let mut mats = std::collections::BTreeMap::new();
    mats.insert(
        "aniso".to_string(),
        shared::Material::Anisotropic {
            C: s3_rotated_anisotropic(22.5),
            rho: 1.0,
        },
    );
    let mesh = rect_with(0.1, 0.1, 10, 10, Kind::Q4, mats, &|_, _| {
        ("aniso".to_string(), 0.0, 0.0)
    });
    let k = k6(&analyze_default(&mesh));
    for (i, j, want) in S3_22_5_DEG {
        assert_sig(
            becas(&k, i, j),
            want,
            4,
            &format!("anisotropic S3(22.5) K{i}{j}"),
        );
    }
    let diff = max_rel_diff(&s3(22.5), &k);
    assert!(
        diff < 1e-12,
        "anisotropic vs orthotropic θ3 = 22.5°: {diff:e}"
    );
}

#[test]
fn anba4_unit_square_p2() {
    // ANBA4 examples/test/test_anbax_isotropic.py: E = 1, ν = 0.33, dolfin UnitSquareMesh(10, 10) (default
    // "right" diagonal: each cell split from its lower-left to its upper-right corner), P2 = tri6, centred.
    // Published diag (Fx, Fy, Fz, Mx, My, Mz) = (0.311064401, 0.311064401, 1.0, 0.0833333, 0.0833333,
    // 0.0528559454); mass (ρ = 1) diag (1, 1, 1, 1/12, 1/12, 1/6).
    let s = analyze_default(&rect(1.0, 1.0, 10, 10, Kind::T6, iso(1.0, 0.33, 1.0)));
    let k = k6(&s);
    let other = k6(&analyze_default(&rect(
        1.0,
        1.0,
        10,
        10,
        Kind::T6Alt,
        iso(1.0, 0.33, 1.0),
    )));
    println!(
        "right diagonal: {:.9} {:.9} {:.10}",
        becas(&k, 1, 1),
        becas(&k, 2, 2),
        becas(&k, 6, 6)
    );
    println!(
        "left diagonal:  {:.9} {:.9} {:.10}",
        becas(&other, 1, 1),
        becas(&other, 2, 2),
        becas(&other, 6, 6)
    );
    assert_becas_diagonal(
        &k,
        [
            0.311064401,
            0.311064401,
            1.0,
            0.0833333,
            0.0833333,
            0.0528559454,
        ],
        6,
        "ANBA ",
    );
    let m = &s.properties.mass_matrix;
    for (i, want) in [
        (0, 1.0),
        (1, 1.0),
        (2, 1.0),
        (3, 1.0 / 6.0),
        (4, 1.0 / 12.0),
        (5, 1.0 / 12.0),
    ] {
        assert!((m[i][i] - want).abs() < 1e-12, "M{i}{i}");
    }
}
