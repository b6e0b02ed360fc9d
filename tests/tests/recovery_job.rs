//! 3-D recovery requests in a job (docs/scene-format.md `recovery`): the engine samples the
//! 1-D strains at the requested bar, station and times and recovers the 3-D stresses through the section
//! source (embedded library, or `POST /v1/sections/{id}/recover` of a real service process).
//!
//! Independent check: the recovered beam-frame stresses at the Gauss points, integrated over the section
//! by this test (`Σ w·[σ11, σ12, σ13, x2σ13 − x3σ12, x3σ11, −x2σ11]`), equal the sectional forces the
//! engine reports for the same station and time in `timeseries.csv` (its own constitutive output `K6·e`,
//! interpolated from the Gauss points), to 1e-6 relative. Bad requests exit 2 with one
//! line naming the field.
use section_service::mesh::{rectangle, ElementKind};
use std::path::Path;
use std::process::Command;
use test_support::{binary, one_line_error, steel, temp_dir, Service};

/// A clamped steel cantilever with a rectangular Q8 section under a ramped tip force (axial, both lateral
/// directions) and a follower twisting moment: all six sectional forces are nonzero at the station.
fn scene(recovery: serde_json::Value) -> serde_json::Value {
    let mesh = rectangle(0.03, 0.02, 6, 4, ElementKind::Quad8, "steel", steel()).unwrap();
    serde_json::json!({
        "name": "recovery-cantilever",
        "bodies": [{ "name": "beam", "points": [[0, 0, 0], [1.0, 0, 0]], "elements": 4, "order": 2,
                     "e2": [0, 1, 0], "section": { "mesh": mesh } }],
        "joints": [{ "name": "root", "type": "clamp", "bodies": ["ground", "beam"], "point": [0, 0, 0] }],
        "loads": [{ "type": "nodal_load", "body": "beam", "point": [1.0, 0, 0],
                    "force": [5.0e3, 300.0, -200.0], "time": { "kind": "ramp", "t_rise": 0.01 } },
                  { "type": "nodal_load", "body": "beam", "point": [1.0, 0, 0],
                    "moment": [40.0, 0, 0], "follower": true, "time": { "kind": "ramp", "t_rise": 0.01 } }],
        "integrator": { "scheme": "eds", "t_end": 0.01, "dt": 5e-4 },
        "coupling": { "mode": "linear" },
        "sensors": [{ "name": "sec", "type": "sectional_forces", "body": "beam", "station": 0.3 }],
        "recovery": recovery
    })
}

fn run(
    scene: &serde_json::Value,
    dir: &Path,
    tag: &str,
    service: Option<&str>,
) -> std::process::Output {
    let p = dir.join(format!("{tag}.json"));
    std::fs::write(&p, scene.to_string()).unwrap();
    let mut c = Command::new(binary("dynamics-engine"));
    c.arg("run")
        .arg(&p)
        .arg("--out")
        .arg(dir.join(tag))
        .arg("--cache-dir")
        .arg(dir.join(format!("cache-{tag}")));
    if let Some(u) = service {
        c.args(["--service", u]);
    }
    c.output().unwrap()
}

/// `(header, rows)` of a CSV file.
fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = text.lines();
    let head = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (head, rows)
}

/// Stress resultants `[F1, F2, F3, M1, M2, M3]` of the Gauss rows at time `t` of a recovery CSV.
fn resultants(head: &[String], rows: &[Vec<String>], t: f64) -> [f64; 6] {
    let col = |n: &str| head.iter().position(|h| h == n).unwrap();
    let (ct, ck, cx2, cx3, cw) = (col("t"), col("kind"), col("x2"), col("x3"), col("weight"));
    let (c11, c13, c12) = (col("sigma11"), col("sigma13"), col("sigma12"));
    let mut r = [0.0; 6];
    let mut n = 0;
    for row in rows {
        let f = |c: usize| row[c].parse::<f64>().unwrap();
        if row[ck] != "gauss" || (f(ct) - t).abs() > 1e-12 {
            continue;
        }
        n += 1;
        let (w, x2, x3) = (f(cw), f(cx2), f(cx3));
        let (s11, s12, s13) = (f(c11), f(c12), f(c13));
        r[0] += w * s11;
        r[1] += w * s12;
        r[2] += w * s13;
        r[3] += w * (x2 * s13 - x3 * s12);
        r[4] += w * x3 * s11;
        r[5] -= w * x2 * s11;
    }
    // 6 x 4 Q8 elements with the analysis' 3x3 Gauss rule
    assert_eq!(n, 24 * 9, "Gauss rows at t = {t}");
    r
}

#[test]
fn recovered_stresses_integrate_back_to_the_engines_sectional_forces() {
    let tmp = temp_dir("recovery");
    let dir = tmp.path();
    // 0.005 and 0.01 are step times (fixed dt 5e-4); 0.00737 lies inside a step, where the engine
    // interpolates the 1-D state linearly in time between the two accepted steps around it
    let times = [0.005, 0.00737, 0.01];
    let sc = scene(
        serde_json::json!([{ "body": "beam", "station": 0.3, "times": times, "plot": "sigma11" }]),
    );
    let o = run(&sc, dir, "embedded", None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let service = Service::start(&binary("section-service"), &dir.join("svc"), "127.0.0.1:0");
    let o = run(&sc, dir, "service", Some(&service.url));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    drop(service);

    let (th, trows) = read_csv(&dir.join("embedded/timeseries.csv"));
    let (head, rows) = read_csv(&dir.join("embedded/recovery/request0_beam.csv"));
    for &t in &times {
        // the engine's forces at the station: the timeseries rows around this time, interpolated
        // linearly by this test (a step time gives one row with weight 1)
        let tt: Vec<f64> = trows.iter().map(|r| r[0].parse().unwrap()).collect();
        let k = tt.partition_point(|&x| x < t - 1e-9).max(1);
        let w = ((t - tt[k - 1]) / (tt[k] - tt[k - 1])).clamp(0.0, 1.0);
        let engine: Vec<f64> = ["sec_F1", "sec_F2", "sec_F3", "sec_M1", "sec_M2", "sec_M3"]
            .iter()
            .map(|c| {
                let j = th.iter().position(|h| h == c).unwrap();
                let (a, b): (f64, f64) = (
                    trows[k - 1][j].parse().unwrap(),
                    trows[k][j].parse().unwrap(),
                );
                a * (1.0 - w) + b * w
            })
            .collect();
        let r = resultants(&head, &rows, t);
        // forces and moments each relative to their own group's magnitude (N vs N·m)
        for (g, range) in [(0, 0..3), (1, 3..6)] {
            let scale = range.clone().map(|c| engine[c].abs()).fold(0.0, f64::max);
            assert!(scale > 0.0);
            for c in range {
                let rel = (r[c] - engine[c]).abs() / scale;
                eprintln!(
                    "t = {t}: component {c}: recovered {:.9e}, engine {:.9e}, rel {rel:.2e}",
                    r[c], engine[c]
                );
                // recovered stresses integrate back to the 1-D forces to 1e-6 relative
                assert!(
                    rel <= 1e-6,
                    "group {g} component {c} at t = {t}: rel {rel:e}"
                );
                assert!(
                    engine[c].abs() > 1e-3 * scale,
                    "component {c} too small to test"
                );
            }
        }
    }
    // the service route answers the same numbers as the embedded library
    let (h2, rows2) = read_csv(&dir.join("service/recovery/request0_beam.csv"));
    assert_eq!(head, h2);
    assert_eq!(rows.len(), rows2.len());
    let mut worst: f64 = 0.0;
    let ci = head.iter().position(|h| h == "sigma11").unwrap();
    let smax = rows
        .iter()
        .map(|r| r[ci].parse::<f64>().unwrap().abs())
        .fold(0.0, f64::max);
    for (a, b) in rows.iter().zip(&rows2) {
        for c in ci..ci + 6 {
            let (x, y): (f64, f64) = (a[c].parse().unwrap(), b[c].parse().unwrap());
            worst = worst.max((x - y).abs() / smax);
        }
    }
    assert!(
        worst <= 1e-12,
        "service vs embedded recovery differ by {worst:e}"
    );
    // contour plots, one per time, and the summary's own check
    for k in 0..times.len() {
        let png = dir.join(format!("embedded/recovery/request0_beam_t{k}_sigma11.png"));
        let b = std::fs::read(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("embedded/summary.json")).unwrap())
            .unwrap();
    let list = s["recovery"].as_array().unwrap();
    assert_eq!(list.len(), times.len());
    for r in list {
        assert!(r["max_rel_diff"].as_f64().unwrap() <= 1e-6, "{r}");
    }
}

#[test]
fn trapeze_field_at_the_peak_state_integrates_to_the_engines_forces() {
    // `inline` coupling: the engine's sectional law is `trapeze`, and the requests ask for the trapeze field
    // (docs/theory/recovery.md §5) at two step times and at the peak state (`peak`: the accepted step with
    // the largest eᵀf at the station). The summary names the model and marks the peak; the peak's eᵀf is at
    // least that of every requested step; the field's resultants equal the engine's forces there.
    let tmp = temp_dir("recovery-peak");
    let dir = tmp.path();
    let times = [0.005, 0.01];
    let mut sc = scene(
        serde_json::json!([{ "body": "beam", "station": 0.3, "times": times,
                                            "peak": true, "model": "trapeze" }]),
    );
    sc["coupling"] = serde_json::json!({ "mode": "inline" });
    let o = run(&sc, dir, "peak", None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("peak/summary.json")).unwrap())
            .unwrap();
    let list = s["recovery"].as_array().unwrap();
    assert_eq!(list.len(), times.len() + 1, "{list:?}");
    let work = |r: &serde_json::Value| -> f64 {
        (0..6)
            .map(|c| r["strains"][c].as_f64().unwrap() * r["engine_forces"][c].as_f64().unwrap())
            .sum()
    };
    let peaks: Vec<&serde_json::Value> = list.iter().filter(|r| r["peak"] == true).collect();
    assert_eq!(peaks.len(), 1, "{list:?}");
    let peak = peaks[0];
    let tp = peak["t"].as_f64().unwrap();
    // a step of the fixed 5e-4 s grid (the initial state included)
    assert!(
        (tp / 5e-4 - (tp / 5e-4).round()).abs() < 1e-6 && (0.0..=0.01).contains(&tp),
        "{tp}"
    );
    for r in list {
        assert_eq!(r["model"], "trapeze", "{r}");
        assert!(work(r) <= work(peak), "{r} above the peak {peak}");
        let d = r["max_rel_diff"].as_f64().unwrap();
        eprintln!("t = {}: trapeze field vs engine forces {d:.2e}", r["t"]);
        assert!(d <= 1e-6, "{r}");
    }
}

#[test]
fn bad_recovery_requests_exit_2_with_one_line() {
    let tmp = temp_dir("recovery-bad");
    let dir = tmp.path();
    let cases = [
        (
            serde_json::json!([{ "body": "bar9", "station": 0.5, "times": [0.005] }]),
            "recovery[0].body",
            "bar9",
        ),
        (
            serde_json::json!([{ "body": "beam", "station": 1.5, "times": [0.005] }]),
            "recovery[0].station",
            "[0, 1]",
        ),
        (
            serde_json::json!([{ "body": "beam", "station": -0.1, "times": [0.005] }]),
            "recovery[0].station",
            "[0, 1]",
        ),
        (
            serde_json::json!([{ "body": "beam", "station": 0.5, "times": [0.5] }]),
            "recovery[0].times[0]",
            "outside",
        ),
        (
            serde_json::json!([{ "body": "beam", "station": 0.5, "times": [] }]),
            "recovery[0].times",
            "empty",
        ),
        (
            serde_json::json!([{ "body": "beam", "station": 0.5, "times": [0.005], "plot": "tau" }]),
            "recovery[0].plot",
            "tau",
        ),
        (
            serde_json::json!([{ "body": "beam", "station": 0.5, "time": [0.005] }]),
            "recovery[0]",
            "time",
        ),
    ];
    for (i, (rec, field, word)) in cases.into_iter().enumerate() {
        let o = run(&scene(rec), dir, &format!("bad{i}"), None);
        one_line_error(&o, &[field, word], &format!("case {i}"));
        assert!(
            !dir.join(format!("bad{i}/summary.json")).exists(),
            "case {i} wrote a summary"
        );
    }
    // an inline 6x6 section has no mesh to recover over
    let mut sc = scene(serde_json::json!([{ "body": "beam", "station": 0.5, "times": [0.005] }]));
    let diag = |v: [f64; 6]| {
        (0..6)
            .map(|i| {
                (0..6)
                    .map(|j| if i == j { v[i] } else { 0.0 })
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    sc["bodies"][0]["section"] = serde_json::json!({
        "stiffness": diag([1.2e8, 4e7, 4e7, 2e4, 4e3, 9e3]), "mass": diag([4.7, 4.7, 4.7, 1e-3, 2e-4, 5e-4]) });
    let o = run(&sc, dir, "inline", None);
    one_line_error(&o, &["recovery[0].body", "inline"], "an inline section");
}
