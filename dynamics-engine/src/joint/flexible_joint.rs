//! Flexible joint (seed eqs. (13)–(14)): strain energy `V = ½ sᵀ C s` of the relative displacement and
//! rotation of node b with respect to side a, with the energy-preserving "mid" force `C (s_f + s_i)/2`.
//!
//! It is built as a zero-length two-node "beam" point (beam_element.rs) with `h = (½, ½)`,
//! `h' = (−1, +1)` and weight 1, so that the discrete-gradient identities of the beam (schemes §3.2)
//! hold for it unchanged:
//! `s = [Q_gᵀ (x_b − x_a) − Q_g0ᵀ (x_b0 − x_a0); κ]`, `κ_1 = κ_0 + Q_gmᵀ T(r_g) (r_b − r_a)`,
//! `Q_g1 = cay(r_g) Q_g0`, `r_g = (r_a + r_b)/2`, and `Q_g0` = a's triad at the reference (the joint
//! frame). κ is the incrementally accumulated relative rotation (equal to the relative rotation angle to
//! second order; exact energy statements do not depend on that). A ground side is a hidden massless
//! node clamped to the ground. Like any beam segment, the joint carries the moment of its own force
//! about the midpoint: with relative displacement u, half of `u × F` goes to each side (second order
//! in the load).
use std::sync::Arc;

use nalgebra::Vector3;

use crate::beam_element::{Element, GaussPoint};
use crate::model::{Beam, DynError, Model, Node, M3, M6, V3, V6};

/// Adds the energy element of a flexible joint between nodes `a` and `b`; returns the element index.
pub(crate) fn add(
    model: &mut Model,
    name: &str,
    a: usize,
    b: usize,
    k6: &M6,
) -> Result<usize, DynError> {
    let item = format!("joint '{name}'.k6");
    if k6.iter().any(|x| !x.is_finite()) {
        return Err(DynError::input(item, "not finite"));
    }
    if (k6 - k6.transpose()).norm() > 1e-9 * k6.norm().max(1e-300) {
        return Err(DynError::input(item, "not symmetric"));
    }
    if k6
        .symmetric_eigenvalues()
        .iter()
        .any(|&e| e < -1e-12 * k6.norm())
    {
        return Err(DynError::input(item, "not positive semi-definite"));
    }
    let q0 = model.nodes[a].q;
    let xp0 = model.nodes[b].x - model.nodes[a].x;
    let law = Arc::new(vamflex_law::LinearLaw { k6: *k6 });
    let beam = model.beams.len();
    model.beams.push(Beam {
        name: format!("joint '{name}'"),
        law: law.clone(),
        elements: vec![model.elements.len()],
        length: 0.0,
    });
    model.elements.push(Element {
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
    });
    Ok(model.elements.len() - 1)
}

/// A massless node at `x` with triad `q` (the ground side of a flexible joint).
pub(crate) fn hidden_ground_node(model: &mut Model, name: &str, x: V3, q: M3) -> usize {
    model.nodes.push(Node {
        name: format!("{name}#ground"),
        x,
        q,
        nu: V6::zeros(),
        acc: V6::zeros(),
        mass: M6::zeros(),
    });
    model.nodes.len() - 1
}
