//! BECAS input folders (docs/formats.md): the BECAS user-guide cases S1, S2 and S3 (the published
//! numbers `linear_becas.rs` holds) through BECAS's own files, which tests the frame conversion (BECAS's
//! beam axis z, its fibre and fibre-plane angles), a hand-written folder against the hand-written VABS
//! file of the same section, and errors with their file, line and column.
mod common;
use common::*;
use section_service::files::{parse_becas, parse_vabs, read_becas_dir, BecasFile, BecasFiles};
use shared::{Material, Mesh};
use std::collections::BTreeMap;

/// BECAS's four files for `mesh` (written here from BECAS's documented layout): nodes and elements
/// numbered from 1, Q4 rows padded with zeros, element angles fibre = θ3 and fibre plane = θ1, the
/// materials in `order` as MATPROPS rows.
fn becas_files(mesh: &Mesh, order: &[&str]) -> BecasFiles {
    let mut n2d = String::new();
    for (i, p) in mesh.nodes.iter().enumerate() {
        n2d += &format!("{} {:e} {:e}\n", i + 1, p[0], p[1]);
    }
    let (mut e2d, mut emat) = (String::new(), String::new());
    for (e, el) in mesh.elements.iter().enumerate() {
        let mut n = [0; 8];
        for (k, &a) in el.nodes.iter().enumerate() {
            n[k] = a + 1;
        }
        let cols: Vec<String> = n.iter().map(|v| v.to_string()).collect();
        e2d += &format!("{} {}\n", e + 1, cols.join(" "));
        let m = order.iter().position(|&o| o == el.material).unwrap() + 1;
        emat += &format!("{} {m} {} {}\n", e + 1, el.theta3_deg, el.theta1_deg);
    }
    let mut matprops = String::new();
    for name in order {
        let v = match mesh.materials[*name] {
            Material::Orthotropic {
                E1,
                E2,
                E3,
                G12,
                G13,
                G23,
                nu12,
                nu13,
                nu23,
                rho,
            } => [E1, E2, E3, G12, G13, G23, nu12, nu13, nu23, rho],
            Material::Isotropic { E, nu, rho } => {
                let g = E / (2.0 * (1.0 + nu));
                [E, E, E, g, g, g, nu, nu, nu, rho]
            }
            _ => panic!("BECAS has no anisotropic rows"),
        };
        let row: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
        matprops += &(row.join(" ") + "\n");
    }
    BecasFiles {
        n2d,
        e2d,
        emat,
        matprops,
    }
}

fn k_of(files: &BecasFiles) -> nalgebra::Matrix6<f64> {
    k6(&analyze_default(&parse_becas(files).unwrap()))
}

#[test]
fn becas_s1_and_s2_through_becas_files() {
    // S1: 0.1 square, E = 100, ν = 0.2, 10x10 Q4 (BECAS diagonal, 5 significant digits).
    let mesh = rect(0.1, 0.1, 10, 10, Kind::Q4, iso(100.0, 0.2, 1.0));
    let k = k_of(&becas_files(&mesh, &["m"]));
    for (i, want) in (1..=6).zip([3.4899e-1, 3.4899e-1, 1.0, 8.3384e-4, 8.3384e-4, 5.9084e-4]) {
        assert_sig(becas(&k, i, i), want, 5, &format!("S1 K{i}{i}"));
    }
    // S2: left half E = 100, right half E = 10 (3 significant digits, with the couplings).
    let mut mats = BTreeMap::new();
    mats.insert("left".to_string(), iso(100.0, 0.2, 1.0));
    mats.insert("right".to_string(), iso(10.0, 0.2, 1.0));
    let mesh = rect_with(0.1, 0.1, 10, 10, Kind::Q4, mats, &|x, _| {
        (if x < 0.0 { "left" } else { "right" }.to_string(), 0.0, 0.0)
    });
    let k = k_of(&becas_files(&mesh, &["right", "left"]));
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
        assert_sig(becas(&k, i, j), want, 3, &format!("S2 K{i}{j}"));
    }
}

fn s3_mesh(fibre: f64) -> Mesh {
    let mut mats = BTreeMap::new();
    mats.insert(
        "ply".to_string(),
        section_service::materials::becas_s3_ply(1.0),
    );
    rect_with(0.1, 0.1, 10, 10, Kind::Q4, mats, &|_, _| {
        ("ply".to_string(), 0.0, fibre)
    })
}

#[test]
fn becas_s3_fibre_angles_through_becas_files() {
    for (theta, want, digits) in [
        (
            0.0,
            [5.039e-1, 4.201e-1, 4.800, 4.001e-3, 4.001e-3, 7.737e-4],
            4,
        ),
        (
            90.0,
            [5.0202e-1, 5.0406e-1, 1.2, 1.0004e-3, 1.0002e-3, 8.5081e-4],
            5,
        ),
    ] {
        let k = k_of(&becas_files(&s3_mesh(theta), &["ply"]));
        for (i, want) in (1..=6).zip(want) {
            assert_sig(
                becas(&k, i, i),
                want,
                digits,
                &format!("S3({theta}) K{i}{i}"),
            );
        }
    }
    // 22.5°: the couplings K13 (shear–extension) and K46 (bending–twist) fix the sign of the fibre angle.
    let k = k_of(&becas_files(&s3_mesh(22.5), &["ply"]));
    for (i, j, want) in [
        (1, 1, 7.598e-1),
        (2, 2, 4.129e-1),
        (3, 3, 3.435),
        (4, 4, 2.489e-3),
        (5, 5, 2.274e-3),
        (6, 6, 9.499e-4),
        (1, 3, 7.387e-1),
        (4, 6, -4.613e-4),
    ] {
        assert_sig(becas(&k, i, j), want, 4, &format!("S3(22.5) K{i}{j}"));
    }
}

#[test]
fn fibre_plane_angle_turns_the_ply_with_the_section() {
    // The S3 square at 22.5° turned by 90° about the beam axis (x, y) -> (−y, x), its plies with it
    // (fibre-plane angle 90°): the 6x6 is the turned one, R K Rᵀ with R taking force components
    // (F1, F2, F3) to (F1, −F3, F2) and the same for the moments. A wrong sign or axis of the fibre-plane angle breaks it.
    let base = s3_mesh(22.5);
    let mut turned = base.clone();
    for p in &mut turned.nodes {
        *p = [-p[1], p[0]];
    }
    for el in &mut turned.elements {
        el.theta1_deg = 90.0;
    }
    let k0 = k_of(&becas_files(&base, &["ply"]));
    let k1 = k_of(&becas_files(&turned, &["ply"]));
    let mut r = nalgebra::Matrix6::<f64>::zeros();
    for b in [0, 3] {
        r[(b, b)] = 1.0;
        r[(b + 1, b + 2)] = -1.0;
        r[(b + 2, b + 1)] = 1.0;
    }
    // F' = R F (and the same for the strains), so K' = R K Rᵀ; compared entry by entry, scaled.
    let want = r * k0 * r.transpose();
    let mut worst = 0.0f64;
    for i in 0..6 {
        for j in 0..6 {
            let s = (want[(i, i)] * want[(j, j)]).sqrt();
            worst = worst.max((k1[(i, j)] - want[(i, j)]).abs() / s);
        }
    }
    assert!(worst < 1e-9, "worst {worst:e}\n{k1:.4e}\n{want:.4e}");
    // With the fibre-plane angle left at 0 the turned section is a different one.
    let mut unturned_plies = turned.clone();
    for el in &mut unturned_plies.elements {
        el.theta1_deg = 0.0;
    }
    let k2 = k_of(&becas_files(&unturned_plies, &["ply"]));
    assert!((k2[(0, 1)] - want[(0, 1)]).abs() > 1e-3 * (want[(0, 0)] * want[(1, 1)]).sqrt());
}

fn folder() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/becas/s3_square_q4")
}

#[test]
fn hand_written_folder_is_the_hand_written_vabs_file() {
    // Comments, commas, five-column Q4 rows and a clockwise element (reversed on reading).
    let becas = read_becas_dir(&folder()).unwrap();
    let vabs_path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/vabs/s3_square_q4.sg");
    let vabs = parse_vabs(&std::fs::read_to_string(vabs_path).unwrap()).unwrap();
    assert_eq!(becas, vabs);
}

#[test]
fn bad_becas_files_name_the_file_line_and_column() {
    let read = |f: &str| std::fs::read_to_string(folder().join(f)).unwrap();
    let good = BecasFiles {
        n2d: read("N2D.in"),
        e2d: read("E2D.in"),
        emat: read("EMAT.in"),
        matprops: read("MATPROPS.in"),
    };
    assert!(parse_becas(&good).is_ok());
    type Edit = fn(&mut BecasFiles);
    let cases: [(Edit, BecasFile, &str, usize, usize); 8] = [
        (
            |f| f.e2d = f.e2d.replace("2 2 3 6 5", "2 2 3 x 5"),
            BecasFile::E2d,
            "malformed_becas",
            2,
            7,
        ),
        (
            |f| f.e2d = f.e2d.replace("2 2 3 6 5", "2 2 3 16 5"),
            BecasFile::E2d,
            "malformed_becas",
            2,
            7,
        ),
        (
            |f| f.e2d = f.e2d.replace("2 2 3 6 5", "2 2 3 6"),
            BecasFile::E2d,
            "malformed_becas",
            2,
            8,
        ),
        (
            |f| f.n2d = f.n2d.replace("3, 0.05, -0.05", "3, 0.05, -0.05, 1"),
            BecasFile::N2d,
            "malformed_becas",
            4,
            17,
        ),
        (
            |f| f.emat = f.emat.replace("3 1 22.5 0.0\n", ""),
            BecasFile::Emat,
            "malformed_becas",
            3,
            1,
        ),
        (
            |f| f.emat = f.emat.replace("3 1 22.5", "3 2 22.5"),
            BecasFile::Emat,
            "malformed_becas",
            3,
            3,
        ),
        (
            |f| f.matprops = f.matprops.replace("0.19 0.26", "0.19 2.26"),
            BecasFile::Matprops,
            "not_positive_definite",
            1,
            1,
        ),
        (
            |f| f.e2d = f.e2d.replace("4 5 6 9 8", "4 5 6 5 8"),
            BecasFile::E2d,
            "repeated_node",
            4,
            1,
        ),
    ];
    for (i, (edit, file, code, line, column)) in cases.into_iter().enumerate() {
        let mut f = good.clone();
        edit(&mut f);
        assert_ne!(f, good, "case {i} changed nothing");
        let e = parse_becas(&f).expect_err(&format!("case {i}"));
        assert_eq!(
            (
                e.file,
                e.source.code.as_str(),
                e.source.line,
                e.source.column
            ),
            (file, code, line, column),
            "case {i}: {e}"
        );
    }
    // A missing file is named by its path.
    let dir = test_support::temp_dir("becas-missing");
    std::fs::write(dir.path().join("N2D.in"), &good.n2d).unwrap();
    let e = read_becas_dir(dir.path()).unwrap_err();
    assert!(
        e.info().field.as_deref().unwrap().ends_with("E2D.in"),
        "{e}"
    );
}
