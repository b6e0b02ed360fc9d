//! Command-line argument errors follow the same rule as bad scenes (docs/cli.md: exit 2 with one
//! clear line on stderr); `--help` and `--version` are not errors (exit 0, on stdout). Reference: the
//! contract, and clap's wording of the offending argument (each case names the word the line must hold).
use std::path::Path;
use test_support::{assert_argument_errors, assert_help_and_version, CliCase};

fn bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_dynamics-engine"))
}

#[test]
fn argument_errors_exit_2_with_one_line() {
    let cases: &[CliCase] = &[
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
    // the tip clap gives for a typo is kept on the line
    let typo: &[&str] = &["run", "s.json", "--outt", "d"];
    assert_argument_errors(bin(), "error: ", cases, typo, "--out");
}

#[test]
fn help_and_version_exit_0_on_stdout() {
    assert_help_and_version(bin(), "run", "dynamics-engine", env!("CARGO_PKG_VERSION"));
}
