//! The scales of one model that the solver's norms and the constraint rows use: the model length
//! (Newton and step-error norms) and the multiplier scale σ (docs/theory/time-integration.md §7), and the increment built
//! from them.
use crate::math::{V3, V6};
use crate::model::Model;
use crate::state::{Ctx, Scheme};

/// Model length scale (for the Newton and step-error norms): largest node distance from the
/// centroid, at least 1e-3 m.
pub(crate) fn length_scale(model: &Model) -> f64 {
    let n = model.nodes.len().max(1) as f64;
    let c: V3 = model.nodes.iter().map(|n| n.x).sum::<V3>() / n;
    model
        .nodes
        .iter()
        .map(|nd| (nd.x - c).norm())
        .fold(1e-3, f64::max)
}

/// Multiplier scale σ (docs/theory/time-integration.md §7): `2 m_ref/Δt + Δt k_ref` in dynamics, `k_ref` in statics, with
/// m_ref the largest nodal mass and k_ref the largest axial stiffness per element length.
pub(crate) fn multiplier_scale(model: &Model, mode: Scheme, dt: f64) -> f64 {
    let m_ref = model
        .nodes
        .iter()
        .map(|n| n.mass[(0, 0)])
        .fold(0.0f64, f64::max);
    let mut k_ref = 0.0f64;
    for e in &model.elements {
        let k = model.beams[e.beam].law.tangent(&V6::zeros());
        let le: f64 = e.gauss.iter().map(|g| g.w).sum();
        k_ref = k_ref.max(k[(0, 0)] / le.max(1e-12));
    }
    if k_ref == 0.0 {
        k_ref = 1.0;
    }
    match mode {
        Scheme::Static => k_ref,
        _ => (2.0 * m_ref / dt + dt * k_ref).max(1e-12),
    }
}

/// Builds the increment context.
pub(crate) fn make_ctx(model: &Model, mode: Scheme, t_i: f64, dt: f64, load_factor: f64) -> Ctx {
    let sigma = multiplier_scale(model, mode, dt);
    let (t_f, dtt, lam_scale) = match mode {
        Scheme::Static => (t_i, 1.0, sigma),
        _ => (t_i + dt, dt, sigma / dt),
    };
    Ctx {
        scheme: mode,
        t_i,
        t_f,
        dt: dtt,
        sigma,
        lam_scale,
        load_factor,
    }
}
