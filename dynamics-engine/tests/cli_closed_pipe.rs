//! A closed standard output ends `dynamics-engine` quietly with exit code 0, no message and no backtrace
//! (docs/cli.md, "Closed pipes"): `dynamics-engine check SCENE | head -c 0`.
use std::path::Path;
use std::process::Command;
use test_support::{run_with_closed_stdout, temp_dir};

#[test]
fn check_into_a_closed_pipe_ends_quietly() {
    let tmp = temp_dir("closed-pipe");
    let fifo = tmp.path().join("scene.json");
    let scene =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/pendulum.json"))
            .unwrap();
    let (status, err) = run_with_closed_stdout(
        Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
            .arg("check")
            .arg(&fifo),
        0,
        Some((&fifo, &scene)),
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(err, "", "a closed pipe is not worth a message");
    assert_eq!(status.code(), Some(0));
}
