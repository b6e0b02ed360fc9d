//! `section-service bench` with the bicubic element, chosen sizes and graded meshes: the table rows, and
//! bad options as clear errors.
/// `(exit code, stdout, stderr)` of the binary.
fn run(args: &[&str]) -> (i32, String, String) {
    test_support::run(env!("CARGO_BIN_EXE_section-service"), args)
}

#[test]
fn quad16_rows_on_chosen_graded_sizes() {
    let (code, out, err) = run(&[
        "bench",
        "--kind",
        "q16",
        "--sizes",
        "2,3",
        "--runs",
        "1",
        "--grading",
        "0.8",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("quad16 elements, cells graded toward the sides (grading 0.8)"),
        "{out}"
    );
    // Rows: | 2x2 | elements | nodes | dofs | runs | ms | GJ | GJ err | k2 | k2 err | CPU |
    let rows: Vec<Vec<String>> = out
        .lines()
        .filter(|l| l.starts_with("| 2x2") || l.starts_with("| 3x3"))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 2, "{out}");
    for (row, n) in rows.iter().zip([2usize, 3]) {
        assert_eq!(row.len(), 11, "{row:?}");
        assert_eq!(row[1], (n * n).to_string());
        // Q16 lattice: (3n + 1)² nodes (closed form of the generator).
        assert_eq!(row[2], ((3 * n + 1) * (3 * n + 1)).to_string());
    }
    // GJ errors against the Saint-Venant series: positive (the FE torsion stiffness is an upper
    // bound), below 1e-3 and falling with refinement (measured 3.59e-4 and 3.19e-5; n = 2 has no
    // interior breakpoint to grade).
    let gj_err: Vec<f64> = rows.iter().map(|r| r[7].parse().unwrap()).collect();
    assert!(
        gj_err[0] > 0.0 && gj_err[1] > 0.0 && gj_err[0] < 1e-3,
        "{gj_err:?}"
    );
    assert!(gj_err[1] < gj_err[0], "{gj_err:?}");
}

#[test]
fn bad_bench_options_are_clear_errors() {
    for (args, word) in [
        (&["bench", "--sizes", "0", "--runs", "1"][..], "--sizes"),
        (
            &["bench", "--sizes", "500", "--max-elements", "400"][..],
            "--sizes",
        ),
        (
            &["bench", "--sizes", "2", "--grading", "1.5"][..],
            "grading",
        ),
    ] {
        let (code, _, err) = run(args);
        assert_ne!(code, 0, "{args:?} accepted");
        assert!(err.contains(word), "{args:?}: {err}");
    }
}
