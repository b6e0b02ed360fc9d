//! EDS (energy-decaying scheme, TDG-P1 structure, docs/theory/time-integration.md §6): predictor and node update.
//! Unknowns per node `[Δx^ij, r^ij, Δx^jf, r^jf]`; velocities from the TDG relations
//! `nu_f = (c^jf − 2 c^ij)/Δt` with `c = [P⁻¹ Δx; Q_startᵀ r]`.
use crate::math::autodiff::{G3, G33};
use crate::math::rotation::cay;
use crate::math::{M3, V3, V6};
use crate::state::Node;

/// Predictor from the TDG relations with a linear-in-time velocity `ν_i + τ a`:
/// `c^ij = Δt(ν_j − ν_f)/6 ≈ −Δt² a/6`, `c^jf = Δt(ν_j + 2ν_f)/3 ≈ Δt ν_i + ⅔ Δt² a` (spatial form;
/// with a = 0 this is the docs/theory/time-integration.md §6.5 predictor). Only the Newton start depends on it.
pub(crate) fn predict(node: &Node, dt: f64, u: &mut [f64]) {
    let a = node.acc.fixed_rows::<3>(0) * (-dt * dt / 6.0);
    let al = node.acc.fixed_rows::<3>(3) * (-dt * dt / 6.0);
    u[0..3].copy_from_slice(a.as_slice());
    u[3..6].copy_from_slice(al.as_slice());
    super::eps::predict_with(node, dt, 2.0 / 3.0, &mut u[6..12]);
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

#[cfg(test)]
mod tests {
    //! EDS high-frequency dissipation on the linearized free beam: excite exactly one eigenmode
    //! (K φ = ω² M φ from the static tangent at the reference state) and compare with the TDG-P1
    //! spectral radius of docs/benchmark-problems.md §3 (ρ(EDS) = 0.2043978 at ωΔt = 10, 0.9999986 at ωΔt = 0.1).
    use crate::integrators::{simulate, Integrator};
    use crate::model::fixtures::unit_beam;
    use crate::model::*;
    use crate::state::Scheme;
    use crate::system::{make_ctx, System};
    use nalgebra::{DMatrix, Vector6};

    fn beam() -> Model {
        unit_beam(
            Vector6::new(60.0, 40.0, 40.0, 1.0, 1.5, 1.0),
            Vector6::new(1.0, 1.0, 1.0, 0.08, 0.05, 0.05),
        )
        .0
    }

    /// Returns (ω, φ) of the mode with index `which` (sorted by frequency), mass-normalized.
    fn mode(m: &Model, which: usize) -> (f64, Vec<f64>) {
        let mut sys = System::new(m, Scheme::Static).unwrap();
        let ctx = make_ctx(m, Scheme::Static, 0.0, 1.0, 0.0);
        let u = vec![0.0; sys.n];
        sys.evaluate(m, &ctx, &u, true);
        let j = sys.dense_jacobian();
        let n = sys.n;
        let k = DMatrix::from_fn(n, n, |r, c| 0.5 * (j[r][c] + j[c][r]));
        let md: Vec<f64> = (0..n)
            .map(|i| m.nodes[i / 6].mass[(i % 6, i % 6)])
            .collect();
        let a = DMatrix::from_fn(n, n, |r, c| k[(r, c)] / (md[r] * md[c]).sqrt());
        let eig = a.symmetric_eigen();
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&x, &y| eig.eigenvalues[x].partial_cmp(&eig.eigenvalues[y]).unwrap());
        let i = idx[which];
        let phi: Vec<f64> = (0..n)
            .map(|r| eig.eigenvectors[(r, i)] / md[r].sqrt())
            .collect();
        (eig.eigenvalues[i].max(0.0).sqrt(), phi)
    }

    fn energy_history(scheme: Scheme, which: usize, w_dt: f64, steps: usize) -> (f64, Vec<f64>) {
        let mut m = beam();
        let (w, phi) = mode(&m, which);
        let amp = 1e-7;
        for k in 0..m.n_nodes() {
            let v = V3::new(phi[6 * k], phi[6 * k + 1], phi[6 * k + 2]) * (amp * w);
            let om = V3::new(phi[6 * k + 3], phi[6 * k + 4], phi[6 * k + 5]) * (amp * w);
            m.set_velocity(NodeId(k), v, om).unwrap();
        }
        let dt = w_dt / w;
        let mut e = Vec::new();
        let mut integ = Integrator::new(scheme, dt * steps as f64, dt);
        integ.newton_tol = 1e-14;
        let st = simulate(&mut m, &integ, &mut |v| {
            e.push(v.energies.total());
            Ok(())
        })
        .unwrap();
        assert_eq!(st.newton_failures, 0);
        (w, e)
    }

    #[test]
    fn eds_removes_highest_mode_in_a_few_steps_eps_keeps_it() {
        let n = 30; // 5 nodes x 6 dofs: the highest mode is index 29
        let (w, e) = energy_history(Scheme::Eds, n - 1, 10.0, 4);
        let rho: f64 = 0.2043978;
        let ratios: Vec<f64> = e.iter().map(|x| x / e[0]).collect();
        println!("highest mode ω = {w:.1} rad/s, EDS energy ratios at ωΔt = 10: {ratios:?}, ρ^(2n) = {:.3e}", rho.powi(8));
        // after n steps the energy is ρ^(2n) of the initial (linear TDG-P1 theory; the mode is an
        // eigenvector of the discrete system, so the amplitude ratio per step is exactly ρ): within 1 %
        for (s, r) in ratios.iter().enumerate().skip(1) {
            assert!(
                (r / rho.powi(2 * s as i32) - 1.0).abs() < 0.01,
                "step {s}: {r:e}"
            );
        }
        assert!(ratios[4] < 1e-5);
        let (_, ep) = energy_history(Scheme::Eps, n - 1, 10.0, 4);
        let drift = (ep[4] / ep[0] - 1.0).abs();
        println!("EPS energy ratio after 4 steps: 1 {drift:+.1e}");
        assert!(drift < 1e-8);
        // the lowest elastic mode (index 6, after 6 rigid-body modes) at ωΔt = 0.1 keeps its energy:
        // ρ^(2·10) = 0.99997 (linear theory)
        let (wl, el) = energy_history(Scheme::Eds, 6, 0.1, 10);
        let r = el[10] / el[0];
        println!("lowest elastic mode ω = {wl:.2} rad/s, EDS energy ratio after 10 steps {r:.7}");
        assert!((r - 0.9999986f64.powi(20)).abs() < 2e-6);
    }
}
