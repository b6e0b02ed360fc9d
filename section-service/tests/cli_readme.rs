//! The README's section-analysis example runs as printed: the seed's bar-1 square with its auxetic material
//! (`--nu -0.28`, a negative Poisson's ratio that the command line must take as a value, not as a flag), then
//! `analyze` of the mesh it wrote.
use shared::{Material, Mesh};
use std::process::Command;
use test_support::{assert_success, temp_dir};

#[test]
fn the_readme_mesh_and_analyze_commands_run_with_a_negative_poisson_ratio() {
    let dir = temp_dir("readme");
    let mesh_path = dir.path().join("bar1.json");
    let bin = env!("CARGO_BIN_EXE_section-service");
    // As in README.md "Section analysis (CLI)".
    let out = Command::new(bin)
        .args([
            "mesh",
            "rectangle",
            "--width",
            "0.26833",
            "--height",
            "0.26833",
            "--nx",
            "10",
            "--ny",
            "10",
            "--kind",
            "quad8",
            "--E",
            "555.55556e6",
            "--nu",
            "-0.28",
            "--rho",
            "44.44444",
            "--out",
        ])
        .arg(&mesh_path)
        .output()
        .unwrap();
    assert_success(&out, "mesh rectangle with --nu -0.28");
    let mesh: Mesh = serde_json::from_str(&std::fs::read_to_string(&mesh_path).unwrap()).unwrap();
    assert_eq!(mesh.elements.len(), 100);
    // The material is the one given on the command line, the sign of ν included.
    let m = mesh.materials.values().next().expect("one material");
    match m {
        Material::Isotropic { E, nu, rho } => {
            assert_eq!((*E, *nu, *rho), (555.55556e6, -0.28, 44.44444));
        }
        other => panic!("expected an isotropic material, got {other:?}"),
    }
    let out = Command::new(bin)
        .arg("analyze")
        .arg(&mesh_path)
        .output()
        .unwrap();
    assert_success(&out, "analyze bar1.json");
}
