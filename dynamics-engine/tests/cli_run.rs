//! `dynamics-engine run SCENE --out DIR` writes the files of docs/cli.md with the fixed
//! names and fields. Reference: the contract (column layout, summary fields) and the scene itself
//! (a 0.05 s pendulum run must have t = 0 first and t_end last).
use std::path::Path;
use std::process::Command;
use test_support::{assert_success, temp_dir};

#[test]
fn run_writes_timeseries_summary_and_figures() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/pendulum.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(src).unwrap()).unwrap();
    v["integrator"]["t_end"] = serde_json::json!(0.05);
    let tmp = temp_dir("run-pendulum");
    let d = tmp.path();
    let scene = d.join("scene.json");
    std::fs::write(&scene, v.to_string()).unwrap();
    let out = d.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_success(&o, "run");
    // timeseries.csv: `t`, then one column per sensor component, in scene order
    let ts = dynamics_engine::output::TimeSeries::read_csv(&out.join("timeseries.csv")).unwrap();
    assert_eq!(
        ts.columns,
        [
            "phi_O",
            "tip_x",
            "tip_y",
            "energy_kinetic",
            "energy_strain",
            "energy_total"
        ]
    );
    assert_eq!(ts.t[0], 0.0);
    assert!((ts.t.last().unwrap() - 0.05).abs() < 1e-12);
    assert_eq!(
        ts.len(),
        51,
        "fixed dt 1e-3 over 0.05 s: 50 steps + the initial state"
    );
    // summary.json: the contract's fields, and stats that agree with the CSV
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in test_support::SUMMARY_FIELDS {
        assert!(s.get(key).is_some(), "summary.json lacks {key}");
    }
    assert_eq!(s["steps"], 50);
    assert_eq!(s["passes"], 1);
    let phi = ts.column("phi_O").unwrap();
    let max = phi.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(s["sensors"]["phi_O"]["max"].as_f64().unwrap(), max);
    assert_eq!(
        s["sensors"]["phi_O"]["final"].as_f64().unwrap(),
        *phi.last().unwrap()
    );
    // a linear run of inline sections analyses nothing, and says so
    let skipped = s["skipped"].as_array().unwrap();
    assert!(skipped
        .iter()
        .any(|k| k["what"].as_str().unwrap().starts_with("section analysis")));
    for f in [
        "joint_rotations.png",
        "tip_displacement.png",
        "energy_energy.png",
        "step_size.png",
    ] {
        let bytes =
            std::fs::read(out.join("figures").join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(&bytes[..4], b"\x89PNG", "{f}");
    }
}
