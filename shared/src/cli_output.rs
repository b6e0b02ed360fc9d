//! The output contract shared by both programs (docs/cli.md, "Closed pipes"): a program whose standard
//! output is closed by its reader (`| head -c 10`) stops quietly with exit code 0, without a message or a
//! backtrace, as a program killed by `SIGPIPE` would stop but without the failure status: the reader
//! chose to stop reading. A line on standard error that cannot be written is dropped (there is nowhere to
//! report it). Rust's `print!` and `eprint!` panic in both cases; these do not.
use std::io::Write;

/// Write `text` to standard output and flush it. A closed pipe ends the process with code 0 (module
/// doc); any other write error is returned.
pub fn print_stdout(text: &str) -> std::io::Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        r => r,
    }
}

/// Write `line` and a newline to standard error, ignoring a failure (module doc).
pub fn eprint_line(line: &str) {
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{line}");
}
