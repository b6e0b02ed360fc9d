//! Command-line argument errors follow the same rule as bad scenes (docs/cli.md: exit 2 with one
//! clear line on stderr); `--help` and `--version` are not errors (exit 0, on stdout). Reference: the
//! contract, and clap's wording of the offending argument (each case names the word the line must hold).
use std::path::Path;
use test_support::{assert_argument_errors, assert_help_and_version, CliCase};

fn bin() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_section-service"))
}

#[test]
fn argument_errors_exit_2_with_one_line() {
    let cases: &[CliCase] = &[
        (&[], "subcommand"),
        (&["bogus"], "'bogus'"),
        (&["analyze"], "<MESH>"),
        (&["serve", "--adr", "x"], "--adr"),
        (&["serve", "--addr"], "--addr"),
        (&["mesh", "rectangle", "--nx", "ten"], "ten"),
        (&["stiffness"], "required"),
    ];
    // the tip clap gives for a typo is kept on the line
    let typo: &[&str] = &["serve", "--adr", "x"];
    assert_argument_errors(bin(), "section-service: error: ", cases, typo, "--addr");
}

#[test]
fn help_and_version_exit_0_on_stdout() {
    assert_help_and_version(bin(), "serve", "section-service", env!("CARGO_PKG_VERSION"));
}
