//! The engine against a real `section-service` process that dies in the middle of a job:
//! the job either retries through a restart or fails with one clear line, and never leaves results that look
//! complete (`--out` is replaced by a finished run's outputs or by a `FAILED` marker, docs/cli.md).
use section_service::mesh::{rectangle, ElementKind};
use std::net::{TcpListener, TcpStream};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use test_support::{
    binary, read_numeric_csv, series_rel_diff, steel, temp_dir, write_outer_strip_scene, Service,
};

/// A clamped thin steel strip under ramped tension and tip twist, `outer` coupling: several passes, each
/// querying the service (the scene of `dynamics-engine/tests/coupling_modes.rs`, mild tension).
fn write_scene(dir: &Path) -> std::path::PathBuf {
    let mesh = rectangle(0.05, 0.002, 10, 2, ElementKind::Quad8, "steel", steel()).unwrap();
    write_outer_strip_scene(&dir.join("scene.json"), "strip-outer", &mesh)
}

fn engine(scene: &Path, out: &Path, service: Option<&str>, cache: &Path) -> Command {
    let mut c = Command::new(binary("dynamics-engine"));
    c.arg("run")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .arg("--no-figures");
    c.arg("--cache-dir").arg(cache);
    if let Some(u) = service {
        c.args(["--service", u]);
    }
    c
}

#[test]
fn service_and_embedded_runs_agree() {
    let tmp = temp_dir("agree");
    let dir = tmp.path();
    let scene = write_scene(dir);
    let service = Service::start(&binary("section-service"), &dir.join("svc"), "127.0.0.1:0");
    let a = engine(
        &scene,
        &dir.join("out-service"),
        Some(&service.url),
        &dir.join("c1"),
    )
    .output()
    .unwrap();
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    let b = engine(&scene, &dir.join("out-embedded"), None, &dir.join("c2"))
        .output()
        .unwrap();
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    // same section numbers and the same closed-form law: the time series agree to round-off
    let (ta, tb) = (
        read_numeric_csv(&dir.join("out-service/timeseries.csv")),
        read_numeric_csv(&dir.join("out-embedded/timeseries.csv")),
    );
    assert_eq!(ta.len(), tb.len(), "different step counts");
    // columns at round-off level (shear strains, off-plane curvatures of this load) carry no signal
    let worst = series_rel_diff(&ta, &tb);
    eprintln!("service vs embedded run: largest relative difference {worst:.3e}");
    assert!(
        worst <= 1e-12,
        "service and embedded runs differ by {worst:e}"
    );
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("out-service/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(s["coupling"]["converged"], true);
    assert!(s["passes"].as_u64().unwrap() >= 3);
    drop(service);
}

/// Killed in the middle of the job (after its first secant batch, so the next pass must query again) and
/// not restarted: the job must fail after its retries (one line each) with one line naming the
/// unreachable address, and leave no `summary.json` (nothing that looks complete), only `FAILED`.
#[test]
fn a_killed_service_fails_the_job_with_one_clear_line() {
    let tmp = temp_dir("kill");
    let dir = tmp.path();
    let scene = write_scene(dir);
    let mut service = Service::start(&binary("section-service"), &dir.join("svc"), "127.0.0.1:0");
    let out = dir.join("out-killed");
    let mut child = engine(&scene, &out, Some(&service.url), &dir.join("c1"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_first_secant(&service.addr, &mut child);
    service.kill();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(1),
        "a job without its service must fail: {err}"
    );
    // one line per retry (docs/cli.md, "Waiting for the service"), then the failure
    let lines: Vec<&str> = err.lines().collect();
    let (last, retries) = lines.split_last().expect("no output");
    for (k, l) in retries.iter().enumerate() {
        assert!(
            l.starts_with("dynamics-engine: ")
                && l.contains(&service.addr)
                && l.contains(&format!("attempt {} of", k + 1))
                && l.contains("retrying in"),
            "not a retry line: {l}"
        );
    }
    assert!(!retries.is_empty(), "no retry before failing: {err}");
    assert!(
        last.starts_with("error: ") && last.contains("unreachable") && last.contains(&service.addr),
        "unclear failure: {err}"
    );
    assert!(
        !out.join("summary.json").exists(),
        "a failed job wrote summary.json"
    );
    let marker = std::fs::read_to_string(out.join("FAILED")).expect("no FAILED marker");
    assert!(marker.contains(&service.addr), "{marker}");
}

/// Wait until the service at `addr` has answered the job's first `/stiffness` batch (pass 2 is running
/// and pass 3 will query again: the scene needs at least 3 passes, `service_and_embedded_runs_agree`).
fn wait_for_first_secant(addr: &str, child: &mut std::process::Child) {
    let t0 = Instant::now();
    while stiffness_answers(addr).unwrap_or(0) < 1 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the job ended before its first secant query"
        );
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "no secant query within 120 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Successful `/stiffness` answers the service has given so far (its `/metrics`), or `None` if it does
/// not answer.
fn stiffness_answers(addr: &str) -> Option<u64> {
    use std::io::{Read, Write};
    let mut c = TcpStream::connect(addr).ok()?;
    c.set_read_timeout(Some(Duration::from_secs(2))).ok()?;
    write!(
        c,
        "GET /metrics HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut text = String::new();
    c.read_to_string(&mut text).ok()?;
    Some(
        text.lines()
            .filter(|l| {
                l.starts_with("vamflex_http_requests_total{route=\"/v1/sections/{id}/stiffness\",status=\"200\"}")
            })
            .filter_map(|l| l.split_whitespace().last()?.parse::<u64>().ok())
            .sum(),
    )
}

/// Time series of a run directory: rows of `t` and the sensor columns.
fn read_series(p: &Path) -> Vec<Vec<f64>> {
    read_numeric_csv(&p.join("timeseries.csv"))
}

/// The retry path itself: the service is killed in the middle of a job (after the job's first secant
/// batch, so the next pass must query again), the job's next request meets the dead port (witnessed: a
/// bare listener on the port accepts that connection and closes it without an answer, which the client
/// must treat as transient), and the service is restarted on the same port with the same cache. The job
/// must then complete with the embedded run's numbers (same library, same closed-form law: round-off
/// only, as in `service_and_embedded_runs_agree`) and `summary.json` must record the retries (> 0).
#[test]
fn a_job_retries_through_a_service_restart() {
    let tmp = temp_dir("restart");
    let dir = tmp.path();
    let scene = write_scene(dir);
    let cache = dir.join("svc");
    let reference = dir.join("out-embedded");
    let o = engine(&scene, &reference, None, &dir.join("c0"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let mut service = Service::start(&binary("section-service"), &cache, "127.0.0.1:0");
    let addr = service.addr.clone();
    let out = dir.join("out-restarted");
    let mut child = engine(&scene, &out, Some(&service.url), &dir.join("c1"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // 1. wait for the first secant batch (pass 2 is running; pass 3 will query again)
    wait_for_first_secant(&addr, &mut child);
    // 2. kill -9, and hold the port with a listener that drops the job's next connection unanswered
    service.kill();
    let listener = {
        let t = Instant::now();
        loop {
            match TcpListener::bind(&addr) {
                Ok(l) => break l,
                Err(e) if t.elapsed() < Duration::from_secs(5) => {
                    let _ = e;
                    std::thread::sleep(Duration::from_millis(10))
                }
                Err(e) => panic!("rebinding {addr} after the kill: {e}"),
            }
        }
    };
    listener.set_nonblocking(true).unwrap();
    let t1 = Instant::now();
    loop {
        match listener.accept() {
            Ok((conn, _)) => {
                drop(conn);
                break;
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                if let Some(st) = child.try_wait().unwrap() {
                    panic!("the job ended ({st}) without another request after the kill");
                }
                assert!(
                    t1.elapsed() < Duration::from_secs(120),
                    "no request after the kill"
                );
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(e) => panic!("accept: {e}"),
        }
    }
    drop(listener);
    // 3. restart on the same port with the same cache, within the client's retry window
    let restarted = Service::start(&binary("section-service"), &cache, &addr);
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "job did not survive the restart: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let retries = s["coupling"]["retries"].as_u64().unwrap();
    eprintln!("retries through the restart: {retries}");
    assert!(retries > 0, "the restart was not seen as retries");
    assert_eq!(s["coupling"]["converged"], true);
    let (a, b) = (read_series(&out), read_series(&reference));
    assert_eq!(a.len(), b.len(), "different step counts");
    // columns at round-off level carry no signal (see service_and_embedded_runs_agree)
    let worst = series_rel_diff(&b, &a);
    assert!(
        worst <= 1e-12,
        "restarted-service run differs from embedded by {worst:e}"
    );
    drop(restarted);
}
