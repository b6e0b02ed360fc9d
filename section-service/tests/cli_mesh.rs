//! `section-service mesh ...` end to end on the built binary.
use section_service::mesh::signed_area;
use shared::Mesh;
use std::process::Command;
use test_support::{assert_success, one_line_failure, scratch_path};

/// Start of every error line of the binary.
const PROG: &str = "section-service: ";

/// Run `cmd`, check that it fails with exit status 2 and one `section-service: ` line, return that line.
fn failure(cmd: &mut Command) -> String {
    one_line_failure(&cmd.output().unwrap(), PROG)
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_section-service"))
}

/// `section-service mesh rectangle --width W --height H --nx NX --ny NY` for `[W, H, NX, NY]`.
fn rectangle([w, h, nx, ny]: [&str; 4]) -> Command {
    let mut c = bin();
    c.args([
        "mesh",
        "rectangle",
        "--width",
        w,
        "--height",
        h,
        "--nx",
        nx,
        "--ny",
        ny,
    ]);
    c
}

/// Run a `mesh` command with `--out` the scratch file `name`, check that it succeeded, read the mesh.
fn mesh_to_file(cmd: &mut Command, name: &str) -> Mesh {
    let out_path = scratch_path(name);
    let out = cmd.arg("--out").arg(&out_path).output().unwrap();
    assert_success(&out, "mesh");
    serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap()
}

/// Run a `mesh` command that writes to stdout, check that it succeeded, parse the mesh.
fn mesh_from_stdout(cmd: &mut Command) -> Mesh {
    let out = cmd.output().unwrap();
    assert_success(&out, "mesh");
    serde_json::from_slice(&out.stdout).unwrap()
}

fn area(mesh: &Mesh) -> f64 {
    mesh.elements
        .iter()
        .map(|e| signed_area(&mesh.nodes, &e.nodes))
        .sum()
}

#[test]
fn rectangle_to_file_and_stdout() {
    let mesh = mesh_to_file(
        rectangle(["0.3", "0.2", "6", "4"]).args([
            "--kind",
            "quad9",
            "--E",
            "2e11",
            "--nu",
            "0.3",
            "--rho",
            "7800",
            "--material",
            "steel",
        ]),
        "rect.json",
    );
    // Q9 lattice: (2·6+1)(2·4+1) nodes, 24 elements; area 0.3·0.2 (closed form).
    assert_eq!(mesh.nodes.len(), 13 * 9);
    assert_eq!(mesh.elements.len(), 24);
    assert!((area(&mesh) - 0.06).abs() < 1e-15);
    assert!(mesh.materials.contains_key("steel"));

    let out = rectangle(["1", "1", "2", "2"])
        .args([
            "--kind",
            "tri3",
            "--diagonal",
            "left",
            "--E",
            "1",
            "--nu",
            "0",
            "--rho",
            "1",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let mesh: Mesh = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(mesh.elements.len(), 8);
    assert!((area(&mesh) - 1.0).abs() < 1e-15);
}

#[test]
fn box_and_tube_from_flags_and_specs() {
    // Uniform isotropic box from flags: area = outer − hollow (closed form).
    let mesh = mesh_from_stdout(
        bin()
            .args([
                "mesh",
                "box",
                "--width",
                "0.2",
                "--height",
                "0.1",
                "--thickness",
                "0.005",
            ])
            .args([
                "--E", "70e9", "--nu", "0.33", "--rho", "2700", "--kind", "quad4",
            ]),
    );
    let exact = 0.2 * 0.1 - 0.19 * 0.09;
    assert!((area(&mesh) - exact).abs() < 1e-15);

    // Layered tube from a spec file: quad8 arcs, relative area error −α⁴/30 (α = π/n_theta) within 1 %.
    let spec = r#"{ "outer_radius": 0.1, "n_theta": 48, "elements_per_ply": 1, "kind": "quad8",
        "plies": [ { "thickness": 0.002, "material": "cfrp", "angle_deg": 30 },
                   { "thickness": 0.002, "material": "cfrp", "angle_deg": -30 } ],
        "materials": { "cfrp": { "kind": "orthotropic", "E1": 140e9, "E2": 10e9, "E3": 10e9,
            "G12": 5e9, "G13": 5e9, "G23": 3.5e9, "nu12": 0.3, "nu13": 0.3, "nu23": 0.4, "rho": 1600 } } }"#;
    let spec_path = scratch_path("tube.json");
    std::fs::write(&spec_path, spec).unwrap();
    let mesh = mesh_to_file(
        bin().args(["mesh", "tube", "--spec"]).arg(&spec_path),
        "tube_mesh.json",
    );
    let pi = std::f64::consts::PI;
    let exact = pi * (0.1f64.powi(2) - 0.096f64.powi(2));
    let alpha = pi / 48.0;
    let rel = (area(&mesh) - exact) / exact;
    assert!(
        (rel + alpha.powi(4) / 30.0).abs() < 0.01 * alpha.powi(4) / 30.0,
        "{rel:e}"
    );
    assert_eq!(
        mesh.elements
            .iter()
            .filter(|e| e.theta3_deg == 30.0)
            .count(),
        48
    );
}

/// `--grading` on the CLI: a graded Q16 rectangle keeps the closed-form area and node count, its cells
/// are smaller at the sides than in the middle (breakpoints x = (1 − β)s + β(w/2)sin(πs/w)), and a grading
/// outside [0, 1] is an error naming the field.
#[test]
fn graded_quad16_rectangle() {
    let args = |grading: &str| {
        let mut c = bin();
        c.args(["mesh", "rectangle", "--width", "0.4", "--height", "0.2"])
            .args([
                "--nx",
                "4",
                "--ny",
                "2",
                "--kind",
                "quad16",
                "--grading",
                grading,
            ])
            .args(["--E", "1", "--nu", "0.3", "--rho", "1"]);
        c
    };
    let mesh = mesh_from_stdout(&mut args("0.8"));
    // Q16 lattice: (3·4+1)(3·2+1) nodes, 8 elements; area 0.4·0.2
    assert_eq!(mesh.nodes.len(), 13 * 7);
    assert_eq!(mesh.elements.len(), 8);
    assert!((area(&mesh) - 0.08).abs() < 1e-15);
    let mut xs: Vec<f64> = mesh
        .elements
        .iter()
        .flat_map(|e| e.nodes[..4].iter().map(|&n| mesh.nodes[n][0]))
        .collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    // breakpoints at s = −0.2, −0.1, 0, 0.1, 0.2: x = 0.2 s + 0.8 · 0.2 · sin(π s / 0.4)
    let expect = |s: f64| 0.2 * s + 0.16 * (std::f64::consts::PI * s / 0.4).sin();
    assert_eq!(xs.len(), 5);
    for (x, s) in xs.iter().zip([-0.2, -0.1, 0.0, 0.1, 0.2]) {
        assert!((x - expect(s)).abs() < 1e-15, "{x} vs {}", expect(s));
    }
    // side cell 0.0669, middle cell 0.1331 (ratio 0.503)
    assert!(xs[1] - xs[0] < 0.6 * (xs[2] - xs[1]));
    let err = failure(&mut args("1.5"));
    assert!(err.contains("grading"), "{err}");
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let err = failure(
        bin()
            .args([
                "mesh",
                "rectangle",
                "--width=-1",
                "--height",
                "1",
                "--nx",
                "2",
                "--ny",
                "2",
            ])
            .args(["--E", "1", "--nu", "0.3", "--rho", "1"]),
    );
    assert!(err.contains("width"), "{err}");
    let err = failure(&mut rectangle(["1", "1", "2", "2"]));
    assert!(err.contains("--E"), "{err}");
    let spec_path = scratch_path("bad_box.json");
    std::fs::write(&spec_path, "{\n  \"width\": 0.2,\n  \"height\": oops\n}").unwrap();
    let err = failure(bin().args(["mesh", "box", "--spec"]).arg(&spec_path));
    assert!(err.contains("line 3 column"), "{err}");
    let err = failure(bin().args(["mesh", "tube", "--spec", "/nonexistent/tube.json"]));
    assert!(err.contains("/nonexistent/tube.json"), "{err}");
    // A layup naming an unknown material names the field.
    let spec = r#"{ "outer_radius": 0.1, "n_theta": 8, "plies": [ { "thickness": 0.01, "material": "wood" } ],
        "materials": { "steel": { "kind": "isotropic", "E": 2e11, "nu": 0.3, "rho": 7800 } } }"#;
    std::fs::write(&spec_path, spec).unwrap();
    let err = failure(bin().args(["mesh", "tube", "--spec"]).arg(&spec_path));
    assert!(err.contains("plies[0].material"), "{err}");
}
