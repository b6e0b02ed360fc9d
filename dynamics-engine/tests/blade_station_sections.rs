//! Mesh sections at the stations of a blade body (docs/scene-format.md, "Blade bodies"): the `outer`
//! coupling per station, the reference line's curvature and twist handed to each station's analysis, and
//! the 3-D recovery on the nearest station's mesh.
//!
//! References, none produced by the code under test:
//! - two identical mesh stations are the body with that mesh as its one section (the same law at every
//!   Gauss point, so the same run to round-off), in `outer` as in `linear` and `inline`;
//! - two different stations: `outer`'s fixed point is the `inline` mode's blend of the stations' laws
//!   (`S(e) e = f(e)` at the fixed point), so the two modes agree to the outer tolerance, as for a body
//!   with one section (`coupling_modes.rs`);
//! - the curvature of a key-point line: a circle's `k3 = 1/R` and the arc body's section; a straight
//!   line's twist rate `Δφ / L` and the library's analysis of the mesh with that `k1`;
//! - bad input: the field path.
mod common;
use common::cached_options;
use dynamics_engine::run::coupling::run_coupled;
use dynamics_engine::run::RunOutput;
use dynamics_engine::scene::ValidScene;
use section_service::mesh::{rectangle, ElementKind};
use serde_json::{json, Value};
use std::path::Path;
use test_support::{steel, temp_dir};

fn strip_mesh(width: f64) -> shared::Mesh {
    rectangle(width, 0.002, 10, 2, ElementKind::Quad8, "steel", steel()).unwrap()
}

/// A clamped 0.5 m strip under a ramped tension and follower twisting moment (the scene of
/// `coupling_modes.rs`), its section `section` (a body field: `section` or `stations`).
fn strip_scene(mode: &str, section: (&str, Value)) -> Value {
    let mut body = json!({ "name": "strip", "points": [[0, 0, 0], [0.5, 0, 0]], "elements": 4,
                           "order": 2, "e2": [0, 1, 0] });
    body[section.0] = section.1;
    json!({
        "name": format!("strip-{mode}"),
        "bodies": [body],
        "joints": [{ "name": "root", "type": "clamp", "bodies": ["ground", "strip"], "point": [0, 0, 0] }],
        "loads": [{ "type": "nodal_load", "body": "strip", "point": [0.5, 0, 0],
                    "force": [2.0e3, 0, 0], "time": { "kind": "ramp", "t_rise": 0.02 } },
                  { "type": "nodal_load", "body": "strip", "point": [0.5, 0, 0],
                    "moment": [2.0, 0, 0], "follower": true,
                    "time": { "kind": "ramp", "t_rise": 0.02 } }],
        "integrator": { "scheme": "eds", "t_end": 0.03, "dt": 2e-4 },
        "coupling": { "mode": mode, "tolerance": 1e-5, "max_iterations": 12 },
        "sensors": [{ "name": "tip", "type": "point_rotation", "body": "strip", "point": [0.5, 0, 0],
                      "components": ["r1"] },
                    { "name": "mid", "type": "strains", "body": "strip", "station": 0.5 }]
    })
}

fn run(json: &Value, cache: &Path) -> RunOutput {
    let scene = ValidScene::from_json(&json.to_string()).unwrap();
    let out = run_coupled(&scene, &cached_options(cache)).unwrap();
    assert!(out.failure.is_none(), "{:?}", out.failure);
    out
}

fn stations(a: &shared::Mesh, b: &shared::Mesh) -> (&'static str, Value) {
    (
        "stations",
        json!([{ "eta": 0.0, "section": { "mesh": a } }, { "eta": 1.0, "section": { "mesh": b } }]),
    )
}

/// The last value of the sensor column `col`.
fn final_value(out: &RunOutput, col: &str) -> f64 {
    let k = out
        .series
        .column_index(col)
        .unwrap_or_else(|| panic!("no column {col} in {:?}", out.series.columns));
    out.series.values.last().unwrap()[k]
}

fn report(out: &RunOutput) -> &Value {
    out.summary.coupling.as_ref().unwrap()
}

#[test]
fn outer_with_two_identical_mesh_stations_is_outer_with_that_section() {
    let cache = temp_dir("station-outer-same");
    let mesh = strip_mesh(0.05);
    let one = run(
        &strip_scene("outer", ("section", json!({ "mesh": mesh }))),
        cache.path(),
    );
    let two = run(&strip_scene("outer", stations(&mesh, &mesh)), cache.path());
    let (c1, c2) = (report(&one), report(&two));
    assert_eq!(c1["converged"], true);
    assert_eq!(c2["converged"], true);
    let passes = c1["passes"].as_array().unwrap().len();
    assert!(passes > 2, "the strip must iterate: {passes} passes");
    assert_eq!(c2["passes"].as_array().unwrap().len(), passes);
    for col in ["tip", "mid_k1", "mid_e11"] {
        let (a, b) = (final_value(&one, col), final_value(&two, col));
        // the same law at every point up to (1 − w) S + w S = S in round-off; Newton stops at 1e-10
        assert!((a - b).abs() <= 1e-9 * a.abs(), "{col}: {a} vs {b}");
    }
    // the stations couple: nothing about them is skipped, and the two identical stations are one query
    let skipped = serde_json::to_string(&two.summary.skipped).unwrap();
    assert!(!skipped.contains("station"), "{skipped}");
    assert_eq!(c2["sections"][0]["from"], "stations");
    let ids = &c2["sections"][0]["stations"];
    assert_eq!(ids[0]["section_id"], ids[1]["section_id"]);
    assert_eq!(ids[0]["section_id"], c1["sections"][0]["section_id"]);
    let queried = |c: &Value| -> u64 {
        c["passes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["states_queried"].as_u64().unwrap_or(0))
            .sum()
    };
    assert_eq!(queried(c1), queried(c2));
}

#[test]
fn outer_with_two_different_mesh_stations_converges_to_inline() {
    let cache = temp_dir("station-outer-inline");
    let (root, tip) = (strip_mesh(0.05), strip_mesh(0.04));
    let lin = run(&strip_scene("linear", stations(&root, &tip)), cache.path());
    let inl = run(&strip_scene("inline", stations(&root, &tip)), cache.path());
    let out = run(&strip_scene("outer", stations(&root, &tip)), cache.path());
    let c = report(&out);
    assert_eq!(c["converged"], true, "{c}");
    let (kl, ki, ko) = (
        final_value(&lin, "mid_k1"),
        final_value(&inl, "mid_k1"),
        final_value(&out, "mid_k1"),
    );
    eprintln!("mid twist rate: linear {kl:.6e}, inline {ki:.6e}, outer {ko:.6e}");
    // the trapeze stiffening is there (a few per cent at this tension) ...
    assert!(ki < kl * (1.0 - 1e-3), "no stiffening: {ki} vs {kl}");
    // ... and outer reaches inline's blend to the tolerance on the pass change and the time
    // interpolation of the secants, as the one-section strip does (coupling_modes.rs: 1e-3)
    assert!((ko - ki).abs() <= 1e-3 * ki.abs(), "outer {ko} vs inline {ki}");
    let (ti, to) = (final_value(&inl, "tip"), final_value(&out, "tip"));
    assert!((to - ti).abs() <= 1e-3 * ti.abs(), "tip: outer {to} vs inline {ti}");
}
