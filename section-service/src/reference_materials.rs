//! Reference plies written once: the benchmark materials of the docs and the carbon ply of the mesh
//! examples, used by the unit tests, the integration tests and the examples alike, so that a changed
//! constant cannot leave one copy behind.
use shared::Material;

/// The BECAS S3 orthotropic ply (docs/theory/section-analysis.md §4.2) with density `rho`.
pub fn becas_s3_ply(rho: f64) -> Material {
    Material::Orthotropic {
        E1: 480.0,
        E2: 120.0,
        E3: 120.0,
        G12: 60.0,
        G13: 50.0,
        G23: 60.0,
        nu12: 0.19,
        nu13: 0.26,
        nu23: 0.19,
        rho,
    }
}

/// A carbon-fibre/epoxy ply (orthotropic, fibres along x1, SI units).
pub fn cfrp_ply() -> Material {
    Material::Orthotropic {
        E1: 140e9,
        E2: 10e9,
        E3: 10e9,
        G12: 5e9,
        G13: 5e9,
        G23: 3.5e9,
        nu12: 0.3,
        nu13: 0.3,
        nu23: 0.4,
        rho: 1600.0,
    }
}
