//! A binary as a process, and the command-line contract both binaries keep: an argument error exits 2
//! with one line on stderr; `--help` and `--version` exit 0 on stdout.
use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output};

/// Run `bin` with `args` to completion: `(exit code, stdout, stderr)`, the code -1 when a signal ended it.
pub fn run<S: AsRef<OsStr>>(bin: impl AsRef<Path>, args: &[S]) -> (i32, String, String) {
    let o = Command::new(bin.as_ref())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e}", bin.as_ref().display()));
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Exit code 2 and exactly one line on stderr starting with `prefix` (the program name); returns the line.
pub fn one_line_failure(out: &Output, prefix: &str) -> String {
    assert_eq!(
        out.status.code(),
        Some(2),
        "stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8(out.stderr.clone()).unwrap();
    assert_eq!(err.lines().count(), 1, "stderr: {err}");
    assert!(err.starts_with(prefix), "{err}");
    err
}

/// Exit code 2 and exactly one line on stderr that holds every one of `words` (the field path and the
/// offending value, say); `what` names the case in the failure messages. Returns the line.
pub fn one_line_error(out: &Output, words: &[&str], what: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{what}: {err}");
    assert_eq!(err.lines().count(), 1, "{what}: not one line: {err:?}");
    for word in words {
        assert!(err.contains(word), "{what}: {err:?} lacks {word:?}");
    }
    err
}

/// Arguments, and the word the error line must hold (clap's wording of the offending argument).
pub type CliCase<'a> = (&'a [&'a str], &'a str);

/// Each case exits 2 with one line on stderr that starts with `prefix`, names its word and holds no usage
/// block, and prints nothing on stdout. `typo` is an argument misspelt by one letter: clap's tip naming
/// the right spelling (`tip:` and the quoted `right`) is kept on the line.
pub fn assert_argument_errors(
    bin: &Path,
    prefix: &str,
    cases: &[CliCase],
    typo: &[&str],
    right: &str,
) {
    for (args, word) in cases {
        let (code, out, err) = run(bin, args);
        assert_eq!(code, 2, "{args:?}: exit code {code}, stderr {err:?}");
        assert_eq!(err.lines().count(), 1, "{args:?}: not one line: {err:?}");
        assert!(err.starts_with(prefix), "{args:?}: {err:?}");
        assert!(err.contains(word), "{args:?}: {err:?} does not name {word}");
        assert!(!err.contains("Usage"), "{args:?}: usage block in {err:?}");
        assert!(out.is_empty(), "{args:?}: stdout {out:?}");
    }
    let (_, _, err) = run(bin, typo);
    assert!(
        err.contains("tip:") && err.contains(&format!("'{right}'")),
        "{err:?}"
    );
}

/// `--help`, `-h` and `SUBCOMMAND --help` exit 0 with the usage on stdout and nothing on stderr;
/// `--version` prints `NAME VERSION`.
pub fn assert_help_and_version(bin: &Path, subcommand: &str, name: &str, version: &str) {
    for args in [&["--help"][..], &[subcommand, "--help"], &["-h"]] {
        let (code, out, err) = run(bin, args);
        assert_eq!(code, 0, "{args:?}: {err}");
        assert!(out.contains("Usage"), "{args:?}: {out:?}");
        assert!(err.is_empty(), "{args:?}: {err:?}");
    }
    let (code, out, _) = run(bin, &["--version"]);
    assert_eq!(code, 0);
    assert_eq!(out.trim(), format!("{name} {version}"));
}

/// The process exited 0; otherwise panic with `what`, its exit code and its stderr.
pub fn assert_success(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: {}, stderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}
