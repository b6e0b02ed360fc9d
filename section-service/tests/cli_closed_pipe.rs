//! A closed standard output ends `section-service` quietly with exit code 0, no message and no backtrace
//! (docs/cli.md, "Closed pipes"): `section-service mesh rectangle ... | head -c 10` (the reader goes away
//! while the program is writing) and `section-service analyze m.json | head -c 0` (gone before it writes).
use std::process::Command;
use test_support::{rectangle_json, run_with_closed_stdout, temp_dir};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_section-service"))
}

fn assert_quiet((status, err): (std::process::ExitStatus, String)) {
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err, "", "a closed pipe is not worth a message");
    assert_eq!(status.code(), Some(0));
}

#[test]
fn a_large_mesh_into_a_pipe_closed_after_ten_bytes_ends_quietly() {
    // 200 x 200 quad8 cells: megabytes of JSON, far more than a pipe buffers
    let mut cmd = bin();
    cmd.args([
        "mesh",
        "rectangle",
        "--width",
        "1",
        "--height",
        "1",
        "--nx",
        "200",
        "--ny",
        "200",
        "--E",
        "2e11",
        "--nu",
        "0.3",
        "--rho",
        "7850",
    ]);
    assert_quiet(run_with_closed_stdout(&mut cmd, 10, None));
}

#[test]
fn analyze_into_a_closed_pipe_ends_quietly() {
    let tmp = temp_dir("closed-pipe");
    let fifo = tmp.path().join("m.json");
    let mesh = rectangle_json(0.1, 0.05, 4, 2).to_string();
    let mut cmd = bin();
    cmd.arg("analyze").arg(&fifo);
    assert_quiet(run_with_closed_stdout(
        &mut cmd,
        0,
        Some((&fifo, mesh.as_bytes())),
    ));
}

#[test]
fn help_and_bench_into_a_closed_pipe_end_quietly() {
    let mut cmd = bin();
    cmd.arg("--help");
    // --help writes at once: whether it meets the closed pipe depends on timing, never on a panic
    let (status, err) = run_with_closed_stdout(&mut cmd, 0, None);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(status.code(), Some(0));
    // bench writes its table after its measurements, long after the reader went away
    let mut cmd = bin();
    cmd.args(["bench", "--sizes", "2", "--runs", "1"]);
    let (status, err) = run_with_closed_stdout(&mut cmd, 0, None);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(status.code(), Some(0), "{err}");
}
