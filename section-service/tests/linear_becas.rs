//! BECAS / ANBA4 mesh-exact references (`section-analysis.md` §4.1–4.2) on the same meshes.
mod common;
use common::*;
use section_service::analyze;
use shared::api::SectionOptions;

#[test]
fn becas_s1_square_q4() {
    // BECAS user guide S1 (GXBeam test/section.jl): 0.1 square, E = 100, ν = 0.2, 10x10 Q4, 4 digits.
    let mesh = rect(0.1, 0.1, 10, 10, Kind::Q4, iso(100.0, 0.2, 1.0));
    let s = analyze(&mesh, &SectionOptions::default()).unwrap();
    let k = k6(&s);
    println!("{k:.6e}");
    for (i, want) in [
        (1, 3.4899e-1),
        (2, 3.4899e-1),
        (3, 1.0),
        (4, 8.3384e-4),
        (5, 8.3384e-4),
        (6, 5.9084e-4),
    ] {
        assert_sig(becas(&k, i, i), want, 5, &format!("K{i}{i}"));
    }
}
