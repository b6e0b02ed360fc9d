//! The windIO mesher on the IEA 15-MW blade's rounded trailing edges at fine column spacings
//! (data: `tests/data/iea15/`, its README names the source and licence; `docs/blade.md` §3).

use section_service::blade::{self, output, MeshOptions};
use shared::Mesh;
use std::path::PathBuf;

fn iea15() -> blade::Blade {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/iea15/IEA-15-240-RWT.yaml");
    blade::read(&path).unwrap()
}

fn at(h: f64) -> MeshOptions {
    MeshOptions {
        max_element_size: Some(h),
        plies_per_element: None,
        ..MeshOptions::default()
    }
}

/// The smallest corner Jacobian of each element over its squared size, from the node positions alone
/// (quadratic elements: corners first, 4 of an 8-node quadrilateral, 3 of a 6-node triangle).
fn smallest_corner_jacobian(mesh: &Mesh) -> f64 {
    let mut worst = f64::INFINITY;
    for e in &mesh.elements {
        let n = if e.nodes.len() == 8 { 4 } else { 3 };
        let p: Vec<[f64; 2]> = e.nodes[..n].iter().map(|&k| mesh.nodes[k]).collect();
        let mut size: f64 = 0.0;
        for a in &p {
            for b in &p {
                size = size.max((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2));
            }
        }
        for k in 0..n {
            let (a, q, b) = (p[(k + n - 1) % n], p[k], p[(k + 1) % n]);
            let cross = (b[0] - q[0]) * (a[1] - q[1]) - (b[1] - q[1]) * (a[0] - q[0]);
            worst = worst.min(cross / size);
        }
    }
    worst
}

/// The stations where the mesher had left inverted elements (the rounded flat back of 14 % span, a
/// sharp contour end; the blunt 22 % span) mesh at column spacings down to 6.25 mm, with every
/// element's corner Jacobians positive, by the first clipping rule, and with the same clipping at
/// every spacing: the clipping is set by the geometry.
#[test]
fn rounded_trailing_edges_mesh_at_fine_spacings_with_the_same_clipping() {
    let b = iea15();
    for eta in [0.14286, 0.22449] {
        let mut clip = Vec::new();
        for h in [0.025, 0.0125, 0.00625] {
            let (mesh, report) = b
                .mesh_station(eta, &at(h))
                .unwrap_or_else(|e| panic!("station {eta} at h = {h}: {e}"));
            let j = smallest_corner_jacobian(&mesh);
            assert!(j > 1e-6, "station {eta} at h = {h}: corner Jacobian {j}");
            assert_eq!(report.clip_rule, 0, "station {eta} at h = {h}");
            clip.push(report.max_clip_fraction);
        }
        let (lo, hi) = clip
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(a, b), &c| (a.min(c), b.max(c)));
        assert!(hi - lo < 0.01, "station {eta}: clip fractions {clip:?}");
    }
}

/// At 20 % span the edgewise bending stiffness converges with the column spacing: within 0.5 %
/// between 12.5 mm and 6.25 mm (the other diagonal entries closer still).
#[test]
fn edgewise_stiffness_at_20_percent_span_converges_with_the_spacing() {
    let b = iea15();
    let rows: Vec<output::Row> = [0.0125, 0.00625]
        .iter()
        .map(|&h| output::row(&b.analyse_station(0.2, &at(h)).unwrap()))
        .collect();
    let rel = |f: fn(&output::Row) -> f64| (f(&rows[0]) / f(&rows[1]) - 1.0).abs();
    let edge = rel(|r| r.ei_edge);
    assert!(edge < 0.005, "EI_edge moves {:.3} %", 100.0 * edge);
    for (name, f) in [
        ("EA", (|r: &output::Row| r.ea) as fn(&output::Row) -> f64),
        ("EI_flap", |r| r.ei_flap),
        ("GJ", |r| r.gj),
    ] {
        assert!(rel(f) < 0.005, "{name} moves {:.3} %", 100.0 * rel(f));
    }
}
