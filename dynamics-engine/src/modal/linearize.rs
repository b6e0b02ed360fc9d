//! The matrices of the linearized equations of motion about the model's current state
//! (docs/theory/linearization.md §1–§2), over the node unknowns `[Δx, r]` of the static problem:
//! `M q̈ + G q̇ + K q = 0` with the constraints `B q = 0`.
//!
//! - `K`: the exact Jacobian of the static residual at the state (`crate::system`: material and
//!   geometric stiffness, the multipliers' `λ·∂²C`, follower-load and offset-gravity terms) plus the
//!   centrifugal stiffness of the turning frame;
//! - `M`, `G`: the derivatives of the nodes' inertial force with respect to the relative accelerations
//!   and velocities (`crate::elements::rotating`); `G` holds the Coriolis and gyroscopic terms and is
//!   zero in the inertial frame;
//! - `B`: the constraint rows of the static Jacobian (their scale does not matter: only their null
//!   space is used).
use crate::elements::rotating::{inertial_blocks_moving, Rotation};
use crate::integrators::initial_guess;
use crate::model::{DynError, Model};
use crate::state::Scheme;
use crate::system::{make_ctx, System};
use faer::Mat;

/// The linearized problem; `k`, `m`, `g` are `n × n` with `n = 6 × nodes`, `b` is `rows × n`.
pub(crate) struct Linearized {
    pub k: Mat<f64>,
    pub m: Mat<f64>,
    pub g: Mat<f64>,
    pub b: Mat<f64>,
}

/// Linearizes `model` at its current configuration and multipliers in the frame turning with `rot`:
/// at rest in it, or (`moving`) about the model's velocities relative to it
/// (docs/theory/linearization.md §3, `t=T`). Loads and gravity at their full value (load factor 1).
pub(crate) fn linearize(
    model: &Model,
    rot: &Rotation,
    moving: bool,
) -> Result<Linearized, DynError> {
    let mut sys = System::new(model, Scheme::Static)?;
    let ctx = make_ctx(model, Scheme::Static, model.t, 1.0, 1.0);
    // the static unknowns at the model's state: no node increment, the converged multipliers
    let mut u = Vec::new();
    initial_guess(model, &sys, &ctx, &mut u);
    sys.evaluate(model, &ctx, &u, true);
    let jd = sys.dense_jacobian();
    let nn = sys.n_node;
    let nc = sys.n - nn;
    let mut k = Mat::<f64>::from_fn(nn, nn, |r, c| jd[r][c]);
    let b = Mat::<f64>::from_fn(nc, nn, |r, c| jd[nn + r][c]);
    let mut m = Mat::<f64>::zeros(nn, nn);
    let mut g = Mat::<f64>::zeros(nn, nn);
    for (kn, node) in model.nodes.iter().enumerate() {
        let qd = if moving {
            relative_velocity(node, rot)
        } else {
            [0.0; 6]
        };
        let (_, kc, gb, mb) = inertial_blocks_moving(node, rot, &[0.0; 6], &qd);
        let o = kn * 6;
        for r in 0..6 {
            for c in 0..6 {
                k[(o + r, o + c)] += kc[r][c];
                g[(o + r, o + c)] = gb[r][c];
                m[(o + r, o + c)] = mb[r][c];
            }
        }
    }
    Ok(Linearized { k, m, g, b })
}

/// A node's velocity relative to the frame turning with `rot`, `[ẋ − Ω × (x − c), ω − Ω]` (global).
pub(crate) fn relative_velocity(node: &crate::state::Node, rot: &Rotation) -> [f64; 6] {
    let xd = node.q * node.nu.fixed_rows::<3>(0);
    let om = node.q * node.nu.fixed_rows::<3>(3);
    let vr = xd - rot.omega.cross(&(node.x - rot.point));
    let wr = om - rot.omega;
    [vr.x, vr.y, vr.z, wr.x, wr.y, wr.z]
}

/// The rigid motion with the model's linear and angular momentum: `[v₀; Ω]` minimizing
/// `Σ (ν − ν_rigid)ᵀ M (ν − ν_rigid)` over the nodes (spatial 6x6 masses, `ν_rigid = [v₀ + Ω × x; Ω]`),
/// as the frame turning with `Ω` about the axis through `c = Ω × v₀ / |Ω|²`. `None` when the
/// model has no rotational momentum to speak of (`|Ω| L` below `10⁻¹²` of the nodes' largest speed, or
/// all at rest) or the fit is singular (every mass on one line without rotary inertia).
pub(crate) fn momentum_frame(model: &Model) -> Option<Rotation> {
    use crate::math::V3;
    use nalgebra::{Matrix6, Vector6};
    let mut a = Matrix6::<f64>::zeros();
    let mut b = Vector6::<f64>::zeros();
    let mut vmax = 0.0f64;
    for node in &model.nodes {
        let mut t = Matrix6::<f64>::zeros();
        t.fixed_view_mut::<3, 3>(0, 0).copy_from(&node.q);
        t.fixed_view_mut::<3, 3>(3, 3).copy_from(&node.q);
        let mg = t * node.mass * t.transpose();
        let nu = t * node.nu;
        vmax = vmax.max(nu.fixed_rows::<3>(0).norm());
        // ν_rigid = A [v₀; Ω], A = [I, −x~; 0, I]
        let mut am = Matrix6::<f64>::identity();
        am.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-crate::math::rotation::skew(&node.x)));
        a += am.transpose() * mg * am;
        b += am.transpose() * mg * nu;
    }
    let sol = a.lu().solve(&b)?;
    let v0 = V3::new(sol[0], sol[1], sol[2]);
    let om = V3::new(sol[3], sol[4], sol[5]);
    let len = crate::system::length_scale(model);
    // (a NaN fit counts as no rotation)
    if om.norm() * len <= 1e-12 * vmax || om.norm() == 0.0 || !om.norm().is_finite() {
        return None;
    }
    Some(Rotation {
        omega: om,
        point: om.cross(&v0) / om.norm_squared(),
    })
}
