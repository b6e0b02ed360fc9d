//! Sweeps that run (docs/sweeps.md): the table's metrics equal, bit for bit, those of `dynamics-engine
//! run` on scenes this test expands itself; a second invocation runs nothing; a changed value reruns only
//! its runs; `--index` (and the Slurm variables) run one run alone; `collect` lists what has not finished;
//! a failing run is recorded and the others finish; the Slurm scripts run a task and submit the collect
//! step after the array. Scene: the shipped pendulum cut to 0.02 s (20 steps).
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use test_support::{assert_success, sorted_names, temp_dir, TempDir};

const W0: &str = "/initial_conditions/bodies/0/angular_velocity/2";
const G: &str = "/loads/0/g/1";
const METRICS: [&str; 4] = ["phi_O.max", "tip_x.peak", "steps", "/energy/max_step_gain"];

fn engine() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dynamics-engine"))
}

fn pendulum() -> Value {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/pendulum.json");
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(src).unwrap()).unwrap();
    v["integrator"]["t_end"] = json!(0.02);
    v
}

/// The 2 x 2 sweep (`w0` 0.01, 0.02 x `g` -9.81, -5) in a fresh folder: the folder, the sweep file, `out`.
fn two_by_two(name: &str) -> (TempDir, PathBuf, PathBuf) {
    let tmp = temp_dir(name);
    let file = sweep_file(tmp.path(), json!([0.01, 0.02]), json!([-9.81, -5.0]));
    let out = tmp.path().join("out");
    (tmp, file, out)
}

/// [`two_by_two`], swept once with `args` (which must succeed).
fn swept_two_by_two(name: &str, args: &[&str]) -> (TempDir, PathBuf, PathBuf) {
    let (tmp, file, out) = two_by_two(name);
    let o = sweep(&file, &out, args);
    assert_success(&o, &format!("sweep {}", args.join(" ")));
    (tmp, file, out)
}

fn sweep_file(dir: &Path, w0: Value, g: Value) -> PathBuf {
    let f = json!({
        "scene": pendulum(),
        "parameters": [
            {"name": "w0", "pointer": W0, "values": w0},
            {"name": "g", "pointer": G, "values": g}
        ],
        "metrics": METRICS
    });
    let p = dir.join("sweep.json");
    std::fs::write(&p, serde_json::to_string_pretty(&f).unwrap()).unwrap();
    p
}

fn sweep(file: &Path, out: &Path, args: &[&str]) -> Output {
    engine()
        .arg("sweep")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("--no-figures")
        .args(args)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `sweep.csv` as a header and rows of cells.
fn table(out: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(out.join("sweep.csv")).unwrap();
    let header = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (header, rows)
}

fn mtime(p: &Path) -> std::time::SystemTime {
    std::fs::metadata(p).unwrap().modified().unwrap()
}

/// The metrics of `METRICS` read from a summary.json by hand.
fn metrics_of(summary: &Value) -> Vec<f64> {
    let s = &summary["sensors"];
    vec![
        s["phi_O"]["max"].as_f64().unwrap(),
        s["tip_x"]["min"]
            .as_f64()
            .unwrap()
            .abs()
            .max(s["tip_x"]["max"].as_f64().unwrap().abs()),
        summary["steps"].as_f64().unwrap(),
        summary["energy"]["max_step_gain"].as_f64().unwrap(),
    ]
}

#[test]
fn a_sweep_tabulates_the_runs_exactly_and_resumes_without_rerunning() {
    let (tmp, file, out) = swept_two_by_two("sweep-run", &["--jobs", "2"]);
    let d = tmp.path();
    let (header, rows) = table(&out);
    let mut want = vec!["index", "status", "w0", "g"];
    want.extend(METRICS);
    want.push("error");
    assert_eq!(header, want);
    assert_eq!(rows.len(), 4);
    let combos = [(0.01, -9.81), (0.01, -5.0), (0.02, -9.81), (0.02, -5.0)];
    for (k, (row, (w0, g))) in rows.iter().zip(combos).enumerate() {
        assert_eq!(row[0], k.to_string());
        assert_eq!(row[1], "ok", "{row:?}");
        assert_eq!(row[2].parse::<f64>().unwrap(), w0);
        assert_eq!(row[3].parse::<f64>().unwrap(), g);
        // the same scene, expanded here, run by `dynamics-engine run`
        let mut scene = pendulum();
        *scene.pointer_mut(W0).unwrap() = json!(w0);
        *scene.pointer_mut(G).unwrap() = json!(g);
        let sp = d.join(format!("scene{k}.json"));
        std::fs::write(&sp, scene.to_string()).unwrap();
        let single = d.join(format!("single{k}"));
        let r = engine()
            .arg("run")
            .arg(&sp)
            .arg("--out")
            .arg(&single)
            .arg("--no-figures")
            .output()
            .unwrap();
        assert_success(&r, "run");
        let summary: Value =
            serde_json::from_str(&std::fs::read_to_string(single.join("summary.json")).unwrap())
                .unwrap();
        let got: Vec<f64> = row[4..8].iter().map(|c| c.parse().unwrap()).collect();
        assert_eq!(
            got,
            metrics_of(&summary),
            "run {k}: the table against `run`"
        );
        assert_eq!(row[8], "");
        // the run folder holds the scene it ran and the outputs
        let rd = out.join(format!("runs/{k:04}"));
        let ran: Value =
            serde_json::from_str(&std::fs::read_to_string(rd.join("scene.json")).unwrap()).unwrap();
        assert_eq!(ran, scene, "run {k}: scene.json");
        assert!(rd.join("output/timeseries.csv").is_file());
        assert!(!rd.join("FAILED").exists());
    }
    // one plot per metric and parameter, PNG
    for m in ["phi_O.max", "tip_x.peak", "steps", "energy_max_step_gain"] {
        for p in ["w0", "g"] {
            let png = std::fs::read(out.join(format!("plots/{m}_vs_{p}.png"))).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{m} vs {p}");
        }
    }
    // nothing left beside the run folders
    assert_eq!(
        sorted_names(&out.join("runs")),
        ["0000", "0001", "0002", "0003"]
    );

    // again: every run is recognised by its scene's hash and skipped
    let stamps: Vec<_> = (0..4)
        .map(|k| mtime(&out.join(format!("runs/{k:04}/run.json"))))
        .collect();
    let csv_before = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let o = sweep(&file, &out, &[]);
    assert_success(&o, "second sweep");
    let err = stderr(&o);
    assert_eq!(err.matches("skipped").count(), 4, "{err}");
    for (k, t) in stamps.iter().enumerate() {
        assert_eq!(mtime(&out.join(format!("runs/{k:04}/run.json"))), *t);
    }
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
        csv_before
    );

    // a changed value: only the runs whose scene changed run again
    let file = sweep_file(d, json!([0.01, 0.03]), json!([-9.81, -5.0]));
    let o = sweep(&file, &out, &[]);
    assert_success(&o, "changed sweep");
    let err = stderr(&o);
    for (k, stamp) in stamps.iter().enumerate().take(2) {
        let lines: Vec<&str> = err
            .lines()
            .filter(|l| l.contains(&format!("run {k:04} (w0=0.01, g=")))
            .collect();
        assert!(lines.len() == 1 && lines[0].contains("skipped"), "{err}");
        assert_eq!(mtime(&out.join(format!("runs/{k:04}/run.json"))), *stamp);
    }
    for k in 2..4 {
        let line = err
            .lines()
            .find(|l| l.contains(&format!("run {k:04}")))
            .unwrap();
        assert!(line.contains("w0=0.03") && line.contains(": ok"), "{line}");
    }
    let (_, rows) = table(&out);
    assert_eq!(rows[3][2], "0.03");
}

#[test]
fn index_runs_one_run_alone_and_collect_lists_the_rest() {
    let (tmp, file, out) = swept_two_by_two("sweep-index", &["--index", "2"]);
    let d = tmp.path();
    let runs = |out: &Path| sorted_names(&out.join("runs"));
    assert_eq!(runs(&out), ["0002"]);
    assert!(
        !out.join("sweep.csv").exists(),
        "a single task leaves the table to collect"
    );
    // the index from Slurm's variable; the flag wins over the Indexed Job's
    let o = engine()
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--no-figures",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    assert_success(&o, "SLURM_ARRAY_TASK_ID=1");
    let o = engine()
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--no-figures",
            "--index",
            "0",
        ])
        .arg("--out")
        .arg(&out)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env("JOB_COMPLETION_INDEX", "3")
        .output()
        .unwrap();
    assert_success(&o, "--index 0 over JOB_COMPLETION_INDEX=3");
    assert_eq!(runs(&out), ["0000", "0001", "0002"]);

    let o = engine()
        .args(["sweep", "collect"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("4 runs: 3 ok, 0 failed, 1 missing"), "{text}");
    assert!(text.contains("missing: 3\n"), "{text}");
    let (_, rows) = table(&out);
    let status: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(status, ["ok", "ok", "ok", "missing"]);
    assert!(rows[3][4..8].iter().all(String::is_empty));
    assert!(rows[0][4..8].iter().all(|c| c.parse::<f64>().is_ok()));

    // a task of a changed sweep may not replace the folder's sweep.json, nor touch its runs
    let frozen = std::fs::read_to_string(out.join("sweep.json")).unwrap();
    let t0 = mtime(&out.join("runs/0000/run.json"));
    let changed = sweep_file(d, json!([0.05, 0.06]), json!([-9.81, -5.0]));
    let o = sweep(&changed, &out, &["--index", "0"]);
    let line = test_support::one_line_failure(&o, "error: ");
    assert!(line.contains("holds another sweep"), "{line}");
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.json")).unwrap(),
        frozen
    );
    assert_eq!(mtime(&out.join("runs/0000/run.json")), t0);
}

#[test]
fn a_failing_run_is_recorded_and_the_others_finish() {
    let tmp = temp_dir("sweep-fail");
    let d = tmp.path();
    // 1e9 rad/s: Newton cannot converge in the first step
    let file = sweep_file(d, json!([0.01, 1e9, 0.02]), json!([-9.81]));
    let out = d.join("out");
    let o = sweep(&file, &out, &["--jobs", "2"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let last = stderr(&o).lines().last().unwrap().to_string();
    assert!(last.starts_with("error: 1 of 3 runs failed (1)"), "{last}");
    let (_, rows) = table(&out);
    let status: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(status, ["ok", "failed", "ok"]);
    let error = &rows[1][8];
    assert!(error.contains("Newton"), "{error}");
    assert!(
        !error.contains(".partial"),
        "the error names the run's own folder: {error}"
    );
    assert!(rows[1][4..8].iter().all(String::is_empty));
    let failed = out.join("runs/0001");
    assert_eq!(
        std::fs::read_to_string(failed.join("FAILED"))
            .unwrap()
            .trim_end(),
        error
    );
    let rec: Value =
        serde_json::from_str(&std::fs::read_to_string(failed.join("run.json")).unwrap()).unwrap();
    assert_eq!(rec["status"], "failed");
    // a failed run is tried again, a finished one is not
    let o = sweep(&file, &out, &[]);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("run 0001 (w0=1000000000, g=-9.81): failed"),
        "{err}"
    );
    assert_eq!(err.matches("skipped").count(), 2, "{err}");
}

#[test]
fn slurm_scripts_run_one_task_each_and_submit_collect_after_the_array() {
    let (tmp, file, out) = two_by_two("sweep-slurm");
    let d = tmp.path();
    let url = "http://127.0.0.1:9";
    let o = sweep(
        &file,
        &out,
        &[
            "--emit",
            "slurm",
            "--service",
            url,
            "--max-parallel",
            "3",
            "--service-attempts",
            "2",
        ],
    );
    assert_success(&o, "--emit slurm");
    assert!(!out.join("runs").exists(), "emitting runs nothing");
    let abs = std::path::absolute(&out).unwrap();
    let array = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    let directives: Vec<&str> = array
        .lines()
        .filter(|l| l.starts_with("#SBATCH "))
        .collect();
    assert!(directives.contains(&"#SBATCH --array=0-3%3"), "{array}");
    let task: Vec<&str> = array.lines().filter(|l| l.starts_with("exec ")).collect();
    assert_eq!(task.len(), 1, "{array}");
    let task = task[0];
    let engine = std::path::absolute(env!("CARGO_BIN_EXE_dynamics-engine")).unwrap();
    for want in [
        format!(
            "exec '{}' sweep '{}'",
            engine.display(),
            abs.join("sweep.json").display()
        ),
        "--index \"$SLURM_ARRAY_TASK_ID\"".to_string(),
        format!("--out '{}'", abs.display()),
        format!("--service {url} "),
        "--service-attempts 2 ".to_string(),
        "--no-figures".to_string(),
    ] {
        assert!(task.contains(&want), "{task} lacks {want}");
    }
    let collect = std::fs::read_to_string(out.join("collect.sbatch")).unwrap();
    assert!(
        collect.contains(&format!(
            "exec '{}' sweep collect '{}'",
            engine.display(),
            abs.display()
        )),
        "{collect}"
    );
    // the task line, as Slurm runs it: task 2, then task 1, then task 2 again (a retry)
    let task = |i: &str| {
        let o = Command::new("sh")
            .arg(out.join("sweep.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", i)
            .output()
            .unwrap();
        assert_success(&o, "sh sweep.sbatch");
        o
    };
    task("2");
    task("1");
    let t1 = mtime(&out.join("runs/0001/run.json"));
    let retry = task("2");
    assert!(stderr(&retry).contains("run 0002") && stderr(&retry).contains("skipped"));
    assert_eq!(
        mtime(&out.join("runs/0001/run.json")),
        t1,
        "a retry touches only its own run"
    );
    // submit.sh with an sbatch that records its arguments and answers as `--parsable` does
    let bin = d.join("bin");
    std::fs::create_dir(&bin).unwrap();
    let log = d.join("sbatch.log");
    let fake = bin.join("sbatch");
    std::fs::write(
        &fake,
        format!(
            "#!/bin/sh\necho \"$@\" >> '{}'\necho '4242;cluster'\n",
            log.display()
        ),
    )
    .unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let o = Command::new("sh")
        .arg(out.join("submit.sh"))
        .env("PATH", path)
        .output()
        .unwrap();
    assert_success(&o, "submit.sh");
    let calls = std::fs::read_to_string(&log).unwrap();
    let calls: Vec<&str> = calls.lines().collect();
    assert_eq!(
        calls,
        [
            format!("--parsable {}", abs.join("sweep.sbatch").display()),
            format!(
                "--dependency=afterany:4242 {}",
                abs.join("collect.sbatch").display()
            ),
        ]
    );
    // the collect step: runs 1 and 2 in the table, 0 and 3 listed as missing
    let o = Command::new("sh")
        .arg(out.join("collect.sbatch"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stdout).contains("missing: 0, 3"));
    let (_, rows) = table(&out);
    let status: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
    assert_eq!(status, ["missing", "ok", "ok", "missing"]);
}
