//! Nodal inertia, gravity and point loads: the per-node residual rows of the schemes
//! (docs/theory/time-integration.md §5.1 EPS-S, §5.2 EPS-M, §6.2–6.3 EDS) and of the static problem.
//!
//! `g` is the sum of the spatial generalized forces of elements and constraints at the node (same layout
//! as the node's unknowns); external loads and gravity are added here because, with a mass-centre
//! offset η or a follower moment, they depend on the node's own rotation. Mass matrices are the lumped
//! 6x6 material matrices pairing `[v*; w*]`; with an offset η the velocity block is `M_vw = −m η~`.
use crate::math::autodiff::{Real, G3, G33};
use crate::math::rotation::cay_g;
use crate::math::{M6, V3};
use crate::state::{Node, Scheme};

/// Point loads acting on a node over an increment (already multiplied by their time scale).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct NodeLoad {
    pub force: V3,
    pub moment: V3,
    pub follower: V3,
    /// Follower force (body axes).
    pub follower_force: V3,
}

/// True when the node mass is `diag(m I, J)` (no offset): the EPS then uses the spatial-momentum form
/// EPS-S, which conserves linear and angular momentum exactly (docs/theory/time-integration.md §5.1).
pub(crate) fn is_simple_mass(m: &M6) -> bool {
    let mut off = 0.0f64;
    for r in 0..3 {
        for c in 3..6 {
            off = off.max(m[(r, c)].abs()).max(m[(c, r)].abs());
        }
        for c in 0..3 {
            if r != c {
                off = off.max(m[(r, c)].abs());
            }
        }
    }
    let mt = m[(0, 0)];
    off <= 1e-14 * m.norm()
        && (m[(1, 1)] - mt).abs() <= 1e-14 * mt
        && (m[(2, 2)] - mt).abs() <= 1e-14 * mt
}

/// Mass-centre offset η (body frame) and total mass m.
pub(crate) fn offset_of(m: &M6) -> (f64, V3) {
    let mt = m[(0, 0)];
    if mt <= 0.0 {
        return (0.0, V3::zeros());
    }
    // M_vw = −m η~  ⇒  η~ = −M_vw/m.
    let a = m.fixed_view::<3, 3>(0, 3) * (-1.0 / mt);
    (mt, crate::math::rotation::axial(&a.into_owned()))
}

/// The non-zero entries of a 6×6 mass matrix, row by row in column order. `M v` summed over them is
/// the sum over all 36 entries with the products by a zero entry skipped, term for term in the same
/// order; the pattern is found once per node evaluation instead of once per product (a node row uses
/// up to four products, `node_residual`).
#[derive(Clone, Copy)]
pub(crate) struct MassRows {
    len: [usize; 6],
    col: [[usize; 6]; 6],
    val: [[f64; 6]; 6],
}

impl MassRows {
    pub(crate) fn new(m: &M6) -> Self {
        let mut rows = MassRows {
            len: [0; 6],
            col: [[0; 6]; 6],
            val: [[0.0; 6]; 6],
        };
        for r in 0..6 {
            for c in 0..6 {
                let mc = m[(r, c)];
                if mc != 0.0 {
                    let k = rows.len[r];
                    rows.col[r][k] = c;
                    rows.val[r][k] = mc;
                    rows.len[r] = k + 1;
                }
            }
        }
        rows
    }

    /// `M v`.
    #[inline]
    pub(crate) fn mul<T: Real>(&self, v: &[T; 6]) -> [T; 6] {
        std::array::from_fn(|r| {
            let mut s = T::c(0.0);
            for k in 0..self.len[r] {
                s += v[self.col[r][k]] * self.val[r][k];
            }
            s
        })
    }
}

/// `M v` (see [`MassRows`]).
#[inline]
pub(crate) fn mass_mul<T: Real>(m: &M6, v: &[T; 6]) -> [T; 6] {
    MassRows::new(m).mul(v)
}

/// Gyroscopic vector `g(nu) = −[w* × p; w* × h + v* × p]`, `[p; h] = M nu` (docs/theory/beams-and-joints.md §1).
#[inline]
pub(crate) fn gyro<T: Real>(m: &M6, nu: &[T; 6]) -> [T; 6] {
    gyro_rows(&MassRows::new(m), nu)
}

/// [`gyro`] with the mass's pattern found.
#[inline]
fn gyro_rows<T: Real>(m: &MassRows, nu: &[T; 6]) -> [T; 6] {
    let ph = m.mul(nu);
    let v = G3([nu[0], nu[1], nu[2]]);
    let w = G3([nu[3], nu[4], nu[5]]);
    let p = G3([ph[0], ph[1], ph[2]]);
    let h = G3([ph[3], ph[4], ph[5]]);
    let a = w.cross(&p);
    let b = w.cross(&h) + v.cross(&p);
    [-a.0[0], -a.0[1], -a.0[2], -b.0[0], -b.0[1], -b.0[2]]
}

/// Adds gravity and loads (spatial, as "−F_ext" in the internal-force convention) to `gx`, `gr`.
/// `qp` is the triad used for the offset and follower terms (Q_m for increments, Q_1 in statics).
#[inline]
fn add_external<T: Real>(
    node: &Node,
    qp: &G33<T>,
    grav: &V3,
    load: &NodeLoad,
    gx: &mut G3<T>,
    gr: &mut G3<T>,
) {
    let (m, eta) = offset_of(&node.mass);
    let mg = G3::<T>::from_f(&(grav * m));
    *gx = *gx - mg - G3::from_f(&load.force) - qp.mv(&G3::from_f(&load.follower_force));
    let arm = qp.mv(&G3::from_f(&eta));
    *gr = *gr - arm.cross(&mg) - G3::from_f(&load.moment) - qp.mv(&G3::from_f(&load.follower));
}

/// The node rows' derivative with respect to the nodal force sum, `A_k = ∂R_k/∂G_k` (row-major
/// `nd × nd`, rows and columns in the node's unknown order), written out from [`node_residual`]: the
/// rows are linear in `G_k`, with coefficients that depend on the node's own unknowns only.
///
/// - Statics: `R = G + …`, so `A = I`.
/// - EPS-S: `A = Δt I`; EPS-M: `A = Δt diag(Pᵀ, Pᵀ)`, `P = (Q_i + Q_f)/2`.
/// - EDS: `A = [[0, Δt D_jf], [−Δt/3 D_ij, 4Δt/3 D_jf]]`, `D = diag(Pᵀ, Pᵀ)` with `P_ij = (Q_i + Q_j)/2`,
///   `P_jf = (Q_j + Q_f)/2` (docs/theory/time-integration.md §6.2–6.3).
///
/// Each entry is formed with the operations, in the order, that the forward derivative of
/// [`node_residual`] along `G_k` performs (`(4 p)(Δt/3)`, `(−p)(Δt/3)`, `p Δt`), so it is the same
/// number, not merely equal to round-off (test `transfer_matrix_is_the_dual_derivative`); the entries
/// that derivative gives as (signed) zeros are `+0` here.
pub(crate) fn transfer_matrix(node: &Node, u: &[f64], mode: Scheme, dt: f64, a: &mut [f64]) {
    let nd = mode.node_dofs();
    let a = &mut a[..nd * nd];
    a.fill(0.0);
    let qi = G33::<f64>::from_f(&node.q);
    let r = G3::from_slice(&u[3..6]);
    let q1 = cay_g(&r).mm(&qi);
    // `D = diag(Pᵀ, Pᵀ)` times `scale(p)` into rows `r0..r0+6`, columns `c0..c0+6`.
    let mut put = |p: &G33<f64>, r0: usize, c0: usize, scale: &dyn Fn(f64) -> f64| {
        for k in 0..3 {
            for i in 0..3 {
                let v = scale(p.0[i][k]);
                a[(r0 + k) * nd + c0 + i] = v;
                a[(r0 + 3 + k) * nd + c0 + 3 + i] = v;
            }
        }
    };
    match mode {
        Scheme::Static => {
            for k in 0..nd {
                a[k * nd + k] = 1.0;
            }
        }
        Scheme::Eps => {
            if is_simple_mass(&node.mass) {
                for k in 0..nd {
                    a[k * nd + k] = dt;
                }
            } else {
                let p = (qi + q1).scale(0.5);
                put(&p, 0, 0, &|x| x * dt);
            }
        }
        Scheme::Eds => {
            let qj = q1;
            let r2 = G3::from_slice(&u[9..12]);
            let qf = cay_g(&r2).mm(&qj);
            let pij = (qi + qj).scale(0.5);
            let pjf = (qj + qf).scale(0.5);
            put(&pjf, 0, 6, &|x| x * dt);
            put(&pjf, 6, 6, &|x| (x * 4.0) * (dt / 3.0));
            put(&pij, 6, 0, &|x| (-x) * (dt / 3.0));
        }
    }
}

/// Node residual rows. `u`, `g`, `out` have `mode.node_dofs()` entries. For the EDS, `load_ij` acts on
/// the i→j increment (at t_i) and `load_jf` on j→f (at t_m); EPS/statics use `load_jf` only.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn node_residual<T: Real>(
    node: &Node,
    u: &[T],
    g: &[T],
    mode: Scheme,
    dt: f64,
    grav: &V3,
    load_ij: &NodeLoad,
    load_jf: &NodeLoad,
    out: &mut [T],
) {
    let qi = G33::<T>::from_f(&node.q);
    let nu_i: [T; 6] = std::array::from_fn(|k| T::c(node.nu[k]));
    let dx = G3::from_slice(&u[0..3]);
    let r = G3::from_slice(&u[3..6]);
    let q1 = cay_g(&r).mm(&qi);
    match mode {
        Scheme::Static => {
            let mut gx = G3::from_slice(&g[0..3]);
            let mut gr = G3::from_slice(&g[3..6]);
            add_external(node, &q1, grav, load_jf, &mut gx, &mut gr);
            out[0..3].copy_from_slice(&gx.0);
            out[3..6].copy_from_slice(&gr.0);
        }
        Scheme::Eps => {
            let qm = (qi + q1).scale(T::c(0.5));
            let mut gx = G3::from_slice(&g[0..3]);
            let mut gr = G3::from_slice(&g[3..6]);
            add_external(node, &qm, grav, load_jf, &mut gx, &mut gr);
            if is_simple_mass(&node.mass) {
                // EPS-S (docs/theory/time-integration.md §5.1): spatial translational momentum, rotational momentum Q J w*.
                let m = node.mass[(0, 0)];
                let vi = qi.mv(&G3([nu_i[0], nu_i[1], nu_i[2]]));
                let wi = G3([nu_i[3], nu_i[4], nu_i[5]]);
                let wf = qi.tmv(&r).scalef(2.0 / dt) - wi;
                let jm = node.mass.fixed_view::<3, 3>(3, 3).into_owned();
                let jmat = G33::<T>::from_f(&jm);
                let hf = q1.mv(&jmat.mv(&wf));
                let hi = qi.mv(&jmat.mv(&wi));
                for k in 0..3 {
                    // m (v_f − v_i) with v_f = 2Δx/dt − v_i.
                    out[k] = (dx.0[k] * (2.0 / dt) - vi.0[k] * 2.0) * m + gx.0[k] * dt;
                    out[3 + k] = hf.0[k] - hi.0[k] + gr.0[k] * dt;
                }
            } else {
                // EPS-M (docs/theory/time-integration.md §5.2).
                let p = (qi + q1).scale(T::c(0.5));
                let c1 = p.inverse().mv(&dx);
                let c2 = qi.tmv(&r);
                let nu_f: [T; 6] = std::array::from_fn(|k| {
                    let c = if k < 3 { c1.0[k] } else { c2.0[k - 3] };
                    c * (2.0 / dt) - nu_i[k]
                });
                let nu_m: [T; 6] = std::array::from_fn(|k| (nu_f[k] + nu_i[k]) * 0.5);
                let dnu: [T; 6] = std::array::from_fn(|k| nu_f[k] - nu_i[k]);
                let mass = MassRows::new(&node.mass);
                let mi = mass.mul(&dnu);
                let gy = gyro_rows(&mass, &nu_m);
                let fx = p.tmv(&gx);
                let fr = p.tmv(&gr);
                for k in 0..3 {
                    out[k] = mi[k] - gy[k] * dt + fx.0[k] * dt;
                    out[3 + k] = mi[3 + k] - gy[3 + k] * dt + fr.0[k] * dt;
                }
            }
        }
        Scheme::Eds => {
            // EDS (docs/theory/time-integration.md §6.2–6.3): u = [Δx^ij, r^ij, Δx^jf, r^jf], g = [F^ij; F^jf].
            let qj = q1;
            let dx2 = G3::from_slice(&u[6..9]);
            let r2 = G3::from_slice(&u[9..12]);
            let qf = cay_g(&r2).mm(&qj);
            let pij = (qi + qj).scale(T::c(0.5));
            let pjf = (qj + qf).scale(T::c(0.5));
            let cij_x = pij.inverse().mv(&dx);
            let cij_r = qi.tmv(&r);
            let cjf_x = pjf.inverse().mv(&dx2);
            let cjf_r = qj.tmv(&r2);
            let cij: [T; 6] =
                std::array::from_fn(|k| if k < 3 { cij_x.0[k] } else { cij_r.0[k - 3] });
            let cjf: [T; 6] =
                std::array::from_fn(|k| if k < 3 { cjf_x.0[k] } else { cjf_r.0[k - 3] });
            let nu_f: [T; 6] = std::array::from_fn(|k| (cjf[k] - cij[k] * 2.0) / dt);
            let nu_j: [T; 6] = std::array::from_fn(|k| (cjf[k] + cij[k] * 4.0) / dt);
            let mass = MassRows::new(&node.mass);
            let mut g1 = [T::c(0.0); 6];
            let mut gt = [T::c(0.0); 6];
            for tau in [0.211_324_865_405_187_1, 0.788_675_134_594_812_9] {
                let nh: [T; 6] = std::array::from_fn(|k| nu_j[k] * (1.0 - tau) + nu_f[k] * tau);
                let gy = gyro_rows(&mass, &nh);
                for k in 0..6 {
                    g1[k] += gy[k] * 0.5;
                    gt[k] += gy[k] * (0.5 * tau);
                }
            }
            let mut gx1 = G3::from_slice(&g[0..3]);
            let mut gr1 = G3::from_slice(&g[3..6]);
            add_external(node, &pij, grav, load_ij, &mut gx1, &mut gr1);
            let mut gx2 = G3::from_slice(&g[6..9]);
            let mut gr2 = G3::from_slice(&g[9..12]);
            add_external(node, &pjf, grav, load_jf, &mut gx2, &mut gr2);
            let fij_x = pij.tmv(&gx1);
            let fij_r = pij.tmv(&gr1);
            let fjf_x = pjf.tmv(&gx2);
            let fjf_r = pjf.tmv(&gr2);
            let fij: [T; 6] =
                std::array::from_fn(|k| if k < 3 { fij_x.0[k] } else { fij_r.0[k - 3] });
            let fjf: [T; 6] =
                std::array::from_fn(|k| if k < 3 { fjf_x.0[k] } else { fjf_r.0[k - 3] });
            let d_fi: [T; 6] = std::array::from_fn(|k| nu_f[k] - nu_i[k]);
            let d_fj: [T; 6] = std::array::from_fn(|k| nu_f[k] - nu_j[k]);
            let mb = mass.mul(&d_fi);
            let md = mass.mul(&d_fj);
            for k in 0..6 {
                out[k] = mb[k] - g1[k] * dt + fjf[k] * dt;
                out[6 + k] = md[k] - gt[k] * (2.0 * dt) + (fjf[k] * 4.0 - fij[k]) * (dt / 3.0);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::autodiff::DualN;
    use crate::math::rotation::cay;
    use crate::math::{M3, V6};

    /// A node off the identity, spinning, with a diagonal mass (`offset: false`) or one with a
    /// mass-centre offset (non-zero `M_vw`, the EPS-M branch).
    fn node(offset: bool) -> Node {
        let mut mass = M6::zeros();
        for k in 0..3 {
            mass[(k, k)] = 2.5;
        }
        mass[(3, 3)] = 0.04;
        mass[(4, 4)] = 0.03;
        mass[(5, 5)] = 0.02;
        if offset {
            // M_vw = −m η~ for η = (0.01, −0.02, 0.005).
            let eta = V3::new(0.01, -0.02, 0.005);
            let s = crate::math::rotation::skew(&eta) * -2.5;
            for r in 0..3 {
                for c in 0..3 {
                    mass[(r, 3 + c)] = s[(r, c)];
                    mass[(3 + c, r)] = s[(r, c)];
                }
            }
        }
        Node {
            name: "n".into(),
            x: V3::new(0.1, 0.2, -0.05),
            q: cay(&V3::new(0.3, -0.7, 0.4)) * cay(&V3::new(-0.1, 0.05, 0.9)),
            nu: V6::new(0.3, -1.2, 0.4, 2.0, -0.5, 0.7),
            acc: V6::zeros(),
            mass,
        }
    }

    /// The old code path of the node Jacobian: the forward derivative of `node_residual` along `G_k`,
    /// LANES directions per pass (as the assembly seeded them).
    fn dual_transfer(n: &Node, u: &[f64], g: &[f64], mode: Scheme, dt: f64) -> Vec<f64> {
        type D = DualN<4>;
        let nd = mode.node_dofs();
        let grav = V3::new(0.0, -9.81, 0.3);
        let load = NodeLoad {
            force: V3::new(1.0, -2.0, 0.5),
            moment: V3::new(0.1, 0.2, -0.3),
            follower: V3::new(-0.4, 0.0, 0.25),
            follower_force: V3::new(0.7, 0.3, -0.2),
        };
        let mut a = vec![0.0; nd * nd];
        for c0 in (0..nd).step_by(4) {
            let ud: Vec<D> = u.iter().map(|&v| D::c(v)).collect();
            let mut gd: Vec<D> = g.iter().map(|&v| D::c(v)).collect();
            let lanes = 4.min(nd - c0);
            for l in 0..lanes {
                gd[c0 + l].d[l] = 1.0;
            }
            let mut od = vec![D::c(0.0); nd];
            node_residual(n, &ud, &gd, mode, dt, &grav, &load, &load, &mut od);
            for l in 0..lanes {
                for r in 0..nd {
                    a[r * nd + c0 + l] = od[r].d[l];
                }
            }
        }
        a
    }

    #[test]
    fn transfer_matrix_is_the_dual_derivative() {
        let dt = 3.7e-4;
        for mode in [Scheme::Static, Scheme::Eps, Scheme::Eds] {
            for offset in [false, true] {
                let n = node(offset);
                let nd = mode.node_dofs();
                let u: Vec<f64> = (0..nd).map(|i| 0.013 * (i as f64 + 1.0).sin()).collect();
                let g: Vec<f64> = (0..nd)
                    .map(|i| 40.0 * (0.7 * i as f64).cos() - 3.0)
                    .collect();
                let want = dual_transfer(&n, &u, &g, mode, dt);
                let mut got = vec![f64::NAN; nd * nd];
                transfer_matrix(&n, &u, mode, dt, &mut got);
                // `==`: the same number to the last bit (a signed zero of the derivative is +0 here).
                for (i, (w, x)) in want.iter().zip(&got).enumerate() {
                    assert!(
                        w == x,
                        "{mode:?} offset {offset}: entry ({}, {}) {x:e} against {w:e}",
                        i / nd,
                        i % nd
                    );
                }
                // The block structure of docs/theory/time-integration.md §6.2–6.3 is not empty.
                assert!(got.iter().filter(|x| **x != 0.0).count() >= nd);
            }
        }
    }

    #[test]
    fn transfer_matrix_of_the_eds_is_the_block_formula() {
        // Independent of the residual code: the EDS blocks from the triads (rotation identity
        // Q_f = cay(r) Q_i), to round-off.
        let n = node(false);
        let dt = 2e-4;
        let u: Vec<f64> = (0..12).map(|i| 0.02 * (i as f64 - 5.0)).collect();
        let mut a = vec![0.0; 144];
        transfer_matrix(&n, &u, Scheme::Eds, dt, &mut a);
        let qj = cay(&V3::new(u[3], u[4], u[5])) * n.q;
        let qf = cay(&V3::new(u[9], u[10], u[11])) * qj;
        let pij: M3 = (n.q + qj) * 0.5;
        let pjf: M3 = (qj + qf) * 0.5;
        for k in 0..3 {
            for i in 0..3 {
                let close = |x: f64, y: f64| assert!((x - y).abs() <= 1e-15, "{x} {y}");
                close(a[k * 12 + 6 + i], dt * pjf[(i, k)]);
                close(a[(3 + k) * 12 + 9 + i], dt * pjf[(i, k)]);
                close(a[(6 + k) * 12 + 6 + i], 4.0 * dt / 3.0 * pjf[(i, k)]);
                close(a[(9 + k) * 12 + i + 3], -dt / 3.0 * pij[(i, k)]);
                close(a[k * 12 + i], 0.0);
            }
        }
    }
}
