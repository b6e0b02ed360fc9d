//! Support of the end-to-end tests: the workspace's real binaries, a section-service process on a free
//! loopback port, temporary directories.
#![allow(dead_code)]
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// `target/<profile>/` of this test executable.
fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test>-<hash>
    exe.parent()
        .and_then(Path::parent)
        .expect("target dir")
        .to_path_buf()
}

/// Newest modification time of the sources a workspace binary is built from (its crate and the
/// workspace crates it depends on, plus the manifests and the lock file).
fn newest_source(name: &str) -> std::time::SystemTime {
    fn walk(p: &Path, newest: &mut std::time::SystemTime) {
        let Ok(meta) = std::fs::metadata(p) else {
            return;
        };
        if meta.is_dir() {
            if let Ok(rd) = std::fs::read_dir(p) {
                for e in rd.flatten() {
                    walk(&e.path(), newest);
                }
            }
        } else if let Ok(m) = meta.modified() {
            *newest = (*newest).max(m);
        }
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .to_path_buf();
    let mut newest = std::time::SystemTime::UNIX_EPOCH;
    let crates: &[&str] = match name {
        "dynamics-engine" => &["shared", "section-service", "dynamics-engine"],
        _ => &["shared", "section-service"],
    };
    for c in crates {
        walk(&root.join(c).join("src"), &mut newest);
        walk(&root.join(c).join("assets"), &mut newest);
        walk(&root.join(c).join("Cargo.toml"), &mut newest);
    }
    walk(&root.join("Cargo.toml"), &mut newest);
    walk(&root.join("Cargo.lock"), &mut newest);
    newest
}

/// Path of a workspace binary. `cargo test --workspace` builds every member's binaries into the
/// target dir of this test executable (`target/<profile>/NAME`) before running the tests, so that one
/// is used. It is built here (`cargo build -p NAME --bin NAME`, once per test process) only when it is
/// missing or older than its sources (e.g. under `cargo test -p vamflex-e2e`, which builds only
/// libraries): a stale binary would test old code.
pub fn binary(name: &str) -> PathBuf {
    static BUILT: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let p = bin_dir().join(name);
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if built.iter().any(|b| b == name) {
        return p;
    }
    let fresh = std::fs::metadata(&p)
        .and_then(|m| m.modified())
        .map(|t| t >= newest_source(name))
        .unwrap_or(false);
    if !fresh {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "-q", "-p", name, "--bin", name])
            .status()
            .expect("running cargo build");
        assert!(status.success(), "cargo build -p {name} failed");
    }
    built.push(name.to_string());
    assert!(p.exists(), "{} missing after build", p.display());
    p
}

/// A fresh empty directory under the system temp dir.
pub fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "vamflex-e2e-{tag}-{}-{:?}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_nanos()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A running `section-service serve` process; killed on drop.
pub struct Service {
    pub child: Child,
    pub url: String,
    pub addr: String,
}

impl Service {
    /// Start on `addr` (`127.0.0.1:0` for a free port) with the cache in `cache_dir`.
    pub fn start(cache_dir: &Path, addr: &str) -> Service {
        let mut child = Command::new(binary("section-service"))
            .args(["serve", "--addr", addr, "--cache-dir"])
            .arg(cache_dir)
            .stderr(Stdio::piped())
            .stdout(Stdio::null())
            .spawn()
            .expect("starting section-service");
        let mut err = BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        err.read_line(&mut line).unwrap();
        std::thread::spawn(move || {
            let mut rest = String::new();
            while err.read_line(&mut rest).map(|n| n > 0).unwrap_or(false) {
                rest.clear();
            }
        });
        let addr = line
            .split("http://")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .unwrap_or_else(|| panic!("no address in {line:?}"))
            .to_string();
        Service {
            child,
            url: format!("http://{addr}"),
            addr,
        }
    }

    /// SIGKILL, as a crash would.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Service {
    fn drop(&mut self) {
        self.kill();
    }
}
