//! Rotations: the Cayley map used for incremental rotations (docs/theory/beams-and-joints.md §1–§2).
//!
//! A node's triad is stored as a rotation matrix `Q` (columns = body axes). Over a step the triad is
//! updated by a *spatial* Cayley increment, `Q_f = cay(r) Q_i`, `r = 2 tan(φ/2) n`. The total rotation
//! is never parameterized, so there is no singularity at 2π (the roll-up benchmark turns the tip by
//! exactly 2π); an increment is singular only at φ = π, far beyond any Newton or time step.
//!
//! Identities used by the schemes (docs/theory/beams-and-joints.md §2, tested in `tests/rotation_identities.rs`):
//! - `cay(r) = (I − r~/2)⁻¹(I + r~/2) = I + (r~ + r~r~/2)/(1 + r·r/4)`, orthogonal, `cay(r) r = r`.
//! - `Q_f − Q_i = r~ (Q_i + Q_f)/2`.
//! - `d cay(r) = (H(r) dr)~ cay(r)`, `H(r) = (I + r~/2)/(1 + r·r/4)`.
//! - Curvature update `k*_f − k*_i = Q_mᵀ T(r) r'`, `T(r) = I − r rᵀ/(4 + r·r)`.
use nalgebra::{Matrix3, Vector3};

use super::autodiff::{Real, G3, G33};

/// Skew matrix `a~` (`a~ b = a × b`).
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Axial vector of the skew part of `m`.
pub fn axial(m: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    ) * 0.5
}

/// Cayley map `cay(r) = I + (r~ + r~ r~/2)/(1 + r·r/4)` (generic for automatic differentiation).
pub fn cay_g<T: Real>(r: &G3<T>) -> G33<T> {
    let rs = r.skew();
    let rr = rs.mm(&rs).scale(T::c(0.5));
    let den = T::c(1.0) / (T::c(1.0) + r.dot(r) * 0.25);
    G33::identity() + (rs + rr).scale(den)
}

/// Cayley map on f64.
pub fn cay(r: &Vector3<f64>) -> Matrix3<f64> {
    cay_g(&G3::<f64>::from_f(r)).re()
}

/// Inverse Cayley map `r = 4 axial(A)/(1 + tr A)` (valid for rotations below π).
pub fn cay_inv(a: &Matrix3<f64>) -> Vector3<f64> {
    axial(a) * (4.0 / (1.0 + a.trace()))
}

/// Spatial tangent operator of the Cayley map: `d cay(r) = (H(r) dr)~ cay(r)`.
pub fn cay_tangent(r: &Vector3<f64>) -> Matrix3<f64> {
    (Matrix3::identity() + skew(r) * 0.5) / (1.0 + r.dot(r) * 0.25)
}

/// `T(r) = I − r rᵀ/(4 + r·r)`, the operator of the curvature update (docs/theory/beams-and-joints.md §2, §3.1).
pub fn curvature_operator_g<T: Real>(r: &G3<T>) -> G33<T> {
    let den = T::c(1.0) / (T::c(4.0) + r.dot(r));
    G33::identity() - r.outer(r).scale(den)
}

/// Exponential map (Rodrigues) of a rotation vector `θ n`.
pub fn exp_map(th: &Vector3<f64>) -> Matrix3<f64> {
    nalgebra::Rotation3::new(*th).into_inner()
}

/// Logarithm of a rotation matrix (rotation vector, angle in [0, π]).
pub fn log_map(q: &Matrix3<f64>) -> Vector3<f64> {
    nalgebra::Rotation3::from_matrix_unchecked(*q).scaled_axis()
}

/// Re-orthonormalizes a triad (polar factor by two Newton steps), to stop round-off drift over very long
/// runs; a no-op to round-off for an orthogonal matrix.
pub fn orthonormalize(q: &Matrix3<f64>) -> Matrix3<f64> {
    let mut m = *q;
    for _ in 0..2 {
        if let Some(inv) = m.transpose().try_inverse() {
            m = (m + inv) * 0.5;
        }
    }
    m
}
