//! The seed paper's Table 1 from its Table 2 (`seed/comprehensive-nonlinear-multibody-beams.txt`):
//! square bars, isotropic, ν = −0.28, 10 x 10 eight-node elements.
mod common;
use common::*;

/// Seed eq. (18): `J = b a³/3 − (64 a⁴/π⁵) Σ_{n≥0} tanh(k_n b/2)/(2n+1)⁵`, `k_n = (2n+1)π/a`, b ≥ a.
/// The seed's argument prints as "k_n b/2a"; read with k_n = (2n+1)π/a that would not be dimensionless,
/// so this is the dimensionless reading, the classical Saint-Venant series (it equals `saint_venant_j`,
/// which reproduces the §4.1 β table).
fn seed_eq18(a: f64, b: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let mut s = 0.0;
    for n in 0..2000 {
        let m = (2 * n + 1) as f64;
        let kn = m * pi / a;
        s += (kn * b / 2.0).tanh() / m.powi(5);
    }
    b * a.powi(3) / 3.0 - 64.0 * a.powi(4) / pi.powi(5) * s
}

fn check_bar(a: f64, e: f64, rho: f64, table1: [f64; 4]) {
    let nu = -0.28;
    let mesh = rect(a, a, 10, 10, Kind::Q8, iso(e, nu, rho));
    let s = analyze_default(&mesh);
    let k = k6(&s);
    let area = a * a;
    let (ea, ei, m) = (e * area, e * a.powi(4) / 12.0, rho * area);
    // Exact integrals of polynomials on the mesh: 1e-9 relative (round-off only).
    assert!(rel(k[(0, 0)], ea) < 1e-9, "EA {} vs {}", k[(0, 0)], ea);
    assert!(rel(k[(4, 4)], ei) < 1e-9, "EI22 {} vs {}", k[(4, 4)], ei);
    assert!(rel(k[(5, 5)], ei) < 1e-9, "EI33 {} vs {}", k[(5, 5)], ei);
    assert!(rel(s.properties.mass_per_length, m) < 1e-9);
    let a4 = a4(&s);
    assert!(rel(a4[(0, 0)], ea) < 1e-9 && rel(a4[(2, 2)], ei) < 1e-9);
    // Saint-Venant GJ, seed eq. (18): within 0.05 % on the 10x10 Q8 mesh.
    let g = e / (2.0 * (1.0 + nu));
    let gj = g * seed_eq18(a, a);
    assert!(rel(k[(3, 3)], gj) < 5e-4, "GJ {} vs {}", k[(3, 3)], gj);
    // They round to Table 1 (2 significant digits): EA, EI, GJ, m.
    for (got, want) in [
        (ea, table1[0]),
        (ei, table1[1]),
        (k[(3, 3)], table1[2]),
        (m, table1[3]),
    ] {
        assert_sig(got, want, 2, "Table 1");
    }
    println!(
        "a = {a}: EA = {:.6e}, EI = {:.6e}, GJ = {:.6e} (series {:.6e}, rel {:.2e}), m = {:.6}",
        k[(0, 0)],
        k[(4, 4)],
        k[(3, 3)],
        gj,
        rel(k[(3, 3)], gj),
        m
    );
}

#[test]
fn seed_bar1_table1_from_table2() {
    // Table 1 bar 1: EA = 40 MN, EI = 0.24 MN m², GJ = 0.28 MN m², m = 3.2 kg/m.
    check_bar(0.26833, 555.55556e6, 44.44444, [40e6, 0.24e6, 0.28e6, 3.2]);
}

#[test]
fn seed_bars2_3_table1_from_table2() {
    // Table 1 bars 2 & 3: EA = 40 MN, EI = 24 kN m², GJ = 28 kN m², m = 1.6 kg/m.
    check_bar(0.08485, 5555.55556e6, 222.2222, [40e6, 24e3, 28e3, 1.6]);
}

#[test]
fn seed_bar1_gj_converges_at_the_q8_rate() {
    // Q8 (quadratic serendipity): energy error O(h^4) for a smooth warping; the square's torsion warping
    // is smooth enough at convex corners, so the measured order must be close to 4 (asserted > 3.5).
    let (a, e, nu) = (0.26833, 555.55556e6, -0.28);
    let gj = e / (2.0 * (1.0 + nu)) * seed_eq18(a, a);
    let mut errs = Vec::new();
    for n in [2usize, 4, 8, 16] {
        let mesh = rect(a, a, n, n, Kind::Q8, iso(e, nu, 1.0));
        let k = k6(&analyze_default(&mesh));
        let err = (k[(3, 3)] - gj) / gj;
        assert!(
            err > 0.0,
            "displacement FE overestimates torsional stiffness"
        );
        errs.push(err);
    }
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!(
            "GJ rel. error {:.3e} -> {:.3e}: measured order {order:.2}",
            w[0], w[1]
        );
    }
    let last = (errs[2] / errs[3]).log2();
    assert!(last > 3.5, "measured order {last}");
}
