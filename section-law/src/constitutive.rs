//! The sectional constitutive law seen by the dynamics engine (docs/theory/nonlinear-laws.md).
//!
//! For a section, `u(e)` is the strain energy per unit length; `forces = ∂u/∂e`, `tangent = ∂²u/∂e²`,
//! `secant = ∫₀¹ K(t·e) dt` with `secant(e)·e = forces(e)` and `secant(0) = K6`.
//! Strains `e = [γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, forces `[F1, F2, F3, M1, M2, M3]`.
use nalgebra::{Matrix6, Vector6};

/// A sectional law evaluated at a strain state. Implemented by the embedded solver, by the HTTP client,
/// and by the closed-form laws the dynamics engine evaluates itself.
pub trait ConstitutiveLaw: Send + Sync {
    /// Strain energy per unit length, J/m.
    fn energy(&self, e: &Vector6<f64>) -> f64;
    /// `f(e) = ∂u/∂e`.
    fn forces(&self, e: &Vector6<f64>) -> Vector6<f64>;
    /// `K(e) = ∂²u/∂e²`, symmetric.
    fn tangent(&self, e: &Vector6<f64>) -> Matrix6<f64>;
}

/// The linear law `u = ½ eᵀ K6 e`.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearLaw {
    pub k6: Matrix6<f64>,
}

impl ConstitutiveLaw for LinearLaw {
    fn energy(&self, e: &Vector6<f64>) -> f64 {
        0.5 * e.dot(&(self.k6 * e))
    }
    fn forces(&self, e: &Vector6<f64>) -> Vector6<f64> {
        self.k6 * e
    }
    fn tangent(&self, _e: &Vector6<f64>) -> Matrix6<f64> {
        self.k6
    }
}
