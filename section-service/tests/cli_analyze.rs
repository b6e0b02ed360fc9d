//! `section-service analyze ...` end to end on the built binary.
use section_service::mesh::{self, ElementKind};
use shared::api::SectionResponse;
use shared::Material;
use std::process::Command;
use test_support::{assert_success, one_line_failure, rel, scratch_path, steel};

/// Start of every error line of the binary.
const PROG: &str = "section-service: ";

/// Run `cmd`, check that it fails with exit status 2 and one `section-service: ` line, return that line.
fn failure(cmd: &mut Command) -> String {
    one_line_failure(&cmd.output().unwrap(), PROG)
}

/// Write `text` to `path`, run `section-service analyze` on it and return its one failure line.
fn analyze_text(path: &std::path::Path, text: &str) -> String {
    std::fs::write(path, text).unwrap();
    failure(analyze().arg(path))
}

/// `section-service analyze`, arguments to follow.
fn analyze() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_section-service"));
    c.arg("analyze");
    c
}

const MATERIALS: &str =
    r#"{ "steel": { "kind": "isotropic", "E": 2.0e11, "nu": 0.3, "rho": 7800 } }"#;

/// 2 x 1 m rectangle as two unit quad4 in a Gmsh 4.1 file, physical surface "plate".
const PLATE_MSH: &str = "$MeshFormat
4.1 0 8
$EndMeshFormat
$PhysicalNames
1
2 1 \"plate\"
$EndPhysicalNames
$Entities
0 0 1 0
1 -1 -0.5 0 1 0.5 0 1 1 0
$EndEntities
$Nodes
1 6 1 6
2 1 0 6
1
2
3
4
5
6
-1 -0.5 0
0 -0.5 0
1 -0.5 0
-1 0.5 0
0 0.5 0
1 0.5 0
$EndNodes
$Elements
1 2 1 2
2 1 3 2
1 1 2 5 4
2 2 3 6 5
$EndElements
";

#[test]
fn unreadable_and_malformed_inputs_exit_2_with_one_line() {
    let err = failure(analyze().args(["/nonexistent/mesh.json"]));
    assert!(
        err.contains("/nonexistent/mesh.json") && err.contains("cannot read"),
        "{err}"
    );

    let bad = scratch_path("bad.json");
    let err = analyze_text(
        &bad,
        "{\n  \"nodes\": [[0, 0], [1, 0]],\n  \"elements\": [ {\"nodes\": [0, 1,, 2]} ]\n}",
    );
    assert!(err.contains("line 3 column"), "{err}");

    // Wrong shape: unknown field (the wire types deny unknown fields).
    let err = analyze_text(
        &bad,
        r#"{"nodes": [], "elements": [], "materials": {}, "extra": 1}"#,
    );
    assert!(err.contains("extra"), "{err}");

    // .msh needs --materials.
    let msh = scratch_path("plate.msh");
    std::fs::write(&msh, PLATE_MSH).unwrap();
    let err = failure(analyze().arg(&msh));
    assert!(err.contains("--materials"), "{err}");

    // The physical group has no material: the error names file and line of the first element.
    let mats = scratch_path("materials.json");
    std::fs::write(&mats, MATERIALS).unwrap();
    let err = failure(&mut analyze_msh(&msh, &mats));
    assert!(err.contains("plate.msh:31"), "{err}");
    assert!(err.contains("'plate'"), "{err}");

    // Truncated .msh: the line of the end of file is named.
    let truncated = scratch_path("truncated.msh");
    std::fs::write(
        &truncated,
        &PLATE_MSH[..PLATE_MSH.find("$EndNodes").unwrap()],
    )
    .unwrap();
    let err = failure(analyze_msh(&truncated, &mats).args(["--material-map", "plate=steel"]));
    assert!(
        err.contains("truncated.msh:26") && err.contains("$EndNodes"),
        "{err}"
    );

    let err = failure(analyze_msh(&msh, &mats).args(["--material-map", "plate"]));
    assert!(err.contains("GROUP=MATERIAL"), "{err}");

    // A float where a node index belongs: the line shows it short (`1e300`), never as its 301 digits.
    let err = analyze_text(
        &bad,
        r#"{"nodes": [[0, 0], [1, 0], [1, 1]], "elements": [{"nodes": [0, 1, 1e300]}], "materials": {}}"#,
    );
    assert!(
        (err.contains("1e300") || err.contains("1e+300")) && !err.contains("0000000000"),
        "{err}"
    );
}

/// `section-service analyze <msh> --materials <mats>`, further arguments to follow.
fn analyze_msh(msh: &std::path::Path, mats: &std::path::Path) -> Command {
    let mut c = analyze();
    c.arg(msh).arg("--materials").arg(mats);
    c
}

fn analyze_ok(args: &[&std::ffi::OsStr]) -> SectionResponse {
    let out = analyze().args(args).output().unwrap();
    assert_success(&out, "analyze");
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn seed_square_properties_and_section_id() {
    // Seed bar 1: a = 0.26833 m, E = 555.55556e6 Pa, nu = -0.28, rho = 44.44444 kg/m³, 10 x 10 Q8.
    let (a, e, rho) = (0.26833, 555.55556e6, 44.44444);
    let mesh = mesh::rectangle(
        a,
        a,
        10,
        10,
        ElementKind::Quad8,
        "bar",
        Material::Isotropic {
            E: e,
            nu: -0.28,
            rho,
        },
    )
    .unwrap();
    let path = scratch_path("seed.json");
    std::fs::write(&path, serde_json::to_string(&mesh).unwrap()).unwrap();
    let r = analyze_ok(&[path.as_os_str()]);
    let p = &r.properties;
    // Closed forms E·A, E·a⁴/12, ρ·A (1e-9 relative).
    assert!(rel(p.area, a * a) < 1e-9);
    assert!(rel(p.timoshenko_stiffness[0][0], e * a * a) < 1e-9);
    assert!(rel(p.classical_stiffness[2][2], e * a.powi(4) / 12.0) < 1e-9);
    assert!(rel(p.classical_stiffness[3][3], e * a.powi(4) / 12.0) < 1e-9);
    assert!(rel(p.mass_per_length, rho * a * a) < 1e-9);
    assert_eq!(p.mesh_stats.elements, 100);
    // section_id: SHA-256 hex of canonical mesh, options and solver version (64 hex digits), stable.
    assert_eq!(r.section_id.len(), 64);
    assert!(r.section_id.chars().all(|c| c.is_ascii_hexdigit()));
    let again = analyze_ok(&[path.as_os_str(), "--compact".as_ref()]);
    assert_eq!(again.section_id, r.section_id);
}

#[test]
fn msh_input_equals_the_generated_json_mesh() {
    // The same 2 x 1 plate of two quad4 from the generator (JSON) and from the .msh file.
    let mesh = mesh::rectangle(2.0, 1.0, 2, 1, ElementKind::Quad4, "steel", steel()).unwrap();
    let json = scratch_path("plate.json");
    std::fs::write(&json, serde_json::to_string(&mesh).unwrap()).unwrap();
    let msh = scratch_path("plate2.msh");
    std::fs::write(&msh, PLATE_MSH).unwrap();
    let mats = scratch_path("materials2.json");
    std::fs::write(&mats, MATERIALS).unwrap();
    let a = analyze_ok(&[json.as_os_str()]);
    let b = analyze_ok(&[
        msh.as_os_str(),
        "--materials".as_ref(),
        mats.as_os_str(),
        "--material-map".as_ref(),
        "plate=steel".as_ref(),
    ]);
    // Same nodes in the same order (tags 1..6 = the generator's row-by-row order): identical meshes,
    // hence the same id and the same numbers.
    assert_eq!(a.section_id, b.section_id);
    assert_eq!(a.properties, b.properties);
}

#[test]
fn invalid_mesh_names_the_field() {
    let bad = scratch_path("unknown_material.json");
    let err = analyze_text(
        &bad,
        r#"{"nodes": [[0,0],[1,0],[0,1]], "elements": [{"nodes": [0,1,2], "material": "wood"}],
            "materials": {"steel": {"kind": "isotropic", "E": 2e11, "nu": 0.3, "rho": 7800}}}"#,
    );
    assert!(err.contains("elements[0].material"), "{err}");
}
