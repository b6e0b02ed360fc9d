//! A sweep of a scene whose section is a mesh, run N at a time against a real `section-service` process
//! (`--service`, forwarded to every run) and with the embedded library (the runs taking turns on its cache):
//! the two tables are identical, bit for bit, and every run asked the one service (docs/sweeps.md).
use section_service::mesh::{rectangle, ElementKind};
use std::path::Path;
use std::process::Command;
use test_support::{assert_success, binary, steel, temp_dir, Service};

/// A clamped steel cantilever with a rectangular Q8 section under a ramped tip force.
fn scene() -> serde_json::Value {
    let mesh = rectangle(0.03, 0.02, 6, 4, ElementKind::Quad8, "steel", steel()).unwrap();
    serde_json::json!({
        "name": "sweep-cantilever",
        "bodies": [{ "name": "beam", "points": [[0, 0, 0], [1.0, 0, 0]], "elements": 4, "order": 2,
                     "e2": [0, 1, 0], "section": { "mesh": mesh } }],
        "joints": [{ "name": "root", "type": "clamp", "bodies": ["ground", "beam"], "point": [0, 0, 0] }],
        "loads": [{ "type": "nodal_load", "body": "beam", "point": [1.0, 0, 0],
                    "force": [5.0e3, 300.0, -200.0], "time": { "kind": "ramp", "t_rise": 0.01 } }],
        "integrator": { "scheme": "eds", "t_end": 0.01, "dt": 5e-4 },
        "coupling": { "mode": "linear" },
        "sensors": [{ "name": "sec", "type": "sectional_forces", "body": "beam", "station": 0.3 },
                    { "name": "tip", "type": "point_displacement", "body": "beam", "point": [1.0, 0, 0] }]
    })
}

fn sweep(file: &Path, out: &Path, cache: &Path, service: Option<&str>) -> std::process::Output {
    let mut c = Command::new(binary("dynamics-engine"));
    c.arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(["--jobs", "3", "--no-figures", "--cache-dir"])
        .arg(cache)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX");
    if let Some(u) = service {
        c.args(["--service", u, "--service-attempts", "2"]);
    }
    c.output().unwrap()
}

#[test]
fn a_mesh_sweep_gives_one_table_through_the_service_and_in_process() {
    let tmp = temp_dir("sweep-service");
    let d = tmp.path();
    let file = d.join("sweep.json");
    let f = serde_json::json!({
        "scene": scene(),
        "parameters": [{"name": "load_y", "pointer": "/loads/0/force/1", "values": [100.0, 300.0, 900.0]}],
        "metrics": ["sec_F2.final", "tip_y.peak", "steps"]
    });
    std::fs::write(&file, f.to_string()).unwrap();
    let service = Service::start(
        &binary("section-service"),
        &d.join("service-cache"),
        "127.0.0.1:0",
    );
    let a = sweep(
        &file,
        &d.join("via-service"),
        &d.join("unused-cache"),
        Some(&service.url),
    );
    assert_success(&a, "sweep --service");
    assert!(
        !d.join("unused-cache").exists(),
        "with --service no run opened the local cache"
    );
    let b = sweep(&file, &d.join("in-process"), &d.join("cache"), None);
    assert_success(&b, "sweep");
    let ta = std::fs::read_to_string(d.join("via-service/sweep.csv")).unwrap();
    let tb = std::fs::read_to_string(d.join("in-process/sweep.csv")).unwrap();
    assert_eq!(ta, tb);
    // three ok rows, and the load moved the shear force: the rows differ
    let rows: Vec<&str> = ta.lines().skip(1).collect();
    assert_eq!(rows.len(), 3, "{ta}");
    assert!(
        rows.iter().all(|r| r.split(',').nth(1) == Some("ok")),
        "{ta}"
    );
    let f2: Vec<f64> = rows
        .iter()
        .map(|r| r.split(',').nth(3).unwrap().parse().unwrap())
        .collect();
    assert!(
        f2[0].abs() < f2[1].abs() && f2[1].abs() < f2[2].abs(),
        "{f2:?}"
    );
    // each run's summary says where its section came from
    for k in 0..3 {
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(
                d.join(format!("via-service/runs/{k:04}/output/summary.json")),
            )
            .unwrap(),
        )
        .unwrap();
        let text = s["coupling"].to_string();
        assert!(text.contains(&service.url), "run {k}: {text}");
    }
}
