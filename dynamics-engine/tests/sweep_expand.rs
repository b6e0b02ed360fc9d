//! Sweep files: expansion into runs (product and zip: counts, order and the values written into each
//! scene) and every bad input of docs/sweeps.md, which exits 2 with one line naming the parameter (and the
//! run, when the fault shows in one) before any run folder is made. References: the values each case
//! writes, by hand; the shipped four-bar scene's own defect axis for the `sin_deg`/`cos_deg` maps.
use dynamics_engine::sweep::{SweepFile, ValidSweep};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use test_support::{one_line_failure, temp_dir};

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes")
}

fn pendulum() -> Value {
    let text = std::fs::read_to_string(scenes().join("pendulum.json")).unwrap();
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["integrator"]["t_end"] = json!(0.02);
    v
}

fn sweep(v: Value) -> Result<ValidSweep, String> {
    let file: SweepFile = serde_json::from_value(v).map_err(|e| e.to_string())?;
    ValidSweep::new(file, &scenes()).map_err(|e| e.to_string())
}

fn at(run: &dynamics_engine::sweep::RunSpec, pointer: &str) -> Value {
    run.scene_json.pointer(pointer).unwrap().clone()
}

const W0: &str = "/initial_conditions/bodies/0/angular_velocity/2";
const G: &str = "/loads/0/g/1";

#[test]
fn product_runs_every_combination_first_parameter_slowest() {
    let s = sweep(json!({
        "scene": pendulum(),
        "parameters": [
            {"name": "w0", "pointer": W0, "values": [0.01, 0.02, 0.03]},
            {"name": "g", "pointer": G, "range": {"start": -10, "stop": -4, "count": 2}}
        ]
    }))
    .unwrap();
    assert_eq!(s.runs.len(), 6);
    let want = [
        (0.01, -10.0),
        (0.01, -4.0),
        (0.02, -10.0),
        (0.02, -4.0),
        (0.03, -10.0),
        (0.03, -4.0),
    ];
    for (run, (w, g)) in s.runs.iter().zip(want) {
        assert_eq!(at(run, W0).as_f64(), Some(w), "run {}", run.index);
        assert_eq!(at(run, G).as_f64(), Some(g), "run {}", run.index);
        // the rest of the scene is the base's
        assert_eq!(at(run, "/integrator/t_end").as_f64(), Some(0.02));
    }
    let mut hashes: Vec<&str> = s.runs.iter().map(|r| r.hash.as_str()).collect();
    hashes.sort();
    hashes.dedup();
    assert_eq!(
        hashes.len(),
        6,
        "every run's scene differs, so does its hash"
    );
}

#[test]
fn zip_pairs_the_lists_and_ranges_include_both_ends() {
    let s = sweep(json!({
        "scene": pendulum(),
        "combine": "zip",
        "parameters": [
            {"name": "w0", "pointer": W0, "range": {"start": 0, "stop": 1, "count": 5}},
            {"name": "g", "pointer": G, "values": [-1, -2, -3, -4, -5]}
        ]
    }))
    .unwrap();
    assert_eq!(s.runs.len(), 5);
    for (k, run) in s.runs.iter().enumerate() {
        assert_eq!(at(run, W0).as_f64(), Some([0.0, 0.25, 0.5, 0.75, 1.0][k]));
        assert_eq!(at(run, G).as_f64(), Some(-(k as f64) - 1.0));
    }
    let one = sweep(json!({
        "scene": pendulum(),
        "parameters": [{"name": "w0", "pointer": W0, "range": {"start": 0.5, "stop": 9, "count": 1}}]
    }))
    .unwrap();
    assert_eq!(one.runs.len(), 1);
    assert_eq!(at(&one.runs[0], W0).as_f64(), Some(0.5));
}

#[test]
fn the_shipped_four_bar_sweep_reaches_crank_speed_and_defect_angle() {
    let s = ValidSweep::from_file(&scenes().join("four-bar-sweep.json")).unwrap();
    assert_eq!(s.runs.len(), 6);
    let names: Vec<&str> = s.parameters.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["omega", "defect_deg"]);
    // the last run is the shipped four-bar itself: 20 rad/s, 5 degrees; its scene gives the axis at C
    // to 6 digits and the rigid-parallelogram initial velocities
    let base: Value =
        serde_json::from_str(&std::fs::read_to_string(scenes().join("four-bar.json")).unwrap())
            .unwrap();
    let last = &s.runs[5];
    for p in [
        "/joints/0/phi/rate",
        "/initial_conditions/bodies/0/angular_velocity/2",
        "/initial_conditions/bodies/1/velocity/0",
        "/initial_conditions/bodies/2/angular_velocity/2",
        "/joints/2/axis/0",
        "/joints/2/axis/2",
    ] {
        let (got, want) = (
            at(last, p).as_f64().unwrap(),
            base.pointer(p).unwrap().as_f64().unwrap(),
        );
        assert!((got - want).abs() < 1e-6, "{p}: {got} against {want}");
    }
    // the first run: 10 rad/s and 3 degrees
    let first = &s.runs[0];
    assert_eq!(at(first, "/joints/0/phi/rate").as_f64(), Some(10.0));
    let v = at(first, "/initial_conditions/bodies/1/velocity/0")
        .as_f64()
        .unwrap();
    assert!((v + 1.2).abs() < 1e-12, "{v}");
    let ax = at(first, "/joints/2/axis/0").as_f64().unwrap();
    assert!(
        (ax - 0.052_335_956_242_943_83).abs() < 1e-15,
        "sin 3 deg: {ax}"
    );
    let mid = at(&s.runs[1], "/joints/2/axis/2").as_f64().unwrap();
    assert!(
        (mid - 0.997_564_050_259_824_2).abs() < 1e-15,
        "cos 4 deg: {mid}"
    );
}

/// Run `sweep FILE` with `args`; the exit code, the one stderr line, and whether `--out` was created.
fn cli(file: &Value, args: &[&str]) -> (i32, String, bool) {
    let tmp = temp_dir("sweep-bad");
    let path = tmp.path().join("sweep.json");
    std::fs::write(&path, file.to_string()).unwrap();
    let out = tmp.path().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
        .arg("sweep")
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .args(args)
        .output()
        .unwrap();
    let line = one_line_failure(&o, "error: ");
    (o.status.code().unwrap_or(-1), line, out.exists())
}

#[test]
fn every_bad_input_exits_2_with_one_line_before_anything_runs() {
    let base = pendulum();
    let p = |v: Value| json!({"scene": base, "parameters": [v]});
    let cases: Vec<(Value, Vec<&str>)> = vec![
        // a pointer into nothing
        (
            p(json!({"name": "w0", "pointer": "/joints/5/axis", "values": [1]})),
            vec![
                "run 0",
                "parameter 'w0'",
                "/joints/5/axis",
                "names no value",
            ],
        ),
        (
            p(
                json!({"name": "w0", "set": [{"pointer": W0}, {"pointer": "/nowhere"}], "values": [1]}),
            ),
            vec!["run 0", "parameter 'w0'", "set[1].pointer", "/nowhere"],
        ),
        // empty lists and ranges
        (
            p(json!({"name": "w0", "pointer": W0, "range": {"start": 0, "stop": 1, "count": 0}})),
            vec!["parameters[0] ('w0').range.count", "empty"],
        ),
        (
            p(json!({"name": "w0", "pointer": W0, "values": []})),
            vec!["parameters[0] ('w0').values", "empty"],
        ),
        // a value that makes run 1's scene invalid
        (
            p(json!({"name": "dt", "pointer": "/integrator/dt", "values": [0.001, -1]})),
            vec!["run 1", "parameter 'dt'", "integrator.dt"],
        ),
        (
            p(json!({"name": "rod", "pointer": "/bodies/0/elements", "values": [2, 0]})),
            vec!["run 1", "parameter 'rod'", "bodies[0].elements"],
        ),
        // zip of unequal lists
        (
            json!({"scene": base, "combine": "zip", "parameters": [
                {"name": "a", "pointer": W0, "values": [1, 2]},
                {"name": "b", "pointer": G, "values": [1, 2, 3]}]}),
            vec!["parameters[1] ('b')", "3 values", "2"],
        ),
        // a map on a value that is not a number
        (
            p(json!({"name": "w0", "set": [{"pointer": W0, "map": "sin_deg"}], "values": ["x"]})),
            vec!["parameters[0] ('w0').values[0]", "not a number"],
        ),
        // metrics
        (
            json!({"scene": base, "parameters": [{"name": "w0", "pointer": W0, "values": [1]}],
                   "metrics": ["z_C.peak"]}),
            vec!["run 0", "metrics[0]", "z_C"],
        ),
        (
            json!({"scene": base, "parameters": [{"name": "w0", "pointer": W0, "values": [1]}],
                   "metrics": ["phi_O.median"]}),
            vec!["metrics[0]", "median"],
        ),
        // the file itself
        (
            json!({"scene": base, "parameters": []}),
            vec!["parameters", "empty"],
        ),
        (
            json!({"scene": "no-such-scene.json", "parameters": [{"name": "w0", "pointer": W0, "values": [1]}]}),
            vec!["no-such-scene.json"],
        ),
        (
            json!({"scene": base, "parameters": [{"name": "w0", "pointer": W0, "values": [1], "step": 2}]}),
            vec!["unknown field", "step"],
        ),
    ];
    for (file, words) in cases {
        for extra in [vec!["--check"], vec![]] {
            let (code, line, made) = cli(&file, &extra);
            assert_eq!(code, 2, "{words:?} {extra:?}: {line}");
            for w in &words {
                assert!(line.contains(w), "{extra:?}: '{line}' lacks '{w}'");
            }
            assert!(!made, "{words:?}: the sweep folder was made");
        }
    }
}

#[test]
fn a_run_index_that_names_no_run_is_bad_input() {
    let file = json!({"scene": pendulum(), "parameters": [{"name": "w0", "pointer": W0, "values": [1, 2]}]});
    let (code, line, made) = cli(&file, &["--index", "2"]);
    assert_eq!(code, 2, "{line}");
    assert!(
        line.contains("--index 2") && line.contains("2 runs"),
        "{line}"
    );
    assert!(!made);
    let tmp = temp_dir("sweep-env");
    let path = tmp.path().join("sweep.json");
    std::fs::write(&path, file.to_string()).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
        .arg("sweep")
        .arg(&path)
        .arg("--out")
        .arg(tmp.path().join("out"))
        .env("SLURM_ARRAY_TASK_ID", "x1")
        .output()
        .unwrap();
    let line = one_line_failure(&o, "error: ");
    assert_eq!(o.status.code(), Some(2), "{line}");
    assert!(line.contains("SLURM_ARRAY_TASK_ID x1"), "{line}");
    assert!(!tmp.path().join("out").exists());
}

#[test]
fn a_folder_with_other_files_is_refused() {
    let tmp = temp_dir("sweep-foreign");
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let path = tmp.path().join("sweep.json");
    let file =
        json!({"scene": pendulum(), "parameters": [{"name": "w0", "pointer": W0, "values": [1]}]});
    std::fs::write(&path, file.to_string()).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
        .arg("sweep")
        .arg(&path)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let line = one_line_failure(&o, "error: ");
    assert_eq!(o.status.code(), Some(2), "{line}");
    assert!(
        line.contains("--out") && line.contains("notes.txt"),
        "{line}"
    );
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["notes.txt"]);
}
