//! The windIO blade mesher and analysis on the IEA 15-MW blade (data: `tests/data/iea15/`).
use section_service::blade::{self, MeshOptions};
use std::path::PathBuf;

fn iea15() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/iea15/IEA-15-240-RWT.yaml")
}

#[test]
fn smoke_mesh_every_station() {
    let b = blade::read(&iea15()).unwrap();
    let only: Option<f64> = std::env::var("ETA").ok().map(|v| v.parse().unwrap());
    for eta in b.default_stations() {
        if only.is_some_and(|o| (o - eta).abs() > 1e-3) { continue; }
        match b.analyse_station(eta, &MeshOptions::default()) {
            Ok(r) => {
                eprintln!("{eta:.4}: {} nodes {} elements clip {:.3} minq {:.2e} m {:.1}", r.mesh.nodes.len(), r.mesh.elements.len(), r.mesh_report.max_clip_fraction, r.mesh_report.min_corner_ratio, r.properties.mass_per_length);
                if only.is_some() {
                    blade::output::station_plot(std::path::Path::new("/tmp/hb/st.png"), &r).unwrap();
                }
            }
            Err(e) => eprintln!("{eta:.4}: {e}"),
        }
    }
}

#[test]
fn debug_plot() {
    let Ok(eta) = std::env::var("PLOT") else { return };
    let eta: f64 = eta.parse().unwrap();
    let w: Vec<f64> = std::env::var("WIN").unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    let b = blade::read(&iea15()).unwrap();
    let (m, _) = b.mesh_station(eta, &MeshOptions::default()).unwrap();
    blade::output::layup_plot(std::path::Path::new("/tmp/hb/zoom.png"), &m, "zoom", &[], Some([w[0], w[1], w[2], w[3]])).unwrap();
}
