//! A program's standard output closed by its reader, as `program | head -c 10` closes it.
use std::io::{Read, Write};
use std::path::Path;
use std::process::{Command, ExitStatus, Stdio};

/// Run `cmd` with stdout a pipe whose reader reads `read` bytes and then closes it, and return the exit
/// status and stderr. With `feed = Some((path, bytes))`, `path` is created as a named pipe (`mkfifo`) that
/// the program is expected to read its input from; it is written only after the reader closed stdout, so
/// that the program's first write meets a closed pipe whatever the size of its output (use `read = 0`).
pub fn run_with_closed_stdout(
    cmd: &mut Command,
    read: usize,
    feed: Option<(&Path, &[u8])>,
) -> (ExitStatus, String) {
    if let Some((path, _)) = feed {
        let made = Command::new("mkfifo").arg(path).status().expect("mkfifo");
        assert!(made.success(), "mkfifo {}", path.display());
    }
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut out = child.stdout.take().expect("stdout");
    let mut head = vec![0u8; read];
    out.read_exact(&mut head)
        .expect("the first bytes of stdout");
    drop(out);
    if let Some((path, bytes)) = feed {
        let mut w = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .expect("opening the named pipe");
        w.write_all(bytes).expect("feeding the named pipe");
    }
    let o = child.wait_with_output().expect("wait");
    (o.status, String::from_utf8_lossy(&o.stderr).into_owned())
}
