//! Numerical stability of the linear analysis at the extremes users meet: sections from a tenth of a
//! millimetre to a hundred metres, moduli from foam (kPa) to ceramics (TPa), skin-to-core stiffness
//! contrasts up to 1e8, and thin walls meshed with elements of aspect ratio up to 100.
//!
//! References: dimensional analysis (exact scaling laws), the closed forms of a layered section with one
//! Poisson ratio, and the Saint-Venant series of a thin rectangle.
mod common;
use common::*;
use nalgebra::Matrix6;
use shared::{Material, Mesh};
use std::collections::BTreeMap;

use common::analyze_default as run;

/// A carbon-like ply with every modulus multiplied by `f` (Pa) and density `rho`.
fn ply(f: f64, rho: f64) -> Material {
    Material::Orthotropic {
        E1: 140.0 * f,
        E2: 10.0 * f,
        E3: 10.0 * f,
        G12: 5.0 * f,
        G13: 5.0 * f,
        G23: 3.6 * f,
        nu12: 0.3,
        nu13: 0.3,
        nu23: 0.4,
        rho,
    }
}

/// Asymmetric two-material 0.2 x 0.1 m section (lengths times `s`, moduli times `f`) with an off-axis ply
/// in three quadrants: every coupling of the 6x6 is nonzero and the centres are off the origin.
fn asymmetric(s: f64, f: f64) -> Mesh {
    let (iso, ply) = (iso(70.0 * f, 0.33, 2700.0), ply(f, 1600.0));
    quadrant_section(0.2 * s, 0.1 * s, Kind::Q8, iso, ply, (25.0, 40.0))
}

#[test]
fn length_and_modulus_scales_follow_dimensional_analysis() {
    // Lengths × s and moduli × f: with strains (γ11, 2γ12, 2γ13, κ1, κ2, κ3) in VABS order, a force row
    // carries length⁰ and a moment row length¹, so K_ij scales as f·s^(2 + p_i + p_j) (p = 0, 0, 0, 1, 1, 1)
    // and M_ij as s^(2 + p_i + p_j) (density unchanged); centres scale as s. Exact in exact arithmetic:
    // the discrete problem is the same one in other units. Tolerance 1e-11 of the diagonal scale: round-off
    // only (measured ≤ 5.5e-14 for stiffness, 1.9e-15 for mass); an absolute threshold anywhere in the
    // pipeline (pins, zero tests, validation) would show here.
    let p = [0, 0, 0, 1, 1, 1];
    let base = run(&asymmetric(1.0, 1e9));
    let k0 = k6(&base);
    let m0 = shared::matrix::mat6_to_na(&base.properties.mass_matrix);
    for (s, f) in [
        (1e-4, 1e9),
        (1e2, 1e9),
        (1.0, 1e3),
        (1.0, 1e12),
        (1e-4, 1e3),
        (1e2, 1e12),
    ] {
        let sec = run(&asymmetric(s, f));
        let law = |i: usize, j: usize| s.powi(2 + p[i] + p[j]);
        let k_want = Matrix6::from_fn(|i, j| k0[(i, j)] * f / 1e9 * law(i, j));
        let m_want = Matrix6::from_fn(|i, j| m0[(i, j)] * law(i, j));
        let dk = max_rel_diff(&k_want, &k6(&sec));
        let dm = max_rel_diff(
            &m_want,
            &shared::matrix::mat6_to_na(&sec.properties.mass_matrix),
        );
        assert!(
            dk < 1e-11,
            "s = {s:e}, f = {f:e}: stiffness off the scaling law by {dk:e}"
        );
        assert!(
            dm < 1e-11,
            "s = {s:e}, f = {f:e}: mass off the scaling law by {dm:e}"
        );
        let (p0, p1) = (&base.properties, &sec.properties);
        for (c0, c1) in [
            (p0.tension_center, p1.tension_center),
            (p0.shear_center, p1.shear_center),
            (p0.mass_center, p1.mass_center),
        ] {
            for k in 0..2 {
                assert!(
                    (c1[k] - s * c0[k]).abs() < 1e-9 * 0.2 * s,
                    "s = {s:e}, f = {f:e}: centre {c1:?} against {c0:?} scaled"
                );
            }
        }
        let dangle = (p0.principal_bending_angle_deg - p1.principal_bending_angle_deg).abs();
        assert!(dangle < 1e-7, "principal angle moved by {dangle:e} deg");
    }
}

#[test]
fn skin_core_contrasts_up_to_1e8_keep_the_layered_closed_forms() {
    // Sandwich 0.1 m wide: three layers stacked in x3 (bottom skin 4 mm, core 40 mm, top skin 8 mm),
    // skins E_s, core E_s/ratio, one ν.
    // With one Poisson ratio the 3-D solution of extension and bending has no interface stresses, so on a
    // mesh of parallelograms whose element edges follow the interfaces quadratic elements reproduce it:
    // EA = Σ E_k A_k, tension centre x3 = Σ E_k A_k c_k / EA, EI22 (about x2 through the tension centre,
    // κ2 bends in x3) = Σ E_k (b t_k³/12 + A_k (c_k − x3_tc)²), EI33 = Σ E_k t_k b³/12, mass Σ ρ_k A_k.
    // Unequal skins put the tension centre off the mid-plane. Tolerance 1e-10 relative: round-off only
    // (measured ≤ 1.1e-14 at every contrast, 1e3 to 1e8: the pinned Cholesky does not lose digits to it).
    let (b, tb, tc, tt) = (0.1, 0.004, 0.04, 0.008);
    let (es, rho_s, rho_c, nu) = (70e9, 2700.0, 40.0, 0.3);
    for ratio in [1e3, 1e6, 1e8] {
        let ec = es / ratio;
        let y0 = -0.5 * (tb + tc + tt);
        // Node rows placed exactly on the interfaces: 2 cells in the bottom skin, 6 in the core, 2 in
        // the top skin.
        let ys: Vec<f64> = {
            let mut v = Vec::new();
            let mut edge = |from: f64, t: f64, n: usize| {
                for k in 0..n {
                    v.push(from + t * k as f64 / n as f64);
                }
            };
            edge(y0, tb, 2);
            edge(y0 + tb, tc, 6);
            edge(y0 + tb + tc, tt, 2);
            v.push(y0 + tb + tc + tt);
            v
        };
        let mut mats = BTreeMap::new();
        mats.insert("skin".to_string(), iso(es, nu, rho_s));
        mats.insert("core".to_string(), iso(ec, nu, rho_c));
        // rect_with builds a uniform grid centred at the origin; map its rows onto `ys` afterwards.
        let h = tb + tc + tt;
        let ny = ys.len() - 1;
        let mut mesh = rect_with(b, h, 8, ny, Kind::Q8, mats, &|_, y| {
            // cell centre in the uniform grid: row index → layer
            let row = ((y + h / 2.0) / (h / ny as f64)).floor() as usize;
            let name = if row < 2 || row >= ny - 2 {
                "skin"
            } else {
                "core"
            };
            (name.to_string(), 0.0, 0.0)
        });
        for node in &mut mesh.nodes {
            // uniform rows (2 per cell for Q8) → the layered rows, midside rows halfway
            let r = (node[1] + h / 2.0) / (h / ny as f64);
            let (cell, frac) = (r.floor() as usize, r - r.floor());
            let cell = cell.min(ny - 1);
            let frac = if (r - ny as f64).abs() < 1e-9 {
                1.0
            } else {
                frac
            };
            node[1] = ys[cell] + frac * (ys[cell + 1] - ys[cell]);
        }
        drop_unused(&mut mesh);
        let sec = run(&mesh);
        let pr = &sec.properties;
        let layers = [
            (es, rho_s, tb, y0 + tb / 2.0),
            (ec, rho_c, tc, y0 + tb + tc / 2.0),
            (es, rho_s, tt, y0 + tb + tc + tt / 2.0),
        ];
        let ea: f64 = layers.iter().map(|l| l.0 * b * l.2).sum();
        let x3_tc = layers.iter().map(|l| l.0 * b * l.2 * l.3).sum::<f64>() / ea;
        let ei22: f64 = layers
            .iter()
            .map(|l| l.0 * (b * l.2.powi(3) / 12.0 + b * l.2 * (l.3 - x3_tc).powi(2)))
            .sum();
        let ei33: f64 = layers.iter().map(|l| l.0 * l.2 * b.powi(3) / 12.0).sum();
        let mass: f64 = layers.iter().map(|l| l.1 * b * l.2).sum();
        let k = &pr.classical_stiffness;
        assert!(rel(k[0][0], ea) < 1e-10, "ratio {ratio:e}: EA {}", k[0][0]);
        assert!(
            rel(pr.mass_per_length, mass) < 1e-12,
            "ratio {ratio:e}: mass"
        );
        assert!(
            (pr.tension_center[1] - x3_tc).abs() < 1e-10 * h
                && pr.tension_center[0].abs() < 1e-10 * h,
            "ratio {ratio:e}: tension centre {:?}, want x3 = {x3_tc:e}",
            pr.tension_center
        );
        // K(κ2, κ2) about the origin = EI22 about the tension centre + EA·x3_tc².
        let e22 = rel(k[2][2], ei22 + ea * x3_tc * x3_tc);
        let e33 = rel(k[3][3], ei33);
        assert!(e22 < 1e-10, "ratio {ratio:e}: EI22 rel. error {e22:e}");
        assert!(e33 < 1e-10, "ratio {ratio:e}: EI33 rel. error {e33:e}");
        // GJ has no closed form here, but must be positive and between the core-only and the
        // skin-material solid bounds.
        let gj = pr.timoshenko_stiffness[3][3];
        let g = |e: f64| e / (2.0 * (1.0 + nu));
        let j_solid = saint_venant_j(b, h);
        assert!(
            gj > g(ec) * j_solid && gj < g(es) * j_solid,
            "ratio {ratio:e}: GJ {gj:e}"
        );
    }
}

#[test]
fn a_thin_strip_meshed_with_high_aspect_elements_gives_the_saint_venant_torsion() {
    // 0.5 m x 0.5 mm strip (b/t = 1000), one or two Q8 elements through the thickness and 100 or 20
    // along the width: element aspect ratios 10:1 to 100:1. The interior warping of a thin strip
    // is x2·x3, which Q8 holds exactly and which alone gives G·b·t³/3; what coarse elements miss is the
    // end layer, the −0.630·t/b term of the series. Two theorems bound the answer: the displacement
    // method is stiffer than the exact solution (GJ ≥ the series), and x2·x3 is in the element space
    // (GJ ≤ G·b·t³/3, 6.30e-4 above the series). Measured 4.8e-4 … 6.0e-4 above the series. A solve
    // that lost digits to the 100:1 elements would leave that window.
    let (b, t) = (0.5, 0.5e-3);
    let (e, nu) = (70e9, 0.33);
    let gj_ref = e / (2.0 * (1.0 + nu)) * saint_venant_j(b, t);
    let bound = (b * t.powi(3) / 3.0) / saint_venant_j(b, t) - 1.0;
    for (nx, ny) in [(100, 1), (100, 2), (20, 1), (20, 2)] {
        let mut mesh = rect(b, t, nx, ny, Kind::Q8, iso(e, nu, 2700.0));
        drop_unused(&mut mesh);
        let sec = run(&mesh);
        let gj = sec.properties.timoshenko_stiffness[3][3];
        let err = (gj - gj_ref) / gj_ref;
        assert!(
            err > 0.0 && err <= bound,
            "{nx} x {ny} Q8 on b/t = 1000: GJ rel. error {err:e}, outside (0, {bound:e}]"
        );
    }
}
