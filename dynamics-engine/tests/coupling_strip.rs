//! The trapeze effect where it matters: `scenes/strip-trapeze.json`, a clamped thin steel strip
//! (50 x 2 mm, ν = 0) under a tip axial force T = 3e4 N and twisting moment M1 = 10 N·m, solved statically
//! with the trapeze law inside Newton (`inline`) and with `linear`. The references are closed forms, not
//! numbers of this code:
//! - linear: `κ1 = M1/GJ` (GJ = the section's K6[3][3], the only number taken from the section analysis);
//! - docs/theory/nonlinear-laws.md §3.4 (leading order): `M1 = (GJ + T·Ip/A) κ1 + c3 κ1³`, `Ip/A = (b² + t²)/12`,
//!   `c3 = E (b⁵t + bt⁵)/360` (free axial shortening);
//! - the same with the stretch term of the Green–Lagrange axial strain that §3.4 drops, i.e. the ν = 0 energy
//!   of docs/theory/nonlinear-laws.md, `Γ11 = s + ½ r² κ1²` with `s = γ11 + ½γ11²`, derived by hand:
//!   `F1 = (1 + γ11)(EA s + ½ E Ip κ1²) = T`, `M1 = GJ κ1 + E Ip s κ1 + ½ E I_rr κ1³`,
//!   `I_rr = (b⁵t + bt⁵)/80 + b³t³/72`.
mod common;
use common::{final_value, run_shipped_in_mode};
use test_support::temp_dir;

const E: f64 = 2.0e11;
const B: f64 = 0.05;
const T: f64 = 0.002;
const TENSION: f64 = 3.0e4;
const M1: f64 = 10.0;

/// The shipped scene of this test.
const SCENE: &str = "strip-trapeze.json";

#[test]
fn strip_twist_under_tension_follows_the_trapeze_closed_forms() {
    let dir = temp_dir("strip");
    let lin = run_shipped_in_mode(SCENE, "linear", dir.path());
    let inl = run_shipped_in_mode(SCENE, "inline", dir.path());
    let gj = inl.summary.coupling.as_ref().unwrap()["sections"][0]["timoshenko_stiffness_diagonal"]
        [3]
    .as_f64()
    .unwrap();
    let (kl, ki) = (final_value(&lin, "mid_k1"), final_value(&inl, "mid_k1"));
    let gi = final_value(&inl, "mid_e11");

    // linear: uniform twist M1/GJ (a straight beam under an axial moment and force), to round-off
    assert!(
        (kl - M1 / gj).abs() <= 1e-9 * kl,
        "linear {kl} vs {}",
        M1 / gj
    );

    let a = B * T;
    let ip = a * (B * B + T * T) / 12.0;
    let irr = (B.powi(5) * T + B * T.powi(5)) / 80.0 + B.powi(3) * T.powi(3) / 72.0;
    let c3 = E * (B.powi(5) * T + B * T.powi(5)) / 360.0;
    // §3.4 leading order, solved by fixed-point iteration (a contraction: c3 κ² ≪ GJ)
    let mut k34 = M1 / gj;
    for _ in 0..100 {
        k34 = M1 / (gj + TENSION * ip / a + c3 * k34 * k34);
    }
    // with the stretch term (module doc)
    let (mut k, mut g) = (k34, TENSION / (E * a));
    for _ in 0..200 {
        let s = TENSION / (E * a * (1.0 + g)) - 0.5 * ip * k * k / a;
        g = -1.0 + (1.0 + 2.0 * s).sqrt();
        k = M1 / (gj + E * ip * s + 0.5 * E * irr * k * k);
    }
    eprintln!(
        "strip: k1 linear {kl:.6e}, inline {ki:.6e} (ratio {:.4}); closed forms: §3.4 {k34:.6e} \
         (ratio {:.4}), with stretch {k:.6e}; γ11 inline {gi:.6e} vs {g:.6e}",
        ki / kl,
        k34 / kl
    );
    // the trapeze law at ν = 0 is this energy (docs/theory/nonlinear-laws.md; the prototype matched §3.4 to 1e-14);
    // what remains is the section's own warping terms at ν = 0, measured 3.4e-7: 1e-5 leaves margin
    assert!((ki - k).abs() <= 1e-5 * k, "inline {ki} vs closed form {k}");
    assert!(
        (gi - g).abs() <= 1e-5 * g,
        "γ11 inline {gi} vs closed form {g}"
    );
    // §3.4 drops the O(γ11) stretch terms: agreement to a few γ11 (γ11 ≈ 1.5e-3)
    assert!(
        (ki - k34).abs() <= 2.0 * g * k34,
        "inline {ki} vs §3.4 {k34}"
    );
    // the difference shown: the tension stiffens the twist by T·Ip/A ≈ 48 % of GJ
    assert!(ki < 0.7 * kl, "no trapeze stiffening: {ki} vs {kl}");
}
