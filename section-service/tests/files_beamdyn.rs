//! The BeamDyn blade-file reader (docs/formats.md §BeamDyn): the public NREL 5-MW file
//! (`tests/data/beamdyn/`, its README names the source and licence) against its own text, the frame change
//! as a rotation, the blade writer read back, the damping types and the errors with line and column, and
//! the `beamdyn-read` command.
mod common;

use nalgebra::Matrix6;
use section_service::blade::{output, MeshReport, StationResult};
use section_service::files::{from_beamdyn, parse_beamdyn_blade, to_beamdyn, DampType};
use std::path::PathBuf;
use std::process::Command;
use test_support::{assert_success, one_line_error, scratch_path};

fn nrel_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/beamdyn/nrel_5mw_blade.inp")
}

fn nrel_text() -> String {
    std::fs::read_to_string(nrel_path()).unwrap()
}

/// The 6x6 written on lines `first..first+6` (1-based) of `text`, read with `str::parse` alone.
fn matrix_in_text(text: &str, first: usize) -> Matrix6<f64> {
    let lines: Vec<&str> = text.lines().collect();
    Matrix6::from_fn(|i, j| {
        lines[first - 1 + i]
            .split_whitespace()
            .nth(j)
            .unwrap()
            .parse()
            .unwrap()
    })
}

#[test]
fn the_nrel_5mw_file_reads_with_its_own_numbers_in_our_frame() {
    let text = nrel_text();
    let b = parse_beamdyn_blade(&text).unwrap();
    assert_eq!(b.title, "NREL 5MW Blade");
    assert_eq!(b.stations.len(), 49);
    assert_eq!(b.damp_type, DampType::StiffnessProportional);
    assert_eq!(b.mu, [1.0e-3, 1.0e-3, 1.0e-3, 0.0014, 0.0022, 0.0022]);
    assert_eq!(b.zeta, vec![0.01, 0.02, 0.03, 0.04]);
    assert_eq!(b.stations[0].eta, 0.0);
    assert_eq!(b.stations[2].eta, 0.019510);
    assert_eq!(b.stations[48].eta, 1.0);
    // Station 3 (line 44 "0.019510"): the file's diagonal [K_ShrFlp, K_ShrEdg, EA, EI_Edg, EI_Flp, GJ]
    // lands on ours [F1 F2 F3 M1 M2 M3] = [EA, GA along x2 (edgewise), GA along x3 (flapwise), GJ,
    // EI about x2 (flap), EI about x3 (edge)].
    let k = &b.stations[2].timoshenko_stiffness;
    assert_eq!(k[0][0], 1.078950E+10);
    assert_eq!(k[1][1], 1.078950E+09);
    assert_eq!(k[2][2], 1.078950E+09);
    assert_eq!(k[3][3], 5.431590E+09);
    assert_eq!(k[4][4], 1.942490E+10);
    assert_eq!(k[5][5], 1.955860E+10);
    let m = &b.stations[2].mass_matrix;
    assert_eq!(m[0][0], 7.733630E+02);
    assert_eq!(m[3][3], 2.157900E+03);
    assert_eq!(m[4][4], 1.091520E+03); // i_Flp
    assert_eq!(m[5][5], 1.066380E+03); // i_Edg
                                       // Every station, both matrices: turned back into BeamDyn's frame they are the file's text, bit for
                                       // bit (the text parsed here line by line, without the reader).
    for (s, st) in b.stations.iter().enumerate() {
        let eta_line = 14 + 15 * s;
        assert_eq!(
            text.lines()
                .nth(eta_line - 1)
                .unwrap()
                .trim()
                .parse::<f64>()
                .unwrap(),
            st.eta
        );
        assert_eq!(
            to_beamdyn(&st.timoshenko_stiffness),
            matrix_in_text(&text, eta_line + 1)
        );
        assert_eq!(
            to_beamdyn(&st.mass_matrix),
            matrix_in_text(&text, eta_line + 8)
        );
    }
}

/// A rotation `R` by `phi` about our x1, as the 6x6 `diag(R, R)` acting on `[F; M]` in our order, and the
/// same physical rotation about BeamDyn's z in BeamDyn's order.
fn turn(phi: f64) -> (Matrix6<f64>, Matrix6<f64>) {
    let (s, c) = phi.sin_cos();
    let mut ours = Matrix6::zeros();
    let mut bd = Matrix6::zeros();
    for o in [0, 3] {
        // ours: x1 fixed, (x2, x3) turned
        ours[(o, o)] = 1.0;
        ours[(o + 1, o + 1)] = c;
        ours[(o + 1, o + 2)] = -s;
        ours[(o + 2, o + 1)] = s;
        ours[(o + 2, o + 2)] = c;
        // BeamDyn: z fixed, (x, y) turned by the same angle (z = x1 and both frames right-handed)
        bd[(o, o)] = c;
        bd[(o, o + 1)] = -s;
        bd[(o + 1, o)] = s;
        bd[(o + 1, o + 1)] = c;
        bd[(o + 2, o + 2)] = 1.0;
    }
    (ours, bd)
}

#[test]
fn the_frame_change_commutes_with_a_turn_of_the_section() {
    // A full symmetric matrix with distinct entries, turned in BeamDyn's frame and read into ours,
    // equals the matrix read into ours and then turned there: the reader's map is a rotation of the
    // frame (right-handed to right-handed), not a reflection. The other sense of the turn fails.
    let kbd = Matrix6::from_fn(|i, j| {
        let (a, b) = (i.min(j), i.max(j));
        if a == b {
            100.0 + 10.0 * a as f64
        } else {
            (1 + a + 2 * b) as f64 * if (a + b) % 2 == 0 { 1.0 } else { -1.0 }
        }
    });
    let phi = 0.6;
    let (q_ours, q_bd) = turn(phi);
    let read_then_turn = {
        let k = from_beamdyn(&kbd);
        q_ours * Matrix6::from_fn(|i, j| k[i][j]) * q_ours.transpose()
    };
    let turn_then_read = {
        let k = from_beamdyn(&(q_bd * kbd * q_bd.transpose()));
        Matrix6::from_fn(|i, j| k[i][j])
    };
    assert!((read_then_turn - turn_then_read).abs().max() < 1e-12);
    let (q_back, _) = turn(-phi);
    let wrong = q_back * Matrix6::from_fn(|i, j| from_beamdyn(&kbd)[i][j]) * q_back.transpose();
    assert!((wrong - turn_then_read).abs().max() > 1.0);
    // and the map is its own inverse
    let k = from_beamdyn(&kbd);
    assert_eq!(to_beamdyn(&k), kbd);
}

fn station(eta: f64, mesh: &shared::Mesh) -> StationResult {
    let section = section_service::analyze(mesh, &shared::api::SectionOptions::default()).unwrap();
    StationResult {
        eta,
        ref_axis: [0.0, 0.0, 10.0 * eta],
        twist_rad: 0.0,
        chord: 0.3,
        mesh_report: MeshReport::default(),
        properties: section.properties,
        mesh: mesh.clone(),
    }
}

#[test]
fn the_blade_writer_read_back_gives_the_matrices_exactly() {
    // An off-axis ply and an off-centre foam strip make every entry of K and M nonzero.
    let mesh = common::asymmetric_ply_foam_mesh();
    let mut thin = mesh.clone();
    for p in &mut thin.nodes {
        p[1] *= 0.7;
    }
    let stations = [
        station(0.1, &mesh),
        station(0.4, &thin),
        station(0.7, &mesh),
    ];
    let text = output::beamdyn_blade(&stations, "round trip");
    let b = parse_beamdyn_blade(&text).unwrap();
    assert_eq!(b.title, "round trip");
    assert_eq!(b.damp_type, DampType::None);
    assert_eq!(b.mu, [0.0; 6]);
    assert_eq!(b.zeta, vec![0.0]);
    let etas: Vec<f64> = b.stations.iter().map(|s| s.eta).collect();
    assert_eq!(etas, vec![0.0, 0.5, 1.0]);
    for (got, want) in b.stations.iter().zip(&stations) {
        assert_eq!(
            got.timoshenko_stiffness,
            want.properties.timoshenko_stiffness
        );
        assert_eq!(got.mass_matrix, want.properties.mass_matrix);
        assert!(got.timoshenko_stiffness.iter().flatten().all(|v| *v != 0.0));
    }
}

/// The NREL text with its damping lines replaced.
fn with_damping(damp_type: &str, modal: Option<(&str, &str)>) -> String {
    let text = nrel_text();
    let lines: Vec<&str> = text.lines().collect();
    let mut out: Vec<String> = lines[..4].iter().map(|s| s.to_string()).collect();
    out.push(format!("{damp_type}   damp_type"));
    out.extend(lines[5..9].iter().map(|s| s.to_string()));
    if let Some((n, zeta)) = modal {
        out.push(lines[9].to_string());
        out.push(format!("{n}   n_modes"));
        out.push(format!("{zeta}   zeta"));
    }
    out.extend(lines[12..].iter().map(|s| s.to_string()));
    out.join("\n")
}

#[test]
fn damping_types_none_stiffness_proportional_and_modal() {
    let none = parse_beamdyn_blade(&with_damping("0", Some(("1", "0.0")))).unwrap();
    assert_eq!(none.damp_type, DampType::None);
    let modal = parse_beamdyn_blade(&with_damping("2", Some(("3", "0.01 0.015 0.02")))).unwrap();
    assert_eq!(modal.damp_type, DampType::Modal);
    assert_eq!(modal.zeta, vec![0.01, 0.015, 0.02]);
    assert_eq!(modal.stations.len(), 49);
    // A file of the layout before OpenFAST 4 (no modal block) reads too, without zeta.
    let old = parse_beamdyn_blade(&with_damping("1", None)).unwrap();
    assert_eq!(old.damp_type, DampType::StiffnessProportional);
    assert!(old.zeta.is_empty());
    assert_eq!(old.stations, modal.stations);
    // Modal damping without the modal block, and an unknown damp_type, are errors at damp_type.
    let e = parse_beamdyn_blade(&with_damping("2", None)).unwrap_err();
    assert_eq!((e.line, e.column), (5, 1), "{e}");
    assert!(e.message.contains("modal block"), "{e}");
    let e = parse_beamdyn_blade(&with_damping("3", Some(("1", "0.0")))).unwrap_err();
    assert_eq!((e.line, e.column), (5, 1), "{e}");
    assert!(e.message.contains("damp_type"), "{e}");
    // n_modes says 3 and the zeta line has two values: at the end of that line.
    let e = parse_beamdyn_blade(&with_damping("2", Some(("3", "0.01 0.02")))).unwrap_err();
    assert_eq!(e.line, 12, "{e}");
    assert!(e.message.contains("zeta"), "{e}");
}

/// The NREL text with line `n` (1-based) replaced.
fn edit_line(n: usize, new: &str) -> String {
    let mut lines: Vec<String> = nrel_text().lines().map(String::from).collect();
    lines[n - 1] = new.to_string();
    lines.join("\n")
}

#[test]
fn bad_lines_are_named_by_line_and_column() {
    // A word in a stiffness row: line 46 (station 3, K row 2), the 3rd value at column 36.
    let e = parse_beamdyn_blade(&edit_line(
        46,
        "   0.000000E+00    1.078950E+09    stiff           0.000000E+00    0.000000E+00    0.000000E+00",
    ))
    .unwrap_err();
    assert_eq!(e.code, "malformed_beamdyn");
    assert_eq!((e.line, e.column), (46, 36), "{e}");
    assert!(
        e.message.contains("stiffness matrix row 2") && e.message.contains("'stiff'"),
        "{e}"
    );
    // A mass row with five values: at the line's end.
    let e = parse_beamdyn_blade(&edit_line(
        52,
        "   7.733630E+02    0.000000E+00    0.000000E+00    0.000000E+00    0.000000E+00",
    ))
    .unwrap_err();
    assert_eq!((e.line, e.column), (52, 80), "{e}");
    assert!(e.message.contains("mass matrix row 1"), "{e}");
    // A seventh value in a row.
    let e = parse_beamdyn_blade(&edit_line(
        45,
        "   1.078950E+09    0.000000E+00    0.000000E+00    0.000000E+00    0.000000E+00    0.000000E+00  9",
    ))
    .unwrap_err();
    assert_eq!((e.line, e.column), (45, 98), "{e}");
    // station_total not an integer, and more stations than the file holds (the end of the file).
    let e = parse_beamdyn_blade(&edit_line(4, "forty   station_total")).unwrap_err();
    assert_eq!((e.line, e.column), (4, 1), "{e}");
    assert!(e.message.contains("station_total"), "{e}");
    let e = parse_beamdyn_blade(&edit_line(4, "50   station_total")).unwrap_err();
    assert!(
        e.message.contains("end of file") && e.message.contains("station 50"),
        "{e}"
    );
    // Fewer stations than the file holds: the first value left over. With 48 the last read is not at 1.
    let e = parse_beamdyn_blade(&edit_line(4, "48   station_total")).unwrap_err();
    assert_eq!(e.line, 14 + 15 * 47, "{e}");
    assert!(e.message.contains("eta must be 1"), "{e}");
    // eta of station 2 below that of station 1... and a root not at 0.
    let e = parse_beamdyn_blade(&edit_line(29, "  -0.1")).unwrap_err();
    assert_eq!((e.line, e.column), (29, 3), "{e}");
    let e = parse_beamdyn_blade(&edit_line(14, "  0.001")).unwrap_err();
    assert!(e.message.contains("first station"), "{e}");
    let e = parse_beamdyn_blade(&edit_line(44, "  0.001")).unwrap_err();
    assert!(e.message.contains("does not increase"), "{e}");
    // A divider missing: the mu table read where the divider belongs.
    let e = parse_beamdyn_blade(&edit_line(6, "")).unwrap_err();
    assert_eq!((e.line, e.column), (7, 4), "{e}");
    // Something after the last station.
    let e = parse_beamdyn_blade(&(nrel_text() + "\n  2.0\n")).unwrap_err();
    assert_eq!(e.line, 749, "{e}");
    assert!(e.message.contains("after the last"), "{e}");
}

#[test]
fn beamdyn_read_prints_our_matrices_and_names_the_file_line_and_column() {
    let bin = env!("CARGO_BIN_EXE_section-service");
    let out = Command::new(bin)
        .args([
            "beamdyn-read".as_ref(),
            nrel_path().as_os_str(),
            "--compact".as_ref(),
        ])
        .output()
        .unwrap();
    assert_success(&out, "beamdyn-read");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["damp_type"], "stiffness_proportional");
    assert_eq!(v["stations"].as_array().unwrap().len(), 49);
    assert_eq!(v["stations"][2]["timoshenko_stiffness"][0][0], 1.078950E+10);
    assert_eq!(v["stations"][2]["mass_matrix"][4][4], 1.091520E+03);
    let bad = scratch_path("bad_blade.dat");
    std::fs::write(&bad, edit_line(5, "7   damp_type")).unwrap();
    let out = Command::new(bin)
        .args(["beamdyn-read".as_ref(), bad.as_os_str()])
        .output()
        .unwrap();
    one_line_error(
        &out,
        &["bad_blade.dat", "line 5, column 1", "damp_type"],
        "damp_type 7",
    );
}
