//! Geometrically exact (Timoshenko–Reissner) beam element with incremental interpolation of the nodal
//! Cayley increments and stored quadrature-point triads and curvatures (docs/theory/beams-and-joints.md §3.1–§3.2).
//!
//! Per Gauss point g (shape functions h_k, h'_k = dh_k/ds), for a configuration change 0 → 1 with nodal
//! increments (Δx_k, r_k):
//! ```text
//! r_g = Σ h_k r_k,  r'_g = Σ h'_k r_k,  Q_g1 = cay(r_g) Q_g0,  Q_gm = (Q_g0 + Q_g1)/2
//! T_g = I − r_g r_gᵀ/(4 + r_g·r_g),     κ_g1 = κ_g0 + Q_gmᵀ T_g r'_g
//! x'_g1 = x'_g0 + Σ h'_k Δx_k,          γ_g1 = Q_g1ᵀ x'_g1 − i1 − γ_ref
//! f_x,k += w_g h'_k F_g,  f_r,k += w_g [h_k F_g × x'_gm + h'_k T_g M_g],  [F_g; M_g] = Q_gm σ_g
//! ```
//! σ is the AVF discrete gradient `∫₀¹ f(ε0 + τ Δε) dτ` (2-point Gauss in τ; exact f(ε_m) for a linear
//! law) in the EPS and the EDS j→f stage, `f(ε1)` ("end" stress) in the EDS i→j stage. The static
//! residual uses `f(ε1)` with the pairing evaluated at state 1 (Q_gm → Q_g1, T → I, x'_gm → x'_g1),
//! i.e. the exact gradient of the strain energy with respect to virtual spatial displacements and
//! rotations. Strains and forces are in section axes, ordered `[γ11, 2γ12, 2γ13, κ1, κ2, κ3]` and
//! `[F1, F2, F3, M1, M2, M3]`.
use std::sync::Arc;

use vamflex_law::ConstitutiveLaw;

use super::law::{LawRef, TimedLaw};
use crate::math::autodiff::{Real, G3, G33};
use crate::math::rotation::{cay_g, curvature_operator_g};
use crate::math::{M3, V3, V6};
use crate::state::{LawTimes, Scheme};

/// Stored state of one Gauss point.
#[derive(Debug, Clone)]
pub(crate) struct GaussPoint {
    /// Reference arclength.
    pub s: f64,
    /// Gauss weight times ds/dξ.
    pub w: f64,
    pub h: Vec<f64>,
    /// dh/ds.
    pub dh: Vec<f64>,
    /// Triad at the last converged state.
    pub q: M3,
    /// Curvature strain κ (relative to the reference) at the last converged state.
    pub kappa: V3,
    /// Reference force strain `Q_refᵀ x'_ref − i1` of the interpolated reference configuration.
    pub gamma_ref: V3,
    /// Last converged strain and force (for output).
    pub strain: V6,
    pub force: V6,
    /// A law for this point alone, replacing the beam's (coupling mode `outer`: the secant frozen from the
    /// previous pass's strain history at this point, `crate::coupling`).
    pub law: Option<PointLaw>,
}

/// A Gauss point's own sectional law (see [`GaussPoint::law`]).
#[derive(Clone)]
pub(crate) struct PointLaw(pub Arc<dyn TimedLaw>);

impl std::fmt::Debug for PointLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PointLaw")
    }
}

impl GaussPoint {
    /// The law this point reads: its own, else the beam's `beam_law`.
    fn law<'a>(&'a self, beam_law: &'a dyn ConstitutiveLaw) -> LawRef<'a> {
        match &self.law {
            Some(l) => LawRef::Point(l.0.as_ref()),
            None => LawRef::Beam(beam_law),
        }
    }
}

/// One beam element.
#[derive(Debug, Clone)]
pub(crate) struct Element {
    pub beam: usize,
    pub nodes: Vec<usize>,
    pub gauss: Vec<GaussPoint>,
}

/// Stress choice for one configuration increment.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Stress {
    /// AVF discrete gradient between the two states, DG pairing.
    Mid,
    /// f(ε1), DG pairing (EDS i→j stage).
    End,
    /// f(ε1), pairing at state 1 (statics).
    Static,
}

/// State of a Gauss point inside a residual evaluation.
struct GState<T> {
    q: G33<T>,
    kappa: G3<T>,
    xp: G3<T>,
}

/// AVF nodes on [0, 1]: 2-point Gauss.
const TAU: [f64; 2] = [0.211_324_865_405_187_1, 0.788_675_134_594_812_9];

fn strain_of<T: Real>(st: &GState<T>, gamma_ref: &V3) -> [T; 6] {
    let g = st.q.tmv(&st.xp);
    [
        g.0[0] - T::c(1.0 + gamma_ref.x),
        g.0[1] - T::c(gamma_ref.y),
        g.0[2] - T::c(gamma_ref.z),
        st.kappa.0[0],
        st.kappa.0[1],
        st.kappa.0[2],
    ]
}

/// One increment 0 → 1 at a Gauss point: returns state 1 and the three force vectors
/// (F, F × x'_m, T M) that multiply w h'_k, w h_k and w h'_k.
#[allow(clippy::too_many_arguments)]
fn gp_increment<T: Real>(
    law: LawRef,
    gp: &GaussPoint,
    s0: &GState<T>,
    r: &G3<T>,
    rp: &G3<T>,
    dxp: &G3<T>,
    stress: Stress,
    times: LawTimes,
) -> (GState<T>, [G3<T>; 3]) {
    let a = cay_g(r);
    let q1 = a.mm(&s0.q);
    let qm = (s0.q + q1).scale(T::c(0.5));
    let tg = curvature_operator_g(r);
    let kappa1 = s0.kappa + qm.tmv(&tg.mv(rp));
    let xp1 = s0.xp + *dxp;
    let st1 = GState {
        q: q1,
        kappa: kappa1,
        xp: xp1,
    };
    let e1 = strain_of(&st1, &gp.gamma_ref);
    let sigma = match stress {
        Stress::Mid => {
            let e0 = strain_of(s0, &gp.gamma_ref);
            let mut sg = [T::c(0.0); 6];
            for tau in TAU {
                let et: [T; 6] = std::array::from_fn(|i| e0[i] + (e1[i] - e0[i]) * tau);
                let f = law.forces(&et, times.main);
                for i in 0..6 {
                    sg[i] += f[i] * 0.5;
                }
            }
            sg
        }
        // the EDS i→j state j lies at t_i: a time-dependent law reads t_i there (`LawTimes`)
        Stress::End => law.forces(&e1, times.jump),
        Stress::Static => law.forces(&e1, times.main),
    };
    let n = G3([sigma[0], sigma[1], sigma[2]]);
    let m = G3([sigma[3], sigma[4], sigma[5]]);
    let out = if stress == Stress::Static {
        let f = st1.q.mv(&n);
        let fx = f.cross(&st1.xp);
        [f, fx, st1.q.mv(&m)]
    } else {
        let f = qm.mv(&n);
        let xpm = (s0.xp + st1.xp).scalef(0.5);
        [f, f.cross(&xpm), tg.mv(&qm.mv(&m))]
    };
    (st1, out)
}

impl Element {
    /// Generalized spatial forces of the element (pairing with the nodal increments).
    ///
    /// `x0`: nodal positions at the last converged state; `u`: local unknowns, `stride` per node
    /// (Static/Eps: `[Δx, r]`; Eds: `[Δx^ij, r^ij, Δx^jf, r^jf]`); `out` gets, with the same layout,
    /// Static/Eps: `[f_x, f_r]`; Eds: `[f^ij_x, f^ij_r, f^jf_x, f^jf_r]`.
    pub(crate) fn forces<T: Real>(
        &self,
        law: &dyn ConstitutiveLaw,
        x0: &[V3],
        u: &[T],
        mode: Scheme,
        times: LawTimes,
        out: &mut [T],
    ) {
        let stride = mode.node_dofs();
        for o in out.iter_mut() {
            *o = T::c(0.0);
        }
        let nn = self.nodes.len();
        let beam_law = law;
        for gp in &self.gauss {
            let law = gp.law(beam_law);
            let mut xp0 = G3::<T>::zero();
            for (a, x) in x0.iter().enumerate().take(nn) {
                xp0 += G3::from_f(x).scalef(gp.dh[a]);
            }
            let st0 = GState {
                q: G33::from_f(&gp.q),
                kappa: G3::from_f(&gp.kappa),
                xp: xp0,
            };
            let stages: &[(usize, Stress)] = match mode {
                Scheme::Static => &[(0, Stress::Static)],
                Scheme::Eps => &[(0, Stress::Mid)],
                Scheme::Eds => &[(0, Stress::End), (6, Stress::Mid)],
            };
            let mut cur = st0;
            for &(off, stress) in stages {
                let mut r = G3::<T>::zero();
                let mut rp = G3::<T>::zero();
                let mut dxp = G3::<T>::zero();
                for a in 0..nn {
                    let b = a * stride + off;
                    let dx = G3::from_slice(&u[b..b + 3]);
                    let ra = G3::from_slice(&u[b + 3..b + 6]);
                    r += ra.scalef(gp.h[a]);
                    rp += ra.scalef(gp.dh[a]);
                    dxp += dx.scalef(gp.dh[a]);
                }
                let (st1, f) = gp_increment(law, gp, &cur, &r, &rp, &dxp, stress, times);
                for a in 0..nn {
                    let b = a * stride + off;
                    let (wh, wdh) = (gp.w * gp.h[a], gp.w * gp.dh[a]);
                    for i in 0..3 {
                        out[b + i] += f[0].0[i] * wdh;
                        out[b + 3 + i] += f[1].0[i] * wh + f[2].0[i] * wdh;
                    }
                }
                cur = st1;
            }
        }
    }

    /// Moves the stored Gauss-point states to the end of the converged increment and records strains
    /// and forces for output; time-dependent laws read `t_f`, the end of the increment.
    pub(crate) fn commit(
        &mut self,
        law: &dyn ConstitutiveLaw,
        x0: &[V3],
        u: &[f64],
        mode: Scheme,
        t_f: f64,
    ) {
        let stride = mode.node_dofs();
        let nn = self.nodes.len();
        let beam_law = law;
        for gp in self.gauss.iter_mut() {
            let point_law = gp.law.clone();
            let law = match &point_law {
                Some(l) => LawRef::Point(l.0.as_ref()),
                None => LawRef::Beam(beam_law),
            };
            let mut xp0 = G3::<f64>::zero();
            for (a, x) in x0.iter().enumerate().take(nn) {
                xp0 += G3::from_f(x).scalef(gp.dh[a]);
            }
            let mut cur = GState {
                q: G33::from_f(&gp.q),
                kappa: G3::from_f(&gp.kappa),
                xp: xp0,
            };
            let offs: &[usize] = if mode == Scheme::Eds { &[0, 6] } else { &[0] };
            for &off in offs {
                let mut r = G3::<f64>::zero();
                let mut rp = G3::<f64>::zero();
                let mut dxp = G3::<f64>::zero();
                for a in 0..nn {
                    let b = a * stride + off;
                    let ra = G3::from_slice(&u[b + 3..b + 6]);
                    r += ra.scalef(gp.h[a]);
                    rp += ra.scalef(gp.dh[a]);
                    dxp += G3::from_slice(&u[b..b + 3]).scalef(gp.dh[a]);
                }
                let (st1, _) =
                    gp_increment(law, gp, &cur, &r, &rp, &dxp, Stress::End, LawTimes::at(t_f));
                cur = st1;
            }
            gp.q = crate::math::rotation::orthonormalize(&cur.q.re());
            gp.kappa = cur.kappa.re();
            let e = strain_of(&cur, &gp.gamma_ref);
            gp.strain = V6::from_column_slice(&e);
            gp.force = law.forces_f64(&gp.strain, t_f);
        }
    }

    /// Strain energy `Σ_g w_g u(ε_g, t)` of the stored state at time `t`.
    pub(crate) fn strain_energy(&self, law: &dyn ConstitutiveLaw, t: f64) -> f64 {
        self.gauss
            .iter()
            .map(|g| g.w * g.law(law).energy(&g.strain, t))
            .sum()
    }
}
