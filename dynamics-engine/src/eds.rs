//! EDS (energy-decaying scheme, TDG-P1 structure, dynamics-schemes.md §6): predictor and node update.
//! Unknowns per node `[Δx^ij, r^ij, Δx^jf, r^jf]`; velocities from the TDG relations
//! `nu_f = (c^jf − 2 c^ij)/Δt` with `c = [P⁻¹ Δx; Q_startᵀ r]`.
use crate::autodiff::{G3, G33};
use crate::model::{Node, M3, V3, V6};
use crate::rotation::cay;

/// Predictor (schemes §6.5): `c^ij = 0`, `[Δx^jf, r^jf] = Δt [Q_i v*_i, Q_i w*_i]`.
pub(crate) fn predict(node: &Node, dt: f64, u: &mut [f64]) {
    u[0..6].iter_mut().for_each(|x| *x = 0.0);
    crate::eps::predict(node, dt, &mut u[6..12]);
}

fn c_of(q0: &M3, q1: &M3, dx: &V3, r: &V3) -> V6 {
    let p = (q0 + q1) * 0.5;
    let a = G33::<f64>::from_f(&p).inverse().mv(&G3::from_f(dx)).re();
    let b = q0.transpose() * r;
    V6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// End state `(x_f, Q_f, nu_f)` of a node from its converged increments.
pub(crate) fn end_state(node: &Node, u: &[f64], dt: f64) -> (V3, M3, V6) {
    let dx1 = V3::new(u[0], u[1], u[2]);
    let r1 = V3::new(u[3], u[4], u[5]);
    let dx2 = V3::new(u[6], u[7], u[8]);
    let r2 = V3::new(u[9], u[10], u[11]);
    let qj = cay(&r1) * node.q;
    let qf = cay(&r2) * qj;
    let cij = c_of(&node.q, &qj, &dx1, &r1);
    let cjf = c_of(&qj, &qf, &dx2, &r2);
    (node.x + dx1 + dx2, qf, (cjf - cij * 2.0) / dt)
}
