//! `section-service analyze FILE.msh` on real Gmsh 4.15 output (fixtures in tests/data, made by
//! tests/data/make_fixtures.py): a 0.2 x 0.1 m rectangle, left half physical surface "soft", right half
//! "hard", meshed as tri6, quad8 (incomplete second order) and quad4.
use shared::api::SectionResponse;
use std::path::PathBuf;
use std::process::Command;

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
    let dir = std::env::temp_dir().join(format!("cli_gmsh_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mats = dir.join("materials.json");
    // Same ν in both halves: no Poisson mismatch, so EA and the tension centre are exact on any mesh.
    std::fs::write(
        &mats,
        format!(
            r#"{{ "soft_mat": {{ "kind": "isotropic", "E": {E_SOFT}, "nu": 0.3, "rho": {RHO_SOFT} }},
                 "hard": {{ "kind": "isotropic", "E": {E_HARD}, "nu": 0.3, "rho": {RHO_HARD} }} }}"#
        ),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_section-service"))
        .arg("analyze")
        .arg(data(file))
        .arg("--materials")
        .arg(&mats)
        // "soft" is mapped explicitly; "hard" finds the material of the same name.
        .args(["--material-map", "soft=soft_mat"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{file}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn gmsh_files_give_the_closed_form_axial_and_mass_properties() {
    let half = 0.1 * 0.1;
    for (file, kind, count) in [
        ("two_halves_tri6.msh", "tri6", 132),
        ("two_halves_quad8.msh", "quad8", 89),
        ("two_halves_quad4.msh", "quad4", 89),
    ] {
        let p = analyze(file).properties;
        assert_eq!(p.mesh_stats.element_types.get(kind), Some(&count), "{file}");
        assert_eq!(p.mesh_stats.elements, count, "{file}");
        let rel = |x: f64, y: f64| ((x - y) / y).abs();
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
        // bilinear Q4 cannot hold a quadratic at all (measured 3.9e-3, converging as h²).
        let ei22 = (E_SOFT + E_HARD) * 0.1 * 0.1f64.powi(3) / 12.0;
        let tol = match kind {
            "tri6" => 1e-9,
            "quad8" => 1e-5,
            _ => 1e-2,
        };
        let err = rel(p.classical_stiffness[2][2], ei22);
        assert!(err < tol, "{file}: EI22 rel. error {err:e}");
    }
}
