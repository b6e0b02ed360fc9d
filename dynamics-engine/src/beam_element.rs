//! Geometrically exact (Timoshenko–Reissner) beam element with incremental interpolation of the nodal
//! Cayley increments and stored quadrature-point triads and curvatures (dynamics-schemes.md §3.1–§3.2).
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

use nalgebra::{Matrix3, Vector3};
use vamflex_law::ConstitutiveLaw;

use crate::assembly::Mode;
use crate::autodiff::{Real, G3, G33};
use crate::interpolation::{gauss, lagrange};
use crate::model::{
    check_mass, Beam, BeamGeometry, BeamHandle, BeamId, BeamSpec, DynError, Model, Node, NodeId,
    SectionState, M3, M6, V3, V6,
};
use crate::rotation::{cay_g, curvature_operator_g};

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
pub(crate) struct PointLaw(pub Arc<dyn ConstitutiveLaw>);

impl std::fmt::Debug for PointLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("PointLaw")
    }
}

/// One beam element.
#[derive(Debug, Clone)]
pub(crate) struct Element {
    pub beam: usize,
    pub nodes: Vec<usize>,
    pub gauss: Vec<GaussPoint>,
}

fn frame_of(geom: &BeamGeometry, s: f64) -> (V3, M3) {
    match geom {
        BeamGeometry::Straight { start, end, e2 } => {
            let e1 = (end - start).normalize();
            let e2 = (e2 - e1 * e1.dot(e2)).normalize();
            let e3 = e1.cross(&e2);
            (start + e1 * s, Matrix3::from_columns(&[e1, e2, e3]))
        }
        BeamGeometry::CircularArc {
            start,
            tangent,
            toward_center,
            radius,
            ..
        } => {
            let t0 = tangent.normalize();
            let n0 = (toward_center - t0 * t0.dot(toward_center)).normalize();
            let b = t0.cross(&n0);
            let a = s / radius;
            let e1 = t0 * a.cos() + n0 * a.sin();
            let e2 = -t0 * a.sin() + n0 * a.cos();
            let x = start + (t0 * a.sin() + n0 * (1.0 - a.cos())) * *radius;
            (x, Matrix3::from_columns(&[e1, e2, b]))
        }
        BeamGeometry::Curve { frame, .. } => frame(s),
    }
}

fn bad(name: &str, field: &str, why: &str) -> DynError {
    DynError::input(format!("beam '{name}'.{field}"), why)
}

/// Builds nodes and elements of a beam (see `Model::add_beam`).
pub(crate) fn add_beam(model: &mut Model, spec: BeamSpec) -> Result<BeamHandle, DynError> {
    let name = spec.name.clone();
    if spec.n_elements == 0 {
        return Err(bad(&name, "n_elements", "must be at least 1"));
    }
    let length = match &spec.geometry {
        BeamGeometry::Straight { start, end, e2 } => {
            if !(start.iter().chain(end.iter()).chain(e2.iter())).all(|x| x.is_finite()) {
                return Err(bad(&name, "geometry", "not finite"));
            }
            let l = (end - start).norm();
            let e1 = (end - start) / l.max(1e-300);
            if (e2 - e1 * e1.dot(e2)).norm() < 1e-9 * e2.norm().max(1e-300) || e2.norm() == 0.0 {
                return Err(bad(
                    &name,
                    "geometry.e2",
                    "parallel to the beam axis or zero",
                ));
            }
            l
        }
        BeamGeometry::CircularArc {
            start,
            tangent,
            toward_center,
            radius,
            angle,
        } => {
            if !(start
                .iter()
                .chain(tangent.iter())
                .chain(toward_center.iter()))
            .all(|x| x.is_finite())
                || !radius.is_finite()
                || !angle.is_finite()
            {
                return Err(bad(&name, "geometry", "not finite"));
            }
            if *radius <= 0.0 {
                return Err(bad(&name, "geometry.radius", "must be positive"));
            }
            let t = tangent.normalize();
            if tangent.norm() == 0.0 || (toward_center - t * t.dot(toward_center)).norm() < 1e-12 {
                return Err(bad(
                    &name,
                    "geometry",
                    "tangent zero or parallel to toward_center",
                ));
            }
            radius * angle
        }
        BeamGeometry::Curve { length, .. } => *length,
    };
    if !length.is_finite() || length <= 0.0 || length < 1e-12 {
        return Err(bad(&name, "geometry", "zero-length beam"));
    }
    check_mass(&spec.mass, &format!("beam '{name}'.mass"))?;
    let k0 = spec.law.tangent(&V6::zeros());
    if k0.iter().any(|x| !x.is_finite()) {
        return Err(bad(&name, "stiffness", "not finite"));
    }
    if (k0 - k0.transpose()).norm() > 1e-9 * k0.norm() {
        return Err(bad(&name, "stiffness", "not symmetric"));
    }
    if k0.symmetric_eigenvalues().iter().any(|&e| e <= 0.0) || k0.cholesky().is_none() {
        return Err(bad(&name, "stiffness", "not positive definite"));
    }

    let nn = spec.order.nodes_per_element();
    let n_nodes = spec.n_elements * (nn - 1) + 1;
    let le = length / spec.n_elements as f64;
    let ds = le / (nn - 1) as f64;
    let beam_idx = model.beams.len();
    let first = model.nodes.len();
    let mut node_ids = Vec::with_capacity(n_nodes);
    let mut node_s = Vec::with_capacity(n_nodes);
    for k in 0..n_nodes {
        let s = k as f64 * ds;
        let (x, q) = frame_of(&spec.geometry, s);
        if x.iter().chain(q.iter()).any(|v| !v.is_finite())
            || (q.transpose() * q - Matrix3::identity()).norm() > 1e-8
        {
            return Err(bad(
                &name,
                "geometry",
                "curve frame is not finite or not orthonormal",
            ));
        }
        model.nodes.push(Node {
            name: format!("{name}#{k}"),
            x,
            q,
            nu: V6::zeros(),
            acc: V6::zeros(),
            mass: M6::zeros(),
        });
        node_ids.push(NodeId(first + k));
        node_s.push(s);
    }
    // Reduced integration: nn - 1 Gauss points; lumped mass from the exact integral of h_k.
    let (gx, gw) = gauss(nn - 1);
    let (mx, mw) = gauss(nn);
    let jac = le / 2.0;
    let mut elements = Vec::with_capacity(spec.n_elements);
    for e in 0..spec.n_elements {
        let nodes: Vec<usize> = (0..nn).map(|a| first + e * (nn - 1) + a).collect();
        let s0 = e as f64 * le;
        for (xi, w) in mx.iter().zip(&mw) {
            let (h, _) = lagrange(nn, *xi);
            for (a, &nd) in nodes.iter().enumerate() {
                model.nodes[nd].mass += spec.mass * (h[a] * w * jac);
            }
        }
        let mut gps = Vec::with_capacity(gx.len());
        for (xi, w) in gx.iter().zip(&gw) {
            let (h, dhx) = lagrange(nn, *xi);
            let dh: Vec<f64> = dhx.iter().map(|d| d / jac).collect();
            let s = s0 + (xi + 1.0) * jac;
            let (_, q) = frame_of(&spec.geometry, s);
            let xp: V3 = nodes
                .iter()
                .enumerate()
                .map(|(a, &nd)| model.nodes[nd].x * dh[a])
                .sum();
            let gamma_ref = q.transpose() * xp - Vector3::x();
            gps.push(GaussPoint {
                s,
                w: w * jac,
                h,
                dh,
                q,
                kappa: V3::zeros(),
                gamma_ref,
                strain: V6::zeros(),
                force: spec.law.forces(&V6::zeros()),
                law: None,
            });
        }
        elements.push(model.elements.len());
        model.elements.push(Element {
            beam: beam_idx,
            nodes,
            gauss: gps,
        });
    }
    model.beams.push(Beam {
        name,
        law: spec.law.clone(),
        elements,
        length,
    });
    Ok(BeamHandle {
        id: BeamId(beam_idx),
        start: node_ids[0],
        end: node_ids[n_nodes - 1],
        nodes: node_ids,
        node_s,
        length,
    })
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
    law: &dyn ConstitutiveLaw,
    gp: &GaussPoint,
    s0: &GState<T>,
    r: &G3<T>,
    rp: &G3<T>,
    dxp: &G3<T>,
    stress: Stress,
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
                let f = T::law_forces(law, &et);
                for i in 0..6 {
                    sg[i] += f[i] * 0.5;
                }
            }
            sg
        }
        // the EDS i→j state j lies at t_i: a time-dependent law reads t_i there (`model::LawClock`)
        Stress::End => crate::model::in_jump_stage(true, || T::law_forces(law, &e1)),
        Stress::Static => T::law_forces(law, &e1),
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
        mode: Mode,
        out: &mut [T],
    ) {
        let stride = mode.node_dofs();
        for o in out.iter_mut() {
            *o = T::c(0.0);
        }
        let nn = self.nodes.len();
        let beam_law = law;
        for gp in &self.gauss {
            let law = gp.law.as_ref().map_or(beam_law, |l| l.0.as_ref());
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
                Mode::Static => &[(0, Stress::Static)],
                Mode::Eps => &[(0, Stress::Mid)],
                Mode::Eds => &[(0, Stress::End), (6, Stress::Mid)],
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
                let (st1, f) = gp_increment(law, gp, &cur, &r, &rp, &dxp, stress);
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
    /// and forces for output.
    pub(crate) fn commit(&mut self, law: &dyn ConstitutiveLaw, x0: &[V3], u: &[f64], mode: Mode) {
        let stride = mode.node_dofs();
        let nn = self.nodes.len();
        let beam_law = law;
        for gp in self.gauss.iter_mut() {
            let point_law = gp.law.clone();
            let law = point_law.as_ref().map_or(beam_law, |l| l.0.as_ref());
            let mut xp0 = G3::<f64>::zero();
            for (a, x) in x0.iter().enumerate().take(nn) {
                xp0 += G3::from_f(x).scalef(gp.dh[a]);
            }
            let mut cur = GState {
                q: G33::from_f(&gp.q),
                kappa: G3::from_f(&gp.kappa),
                xp: xp0,
            };
            let offs: &[usize] = if mode == Mode::Eds { &[0, 6] } else { &[0] };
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
                let (st1, _) = gp_increment(law, gp, &cur, &r, &rp, &dxp, Stress::End);
                cur = st1;
            }
            gp.q = crate::rotation::orthonormalize(&cur.q.re());
            gp.kappa = cur.kappa.re();
            let e = strain_of(&cur, &gp.gamma_ref);
            gp.strain = V6::from_column_slice(&e);
            gp.force = law.forces(&gp.strain);
        }
    }

    /// Strain energy `Σ_g w_g u(ε_g)` of the stored state.
    pub(crate) fn strain_energy(&self, law: &dyn ConstitutiveLaw) -> f64 {
        self.gauss
            .iter()
            .map(|g| {
                g.w * g
                    .law
                    .as_ref()
                    .map_or(law, |l| l.0.as_ref())
                    .energy(&g.strain)
            })
            .sum()
    }
}

impl Model {
    /// Gives every Gauss point of `beam` its own law (`laws` in the order of [`Model::beam_sections`]),
    /// replacing the beam's law there; `None` restores the beam's law everywhere.
    pub fn set_point_laws(
        &mut self,
        beam: BeamId,
        laws: Option<Vec<Arc<dyn ConstitutiveLaw>>>,
    ) -> Result<(), DynError> {
        let b = self
            .beams
            .get(beam.0)
            .ok_or_else(|| DynError::input(format!("beam {}", beam.0), "unknown beam"))?;
        let n: usize = b
            .elements
            .iter()
            .map(|&e| self.elements[e].gauss.len())
            .sum();
        if let Some(l) = &laws {
            if l.len() != n {
                return Err(DynError::input(
                    format!("beam '{}' point laws", b.name),
                    format!("{} laws for {n} Gauss points", l.len()),
                ));
            }
        }
        let mut k = 0;
        for &e in &b.elements.clone() {
            for gp in self.elements[e].gauss.iter_mut() {
                gp.law = laws.as_ref().map(|l| PointLaw(l[k].clone()));
                k += 1;
            }
        }
        Ok(())
    }

    /// Sectional states at the Gauss points of a beam, ordered by arclength.
    pub fn beam_sections(&self, beam: BeamId) -> Vec<SectionState> {
        let Some(b) = self.beams.get(beam.0) else {
            return Vec::new();
        };
        b.elements
            .iter()
            .flat_map(|&e| self.elements[e].gauss.iter())
            .map(|g| SectionState {
                s: g.s,
                strain: g.strain,
                force: g.force,
            })
            .collect()
    }

    /// Sectional state at reference arclength `s` of a beam: Lagrange interpolation (or extrapolation,
    /// e.g. to the root) of the Gauss-point values of the element containing `s`. With reduced
    /// integration the Gauss values are the accurate ones; a linear element gives its constant value.
    pub fn section_at(&self, beam: BeamId, s: f64) -> Result<SectionState, DynError> {
        let b = self
            .beams
            .get(beam.0)
            .ok_or_else(|| DynError::input(format!("beam {}", beam.0), "unknown beam"))?;
        if !(s.is_finite() && s >= -1e-12 && s <= b.length * (1.0 + 1e-12)) {
            return Err(DynError::input(
                format!("beam '{}' station", b.name),
                format!("s = {s} outside [0, {}]", b.length),
            ));
        }
        let ne = b.elements.len();
        let le = b.length / ne as f64;
        let ie = ((s / le).floor() as usize).min(ne - 1);
        let el = &self.elements[b.elements[ie]];
        let mut strain = V6::zeros();
        let mut force = V6::zeros();
        for (i, gi) in el.gauss.iter().enumerate() {
            let mut l = 1.0;
            for (j, gj) in el.gauss.iter().enumerate() {
                if i != j {
                    l *= (s - gj.s) / (gi.s - gj.s);
                }
            }
            strain += gi.strain * l;
            force += gi.force * l;
        }
        Ok(SectionState { s, strain, force })
    }

    /// Beam strain energy (J).
    pub fn strain_energy(&self) -> f64 {
        self.elements
            .iter()
            .map(|e| e.strain_energy(self.beams[e.beam].law.as_ref()))
            .sum()
    }
}

#[allow(dead_code)]
pub(crate) fn law_of(model: &Model, el: &Element) -> Arc<dyn ConstitutiveLaw> {
    model.beams[el.beam].law.clone()
}
