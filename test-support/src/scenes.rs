//! Scenes that tests of more than one crate run, as scene JSON (docs/scene-format.md).
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// Fields that every `summary.json` of a run holds (docs/cli.md, "summary.json"), whatever the scene.
pub const SUMMARY_FIELDS: [&str; 6] = [
    "wall_time_s",
    "steps",
    "newton_iterations",
    "passes",
    "skipped",
    "sensors",
];

/// A clamped thin steel strip (0.5 m, 4 cubic elements) under a ramped tip tension of 2 kN and a ramped
/// follower tip moment `moment`, `outer` coupling, with a `strains` sensor `mid` at mid-span: several
/// coupling passes, each querying the section source. `mesh` is the strip's section as mesh JSON (the
/// engine's and the end-to-end tests use `section_service::mesh::rectangle(0.05, 0.002, 10, 2, Quad8, ..)`).
pub fn outer_strip_scene(name: &str, mesh: Value, moment: [f64; 3]) -> Value {
    json!({
        "name": name,
        "bodies": [{ "name": "strip", "points": [[0, 0, 0], [0.5, 0, 0]], "elements": 4, "order": 2,
                     "e2": [0, 1, 0], "section": { "mesh": mesh } }],
        "joints": [{ "name": "root", "type": "clamp", "bodies": ["ground", "strip"], "point": [0, 0, 0] }],
        "loads": [{ "type": "nodal_load", "body": "strip", "point": [0.5, 0, 0],
                    "force": [2.0e3, 0, 0], "time": { "kind": "ramp", "t_rise": 0.02 } },
                  { "type": "nodal_load", "body": "strip", "point": [0.5, 0, 0],
                    "moment": moment, "follower": true, "time": { "kind": "ramp", "t_rise": 0.02 } }],
        "integrator": { "scheme": "eds", "t_end": 0.03, "dt": 2e-4 },
        "coupling": { "mode": "outer", "tolerance": 1e-5, "max_iterations": 12 },
        "sensors": [{ "name": "mid", "type": "strains", "body": "strip", "station": 0.5 }]
    })
}

/// Write [`outer_strip_scene`] named `name` with the section `mesh` (any mesh the wire format takes) and a
/// tip moment of (2, 0, 0) N·m to the file `path`; returns `path`.
pub fn write_outer_strip_scene(path: &Path, name: &str, mesh: &impl serde::Serialize) -> PathBuf {
    let mesh = serde_json::to_value(mesh).expect("a mesh serialises to JSON");
    let scene = outer_strip_scene(name, mesh, [2.0, 0.0, 0.0]);
    std::fs::write(path, scene.to_string())
        .unwrap_or_else(|e| panic!("writing {}: {e}", path.display()));
    path.to_path_buf()
}
