//! The surfaces over time and span and the seed figures of a coupled run (seed Figs. 3–16,
//! 26–28), on the thin steel strip of `coupling_modes.rs` (outer coupling, mild tension and twist).
//!
//! Independent references: the `S_NL(1,4..6)` surfaces (the engine's 3-point Gauss integral of the
//! closed-form tangent, `output::surfaces::secant`) are compared with the section library's own secant
//! answer (`section_service::nonlinear::evaluate`, the `/stiffness` route's code, a separate analysis of the same
//! mesh) at the CSV's strain states; the surfaces' strains are compared with the engine's `strains` sensor
//! at mid-span, which samples them through another path (`Model::section_at`).
use dynamics_engine::run::{run_to_dir, RunOptions};
use dynamics_engine::scene::ValidScene;
use section_service::mesh::{rectangle, ElementKind};
use shared::{LawModel, LawOutput};
use test_support::{outer_strip_scene, steel, temp_dir};

#[test]
fn outer_run_writes_surfaces_that_match_the_section_library() {
    let mesh = rectangle(0.05, 0.002, 10, 2, ElementKind::Quad8, "steel", steel()).unwrap();
    let json = outer_strip_scene(
        "strip-surfaces",
        serde_json::to_value(&mesh).unwrap(),
        [2.0, 0.5, 0.0],
    );
    let scene = ValidScene::from_json(&json.to_string()).unwrap();
    let tmp = temp_dir("surfaces");
    let dir = tmp.path();
    let opts = RunOptions {
        figures: true,
        cache_dir: Some(dir.join("cache")),
        ..Default::default()
    };
    let out = dir.join("out");
    let summary = run_to_dir(&scene, &out, &opts).unwrap();
    assert!(summary.passes >= 2, "outer ran {} passes", summary.passes);

    // CSV: t, s, six strains, S_NL/K entries, linear-pass strains and differences
    let text = std::fs::read_to_string(out.join("surfaces/strip.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| {
        head.iter()
            .position(|h| *h == n)
            .unwrap_or_else(|| panic!("no column {n} in {head:?}"))
    };
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    // 151 accepted times (150 fixed steps + t = 0) x the Gauss points
    let nst = rows.iter().filter(|r| r[0] == 0.0).count();
    assert_eq!(rows.len(), 151 * nst);
    let strain_cols = [
        "gamma11",
        "two_gamma12",
        "two_gamma13",
        "kappa1",
        "kappa2",
        "kappa3",
    ]
    .map(col);
    let states: Vec<[f64; 6]> = rows
        .iter()
        .step_by(37)
        .map(|r| strain_cols.map(|c| r[c]))
        .collect();
    let section =
        section_service::analyze(&mesh, &Default::default()).expect("analysis of the strip");
    let res = section_service::nonlinear::evaluate(
        &section,
        LawModel::Trapeze,
        &states,
        &[LawOutput::Secant],
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    let mut peak: f64 = 0.0;
    for (r, q) in rows.iter().step_by(37).zip(&res) {
        let s = q.secant.unwrap();
        for j in 0..3 {
            let ours = r[col(&format!("S_NL_1{}", 4 + j))];
            peak = peak.max(s[0][3 + j].abs());
            worst = worst.max((ours - s[0][3 + j]).abs());
        }
    }
    eprintln!("S_NL(1,4..6): largest |surface − library secant| {worst:.3e} of peak {peak:.3e}");
    // the trapeze energy is quartic: 3-point Gauss in τ is exact, so round-off only
    assert!(peak > 0.0, "no coupling in the strip run");
    assert!(
        worst <= 1e-9 * peak,
        "surface S_NL differs from the library secant by {worst:e}"
    );

    // strains: the Gauss-point surface against the engine's mid-span sensor at the last time. With 4
    // elements of order 2 the mid-span station lies on an element boundary; the sensor extrapolates
    // the two Gauss values of the element after it. Reproduce that from the CSV (Lagrange, 2 points).
    let ts = dynamics_engine::output::TimeSeries::read_csv(&out.join("timeseries.csv")).unwrap();
    let t_last = *ts.t.last().unwrap();
    let last: Vec<&Vec<f64>> = rows.iter().filter(|r| r[0] == t_last).collect();
    let s_mid = 0.25;
    let el: Vec<&&Vec<f64>> = last
        .iter()
        .filter(|r| r[1] > s_mid && r[1] < s_mid + 0.125)
        .collect();
    assert!(el.len() >= 2, "Gauss points of element 3");
    let k1 = ts.column("mid_k1").unwrap();
    let sensor = *k1.last().unwrap();
    let c = col("kappa1");
    let lag: f64 = (0..el.len())
        .map(|i| {
            let l: f64 = (0..el.len())
                .filter(|&j| j != i)
                .map(|j| (s_mid - el[j][1]) / (el[i][1] - el[j][1]))
                .product();
            el[i][c] * l
        })
        .sum();
    assert!(
        (lag - sensor).abs() <= 1e-12 * sensor.abs(),
        "κ1 at mid-span: surface {lag:e} vs sensor {sensor:e}"
    );

    // figures and the summary's key numbers
    for f in [
        "surfaces/strip_S_NL_14.png",
        "surfaces/strip_kappa1.png",
        "surfaces/strip_kappa1_nl_minus_linear.png",
    ] {
        let b = std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{f}");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let p = s["surfaces"]["strip"]["peak_abs"]["S_NL_14"]
        .as_f64()
        .unwrap();
    // over all rows, at least the peak of the sampled rows
    assert!(p >= peak * (1.0 - 1e-9), "{p} < {peak}");
    // the trapeze effect softens the twist under tension: the linear and nonlinear κ1 differ
    let d = s["coupling"]["linear_vs_nonlinear"]["sensors"]["mid_k1"]["history_max_rel_diff"]
        .as_f64()
        .unwrap();
    eprintln!("mid-span κ1: nonlinear vs linear pass differ by {d:.3e} (relative)");
    assert!(d > 1e-4, "no linear/nonlinear difference recorded: {d}");
}
