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
//! - translation `u·w`, `u = Q_a ē_k`, `w = p_a − p_b` the gap between the joint points (product rule of
//!   exact means): `Δ(u·w) = r_a·(u_m × w_m) + u_m·Δw`; a slide drive adds `s(t)` with `E_t = Δs`.
//!
//! Each side's joint point is the end of a rigid arm frozen in its body frame (`d`, `db`), and each
//! side has its own joint frame (`ea`, `eb`), so eccentric and turned joints need no extra body.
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
pub(crate) mod planar;
pub(crate) mod prismatic;
pub(crate) mod revolute;
pub(crate) mod rigid;
pub(crate) mod spherical;
pub(crate) mod universal;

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
    /// Component along joint-frame column `k` of side a of the gap between the joint points,
    /// `(Q_a ē_k)·(p_a − p_b)` (prismatic, cylindrical, planar).
    Trans(usize),
    /// The driving row of a driven prismatic: `(Q_a ē_3)·(p_a − p_b) + s(t)`, so that the slide of b
    /// along a's axis is `s(t)`.
    Slide,
}

/// A linear spring-damper on the joint coordinate q — the slide `s = (Q_a ē_3)·(p_b − p_a)` of a
/// prismatic joint, or the unwrapped angle φ of a revolute — unstretched at q = 0: the generalized
/// force `k q̄ + c (q_f − q_i)/Δt` paired with an exact discrete gradient of q. `q̄` is the mean of the
/// increment's ends (EPS), the end of the jump (EDS level j) or the state-1 value (statics, no damper).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SpringDamper {
    /// Stiffness (N/m or N·m/rad).
    pub k: f64,
    /// Damping (N·s/m or N·m·s/rad).
    pub c: f64,
}

/// `reference + wrap(atan2(−g12, g11) − reference)` (wrap to [−π, π)), with its first-order
/// derivative for dual numbers: the relative angle φ of a revolute near `reference`.
fn angle<T: Real>(g11: T, g12: T, reference: f64) -> T {
    let (x, y) = (g11, -g12);
    let (xr, yr) = (x.re(), y.re());
    let tau = 2.0 * std::f64::consts::PI;
    let d =
        (yr.atan2(xr) - reference + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI;
    let r2 = xr * xr + yr * yr;
    let (dx, dy) = (x - T::c(xr), y - T::c(yr));
    T::c(reference + d) + (dy * xr - dx * yr) / r2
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
    /// Offset of the joint point in b's body frame (the rigid arm of b; zero: the node itself, and
    /// then no arm term is evaluated, so joints without arms cost what they did before).
    pub db: V3,
    /// The spring-damper on the joint coordinate, if any.
    pub spring: Option<SpringDamper>,
    /// The spring's coordinate at the last converged state (for the damper's work).
    pub coord: f64,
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

impl<T: Real> Side<T> {
    /// A node's state as a side, or the ground's (at the origin, unturned) for `None`.
    fn of(n: Option<&Node>) -> Side<T> {
        match n {
            Some(n) => Side {
                x: G3::from_f(&n.x),
                q: G33::from_f(&n.q),
            },
            None => Side {
                x: G3::zero(),
                q: G33::identity(),
            },
        }
    }

    /// The side after the increment `u = [Δx, r]` (Cayley update of the triad).
    fn advance(&self, u: &[T]) -> Side<T> {
        Side {
            x: self.x + G3::from_slice(&u[0..3]),
            q: cay_g(&G3::from_slice(&u[3..6])).mm(&self.q),
        }
    }
}

impl Joint {
    /// Whether the spring acts on the slide (prismatic) rather than on the angle (revolute).
    fn on_slide(&self) -> bool {
        self.rows.first() == Some(&Row::Trans(0))
    }

    /// `k q̄ + c·rate` for the coordinate's values `q0`, `q1` at the ends of the increment.
    fn spring_force<T: Real>(
        &self,
        sp: SpringDamper,
        q0: T,
        q1: T,
        statics: bool,
        spring_end: bool,
        rate: T,
    ) -> T {
        if statics {
            q1 * sp.k
        } else {
            let qm = if spring_end { q1 } else { (q0 + q1) * 0.5 };
            qm * sp.k + rate * sp.c
        }
    }

    /// The spring's coordinate at the state (`sa`, `sb`): the slide, or the angle near the last
    /// converged one.
    fn coordinate<T: Real>(&self, sa: &Side<T>, sb: &Side<T>) -> T {
        if self.on_slide() {
            return self.slide(sa, sb);
        }
        let ea = G33::<T>::from_f(&self.ea);
        let eb = G33::<T>::from_f(&self.eb);
        let a1 = sa.q.mv(&ea.col(0));
        let (b1, b2) = (sb.q.mv(&eb.col(0)), sb.q.mv(&eb.col(1)));
        angle(a1.dot(&b1), a1.dot(&b2), self.phi.unwrap_or(0.0))
    }

    /// The slide `(Q_a ē_3)·(p_b − p_a)` of b along a's joint axis at the state (`sa`, `sb`).
    fn slide<T: Real>(&self, sa: &Side<T>, sb: &Side<T>) -> T {
        let e = G33::<T>::from_f(&self.ea).col(2);
        let (u, pa) = match self.a {
            None => (e, G3::from_f(&self.d)),
            Some(_) => (sa.q.mv(&e), sa.x + sa.q.mv(&G3::from_f(&self.d))),
        };
        let pb = sb.x + sb.q.mv(&G3::from_f(&self.db));
        u.dot(&(pb - pa))
    }

    /// The slide of a prismatic-type joint at the current state (m).
    pub(crate) fn slide_now(&self, na: Option<&Node>, nb: &Node) -> f64 {
        self.slide::<f64>(&Side::of(na), &Side::of(Some(nb)))
    }

    /// The spring's coordinate at the current state: the slide, or the unwrapped angle (which the
    /// step commit keeps in `phi`).
    pub(crate) fn coordinate_now(&self, na: Option<&Node>, nb: &Node) -> f64 {
        if self.on_slide() {
            self.slide_now(na, nb)
        } else {
            self.phi.unwrap_or(0.0)
        }
    }

    /// Energy of the joint's spring at the current state (J).
    pub(crate) fn spring_energy(&self, na: Option<&Node>, nb: &Node) -> f64 {
        match self.spring {
            Some(sp) => 0.5 * sp.k * self.coordinate_now(na, nb).powi(2),
            None => 0.0,
        }
    }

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
        spring_end: bool,
        rate: T,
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
        let has_db = self.db != V3::zeros();
        let dbvec = G3::<T>::from_f(&self.db);
        let (armb0, armb1) = if has_db {
            (sb.q.mv(&dbvec), qb1.mv(&dbvec))
        } else {
            (G3::zero(), G3::zero())
        };
        let armb_m = mean(armb0, armb1);
        let point_b1 = if has_db { sb1.x + armb1 } else { sb1.x };
        // The gap p_a − p_b between the joint points at 0 and 1 (translation rows only).
        let gap = || {
            let pa0 = if ground { dvec } else { sa.x + armd0 };
            let pb0 = if has_db { sb.x + armb0 } else { sb.x };
            (pa0 - pb0, point_a1 - point_b1)
        };
        // Adds B^T l of the row `u·(p_a − p_b)`, u = column k of a's joint frame, and returns (u0·w0, u1·w1):
        // Δ(u·w) = r_a·(u_m × w_m) + u_m·(Δx_a + r_a × arm_a − Δx_b − r_b × arm_b) (the means exact
        // under the Cayley update, so the identity C1 − C0 = B·Δq holds to round-off).
        let trans = |k: usize, l: T, ga: &mut [T], gb: &mut [T]| {
            let (w0, w1) = gap();
            let e = ea.col(k);
            let (u0, u1) = if ground {
                (e, e)
            } else {
                (sa.q.mv(&e), qa1.mv(&e))
            };
            let (um, wm) = (mean(u0, u1), mean(w0, w1));
            let f = um.scale(l);
            for (g, fj) in gb.iter_mut().zip(f.0) {
                *g -= fj;
            }
            if !ground {
                let m = um.cross(&wm) + arm_m.cross(&um);
                for j in 0..3 {
                    ga[j] += f.0[j];
                    ga[3 + j] += m.0[j] * l;
                }
            }
            if has_db {
                let m = armb_m.cross(&um);
                for j in 0..3 {
                    gb[3 + j] -= m.0[j] * l;
                }
            }
            (u0.dot(&w0), u1.dot(&w1))
        };
        if let Some(sp) = self.spring {
            if self.on_slide() {
                // The slide s = −u3·w: G = F DG(s) = −F DG(u3·w), F = k s̄ + c ṡ along the axis.
                let (w0, w1) = gap();
                let e = ea.col(2);
                let (u0, u1) = if ground {
                    (e, e)
                } else {
                    (sa.q.mv(&e), qa1.mv(&e))
                };
                let (s0, s1) = (-u0.dot(&w0), -u1.dot(&w1));
                let f = self.spring_force(sp, s0, s1, statics, spring_end, rate);
                trans(2, -f, ga, gb);
            } else {
                // The angle φ(g11, g12): G = M ∇̄φ·DG(g), with the discrete gradient of Gonzalez,
                // ∇̄φ = ∇φ(g_m) + (Δφ − ∇φ(g_m)·Δg) Δg/|Δg|², so that ∇̄φ·Δg = Δφ exactly.
                let (a10, a11) = (pa(&sa.q, 0), pa(&qa1, 0));
                let (b10, b11) = (pb(&sb.q, 0), pb(&qb1, 0));
                let (b20, b21) = (pb(&sb.q, 1), pb(&qb1, 1));
                let g0 = (a10.dot(&b10), a10.dot(&b20));
                let g1 = (a11.dot(&b11), a11.dot(&b21));
                let reference = self.phi.unwrap_or(0.0);
                let (p0, p1) = (angle(g0.0, g0.1, reference), angle(g1.0, g1.1, reference));
                let gm = if statics {
                    g1
                } else {
                    ((g0.0 + g1.0) * 0.5, (g0.1 + g1.1) * 0.5)
                };
                let r2 = gm.0 * gm.0 + gm.1 * gm.1;
                let mut grad = (gm.1 / r2, -gm.0 / r2);
                if !statics {
                    let dg = (g1.0 - g0.0, g1.1 - g0.1);
                    let n2 = dg.0 * dg.0 + dg.1 * dg.1;
                    // below this the correction is round-off: the midpoint gradient is exact to it
                    if n2.re() > 1e-24 {
                        let k = (p1 - p0 - grad.0 * dg.0 - grad.1 * dg.1) / n2;
                        grad = (grad.0 + k * dg.0, grad.1 + k * dg.1);
                    }
                }
                let m = self.spring_force(sp, p0, p1, statics, spring_end, rate);
                let am = mean(a10, a11);
                let v = (am.cross(&mean(b10, b11)).scale(grad.0)
                    + am.cross(&mean(b20, b21)).scale(grad.1))
                .scale(m);
                for j in 0..3 {
                    if !ground {
                        ga[3 + j] += v.0[j];
                    }
                    gb[3 + j] -= v.0[j];
                }
            }
        }
        for (i, row) in self.rows.iter().enumerate() {
            let l = lam[i] * lam_scale;
            et[i] = 0.0;
            match *row {
                Row::Pos(k) => {
                    c[i] = (point_a1.0[k] - point_b1.0[k]) * sigma;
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
                    if has_db {
                        let m = armb_m.cross(&ek);
                        for j in 0..3 {
                            gb[3 + j] -= m.0[j];
                        }
                    }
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
                Row::Trans(k) => {
                    let (_, v1) = trans(k, l, ga, gb);
                    c[i] = v1 * sigma;
                }
                Row::Slide => {
                    let f = self.drive.as_ref().expect("slide row without a drive");
                    let (s0, s1) = (f(t0), f(t1));
                    let (_, v1) = trans(2, l, ga, gb);
                    c[i] = (v1 + T::c(s1)) * sigma;
                    et[i] = s1 - s0;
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
        let sa = Side::<T>::of(na);
        let sb = Side::<T>::of(Some(nb));
        let n = self.n_rows();
        let zero6 = [T::c(0.0); 6];
        let mut dummy = [T::c(0.0); 12];
        let ga: &mut [T] = if na.is_some() { ga } else { &mut dummy };
        // One increment of the scheme at level `k` (EDS: 0 = μ, 1 = λ): its slices of every array.
        // The damper's rate (s_f − s_i)/Δt over the whole step, the same at both EDS levels so that its
        // pairing with the two increments is c (s_f − s_i)²/Δt ≥ 0.
        let rate = match self.spring {
            Some(sp) if sp.c != 0.0 && ctx.scheme != Scheme::Static => {
                let (mut a, mut b) = (sa, sb);
                for k in 0..ctx.scheme.levels() {
                    let d = 6 * k..6 * k + 6;
                    if na.is_some() {
                        a = a.advance(&ua[d.clone()]);
                    }
                    b = b.advance(&ub[d]);
                }
                (self.coordinate(&a, &b) - self.coordinate(&sa, &sb)) / ctx.dt
            }
            _ => T::c(0.0),
        };
        let mut level = |k: usize,
                         sa: &Side<T>,
                         sb: &Side<T>,
                         t0: f64,
                         t1: f64,
                         statics: bool,
                         spring_end: bool| {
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
                spring_end,
                rate,
                &mut ga[d.clone()],
                &mut gb[d],
                &mut c[r.clone()],
                &mut et[r],
            )
        };
        match ctx.scheme {
            Scheme::Static | Scheme::Eps => {
                level(
                    0,
                    &sa,
                    &sb,
                    ctx.t_i,
                    ctx.t_f,
                    ctx.scheme == Scheme::Static,
                    false,
                );
            }
            Scheme::Eds => {
                // The jump i → j pairs with the spring force at j (the "end" force of the beams), which
                // gives V_j − V_i + ½ k (s_j − s_i)² ≥ V_j − V_i.
                let (sa_j, sb_j) = level(0, &sa, &sb, ctx.t_i, ctx.t_i, false, true);
                level(1, &sa_j, &sb_j, ctx.t_i, ctx.t_f, false, false);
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
        let point_b = nb.x + nb.q * self.db;
        let gap = point - point_b;
        let mut pos = 0.0f64;
        let mut ang = 0.0f64;
        for row in &self.rows {
            match *row {
                Row::Pos(k) => pos = pos.max((point[k] - point_b[k]).abs()),
                Row::Trans(k) => pos = pos.max((qa * self.ea.column(k)).dot(&gap).abs()),
                Row::Slide => {
                    let s = self.drive.as_ref().map(|f| f(t)).unwrap_or(0.0);
                    pos = pos.max(((qa * self.ea.column(2)).dot(&gap) + s).abs());
                }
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
