//! `section-service stiffness MESH.json --model trapeze --strains STRAINS.json` end to end: the printed
//! forces/tangent/secant equal the library's, and bad strain input exits 2 naming `strains[i]`.
#![allow(clippy::needless_range_loop)]
mod nonlinear_common;
use nonlinear_common::*;
use section_service::nonlinear::trapeze_law;
use shared::matrix::vec6_to_na;

fn run(args: &[&str]) -> (i32, String, String) {
    test_support::run(env!("CARGO_BIN_EXE_section-service"), args)
}

#[test]
fn stiffness_command_prints_the_law() {
    let tmp = test_support::temp_dir("nl-cli");
    let dir = tmp.path();
    let mesh = rect_mesh(0.2, 0.1, 4, 2, iso(2.0e11, 0.3));
    let mesh_path = dir.join("mesh.json");
    std::fs::write(&mesh_path, serde_json::to_string(&mesh).unwrap()).unwrap();
    let strains = [
        [1e-3, 0.0, 0.0, 0.05, 0.02, -0.01],
        [0.0, 1e-4, 0.0, 0.0, 0.0, 0.03],
    ];
    let s_path = dir.join("strains.json");
    std::fs::write(&s_path, serde_json::to_string(&strains).unwrap()).unwrap();
    // `stiffness MESH --strains STRAINS` and the further options
    let (mesh_arg, strains_arg) = (mesh_path.to_str().unwrap(), s_path.to_str().unwrap());
    let stiffness = |options: &[&str]| {
        let mut args = vec!["stiffness", mesh_arg, "--strains", strains_arg];
        args.extend_from_slice(options);
        run(&args)
    };
    let (code, out, err) = stiffness(&["--model", "trapeze", "--summary"]);
    assert_eq!(code, 0, "stderr: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let section = rect_section(0.2, 0.1, 4, 2, iso(2.0e11, 0.3));
    let law = trapeze_law(&section).unwrap();
    for (i, e) in strains.iter().enumerate() {
        let r = &v["results"][i];
        let f: [f64; 6] = serde_json::from_value(r["forces"].clone()).unwrap();
        let st = law.state(&vec6_to_na(e));
        for k in 0..6 {
            assert!((f[k] - st.forces[k]).abs() <= 1e-12 * st.forces.amax());
        }
        let s: [[f64; 6]; 6] = serde_json::from_value(r["secant"].clone()).unwrap();
        assert!((s[0][4] - st.secant[(0, 4)]).abs() <= 1e-12 * st.secant.amax());
        assert!(r["error_estimate"].as_f64().unwrap() > 0.0);
    }
    assert!(v["non_classical"]["A_gamma11"].is_array());
    // exact reports its Newton iterations
    let (code, out, err) = stiffness(&["--model", "exact", "--outputs", "forces"]);
    assert_eq!(code, 0, "stderr: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["results"][0]["newton_iterations"].as_u64().unwrap() >= 1);
    assert!(v["results"][0].get("tangent").is_none());
    // bad input: a 5-component state and an absurd curvature
    std::fs::write(&s_path, "[[0,0,0,0,0,0],[1,2,3,4,5]]").unwrap();
    let (code, _, err) = stiffness(&[]);
    assert_eq!(code, 2);
    assert!(err.contains("strains[1]"), "{err}");
    std::fs::write(&s_path, "[[0,0,0,0,0,0],[0,0,0,0,1e4,0]]").unwrap();
    let (code, _, err) = stiffness(&[]);
    assert_eq!(code, 2);
    assert!(
        err.contains("strains[1][4]") && err.contains("strain_out_of_range"),
        "{err}"
    );
}
