//! Criterion bench of the full linear section analysis: the seed's bar-1 square
//! (a = 0.26833 m, E = 555.55556e6 Pa, ν = −0.28, ρ = 44.44444 kg/m³) on n x n eight-node elements, from
//! the seed's 10 x 10 mesh upward, and on n x n bicubic Q16 elements graded toward the sides (β = 0.8,
//! `mesh::rectangle_graded`), the fast element at matched error. Besides criterion's timing, each mesh's GJ error against the
//! Saint-Venant series (seed eq. (18)) is printed once, so the time sits beside the error it buys.
//! The full time-against-error table up to 10^5 elements (with the shear factor and the cost exponent) is
//! `section-service bench`; this bench stays at 10 x 10 to 40 x 40 to keep `cargo bench` short.
//!
//! Run: `cargo bench -p section-service --bench section_linear`.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use section_service::linear::rectangle_torsion_constant;
use section_service::mesh::{self, ElementKind};
use shared::api::SectionOptions;
use shared::Material;
use std::hint::black_box;

const A: f64 = 0.26833;
const E: f64 = 555.55556e6;
const NU: f64 = -0.28;
const RHO: f64 = 44.44444;

fn linear_analysis(c: &mut Criterion) {
    let g = E / (2.0 * (1.0 + NU));
    let gj_ref = g * rectangle_torsion_constant(A, A);
    let options = SectionOptions::default();
    let cases: [(&str, ElementKind, f64, &[usize]); 2] = [
        ("q8", ElementKind::Quad8, 0.0, &[10, 20, 40]),
        ("q16_graded", ElementKind::Quad16, 0.8, &[3, 5, 7, 10]),
    ];
    for (name, kind, grading, sizes) in cases {
        let mut group = c.benchmark_group(format!("linear_analysis_seed_square_{name}"));
        group.sample_size(20);
        for &n in sizes {
            let material = Material::Isotropic {
                E,
                nu: NU,
                rho: RHO,
            };
            let mesh = mesh::rectangle_graded(A, A, n, n, kind, grading, "bar", material)
                .expect("valid rectangle");
            match section_service::analyze(&mesh, &options) {
                Ok(s) => {
                    let gj = s.properties.timoshenko_stiffness[3][3];
                    eprintln!(
                        "{n}x{n} {name} ({} elements): GJ = {gj:.6e}, rel. error vs Saint-Venant {:+.2e}",
                        mesh.elements.len(),
                        (gj - gj_ref) / gj_ref
                    );
                }
                Err(e) => {
                    eprintln!("{n}x{n} {name}: analysis failed: {e}; nothing to time");
                    continue;
                }
            }
            group.bench_with_input(
                BenchmarkId::from_parameter(mesh.elements.len()),
                &mesh,
                |b, m| {
                    b.iter(|| section_service::analyze(black_box(m), &options).expect("analysis"))
                },
            );
        }
        group.finish();
    }
}

criterion_group!(benches, linear_analysis);
criterion_main!(benches);
