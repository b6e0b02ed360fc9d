//! EPS (energy-preserving scheme, docs/theory/time-integration.md §5): predictor and the update of the node
//! states from a converged increment. The residual rows live in elements/inertia.rs (EPS-S for nodes
//! with `diag(m I, J)` mass, EPS-M otherwise), elements/beam.rs (AVF discrete-gradient forces) and
//! elements/joints/.
use crate::elements::inertia::is_simple_mass;
use crate::math::autodiff::{G3, G33};
use crate::math::rotation::cay;
use crate::math::{M3, V3, V6};
use crate::state::Node;

/// Predictor `[Δx, r] = Δt [v, w] + c Δt² [a, α]` with the spatial velocities and the mean
/// accelerations of the previous step (c = ½ for the EPS); only the Newton start depends on it.
pub(crate) fn predict_with(node: &Node, dt: f64, c: f64, u: &mut [f64]) {
    let v = node.q * node.nu.fixed_rows::<3>(0);
    let w = node.q * node.nu.fixed_rows::<3>(3);
    let a = node.acc.fixed_rows::<3>(0);
    let al = node.acc.fixed_rows::<3>(3);
    u[0..3].copy_from_slice((v * dt + a * (c * dt * dt)).as_slice());
    u[3..6].copy_from_slice((w * dt + al * (c * dt * dt)).as_slice());
}

/// EPS predictor (see [`predict_with`]).
pub(crate) fn predict(node: &Node, dt: f64, u: &mut [f64]) {
    predict_with(node, dt, 0.5, u);
}

/// End state `(x_f, Q_f, nu_f)` of a node from its converged increment (docs/theory/time-integration.md §5.1/§5.2).
pub(crate) fn end_state(node: &Node, u: &[f64], dt: f64) -> (V3, M3, V6) {
    let dx = V3::new(u[0], u[1], u[2]);
    let r = V3::new(u[3], u[4], u[5]);
    let qf = cay(&r) * node.q;
    let wi = node.nu.fixed_rows::<3>(3).into_owned();
    let wf = node.q.transpose() * r * (2.0 / dt) - wi;
    let vf_mat = if is_simple_mass(&node.mass) {
        let vi = node.q * node.nu.fixed_rows::<3>(0);
        qf.transpose() * (dx * (2.0 / dt) - vi)
    } else {
        let p = (node.q + qf) * 0.5;
        let pinv = G33::<f64>::from_f(&p).inverse();
        let c = pinv.mv(&G3::from_f(&dx)).re();
        c * (2.0 / dt) - node.nu.fixed_rows::<3>(0)
    };
    let nu = V6::new(vf_mat.x, vf_mat.y, vf_mat.z, wf.x, wf.y, wf.z);
    (node.x + dx, qf, nu)
}
