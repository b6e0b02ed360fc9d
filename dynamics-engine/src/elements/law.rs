//! The sectional law as the elements read it: strains to forces at a given time.
//!
//! A beam's own law is a [`ConstitutiveLaw`] (no time). A Gauss point may carry a law of its own that
//! also depends on time, a [`TimedLaw`] (coupling mode `outer`: the secant frozen from an earlier pass
//! and interpolated in time); every `ConstitutiveLaw` is a `TimedLaw` that ignores the time. The time
//! comes from the integrator, through the increment (`Ctx::law_times`), as an argument: [`AtTime`]
//! binds it for the dual-number kernels, which only see a `ConstitutiveLaw`.
//!
//! Strains `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`, forces `[F1, F2, F3, M1, M2, M3]`, in section axes.
use vamflex_law::ConstitutiveLaw;

use crate::math::{M6, V6};

/// A sectional law that may depend on time `t` (s): energy `u(e, t)`, forces `f = ∂u/∂e`, tangent
/// `K = ∂f/∂e`.
pub trait TimedLaw: Send + Sync {
    /// Strain energy per unit length, J/m.
    fn energy_at(&self, e: &V6, t: f64) -> f64;
    /// Sectional forces.
    fn forces_at(&self, e: &V6, t: f64) -> V6;
    /// Tangent `∂f/∂e`.
    fn tangent_at(&self, e: &V6, t: f64) -> M6;
}

impl<L: ConstitutiveLaw> TimedLaw for L {
    fn energy_at(&self, e: &V6, _t: f64) -> f64 {
        self.energy(e)
    }
    fn forces_at(&self, e: &V6, _t: f64) -> V6 {
        self.forces(e)
    }
    fn tangent_at(&self, e: &V6, _t: f64) -> M6 {
        self.tangent(e)
    }
}

/// A [`TimedLaw`] read at one time.
pub(crate) struct AtTime<'a> {
    pub law: &'a dyn TimedLaw,
    pub t: f64,
}

impl ConstitutiveLaw for AtTime<'_> {
    fn energy(&self, e: &V6) -> f64 {
        self.law.energy_at(e, self.t)
    }
    fn forces(&self, e: &V6) -> V6 {
        self.law.forces_at(e, self.t)
    }
    fn tangent(&self, e: &V6) -> M6 {
        self.law.tangent_at(e, self.t)
    }
}

/// The law a Gauss point reads: the beam's (no time) or its own (at a time).
#[derive(Clone, Copy)]
pub(crate) enum LawRef<'a> {
    Beam(&'a dyn ConstitutiveLaw),
    Point(&'a dyn TimedLaw),
}

impl LawRef<'_> {
    /// Forces (and, for dual numbers, their derivative through the tangent) at strain `e`, time `t`.
    #[inline]
    pub(crate) fn forces<T: crate::math::autodiff::Real>(self, e: &[T; 6], t: f64) -> [T; 6] {
        match self {
            LawRef::Beam(law) => T::law_forces(law, e),
            LawRef::Point(law) => T::law_forces(&AtTime { law, t }, e),
        }
    }
    pub(crate) fn forces_f64(self, e: &V6, t: f64) -> V6 {
        match self {
            LawRef::Beam(law) => law.forces(e),
            LawRef::Point(law) => law.forces_at(e, t),
        }
    }
    pub(crate) fn energy(self, e: &V6, t: f64) -> f64 {
        match self {
            LawRef::Beam(law) => law.energy(e),
            LawRef::Point(law) => law.energy_at(e, t),
        }
    }
}
