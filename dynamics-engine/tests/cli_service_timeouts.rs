//! `dynamics-engine run --service URL` against services that do not answer (docs/cli.md, "Waiting for the
//! service"): a listener that accepts and never sends a byte, and one that closes every connection at
//! once. The run must end with exit code 1 within a bound set by the `--service-*` flags, print one line
//! per retry (what failed, attempt k of n, the wait) and a last line naming the URL and what was tried.
//! References: the flags given (timeouts, attempts, deadline) and the documented backoff (0.25 s,
//! doubled per retry), not the client's own numbers.
use section_service::mesh::{rectangle, ElementKind};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use test_support::{one_line_error, steel, temp_dir, write_outer_strip_scene};

/// What the fake service does with a connection.
#[derive(Clone, Copy, PartialEq)]
enum Behaviour {
    /// Accept and hold the connection open without reading or answering.
    Silent,
    /// Accept and close at once.
    Closing,
}

/// A loopback listener served by a thread until dropped; counts the connections it accepted.
struct FakeService {
    url: String,
    accepted: Arc<AtomicUsize>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl FakeService {
    fn start(behaviour: Behaviour) -> FakeService {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let url = format!("http://{}", listener.local_addr().unwrap());
        listener.set_nonblocking(true).unwrap();
        let accepted = Arc::new(AtomicUsize::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let (a, s) = (accepted.clone(), stop.clone());
        let thread = std::thread::spawn(move || {
            let mut held: Vec<TcpStream> = Vec::new();
            while !s.load(Ordering::Relaxed) {
                match listener.accept() {
                    Ok((conn, _)) => {
                        a.fetch_add(1, Ordering::Relaxed);
                        if behaviour == Behaviour::Silent {
                            held.push(conn);
                        }
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        std::thread::sleep(Duration::from_millis(5))
                    }
                    Err(e) => panic!("accept: {e}"),
                }
            }
        });
        FakeService {
            url,
            accepted,
            stop,
            thread: Some(thread),
        }
    }
}

impl Drop for FakeService {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A coupled scene whose section is a mesh: the run's first act is `POST /v1/sections`.
fn mesh_scene(dir: &Path) -> PathBuf {
    let mesh = rectangle(0.05, 0.002, 10, 2, ElementKind::Quad8, "steel", steel()).unwrap();
    write_outer_strip_scene(&dir.join("scene.json"), "strip", &mesh)
}

/// Run the engine against `url` with `flags`; returns the exit code, the stderr lines and the wall time.
fn run_against(url: &str, flags: &[&str], dir: &Path) -> (Option<i32>, Vec<String>, f64) {
    let scene = mesh_scene(dir);
    let t0 = Instant::now();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.join("out"))
        .args(["--no-figures", "--service", url])
        .args(flags)
        .output()
        .unwrap();
    let wall = t0.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&o.stderr);
    eprintln!("{err}");
    assert!(!err.contains("panicked"), "{err}");
    (
        o.status.code(),
        err.lines().map(String::from).collect(),
        wall,
    )
}

/// The retry lines and the final line, checked against the attempts made and the waits documented.
fn check_lines(lines: &[String], url: &str, attempts: usize, failure: &str) {
    let post = format!("POST {url}/v1/sections");
    assert_eq!(
        lines.len(),
        attempts,
        "one line per retry and a last one: {lines:#?}"
    );
    let waits = ["0.25 s", "0.5 s", "1 s", "2 s", "4 s"];
    for (k, line) in lines[..attempts - 1].iter().enumerate() {
        assert!(line.starts_with("dynamics-engine: "), "{line}");
        assert!(line.contains(&post), "retry line without the URL: {line}");
        assert!(
            line.contains(failure),
            "retry line without the failure: {line}"
        );
        assert!(
            line.contains(&format!("attempt {} of", k + 1))
                && line.ends_with(&format!("retrying in {}", waits[k])),
            "retry line {k}: {line}"
        );
    }
    let last = &lines[attempts - 1];
    assert!(last.starts_with("error: "), "{last}");
    assert!(
        last.contains("unreachable") && last.contains(&post),
        "the last line must name the URL: {last}"
    );
    assert!(
        last.contains(&format!("after {attempts} attempts")),
        "the last line must say what was tried: {last}"
    );
}

/// The run left a `FAILED` marker and nothing that looks like a result.
fn check_failed_out(dir: &Path) {
    let out = dir.join("out");
    let failed = std::fs::read_to_string(out.join("FAILED")).unwrap();
    assert!(failed.contains("unreachable"), "{failed}");
    assert!(!out.join("summary.json").exists());
    assert!(!out.join("timeseries.csv").exists());
}

#[test]
fn a_silent_service_fails_the_run_after_the_timeout_of_each_attempt() {
    let svc = FakeService::start(Behaviour::Silent);
    let tmp = temp_dir("silent");
    let (timeout, attempts) = (1.0, 3);
    let (code, lines, wall) = run_against(
        &svc.url,
        &["--service-timeout", "1", "--service-attempts", "3"],
        tmp.path(),
    );
    eprintln!("silent service, --service-timeout 1 --service-attempts 3: failed after {wall:.2} s");
    assert_eq!(code, Some(1), "{lines:#?}");
    check_lines(&lines, &svc.url, attempts, "no complete answer within 1 s");
    assert!(
        lines[attempts - 1].contains("timeout per attempt 1 s"),
        "{}",
        lines[attempts - 1]
    );
    // every attempt waited its full timeout on a connection of its own, and no longer than a generous bound
    assert_eq!(svc.accepted.load(Ordering::Relaxed), attempts);
    let floor = timeout * attempts as f64 + 0.25 + 0.5;
    assert!(
        wall >= floor - 0.05,
        "{wall} s < {floor} s: an attempt gave up early"
    );
    assert!(
        wall < 3.0 * floor + 5.0,
        "{wall} s: the timeouts did not bound the run"
    );
    check_failed_out(tmp.path());
}

#[test]
fn the_deadline_per_query_cuts_the_attempts() {
    let svc = FakeService::start(Behaviour::Silent);
    let tmp = temp_dir("deadline");
    // 1 s per attempt, 2.5 s per query: 1 s, wait 0.25 s, 1 s; the next wait (0.5 s) would pass the deadline
    let (code, lines, wall) = run_against(
        &svc.url,
        &[
            "--service-timeout",
            "1",
            "--service-deadline",
            "2.5",
            "--service-attempts",
            "6",
        ],
        tmp.path(),
    );
    eprintln!("silent service, --service-deadline 2.5: failed after {wall:.2} s");
    assert_eq!(code, Some(1), "{lines:#?}");
    check_lines(&lines, &svc.url, 2, "no complete answer within 1 s");
    assert!(
        lines[1].contains("the deadline of 2.5 s per query was reached"),
        "{}",
        lines[1]
    );
    assert!((2.2..2.5 * 3.0 + 5.0).contains(&wall), "{wall} s");
    check_failed_out(tmp.path());
}

#[test]
fn a_service_that_closes_every_connection_fails_the_run_quickly() {
    let svc = FakeService::start(Behaviour::Closing);
    let tmp = temp_dir("closing");
    let (code, lines, wall) = run_against(&svc.url, &["--service-attempts", "3"], tmp.path());
    eprintln!("closing service, --service-attempts 3: failed after {wall:.2} s");
    assert_eq!(code, Some(1), "{lines:#?}");
    // the exact wording of a closed connection is the transport's; the lines' shape is ours
    check_lines(&lines, &svc.url, 3, "");
    assert!(svc.accepted.load(Ordering::Relaxed) >= 3);
    assert!(wall < 0.75 * 3.0 + 10.0, "{wall} s");
    check_failed_out(tmp.path());
}

#[test]
fn bad_service_flags_are_argument_errors() {
    for (flag, value) in [
        ("--service-timeout", "0"),
        ("--service-timeout", "-1"),
        ("--service-timeout", "NaN"),
        ("--service-timeout", "1e300"),
        ("--service-connect-timeout", "soon"),
        ("--service-deadline", "inf"),
        ("--service-attempts", "0"),
        ("--service-attempts", "1.5"),
    ] {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
            .args([
                "run",
                "scene.json",
                "--out",
                "d",
                &format!("{flag}={value}"),
            ])
            .output()
            .unwrap();
        one_line_error(&o, &[flag, value], &format!("{flag} {value}"));
    }
}
