//! Helpers shared by the `nonlinear_*` tests: meshes, sections and small numerics.
#![allow(dead_code, clippy::needless_range_loop)]
use nalgebra::{Matrix6, Vector6};
use section_service::mesh::{rectangle, tube, ElementKind, Ply, TubeSpec};
use section_service::{analyze, Section};
use shared::api::SectionOptions;
use shared::{Material, Mesh};
use std::collections::BTreeMap;

pub fn iso(e: f64, nu: f64) -> Material {
    Material::Isotropic { E: e, nu, rho: 1.0 }
}

/// Centred `b` (x2) × `t` (x3) rectangle of Q8 elements.
pub fn rect_mesh(b: f64, t: f64, nx: usize, ny: usize, m: Material) -> Mesh {
    rectangle(b, t, nx, ny, ElementKind::Quad8, "m", m).expect("valid rectangle")
}

pub fn rect_section(b: f64, t: f64, nx: usize, ny: usize, m: Material) -> Section {
    analyze(&rect_mesh(b, t, nx, ny, m), &SectionOptions::default()).expect("analysis")
}

/// Annulus `ri..ro` of Q8 elements (isoparametric arcs).
pub fn tube_section(ro: f64, ri: f64, n_theta: usize, layers: usize, m: Material) -> Section {
    let mut materials = BTreeMap::new();
    materials.insert("m".to_string(), m);
    let spec = TubeSpec {
        outer_radius: ro,
        plies: vec![Ply {
            thickness: ro - ri,
            material: "m".into(),
            angle_deg: 0.0,
        }],
        n_theta,
        elements_per_ply: layers,
        kind: ElementKind::Quad8,
        diagonal: Default::default(),
        materials,
    };
    analyze(
        &tube(&spec).expect("valid tube"),
        &SectionOptions::default(),
    )
    .expect("analysis")
}

/// A fully anisotropic (all 21 constants non-zero, positive definite) material.
pub fn anisotropic() -> Material {
    // C = L Lᵀ + 2 I scaled to 1e9 Pa, L lower-triangular with fixed entries.
    let mut l = [[0.0f64; 6]; 6];
    let mut v = 0.37;
    for (i, row) in l.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate().take(i + 1) {
            v = (v * 7.3 + 0.11) % 1.0;
            *x = if i == j { 1.5 + v } else { v - 0.5 };
        }
    }
    let mut c = Vec::with_capacity(21);
    for i in 0..6 {
        for j in i..6 {
            let mut s = if i == j { 2.0 } else { 0.0 };
            for k in 0..6 {
                s += l[i][k] * l[j][k];
            }
            c.push(s * 1e9);
        }
    }
    Material::Anisotropic { C: c, rho: 1.0 }
}

/// Rectangle off the origin made of an anisotropic material (all couplings present).
pub fn anisotropic_section() -> Section {
    let mut mesh = rect_mesh(0.2, 0.1, 4, 2, anisotropic());
    for p in mesh.nodes.iter_mut() {
        p[0] += 0.03;
        p[1] -= 0.02;
    }
    analyze(&mesh, &SectionOptions::default()).expect("analysis")
}

/// The same mesh with every node moved by `(s2, s3)`.
pub fn shifted(mesh: &Mesh, s2: f64, s3: f64) -> Mesh {
    let mut m = mesh.clone();
    for p in m.nodes.iter_mut() {
        p[0] += s2;
        p[1] += s3;
    }
    m
}

/// Strains of the same physical state described about an origin moved by `-s` (mesh nodes moved by `+s`):
/// `(1 + γ11, g2, g3)` changes by `−K × (0, s2, s3)`, the curvatures are unchanged (helical kinematics).
pub fn strains_after_shift(e: &Vector6<f64>, s2: f64, s3: f64) -> Vector6<f64> {
    let k = nalgebra::Vector3::new(e[3], e[4], e[5]);
    let d = k.cross(&nalgebra::Vector3::new(0.0, s2, s3));
    Vector6::new(e[0] - d[0], e[1] - d[1], e[2] - d[2], e[3], e[4], e[5])
}

#[allow(unused_imports)] // each test file uses some of them
pub use test_support::rel;

#[allow(unused_imports)] // each test file uses some of them
pub use section_service::nonlinear::section_radius;

pub fn sym_defect(m: &Matrix6<f64>) -> f64 {
    (m - m.transpose()).amax() / m.amax()
}

/// A direction with all six strains, scaled so that its dimensionless size (curvatures times `radius`) is 1.
pub fn mixed_direction(radius: f64, seed: u64) -> Vector6<f64> {
    let mut s = seed
        .wrapping_mul(2862933555777941757)
        .wrapping_add(3037000493);
    let mut v = Vector6::zeros();
    for i in 0..6 {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let r = ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
        v[i] = if i >= 3 { r / radius } else { r };
    }
    v
}
