//! `section-service analyze FILE.msh` on real Gmsh 4.15 output (fixtures in tests/data, made by
//! tests/data/make_fixtures.py): a 0.2 x 0.1 m rectangle, left half physical surface "soft", right half
//! "hard", meshed as tri6, quad8 (incomplete second order), quad4 and quad16 (complete third order, type 36);
//! and a circular tube (physical surface "alu") meshed as quad8 and quad16, whose high-order nodes Gmsh puts
//! on the arcs.
use shared::api::SectionResponse;
use std::path::PathBuf;
use std::process::Command;
use test_support::{assert_success, rel, scratch_path};

const E_SOFT: f64 = 1.0e9;
const E_HARD: f64 = 1.0e10;
const RHO_SOFT: f64 = 1000.0;
const RHO_HARD: f64 = 3000.0;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn analyze(file: &str) -> SectionResponse {
    // Same ν in both halves: no Poisson mismatch, so EA and the tension centre are exact on any mesh.
    let materials = format!(
        r#"{{ "soft_mat": {{ "kind": "isotropic", "E": {E_SOFT}, "nu": 0.3, "rho": {RHO_SOFT} }},
             "hard": {{ "kind": "isotropic", "E": {E_HARD}, "nu": 0.3, "rho": {RHO_HARD} }} }}"#
    );
    // "soft" is mapped explicitly; "hard" finds the material of the same name.
    analyze_with(file, &materials, &["--material-map", "soft=soft_mat"])
}

fn analyze_with(file: &str, materials: &str, extra: &[&str]) -> SectionResponse {
    let mats = scratch_path(&format!("materials_{file}.json"));
    std::fs::write(&mats, materials).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_section-service"))
        .arg("analyze")
        .arg(data(file))
        .arg("--materials")
        .arg(&mats)
        .args(extra)
        .output()
        .unwrap();
    assert_success(&out, file);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn gmsh_files_give_the_closed_form_axial_and_mass_properties() {
    let half = 0.1 * 0.1;
    for (file, kind, count) in [
        ("two_halves_tri6.msh", "tri6", 132),
        ("two_halves_quad8.msh", "quad8", 89),
        ("two_halves_quad4.msh", "quad4", 89),
        ("two_halves_quad16.msh", "quad16", 89),
    ] {
        let p = analyze(file).properties;
        assert_eq!(p.mesh_stats.element_types.get(kind), Some(&count), "{file}");
        assert_eq!(p.mesh_stats.elements, count, "{file}");
        // Closed forms (straight-edged rectangle, exact on any mesh of it): area, EA = ΣE·A,
        // mass = Σρ·A, tension centre x2 = Σ E·A·x̄2 / EA with half centroids at ∓0.05 m, mass centre
        // likewise with ρ. Tolerance 1e-9 relative (round-off of the solver only).
        assert!(rel(p.area, 2.0 * half) < 1e-12, "{file}: area {}", p.area);
        let ea = (E_SOFT + E_HARD) * half;
        assert!(rel(p.timoshenko_stiffness[0][0], ea) < 1e-9, "{file}");
        assert!(rel(p.classical_stiffness[0][0], ea) < 1e-9, "{file}");
        assert!(rel(p.mass_per_length, (RHO_SOFT + RHO_HARD) * half) < 1e-12);
        let tc = 0.05 * (E_HARD - E_SOFT) / (E_HARD + E_SOFT);
        assert!(
            rel(p.tension_center[0], tc) < 1e-9,
            "{file}: {:?}",
            p.tension_center
        );
        assert!(p.tension_center[1].abs() < 1e-9 * 0.05, "{file}");
        let mc = 0.05 * (RHO_HARD - RHO_SOFT) / (RHO_HARD + RHO_SOFT);
        assert!(rel(p.mass_center[0], mc) < 1e-12, "{file}");
        // EI22 (bending about x2, curvature κ2) about the origin: Σ E·b·h³/12 (h = 0.1 along x3),
        // unaffected by the x2 offset of the tension centre. Exact only if the elements reproduce the
        // quadratic anticlastic warping: tri6 (affine) do, to round-off; Gmsh's quads are not
        // parallelograms, where serendipity Q8 loses quadratic completeness (measured 1.5e-6) and
        // bilinear Q4 cannot hold a quadratic at all (measured 3.9e-3, converging as h²). Gmsh places the
        // Q16 edge and interior nodes at the bilinear images of the 1/3 points, so the map is bilinear and
        // the bicubic space holds every cubic of (x2, x3): exact to round-off (measured 3e-15). A wrong
        // type-36 interior order would bend the map and lose that (or invert the element).
        let ei22 = (E_SOFT + E_HARD) * 0.1 * 0.1f64.powi(3) / 12.0;
        let tol = match kind {
            "tri6" | "quad16" => 1e-9,
            "quad8" => 1e-5,
            _ => 1e-2,
        };
        let err = rel(p.classical_stiffness[2][2], ei22);
        assert!(err < tol, "{file}: EI22 rel. error {err:e}");
    }
}

#[test]
fn gmsh_tube_meshes_give_the_closed_form_tube_properties() {
    // Circular tube Ri = 0.03 m, Ro = 0.05 m of one isotropic material, meshed by Gmsh with curved quads.
    // Closed forms: A = π(Ro²−Ri²), GJ = G·π/2·(Ro⁴−Ri⁴) (Saint-Venant: no warping in a circular tube),
    // EI22 = EI33 = E·π/4·(Ro⁴−Ri⁴), shear and tension centres at the axis.
    // The only error is the elements' polynomial approximation of the two circles (Gmsh puts the edge nodes
    // on the arcs): measured area / GJ / EI errors 1.7e-7 / 6.4e-9 / 6.2e-9 for quad16 (cubic edges) and
    // 1.1e-6 / 4.4e-8 / 5.2e-7 for quad8 (quadratic edges). Tolerances: 5e-7 (area) and 5e-8 (GJ, EI) for
    // quad16, 5e-6 and 2e-6 for quad8.
    let (e, nu, rho) = (73.0e9, 0.33, 2700.0);
    let materials =
        format!(r#"{{ "alu": {{ "kind": "isotropic", "E": {e}, "nu": {nu}, "rho": {rho} }} }}"#);
    let (ri, ro) = (0.03f64, 0.05f64);
    let area = std::f64::consts::PI * (ro * ro - ri * ri);
    let ip = std::f64::consts::FRAC_PI_2 * (ro.powi(4) - ri.powi(4));
    let g = e / (2.0 * (1.0 + nu));
    for (file, kind, tol_area, tol_k) in [
        ("tube_quad16.msh", "quad16", 5e-7, 5e-8),
        ("tube_quad8.msh", "quad8", 5e-6, 2e-6),
    ] {
        let p = analyze_with(file, &materials, &[]).properties;
        assert_eq!(p.mesh_stats.element_types.get(kind), Some(&183), "{file}");
        assert!(rel(p.area, area) < tol_area, "{file}: area {}", p.area);
        assert!(rel(p.mass_per_length, rho * area) < tol_area, "{file}");
        let k = &p.timoshenko_stiffness;
        assert!(rel(k[0][0], e * area) < tol_area, "{file}: EA");
        let gj = rel(k[3][3], g * ip);
        assert!(gj < tol_k, "{file}: GJ rel. error {gj:e}");
        for i in [4, 5] {
            let ei = rel(k[i][i], e * ip / 2.0);
            assert!(ei < tol_k, "{file}: K{i}{i} rel. error {ei:e}");
        }
        for c in p.shear_center.iter().chain(p.tension_center.iter()) {
            assert!(
                c.abs() < 1e-10 * ro,
                "{file}: centres {:?} {:?}",
                p.shear_center,
                p.tension_center
            );
        }
    }
}
