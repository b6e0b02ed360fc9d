//! Joints as discrete-gradient constraints (docs/theory/beams-and-joints.md §4; the seed's eqs. (15)–(17)).
//!
//! Every joint is a list of scalar constraint rows built from three primitives, each supplying for a
//! configuration change 0 → 1 the value C(q1, t1), the exact discrete gradient B with
//! `C1 − C0 = B·[Δx; r] + E_t`, and the explicit-time part E_t:
//! - position component i of `x_a + Q_a d − x_b` (d frozen in a's body frame; ground: fixed point),
//!   `B = [I, −(Q_am d)~; −I, 0]`;
//! - dot product `p·q` of body vectors `p = Q_a p̄`, `q = Q_b q̄`: `Δc = r_a·(p_m × q_m) + r_b·(q_m × p_m)`;
//! - drive `g11 sin φ(t) + g12 cos φ(t)`, `g11 = e_a1·e_b1`, `g12 = e_a1·e_b2`:
//!   `B = s_m DG(g11) + c_m DG(g12)`, `E_t = g11_m Δsin φ + g12_m Δcos φ`.
//!
//! In the statics the rows use the gradient at state 1 instead (means → state-1 values).
//! Forces enter the node rows as `B^T λ` inside the spatial generalized force (which the schemes
//! multiply by Δt). Multipliers are unknowns scaled as `λ = σ λ̂ / Δt` (dynamics) or `λ = σ λ̂`
//! (statics) and the constraint rows are multiplied by σ, with σ ≈ 2 m_ref/Δt + Δt k_ref, so that both
//! off-diagonal blocks have the size of the momentum block as Δt shrinks (docs/theory/time-integration.md §7).
//! Reported multipliers are physical: forces (N) for position rows, moments (N·m) for the others.
pub(crate) mod clamp;
pub(crate) mod driven;
pub(crate) mod flexible;
pub(crate) mod revolute;
pub(crate) mod rigid;
pub(crate) mod spherical;

use std::sync::Arc;

use crate::math::autodiff::{Real, G3, G33};
use crate::math::rotation::cay_g;
use crate::math::{M3, V3};
use crate::state::{Ctx, Node, Scheme};

/// A scalar constraint row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Row {
    /// Component i (global) of the position constraint.
    Pos(usize),
    /// Dot product of joint-frame column `ca` of side a and column `cb` of b.
    Dot(usize, usize),
    /// The driving row of a driven revolute.
    Drive,
}

#[derive(Clone)]
pub(crate) struct Joint {
    pub name: String,
    pub a: Option<usize>,
    pub b: usize,
    pub rows: Vec<Row>,
    /// Joint frame columns in a's body frame (or global for the ground).
    pub ea: M3,
    /// Joint frame columns in b's body frame.
    pub eb: M3,
    /// Offset of the joint point in a's body frame (global fixed point when a is the ground).
    pub d: V3,
    pub drive: Option<Arc<dyn Fn(f64) -> f64 + Send + Sync>>,
    /// Last converged physical multipliers (level f).
    pub lambda: Vec<f64>,
    /// Relative rotation about e3, unwrapped (revolute-type joints).
    pub phi: Option<f64>,
    /// Energy element of a flexible joint.
    pub flex_element: Option<usize>,
}

/// State (position, triad) of one side at the start of an increment.
#[derive(Clone, Copy)]
pub(crate) struct Side<T> {
    pub x: G3<T>,
    pub q: G33<T>,
}

impl Joint {
    pub(crate) fn n_rows(&self) -> usize {
        self.rows.len()
    }

    /// Rows of one increment 0 → 1. `ua`, `ub`: `[Δx, r]` of each side (ua ignored for the ground);
    /// `lam`: scaled multipliers; adds `B^T λ` to `ga`, `gb` and writes `σ C(q1, t1)` to `c`.
    /// Returns the state at 1 of both sides and `E_t` per row (f64 part only meaningful for f64).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn increment<T: Real>(
        &self,
        sa: &Side<T>,
        sb: &Side<T>,
        ua: &[T],
        ub: &[T],
        lam: &[T],
        lam_scale: f64,
        sigma: f64,
        t0: f64,
        t1: f64,
        statics: bool,
        ga: &mut [T],
        gb: &mut [T],
        c: &mut [T],
        et: &mut [f64],
    ) -> (Side<T>, Side<T>) {
        let ground = self.a.is_none();
        let (ra, dxa) = if ground {
            (G3::zero(), G3::zero())
        } else {
            (G3::from_slice(&ua[3..6]), G3::from_slice(&ua[0..3]))
        };
        let rb = G3::from_slice(&ub[3..6]);
        let dxb = G3::from_slice(&ub[0..3]);
        let qa1 = if ground { sa.q } else { cay_g(&ra).mm(&sa.q) };
        let qb1 = cay_g(&rb).mm(&sb.q);
        let sa1 = Side {
            x: sa.x + dxa,
            q: qa1,
        };
        let sb1 = Side {
            x: sb.x + dxb,
            q: qb1,
        };
        let mean = |a0: G3<T>, a1: G3<T>| if statics { a1 } else { (a0 + a1).scalef(0.5) };
        let dvec = G3::<T>::from_f(&self.d);
        let (armd0, armd1) = if ground {
            (G3::zero(), G3::zero())
        } else {
            (sa.q.mv(&dvec), qa1.mv(&dvec))
        };
        let ea = G33::<T>::from_f(&self.ea);
        let eb = G33::<T>::from_f(&self.eb);
        let pa = |q: &G33<T>, k: usize| q.mv(&ea.col(k));
        let pb = |q: &G33<T>, k: usize| q.mv(&eb.col(k));
        let point_a1 = if ground { dvec } else { sa1.x + armd1 };
        let arm_m = mean(armd0, armd1);
        for (i, row) in self.rows.iter().enumerate() {
            let l = lam[i] * lam_scale;
            et[i] = 0.0;
            match *row {
                Row::Pos(k) => {
                    c[i] = (point_a1.0[k] - sb1.x.0[k]) * sigma;
                    let mut ek = G3::<T>::zero();
                    ek.0[k] = l;
                    if !ground {
                        ga[k] += l;
                        let m = arm_m.cross(&ek);
                        for j in 0..3 {
                            ga[3 + j] += m.0[j];
                        }
                    }
                    gb[k] -= l;
                }
                Row::Dot(ka, kb) => {
                    let p0 = pa(&sa.q, ka);
                    let p1 = pa(&qa1, ka);
                    let q0 = pb(&sb.q, kb);
                    let q1 = pb(&qb1, kb);
                    c[i] = p1.dot(&q1) * sigma;
                    let pq = mean(p0, p1).cross(&mean(q0, q1)).scale(l);
                    for j in 0..3 {
                        if !ground {
                            ga[3 + j] += pq.0[j];
                        }
                        gb[3 + j] -= pq.0[j];
                    }
                }
                Row::Drive => {
                    let f = self.drive.as_ref().expect("drive row without a drive");
                    let (ph0, ph1) = (f(t0), f(t1));
                    let (s0, s1, c0, c1) = (ph0.sin(), ph1.sin(), ph0.cos(), ph1.cos());
                    let (sm, cm) = if statics {
                        (s1, c1)
                    } else {
                        ((s0 + s1) / 2.0, (c0 + c1) / 2.0)
                    };
                    let a10 = pa(&sa.q, 0);
                    let a11 = pa(&qa1, 0);
                    let b10 = pb(&sb.q, 0);
                    let b11 = pb(&qb1, 0);
                    let b20 = pb(&sb.q, 1);
                    let b21 = pb(&qb1, 1);
                    let g11_1 = a11.dot(&b11);
                    let g12_1 = a11.dot(&b21);
                    c[i] = (g11_1 * s1 + g12_1 * c1) * sigma;
                    let am = mean(a10, a11);
                    let d11 = am.cross(&mean(b10, b11)).scalef(sm);
                    let d12 = am.cross(&mean(b20, b21)).scalef(cm);
                    let v = (d11 + d12).scale(l);
                    for j in 0..3 {
                        if !ground {
                            ga[3 + j] += v.0[j];
                        }
                        gb[3 + j] -= v.0[j];
                    }
                    let g11_m = (a10.dot(&b10) + g11_1).re() / 2.0;
                    let g12_m = (a10.dot(&b20) + g12_1).re() / 2.0;
                    et[i] = g11_m * (s1 - s0) + g12_m * (c1 - c0);
                }
            }
        }
        (sa1, sb1)
    }

    /// Residual of the joint over the increment `ctx`: `ua`, `ub` have `ctx.scheme.node_dofs()`
    /// entries; `lam` has `ctx.scheme.levels() * n_rows` scaled multipliers (EDS: μ then λ); `ga`,
    /// `gb` get B^T λ in the node layout, `c` the constraint rows, `et` the E_t of each increment
    /// (driver work per unit λ).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn residual<T: Real>(
        &self,
        na: Option<&Node>,
        nb: &Node,
        ua: &[T],
        ub: &[T],
        lam: &[T],
        ctx: &Ctx,
        ga: &mut [T],
        gb: &mut [T],
        c: &mut [T],
        et: &mut [f64],
    ) {
        let sa = match na {
            Some(n) => Side {
                x: G3::from_f(&n.x),
                q: G33::from_f(&n.q),
            },
            None => Side {
                x: G3::zero(),
                q: G33::identity(),
            },
        };
        let sb = Side {
            x: G3::from_f(&nb.x),
            q: G33::from_f(&nb.q),
        };
        let n = self.n_rows();
        let zero6 = [T::c(0.0); 6];
        let mut dummy = [T::c(0.0); 12];
        let ga: &mut [T] = if na.is_some() { ga } else { &mut dummy };
        // One increment of the scheme at level `k` (EDS: 0 = μ, 1 = λ): its slices of every array.
        let mut level = |k: usize, sa: &Side<T>, sb: &Side<T>, t0: f64, t1: f64, statics: bool| {
            let (d, r) = (6 * k..6 * k + 6, n * k..n * (k + 1));
            let uak: &[T] = if na.is_some() { &ua[d.clone()] } else { &zero6 };
            self.increment(
                sa,
                sb,
                uak,
                &ub[d.clone()],
                &lam[r.clone()],
                ctx.lam_scale,
                ctx.sigma,
                t0,
                t1,
                statics,
                &mut ga[d.clone()],
                &mut gb[d],
                &mut c[r.clone()],
                &mut et[r],
            )
        };
        match ctx.scheme {
            Scheme::Static | Scheme::Eps => {
                level(0, &sa, &sb, ctx.t_i, ctx.t_f, ctx.scheme == Scheme::Static);
            }
            Scheme::Eds => {
                let (sa_j, sb_j) = level(0, &sa, &sb, ctx.t_i, ctx.t_i, false);
                level(1, &sa_j, &sb_j, ctx.t_i, ctx.t_f, false);
            }
        }
    }

    /// The residual from the joint's local unknowns `[u_a (if any), u_b, multipliers]` into the local
    /// rows `[G_a, G_b, constraint rows]` (the ordering of the assembly's local dof list), `nd` unknowns
    /// per node.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn local_residual<T: Real>(
        &self,
        na: Option<&Node>,
        nb: &Node,
        nd: usize,
        ctx: &Ctx,
        ul: &[T],
        ol: &mut [T],
        et: &mut [f64],
    ) {
        let na_dofs = if na.is_some() { nd } else { 0 };
        let (ga, rest) = ol.split_at_mut(na_dofs);
        let (gb, c) = rest.split_at_mut(nd);
        let (ua, rest_u) = ul.split_at(na_dofs);
        let (ub, lam) = rest_u.split_at(nd);
        self.residual(na, nb, ua, ub, lam, ctx, ga, gb, c, et);
    }

    /// g11 = e_a1·e_b1, g12 = e_a1·e_b2 at the current state.
    pub(crate) fn g11_g12(&self, na: Option<&Node>, nb: &Node) -> (f64, f64) {
        let qa = na.map(|n| n.q).unwrap_or_else(M3::identity);
        let a1 = qa * self.ea.column(0);
        let b1 = nb.q * self.eb.column(0);
        let b2 = nb.q * self.eb.column(1);
        (a1.dot(&b1), a1.dot(&b2))
    }

    /// Largest constraint violation of the current state: position rows in m, others dimensionless.
    pub(crate) fn violation(&self, na: Option<&Node>, nb: &Node, t: f64) -> (f64, f64) {
        let (qa, xa) = na
            .map(|n| (n.q, n.x))
            .unwrap_or((M3::identity(), V3::zeros()));
        let point = if na.is_some() {
            xa + qa * self.d
        } else {
            self.d
        };
        let mut pos = 0.0f64;
        let mut ang = 0.0f64;
        for row in &self.rows {
            match *row {
                Row::Pos(k) => pos = pos.max((point[k] - nb.x[k]).abs()),
                Row::Dot(ka, kb) => {
                    let p = qa * self.ea.column(ka);
                    let q = nb.q * self.eb.column(kb);
                    ang = ang.max(p.dot(&q).abs());
                }
                Row::Drive => {
                    let ph = self.drive.as_ref().map(|f| f(t)).unwrap_or(0.0);
                    let (g11, g12) = self.g11_g12(na, nb);
                    ang = ang.max((g11 * ph.sin() + g12 * ph.cos()).abs());
                }
            }
        }
        (pos, ang)
    }
}
