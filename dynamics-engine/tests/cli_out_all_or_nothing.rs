//! `--out DIR` is all or nothing (docs/cli.md, "All or nothing"): after a failed run `DIR` holds a
//! `FAILED` marker with the error and no file of an earlier run; a successful rerun replaces it wholly;
//! a run stopped part-way keeps its outputs under `DIR/partial/`; a folder that holds anything but a run's
//! outputs is refused before the run and left as it was. Reference: the contract, and the first run's
//! own files (a rerun must reproduce the same listing).
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use test_support::{
    one_line_error, sorted_names as listing, steel, temp_dir, write_outer_strip_scene,
};

/// The pendulum scene cut to 0.05 s, with `edit` applied, written into `dir`.
fn pendulum(dir: &Path, tag: &str, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/pendulum.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(src).unwrap()).unwrap();
    v["integrator"]["t_end"] = serde_json::json!(0.05);
    edit(&mut v);
    let p = dir.join(format!("{tag}.json"));
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

/// A scene whose section is a mesh, so that the run must ask the section service.
fn mesh_scene(dir: &Path) -> PathBuf {
    use section_service::mesh::{rectangle, ElementKind};
    let mesh = rectangle(0.05, 0.002, 10, 2, ElementKind::Quad8, "steel", steel()).unwrap();
    write_outer_strip_scene(&dir.join("mesh.json"), "strip", &mesh)
}

fn engine(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
        .arg("run")
        .arg(scene)
        .arg("--out")
        .arg(out)
        .arg("--no-figures")
        .args(extra)
        .output()
        .unwrap()
}

/// A loopback port nobody listens on.
fn dead_url() -> String {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    format!("http://{}", l.local_addr().unwrap())
}

#[test]
fn a_failed_run_replaces_the_previous_result_with_a_failed_marker() {
    let tmp = temp_dir("all-or-nothing");
    let root = tmp.path();
    let out = root.join("out");
    let good = pendulum(root, "good", |_| {});

    let o = engine(&good, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = listing(&out);
    assert!(first.contains(&"summary.json".to_string()), "{first:?}");

    // the second run fails at run time: its section service is not there
    let url = dead_url();
    let o = engine(
        &mesh_scene(root),
        &out,
        &["--service", &url, "--service-attempts", "2"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(
        listing(&out),
        ["FAILED"],
        "the first run's outputs survived"
    );
    let marker = std::fs::read_to_string(out.join("FAILED")).unwrap();
    let last = err.lines().last().unwrap();
    assert_eq!(
        format!("error: {}", marker.trim_end()),
        last,
        "FAILED must hold the error the run printed"
    );
    assert!(marker.contains(&url), "{marker}");

    // a successful rerun replaces the marker with a whole result
    let o = engine(&good, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(listing(&out), first);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["steps"], 50);
    // nothing left beside the result: no partial, old or failed folders
    let beside = listing(root);
    assert!(
        beside.iter().all(|n| !n.starts_with(".out.")),
        "left beside --out: {beside:?}"
    );
}

#[test]
fn a_run_stopped_part_way_keeps_its_outputs_under_partial() {
    let tmp = temp_dir("stopped");
    let root = tmp.path();
    let out = root.join("out");
    let o = engine(&pendulum(root, "good", |_| {}), &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // a Newton tolerance no iteration can meet: the first step fails and the run stops at t = 0
    let stuck = pendulum(root, "stuck", |v| {
        v["integrator"]["newton_tolerance"] = serde_json::json!(1e-300)
    });
    let o = engine(&stuck, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("run stopped at t = 0"), "{err}");
    assert_eq!(listing(&out), ["FAILED", "partial"]);
    let marker = std::fs::read_to_string(out.join("FAILED")).unwrap();
    assert!(
        marker.contains("stopped") && marker.contains("partial"),
        "{marker}"
    );
    // the partial time series is this run's: the initial state only, not the first run's 51 rows
    let ts = std::fs::read_to_string(out.join("partial/timeseries.csv")).unwrap();
    assert_eq!(ts.lines().count(), 2, "{ts}");
}

#[test]
fn a_folder_with_other_files_is_refused_and_left_alone() {
    let tmp = temp_dir("refused");
    let root = tmp.path();
    let good = pendulum(root, "good", |_| {});
    // `root` holds the scene file itself: not a result folder
    let o = engine(&good, root, &[]);
    // the refusal names --out and the foreign file
    one_line_error(&o, &["--out", "good.json"], "a folder with a scene in it");
    assert_eq!(listing(root), ["good.json"]);
    // a file is not a folder either
    let o = engine(&good, &good, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(good.is_file());
}
