//! The engine against a real `section-service` process that dies in the middle of a job (issue 6, item 6):
//! the job either retries through a restart or fails with one clear line, and never leaves results that look
//! complete (`summary.json` is written last, only by a run that finished).
mod common;
use common::{binary, temp_dir, Service};
use section_service::mesh_gen::{rectangle, ElementKind};
use shared::Material;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// A clamped thin steel strip under ramped tension and tip twist, `outer` coupling: several passes, each
/// querying the service (the scene of `dynamics-engine/tests/coupling_modes.rs`, mild tension).
fn write_scene(dir: &Path) -> std::path::PathBuf {
    let mesh = rectangle(
        0.05,
        0.002,
        10,
        2,
        ElementKind::Quad8,
        "steel",
        Material::Isotropic {
            E: 2e11,
            nu: 0.3,
            rho: 7800.0,
        },
    )
    .unwrap();
    let json = serde_json::json!({
        "name": "strip-outer",
        "bodies": [{ "name": "strip", "points": [[0, 0, 0], [0.5, 0, 0]], "elements": 4, "order": 2,
                     "e2": [0, 1, 0], "section": { "mesh": mesh } }],
        "joints": [{ "name": "root", "type": "clamp", "bodies": ["ground", "strip"], "point": [0, 0, 0] }],
        "loads": [{ "type": "nodal_load", "body": "strip", "point": [0.5, 0, 0],
                    "force": [2.0e3, 0, 0], "time": { "kind": "ramp", "t_rise": 0.02 } },
                  { "type": "nodal_load", "body": "strip", "point": [0.5, 0, 0],
                    "moment": [2.0, 0, 0], "follower": true, "time": { "kind": "ramp", "t_rise": 0.02 } }],
        "integrator": { "scheme": "eds", "t_end": 0.03, "dt": 2e-4 },
        "coupling": { "mode": "outer", "tolerance": 1e-5, "max_iterations": 12 },
        "sensors": [{ "name": "mid", "type": "strains", "body": "strip", "station": 0.5 }]
    });
    let p = dir.join("scene.json");
    std::fs::write(&p, json.to_string()).unwrap();
    p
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
    let dir = temp_dir("agree");
    let scene = write_scene(&dir);
    let service = Service::start(&dir.join("svc"), "127.0.0.1:0");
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
    let read = |p: &str| -> Vec<Vec<f64>> {
        std::fs::read_to_string(dir.join(p))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect()
    };
    let (ta, tb) = (
        read("out-service/timeseries.csv"),
        read("out-embedded/timeseries.csv"),
    );
    assert_eq!(ta.len(), tb.len(), "different step counts");
    let ncol = ta[0].len();
    let mut worst: f64 = 0.0;
    let gmax = ta
        .iter()
        .flat_map(|r| r[1..].iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    for c in 1..ncol {
        let scale = ta.iter().map(|r| r[c].abs()).fold(0.0, f64::max);
        // columns at round-off level (shear strains, off-plane curvatures of this load) carry no signal
        if scale > 1e-9 * gmax {
            let d = ta
                .iter()
                .zip(&tb)
                .map(|(x, y)| (x[c] - y[c]).abs())
                .fold(0.0, f64::max);
            worst = worst.max(d / scale);
        }
    }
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
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_service_fails_the_job_clearly_or_is_retried_through_a_restart() {
    let dir = temp_dir("kill");
    let scene = write_scene(&dir);
    let cache = dir.join("svc");
    // 1. killed and not restarted: the job must fail with a clear line and no summary.json
    let mut service = Service::start(&cache, "127.0.0.1:0");
    let out = dir.join("out-killed");
    let child = engine(&scene, &out, Some(&service.url), &dir.join("c1"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    service.kill();
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    if o.status.success() {
        // the job was faster than the kill: then its outputs are complete
        assert!(out.join("summary.json").exists());
    } else {
        assert!(
            err.contains("unreachable") && err.contains(&service.addr),
            "unclear failure: {err}"
        );
        assert!(
            !out.join("summary.json").exists(),
            "a failed job wrote summary.json"
        );
    }
    // 2. killed and restarted on the same port within the retry window: the job completes
    let addr = service.addr.clone();
    let mut service = Service::start(&cache, &addr);
    let out = dir.join("out-restarted");
    let child = engine(&scene, &out, Some(&service.url), &dir.join("c2"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    service.kill();
    let t = Instant::now();
    std::thread::sleep(Duration::from_millis(500));
    let restarted = Service::start(&cache, &addr);
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "job did not survive a restart {:?} after the kill: {}",
        t.elapsed(),
        String::from_utf8_lossy(&o.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    eprintln!("retries after the restart: {}", s["coupling"]["retries"]);
    drop(restarted);
    let _ = std::fs::remove_dir_all(&dir);
}
