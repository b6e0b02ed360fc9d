//! Flexible joint (seed eqs. (13)–(14)): strain energy `V = ½ sᵀ C s` of the relative displacement and
//! rotation of node b with respect to side a, with the energy-preserving "mid" force `C (s_f + s_i)/2`.
//!
//! It is built as a zero-length two-node "beam" point (elements/beam.rs) with `h = (½, ½)`,
//! `h' = (−1, +1)` and weight 1, so that the discrete-gradient identities of the beam (docs/theory/beams-and-joints.md §3.2)
//! hold for it unchanged:
//! `s = [Q_gᵀ (x_b − x_a) − Q_g0ᵀ (x_b0 − x_a0); κ]`, `κ_1 = κ_0 + Q_gmᵀ T(r_g) (r_b − r_a)`,
//! `Q_g1 = cay(r_g) Q_g0`, `r_g = (r_a + r_b)/2`, and `Q_g0` = a's triad at the reference (the joint
//! frame). κ is the incrementally accumulated relative rotation (equal to the relative rotation angle to
//! second order; exact energy statements do not depend on that). A ground side is a hidden massless
//! node clamped to the ground. Like any beam segment, the joint carries the moment of its own force
//! about the midpoint: with relative displacement u, half of `u × F` goes to each side (second order
//! in the load).
use nalgebra::Vector3;

use crate::elements::beam::{Element, GaussPoint};
use crate::math::{M3, V3, V6};

/// The energy element of a flexible joint between nodes `a` and `b` (the joint's law is the beam
/// `beam`): one point with `h = (½, ½)`, `h' = (−1, +1)`, weight 1, the reference triad `q0` (a's
/// triad) and the reference offset `xp0 = x_b − x_a`.
pub(crate) fn energy_element(beam: usize, a: usize, b: usize, q0: M3, xp0: V3) -> Element {
    Element {
        beam,
        nodes: vec![a, b],
        gauss: vec![GaussPoint {
            s: 0.0,
            w: 1.0,
            h: vec![0.5, 0.5],
            dh: vec![-1.0, 1.0],
            q: q0,
            kappa: V3::zeros(),
            gamma_ref: q0.transpose() * xp0 - Vector3::x(),
            strain: V6::zeros(),
            force: V6::zeros(),
            law: None,
        }],
    }
}
