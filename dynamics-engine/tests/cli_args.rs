//! Command-line argument errors follow the same rule as bad scenes (architecture.md §4: exit 2 with one
//! clear line on stderr); `--help` and `--version` are not errors (exit 0, on stdout). Reference: the
//! contract, and clap's wording of the offending argument (each case names the word the line must hold).
use std::process::Command;

fn run(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn argument_errors_exit_2_with_one_line() {
    let cases: &[(&[&str], &str)] = &[
        (&[], "subcommand"),
        (&["bogus"], "'bogus'"),
        (&["run"], "--out"),
        (&["run", "scene.json"], "--out"),
        (
            &["run", "scene.json", "--out", "d", "--outt", "x"],
            "--outt",
        ),
        (&["check"], "<SCENE>"),
        (
            &["run", "s.json", "--out", "d", "--no-figures=3"],
            "--no-figures",
        ),
        (&["bench", "--quick", "--scene"], "--scene"),
    ];
    for (args, word) in cases {
        let (code, out, err) = run(args);
        assert_eq!(code, 2, "{args:?}: exit code {code}, stderr {err:?}");
        assert_eq!(err.lines().count(), 1, "{args:?}: not one line: {err:?}");
        assert!(err.starts_with("error: "), "{args:?}: {err:?}");
        assert!(err.contains(word), "{args:?}: {err:?} does not name {word}");
        assert!(!err.contains("Usage"), "{args:?}: usage block in {err:?}");
        assert!(out.is_empty(), "{args:?}: stdout {out:?}");
    }
    // the tip clap gives for a typo is kept on the line
    let (_, _, err) = run(&["run", "s.json", "--outt", "d"]);
    assert!(err.contains("tip:") && err.contains("'--out'"), "{err:?}");
}

#[test]
fn help_and_version_exit_0_on_stdout() {
    for args in [&["--help"][..], &["run", "--help"], &["-h"]] {
        let (code, out, err) = run(args);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert!(out.contains("Usage"), "{args:?}: {out:?}");
        assert!(err.is_empty(), "{args:?}: {err:?}");
    }
    let (code, out, _) = run(&["--version"]);
    assert_eq!(code, 0);
    assert_eq!(
        out.trim(),
        format!("dynamics-engine {}", env!("CARGO_PKG_VERSION"))
    );
}
