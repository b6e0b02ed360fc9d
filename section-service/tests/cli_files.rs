//! `section-service analyze` on VABS and BECAS inputs, `--report vabs-k`, and `export --format vabs`
//! (docs/cli.md, docs/formats.md).
use shared::api::SectionResponse;
use std::path::PathBuf;
use std::process::{Command, Output};
use test_support::{assert_success, scratch_path};

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn run(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_section-service"))
        .args(args)
        .output()
        .unwrap()
}

fn analyze(args: &[&std::ffi::OsStr]) -> SectionResponse {
    let mut all: Vec<&std::ffi::OsStr> = vec!["analyze".as_ref()];
    all.extend_from_slice(args);
    let out = run(&all);
    assert_success(&out, "analyze");
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn vabs_file_becas_folder_and_their_export_give_one_section() {
    let vabs = data("vabs/s3_square_q4.sg");
    let becas = data("becas/s3_square_q4");
    let a = analyze(&[vabs.as_os_str()]);
    // The folder is recognised as BECAS input; --format says so explicitly too.
    let b = analyze(&[becas.as_os_str()]);
    let c = analyze(&[becas.as_os_str(), "--format".as_ref(), "becas".as_ref()]);
    assert_eq!(a, b);
    assert_eq!(a, c);
    // Exported as VABS (from the VABS file and from the BECAS folder) and read again: the same id.
    for input in [&vabs, &becas] {
        let out_path = scratch_path(&format!(
            "export_{}.txt",
            input.file_name().unwrap().to_string_lossy()
        ));
        let out = run(&[
            "export".as_ref(),
            input.as_os_str(),
            "--format".as_ref(),
            "vabs".as_ref(),
            "--out".as_ref(),
            out_path.as_os_str(),
        ]);
        assert_success(&out, "export");
        let again = analyze(&[out_path.as_os_str(), "--format".as_ref(), "vabs".as_ref()]);
        assert_eq!(again, a);
    }
}

#[test]
fn report_vabs_k_prints_the_k_blocks() {
    let vabs = data("vabs/s3_square_q4.sg");
    let json = analyze(&[vabs.as_os_str()]);
    let out = run(&[
        "analyze".as_ref(),
        vabs.as_os_str(),
        "--report".as_ref(),
        "vabs-k".as_ref(),
    ]);
    assert_success(&out, "analyze --report vabs-k");
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.trim().starts_with("Timoshenko Stiffness Matrix"))
        .expect("Timoshenko block");
    let k = json.properties.timoshenko_stiffness;
    for i in 0..6 {
        let row: Vec<f64> = lines[at + 3 + i]
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect();
        for j in 0..6 {
            let scale = (k[i][i] * k[j][j]).sqrt();
            assert!((row[j] - k[i][j]).abs() <= 1e-10 * scale, "K{i}{j}");
        }
    }
}

#[test]
fn bad_files_exit_2_with_one_line_naming_file_line_and_column() {
    let good = std::fs::read_to_string(data("vabs/s3_square_q4.sg")).unwrap();
    let bad = scratch_path("bad.sg");
    std::fs::write(&bad, good.replacen("9 4 1 ", "9 4 x ", 1)).unwrap();
    let out = run(&["analyze".as_ref(), bad.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains(&format!("{}: line 6, column 5: ", bad.display()))
            && err.contains("malformed_vabs"),
        "{err}"
    );
    // A BECAS folder with a bad E2D.in names that file.
    let dir = scratch_path("bad_becas");
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["N2D.in", "E2D.in", "EMAT.in", "MATPROPS.in"] {
        let text = std::fs::read_to_string(data("becas/s3_square_q4").join(f)).unwrap();
        std::fs::write(dir.join(f), text.replace("2 2 3 6 5", "2 2 3 x 5")).unwrap();
    }
    let out = run(&["analyze".as_ref(), dir.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("E2D.in: line 2, column 7: "), "{err}");
    // VABS files carry their materials.
    let out = run(&[
        "analyze".as_ref(),
        data("vabs/s3_square_q4.sg").as_os_str(),
        "--materials".as_ref(),
        bad.as_os_str(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    // A 16-node mesh cannot be exported to VABS.
    let mesh = scratch_path("q16.json");
    let gen = run(&[
        "mesh".as_ref(),
        "rectangle".as_ref(),
        "--width".as_ref(),
        "0.1".as_ref(),
        "--height".as_ref(),
        "0.05".as_ref(),
        "--nx".as_ref(),
        "1".as_ref(),
        "--ny".as_ref(),
        "1".as_ref(),
        "--kind".as_ref(),
        "quad16".as_ref(),
        "--E".as_ref(),
        "1e9".as_ref(),
        "--nu".as_ref(),
        "0.3".as_ref(),
        "--rho".as_ref(),
        "1000".as_ref(),
        "--out".as_ref(),
        mesh.as_os_str(),
    ]);
    assert_success(&gen, "mesh rectangle");
    let out = run(&[
        "export".as_ref(),
        mesh.as_os_str(),
        "--format".as_ref(),
        "vabs".as_ref(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("elements[0].nodes") && err.contains("unsupported_element"),
        "{err}"
    );
}
