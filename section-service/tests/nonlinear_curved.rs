//! The nonlinear laws of initially twisted and curved sections (`docs/theory/nonlinear-laws.md` §2.6)
//! against references the code does not produce: the helical-fibre model of the pretwisted thin strip
//! (every fibre a helix of the pretwist, stretched and twisted further; Rosen; Krenk 1983), exact in
//! both the pretwist `k1` and the twist `κ1`; and the curved linear analysis solved exactly in `k`
//! (docs/theory/section-analysis.md §2.13), which the exact law's small-strain stiffness must reproduce.
mod nonlinear_common;
use nalgebra::Vector6;
use nonlinear_common::*;
use section_service::nonlinear::{exact_solver, trapeze_law};
use section_service::Section;
use shared::api::{CurvatureSolve, SectionOptions};
use shared::recovery::{RecoverInput, RecoverOutput, RecoveryModel};
use shared::{InitialCurvature, Mesh};
use vamflex_law::ConstitutiveLaw;

fn with_k(mesh: &Mesh, k1: f64, k2: f64, k3: f64) -> Mesh {
    let mut m = mesh.clone();
    m.initial_curvature = Some(InitialCurvature { k1, k2, k3 });
    m
}

/// The analysis with the curved classical problem solved exactly in `k`.
fn analyze_exact(mesh: &Mesh) -> Section {
    let options = SectionOptions {
        curvature: CurvatureSolve::Exact,
    };
    section_service::analyze(mesh, &options).unwrap()
}

/// Composite Simpson rule with `n` (even) intervals.
fn simpson(a: f64, b: f64, n: usize, f: impl Fn(f64) -> f64) -> f64 {
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        let x = a + h * i as f64;
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
    }
    s * h / 3.0
}

/// The helical-fibre strip `b × t` (modulus `e`, ν = 0) with pretwist `k`: a fibre at distance `x` from
/// the axis has the stretch `λ = √((1 + γ11)² + (k + κ1)² x²) / √(1 + k² x²)`, its Green strain is
/// `ε = ½(λ² − 1)`, and the energy per unit length is `½ E t ∫ ε² dx` (the fibre's reference volume per
/// unit axial length is `t dx` for a pure twist rate) plus the Saint-Venant `½ GJ κ1²`, left out here:
/// it is linear in the forces and cancels from the nonlinear parts compared. Returns `(N, M1)` without
/// the `GJ κ1` term, and their linear parts `H (γ11, κ1)` with `H` the model's Hessian at zero.
struct HelicalStrip {
    b: f64,
    t: f64,
    e: f64,
    k: f64,
}

impl HelicalStrip {
    fn integrate(&self, f: impl Fn(f64) -> f64) -> f64 {
        self.t * self.e * simpson(-self.b / 2.0, self.b / 2.0, 4000, f)
    }

    fn forces(&self, g: f64, kap: f64) -> [f64; 2] {
        let k = self.k;
        let eps = |x: f64| {
            let s = 1.0 + k * k * x * x;
            (((1.0 + g).powi(2) + (k + kap).powi(2) * x * x) / s - 1.0) / 2.0
        };
        let n = self.integrate(|x| eps(x) * (1.0 + g) / (1.0 + k * k * x * x));
        let m = self.integrate(|x| eps(x) * (k + kap) * x * x / (1.0 + k * k * x * x));
        [n, m]
    }

    fn linear(&self, g: f64, kap: f64) -> [f64; 2] {
        let k = self.k;
        let w = |x: f64| 1.0 / (1.0 + k * k * x * x).powi(2);
        let h11 = self.integrate(w);
        let h14 = self.integrate(|x| k * x * x * w(x));
        let h44 = self.integrate(|x| k * k * x.powi(4) * w(x));
        [h11 * g + h14 * kap, h14 * g + h44 * kap]
    }

    /// The cubic energy along `(γ11, κ1)`: with `a = 2γ11 + 2kκ1x²`, `c = γ11² + κ1²x²`,
    /// `s = 1 + k²x²`, `ε = (a + c)/(2s)` and the cubic part of `½Eε²` is `E a c/(4s²)`.
    fn cubic_energy(&self, g: f64, kap: f64) -> f64 {
        let k = self.k;
        self.integrate(|x| {
            let s = 1.0 + k * k * x * x;
            (2.0 * g + 2.0 * k * kap * x * x) * (g * g + kap * kap * x * x) / (4.0 * s * s)
        })
    }
}

const B: f64 = 1.0;
const T: f64 = 0.02;
const E: f64 = 70e9;

fn strip_mesh() -> Mesh {
    rect_mesh(B, T, 100, 2, iso(E, 0.0))
}

/// The `exact` law of the pretwisted strip (b/t = 50, ν = 0) against the helical-fibre model on a
/// ladder of pretwist `k1·b/2`, twist `κ1·b/2` and stretch `γ11`: the nonlinear parts of `N` and `M1`
/// (the forces minus their linear parts, so the Saint-Venant `GJ` drops out) agree to the model's
/// `O((t/b)²)` neglect (the thin-strip closed forms of the straight case differ by 1–2 % at t/b = 0.05;
/// here t/b = 0.02; measured at most 0.73 %, growing with the pretwist as in the linear check), asserted 1 %; the `k1 = 0` rung is the straight strip of §3.4.
#[test]
fn exact_law_of_the_pretwisted_strip_follows_the_helical_fibre_model() {
    let mesh = strip_mesh();
    let mut worst: f64 = 0.0;
    for k_half in [0.0, 0.05, 0.1, 0.2] {
        let k = 2.0 * k_half / B;
        let section = if k == 0.0 {
            analyze_exact(&mesh)
        } else {
            analyze_exact(&with_k(&mesh, k, 0.0, 0.0))
        };
        let solver = exact_solver(&section).unwrap();
        let k6 = shared::matrix::mat6_to_na(&section.properties.timoshenko_stiffness);
        let model = HelicalStrip {
            b: B,
            t: T,
            e: E,
            k,
        };
        for kap_half in [0.05, 0.1] {
            let kap = 2.0 * kap_half / B;
            for g in [0.0, 1e-3] {
                let e = Vector6::new(g, 0.0, 0.0, kap, 0.0, 0.0);
                let f = solver.solve(&e, None, false).unwrap().forces;
                let fl = k6 * e;
                let [n, m] = model.forces(g, kap);
                let [nl, ml] = model.linear(g, kap);
                let (dn, dm) = (f[0] - fl[0], f[3] - fl[3]);
                let (rn, rm) = (n - nl, m - ml);
                let err_n = (dn - rn).abs() / rn.abs();
                let err_m = (dm - rm).abs() / rm.abs();
                println!(
                    "k1 b/2 {k_half}, κ1 b/2 {kap_half}, γ11 {g:.0e}: ΔN exact {dn:.6e} helical {rn:.6e} ({err_n:.2e}); \
                     ΔM1 exact {dm:.6e} helical {rm:.6e} ({err_m:.2e})"
                );
                assert!(
                    err_n < 1e-2 && err_m < 1e-2,
                    "k1 b/2 {k_half}, κ1 b/2 {kap_half}, γ11 {g}"
                );
                worst = worst.max(err_n).max(err_m);
                // the whole forces, with the Saint-Venant GJ of the rectangle series (b/t = 50: β = 0.329132)
                let gj = E / 2.0 * 0.329132 * B * T.powi(3);
                let m_total = m + gj * kap;
                assert!(
                    (f[3] - m_total).abs() < 1e-2 * m_total.abs(),
                    "M1 {} vs helical + GJ κ1 {m_total}",
                    f[3]
                );
                assert!((f[0] - n).abs() < 1e-2 * n.abs().max(1e-3 * E * B * T));
            }
        }
    }
    println!("largest relative difference of the nonlinear parts: {worst:.3e}");
}

/// Odd part of an energy along `±s·d`, Richardson-eliminated: the cubic coefficient along `d`.
fn cubic_coefficient(u: impl Fn(&Vector6<f64>) -> f64, d: &Vector6<f64>, s: f64) -> f64 {
    let odd = |s: f64| (u(&(d * s)) - u(&(-d * s))) / (2.0 * s * s * s);
    (4.0 * odd(s / 2.0) - odd(s)) / 3.0
}

/// `trapeze` carries the cubic energy of the curved kinematics exactly (its `dT` is built from it) and
/// the straight quartic: on the pretwisted strip its cubic coefficient along (γ11, κ1) directions is
/// the `exact` law's to 1e-4, and the helical-fibre model's to its `O((t/b)²)` (2 %); and the cubic
/// coefficient depends on the pretwist (the `2kκ1x²·κ1²x²` term), which the straight tensor missed.
#[test]
fn trapeze_of_the_pretwisted_strip_carries_the_curved_cubic_energy() {
    let mesh = strip_mesh();
    let k_half = 0.2;
    let k = 2.0 * k_half / B;
    let section = analyze_exact(&with_k(&mesh, k, 0.0, 0.0));
    let law = trapeze_law(&section).unwrap();
    let solver = exact_solver(&section).unwrap();
    let model = HelicalStrip {
        b: B,
        t: T,
        e: E,
        k,
    };
    for (g, kap) in [(0.0, 1.0), (1.0, 0.0), (0.02, 0.2), (-0.02, 0.2)] {
        let d = Vector6::new(g, 0.0, 0.0, kap, 0.0, 0.0);
        let s = 2e-2;
        let ct = cubic_coefficient(|e| law.energy(e), &d, s);
        let ce = cubic_coefficient(|e| solver.solve(e, None, false).unwrap().energy, &d, s);
        let ch = model.cubic_energy(g, kap);
        println!(
            "direction ({g}, {kap}): cubic trapeze {ct:.8e}, exact {ce:.8e}, helical {ch:.8e}"
        );
        assert!((ct - ce).abs() < 1e-4 * ce.abs(), "trapeze vs exact");
        assert!((ct - ch).abs() < 2e-2 * ch.abs(), "trapeze vs helical");
    }
    // the pretwist's own cubic term: along pure twist the helical cubic energy is E t ∫ k x² κ1³ x²/(2s²)
    // dx, absent for the straight strip (odd in κ1 only through k)
    let straight = trapeze_law(&analyze_exact(&mesh)).unwrap();
    let d = Vector6::new(0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
    let c0 = cubic_coefficient(|e| straight.energy(e), &d, 2e-2);
    let ck = cubic_coefficient(|e| law.energy(e), &d, 2e-2);
    println!("pure twist cubic: straight {c0:.3e}, pretwisted {ck:.6e}");
    assert!(c0.abs() < 1e-6 * ck.abs());
}

/// A curved bar (k3; the rectangle `h × w` bent in its plane, ν = 0.3) with its classical problem solved
/// exactly in `k`: the exact law's own small-strain stiffness, the uniform-strain Hessian `H_NL` of its
/// curved energy, has the classical block of the curved linear analysis (`curved_classical`, a different
/// solver: conjugate gradients on the curved operators), to the solvers' tolerance; and the law's tangent
/// at a small tension is `K6` plus the trapeze-size term only.
#[test]
fn curved_bar_small_strain_tangent_is_the_curved_linear_stiffness() {
    let (h, w) = (0.2, 0.1);
    let mesh = with_k(&rect_mesh(h, w, 12, 6, iso(2.0e11, 0.3)), 0.0, 0.0, 0.6 / h);
    let section = analyze_exact(&mesh);
    let cc = section.curved_classical().unwrap().unwrap();
    let solver = exact_solver(&section).unwrap();
    let hnl = solver.h_nl();
    let idx = [0, 3, 4, 5];
    let mut worst: f64 = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            let scale = (cc.stiffness[(i, i)] * cc.stiffness[(j, j)]).sqrt();
            let d = (hnl[(idx[i], idx[j])] - cc.stiffness[(i, j)]).abs() / scale;
            worst = worst.max(d);
        }
    }
    println!("H_NL classical block vs curved classical stiffness: {worst:.3e}");
    assert!(worst < 1e-8, "{worst}");
    // the curvature matters at this k: the straight analysis' classical stiffness is visibly different
    let straight = rect_section(h, w, 12, 6, iso(2.0e11, 0.3));
    let a_straight = shared::matrix::mat4_to_na(&straight.properties.classical_stiffness);
    assert!(
        (a_straight[(0, 3)] - cc.stiffness[(0, 3)]).abs()
            > 1e-2 * cc.stiffness[(0, 0)].sqrt() * cc.stiffness[(3, 3)].sqrt()
    );
    // tangent under a small tension: K6 + O(γ11) (the trapeze-size change), never the straight one
    let k6 = shared::matrix::mat6_to_na(&section.properties.timoshenko_stiffness);
    let g = 1e-6;
    let kt = solver
        .solve(&Vector6::new(g, 0.0, 0.0, 0.0, 0.0, 0.0), None, true)
        .unwrap()
        .tangent
        .unwrap();
    let diff = (kt - k6).amax() / k6.amax();
    println!("|K(γ11 = 1e-6) − K6| / max K6 = {diff:.3e}");
    assert!(diff < 1e-5);
}

fn recover_at(s: &Section, e: [f64; 6], model: RecoveryModel) -> RecoverOutput {
    section_service::recover(
        s,
        &RecoverInput {
            model,
            strains: Some(e),
            ..Default::default()
        },
    )
    .unwrap_or_else(|err| panic!("{err}"))
}

/// Largest resultant error of a field relative to the largest force (forces) or moment (moments).
fn resultant_error(out: &RecoverOutput) -> f64 {
    let (r, f) = (out.resultants(), out.forces);
    let fmax = f[..3].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mmax = f[3..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (0..6)
        .map(|i| (r[i] - f[i]).abs() / if i < 3 { fmax } else { mmax })
        .fold(0.0, f64::max)
}

/// The `exact` field of the pretwisted strip under tension and twist: its resultants `∫ P e1 dA`,
/// `∫ y × P e1 dA` are the curved exact law's forces to 1e-6 (the envelope theorem, as for the straight
/// field; the linear correction vanishes for this state), and the Green strain along each point's
/// reference fibre `τ = g1/|g1|` is the helical model's `ε = ½(λ² − 1)` up to the in-plane warping's
/// share (the straight strip's `½κ1²·2r·|w|`), asserted 1e-3 of the peak.
#[test]
fn exact_field_of_the_pretwisted_strip_integrates_to_the_law_and_follows_the_helices() {
    let k = 2.0 * 0.1 / B;
    let s = analyze_exact(&with_k(&strip_mesh(), k, 0.0, 0.0));
    let (g, kap) = (1e-3, 2.0 * 0.1 / B);
    let out = recover_at(&s, [g, 0.0, 0.0, kap, 0.0, 0.0], RecoveryModel::Exact);
    assert_eq!(out.model, RecoveryModel::Exact);
    let err = resultant_error(&out);
    println!("pretwisted strip, exact field: resultants vs law {err:.3e}");
    assert!(err < 1e-6, "{err}");
    let law = exact_solver(&s)
        .unwrap()
        .solve(&Vector6::new(g, 0.0, 0.0, kap, 0.0, 0.0), None, false)
        .unwrap()
        .forces;
    for (a, b) in law.iter().zip(&out.forces) {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0));
    }
    let eps = |x: f64| {
        let s = 1.0 + k * k * x * x;
        (((1.0 + g).powi(2) + (k + kap).powi(2) * x * x) / s - 1.0) / 2.0
    };
    let peak = eps(B / 2.0);
    let mut worst: f64 = 0.0;
    for el in &out.elements {
        for p in &el.gauss_points {
            let [x2, x3] = p.position;
            let tau = nalgebra::Vector3::new(1.0, -k * x3, k * x2).normalize();
            let v = p.strain_beam;
            let m = nalgebra::Matrix3::new(
                v[0],
                0.5 * v[5],
                0.5 * v[4],
                0.5 * v[5],
                v[1],
                0.5 * v[3],
                0.5 * v[4],
                0.5 * v[3],
                v[2],
            );
            let ef = tau.dot(&(m * tau));
            worst = worst.max((ef - eps(x2)).abs() / peak);
        }
    }
    println!("fibre Green strain vs helical model: {worst:.3e} of the peak");
    assert!(worst < 1e-3, "{worst}");
}

/// The `exact` field of a curved bar (k3, ν = 0.3) at a general state with all six strains: the
/// resultants equal the law's forces to the size of the linear correction's second-order moment arm
/// (`y` instead of `x`; the straight field's 6e-5 on a coupled section), asserted 5e-4; the forces
/// `F1..F3` to 1e-9. The `trapeze` field of the same state integrates to the trapeze law's forces
/// (with its `correction_forces`, now carrying the curved cubic terms) to 1e-9.
#[test]
fn curved_bar_fields_integrate_to_their_laws() {
    let (h, w) = (0.2, 0.1);
    let s = analyze_exact(&with_k(
        &rect_mesh(h, w, 12, 6, iso(2.0e11, 0.3)),
        0.5,
        0.8,
        0.6 / h,
    ));
    let r = (h * h + w * w).sqrt() / 2.0;
    let e = [2e-3, 5e-4, -4e-4, 2e-3 / r, -1e-3 / r, 3e-3 / r];
    let out = recover_at(&s, e, RecoveryModel::Exact);
    assert_eq!(out.model, RecoveryModel::Exact);
    let (res, f) = (out.resultants(), out.forces);
    let fmax = f[..3].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for i in 0..3 {
        assert!(
            (res[i] - f[i]).abs() < 1e-9 * fmax,
            "F{}: {} vs {}",
            i + 1,
            res[i],
            f[i]
        );
    }
    let err = resultant_error(&out);
    println!("curved bar, exact field: resultants vs law {err:.3e}");
    assert!(err < 5e-4, "{err}");
    let out = recover_at(&s, e, RecoveryModel::Trapeze);
    assert_eq!(out.model, RecoveryModel::Trapeze);
    let law = trapeze_law(&s).unwrap().forces(&Vector6::from(e));
    for (a, b) in law.iter().zip(&out.forces) {
        assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0));
    }
    let err = resultant_error(&out);
    println!("curved bar, trapeze field: resultants vs law {err:.3e}");
    assert!(err < 1e-9, "{err}");
    // the pretwisted strip's trapeze field, too
    let k = 2.0 * 0.1 / B;
    let s = analyze_exact(&with_k(&strip_mesh(), k, 0.0, 0.0));
    let out = recover_at(&s, [1e-3, 0.0, 0.0, 0.2, 0.0, 0.0], RecoveryModel::Trapeze);
    let err = resultant_error(&out);
    println!("pretwisted strip, trapeze field: resultants vs law {err:.3e}");
    assert!(err < 1e-9, "{err}");
}

/// States outside the laws' range are refused on curved sections as on straight ones, naming the
/// component, for both nonlinear fields; never a field of nulls.
#[test]
fn curved_nonlinear_recovery_refuses_states_beyond_the_range() {
    let s = analyze_exact(&with_k(&strip_mesh(), 0.2, 0.0, 0.0));
    for model in [RecoveryModel::Exact, RecoveryModel::Trapeze] {
        let err = section_service::recover(
            &s,
            &RecoverInput {
                model,
                strains: Some([0.0, 0.0, 0.0, 1e6, 0.0, 0.0]),
                ..Default::default()
            },
        )
        .unwrap_err();
        let info = err.info();
        println!(
            "{model:?}: {} ({:?}): {}",
            info.code, info.field, info.message
        );
        assert_eq!(info.field.as_deref(), Some("strains[3]"));
        assert_eq!(info.code, "strain_out_of_range");
    }
}

/// `k → 0`: an all-zero `initial_curvature` is the straight section bit for bit (the straight code path,
/// the same `section_id`), and a tiny curvature moves the laws continuously (by `O(k r)` relative).
#[test]
fn zero_curvature_is_the_straight_section_bit_for_bit() {
    let mesh = nonlinear_common::rect_mesh(0.2, 0.1, 6, 4, anisotropic());
    let straight = section_service::analyze(&mesh, &SectionOptions::default()).unwrap();
    let zero = section_service::analyze(&with_k(&mesh, 0.0, -0.0, 0.0), &SectionOptions::default())
        .unwrap();
    assert!(zero.initial_curvature().is_none());
    let tiny = section_service::analyze(
        &with_k(&mesh, 1e-7, 2e-7, -1e-7),
        &SectionOptions::default(),
    )
    .unwrap();
    let e = Vector6::new(2e-3, 1e-3, -5e-4, 0.02, -0.01, 0.03);
    let exact = |s: &Section| exact_solver(s).unwrap().solve(&e, None, true).unwrap();
    let (a, b, c) = (exact(&straight), exact(&zero), exact(&tiny));
    assert_eq!(a.forces, b.forces);
    assert_eq!(a.tangent, b.tangent);
    assert_eq!(a.warping, b.warping);
    let (ta, tb, tc) = (
        trapeze_law(&straight).unwrap(),
        trapeze_law(&zero).unwrap(),
        trapeze_law(&tiny).unwrap(),
    );
    assert_eq!(ta.forces(&e), tb.forces(&e));
    assert_eq!(ta.tangent(&e), tb.tangent(&e));
    let r = 0.2f64.hypot(0.1) / 2.0;
    let d_exact = (c.forces - a.forces).amax() / a.forces.amax();
    let d_trap = (tc.forces(&e) - ta.forces(&e)).amax() / ta.forces(&e).amax();
    println!(
        "tiny curvature: exact forces move {d_exact:.2e}, trapeze {d_trap:.2e} (k r ≈ {:.1e})",
        2e-7 * r
    );
    assert!(d_exact > 0.0 && d_exact < 1e-5);
    assert!(d_trap > 0.0 && d_trap < 1e-5);
}
