//! The trapeze effect in `modes` (docs/cli.md, "modes"; docs/theory/nonlinear-laws.md §3.3–§3.4): the
//! shipped thin steel strip of `scenes/strip-trapeze.json` (50 x 2 mm mesh section, ν = 0, clamped,
//! L = 0.5 m) under its tip axial force T = 3e4 N alone, linearized about the static equilibrium
//! (`--at static`). Its first torsion frequency against the clamped–free shaft,
//! `f = (1/4L) √(GJ_eff / ρIp)`, with `GJ_eff = GJ + T·Ip/A` in coupling mode `inline` (the trapeze
//! law's tangent at the stretched state) and `GJ_eff = GJ` in mode `linear` (`K6` alone, which misses
//! the effect). `GJ` (the section's `K6[3][3]`) and `ρIp` (its mass `[3][3]`) are the only numbers taken
//! from the section analysis; `Ip/A = (b² + t²)/12` is the rectangle's.
use dynamics_engine::modal::run::{run_modes, At, ModesRequest, SectionLaw};
use dynamics_engine::run::RunOptions;
use dynamics_engine::scene::ValidScene;
use dynamics_engine::section_source::embedded::EmbeddedSource;
use dynamics_engine::section_source::{SectionRef, SectionSource};
use test_support::temp_dir;

const B: f64 = 0.05;
const T: f64 = 0.002;
const L: f64 = 0.5;
const TENSION: f64 = 3.0e4;

/// The shipped strip in coupling `mode`, under the tip force alone.
fn strip(mode: &str) -> ValidScene {
    twisted_strip(mode, 0.0)
}

/// The strip of [`strip`] with a tip twisting moment `M1` (N m, dead, along the axis) as well.
fn twisted_strip(mode: &str, m1: f64) -> ValidScene {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/strip-trapeze.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    v["coupling"]["mode"] = mode.into();
    v["loads"][0]["moment"] = serde_json::json!([m1, 0.0, 0.0]);
    v["integrator"]["load_steps"] = 4.into();
    ValidScene::from_json(&v.to_string()).unwrap()
}

/// The lowest mode whose largest component is a rotation about the strip's axis (x), in Hz.
fn first_torsion(scene: &ValidScene, cache: &std::path::Path, out: &std::path::Path) -> f64 {
    first_torsion_with(scene, SectionLaw::Coupling, cache, out)
}

fn first_torsion_with(
    scene: &ValidScene,
    law: SectionLaw,
    cache: &std::path::Path,
    out: &std::path::Path,
) -> f64 {
    let req = ModesRequest {
        at: At::Static,
        sweep: None,
        count: 20,
        law,
        sections: RunOptions {
            cache_dir: Some(cache.to_path_buf()),
            figures: false,
            ..Default::default()
        },
    };
    let s = run_modes(scene, &req, out).unwrap();
    s.file
        .modes
        .iter()
        .find(|m| {
            let rx = m.shape.iter().fold(0.0f64, |a, c| a.max(c[3].abs()));
            (rx - 1.0).abs() < 1e-9
        })
        .map(|m| m.frequency_hz)
        .unwrap_or_else(|| panic!("no torsion mode among {:?}", s.file.frequencies_hz))
}

#[test]
fn torsion_frequency_under_tension_rises_by_the_trapeze_term_and_linear_misses_it() {
    let tmp = temp_dir("modes-trapeze");
    let cache = tmp.path().join("cache");
    let lin_scene = strip("linear");
    let f_lin = first_torsion(&lin_scene, &cache, &tmp.path().join("lin"));
    let f_trap = first_torsion(&strip("inline"), &cache, &tmp.path().join("inline"));

    let mesh = lin_scene.bodies[0].section_mesh().unwrap().unwrap();
    let sec = EmbeddedSource::open(&cache)
        .unwrap()
        .resolve(&SectionRef::Mesh(mesh))
        .unwrap();
    let gj = sec.k6()[(3, 3)];
    let rho_ip = sec.mass()[(3, 3)];
    let ip_a = (B * B + T * T) / 12.0;
    let shaft = |k: f64| (k / rho_ip).sqrt() / (4.0 * L);
    let trapeze = TENSION * ip_a;
    eprintln!(
        "GJ = {gj:.4} N m², T·Ip/A = {trapeze:.4} N m²; f linear {f_lin:.4} Hz (shaft {:.4}), \
         inline {f_trap:.4} Hz (shaft {:.4})",
        shaft(gj),
        shaft(gj + trapeze)
    );
    // the tension is about half of GJ: the effect is large
    assert!(trapeze > 0.4 * gj, "{trapeze} vs {gj}");
    // linear: the Saint-Venant shaft, to the discretization of 4 quadratic elements
    assert!(
        (f_lin / shaft(gj) - 1.0).abs() < 1e-3,
        "linear {f_lin} vs {}",
        shaft(gj)
    );
    // inline: GJ + T·Ip/A, to the discretization and the O(γ11) = 1.5e-3 of the axial stretch that
    // the leading-order closed form drops
    assert!(
        (f_trap / shaft(gj + trapeze) - 1.0).abs() < 3e-3,
        "inline {f_trap} vs {}",
        shaft(gj + trapeze)
    );
    // and the difference is the trapeze term: (f² − f_lin²) 16 L² ρIp = T·Ip/A
    let dk = (f_trap * f_trap - f_lin * f_lin) * 16.0 * L * L * rho_ip;
    assert!(
        (dk / trapeze - 1.0).abs() < 5e-3,
        "stiffening {dk} N m² vs T·Ip/A = {trapeze}"
    );
}

/// The `exact` law (`--law exact`, the section source's helical-strain solve) on the same strip: the
/// state is its own equilibrium and `K` its tangent there.
///
/// Under the tension alone the strain is a pure stretch `γ11 = T/EA`, for which (ν = 0, no in-plane
/// warping) the trapeze law carries every term of the exact energy: the source's two tangents agree
/// to its solve's round-off (`ΔK₄₄/GJ_eff` ≈ 3e-11), so the exact torsion frequency is the trapeze
/// one to 1e-8 and on the closed form `GJ + T·Ip/A` to the same 3e-3.
///
/// With the scene's twisting moment too (twist rate ≈ 0.5 rad/m, edge strains ≈ 1 %) the laws
/// differ: the frequency ratio follows the tangents' difference at the state
/// (`f_e²/f_t² − 1 ≈ ΔK₄₄/K₄₄`, from the source at the closed form's twist), and that difference is
/// of the order the theory gives a tangent (the forces differ by `O(|e|³)`, the tangent by `O(|e|²)`):
/// at half the twist it is a quarter.
#[test]
fn the_exact_law_gives_the_trapeze_torsion_frequency_to_its_own_difference_from_trapeze() {
    use dynamics_engine::section_source::SectionSource;
    use shared::{LawModel, LawOutput};
    let tmp = temp_dir("modes-exact");
    let cache = tmp.path().join("cache");
    let scene = strip("inline");
    let f_trap = first_torsion(&scene, &cache, &tmp.path().join("inline"));
    let f_exact = first_torsion_with(&scene, SectionLaw::Exact, &cache, &tmp.path().join("exact"));
    // the same number with the coupling mode `linear`: `--law exact` overrides it
    let f_exact_lin = first_torsion_with(
        &strip("linear"),
        SectionLaw::Exact,
        &cache,
        &tmp.path().join("exact-lin"),
    );
    assert_eq!(f_exact, f_exact_lin);

    // the twisted strip's modes (before the test opens the cache itself)
    let m1 = 10.0;
    let ft = first_torsion(
        &twisted_strip("inline", m1),
        &cache,
        &tmp.path().join("tw-t"),
    );
    let fe = first_torsion_with(
        &twisted_strip("inline", m1),
        SectionLaw::Exact,
        &cache,
        &tmp.path().join("tw-e"),
    );

    let mesh = scene.bodies[0].section_mesh().unwrap().unwrap();
    let src = EmbeddedSource::open(&cache).unwrap();
    let sec = src.resolve(&SectionRef::Mesh(mesh)).unwrap();
    let gj = sec.k6()[(3, 3)];
    let ea = sec.k6()[(0, 0)];
    let rho_ip = sec.mass()[(3, 3)];
    let gj_eff = gj + TENSION * (B * B + T * T) / 12.0;
    let shaft = (gj_eff / rho_ip).sqrt() / (4.0 * L);
    let k44 = |model: LawModel, e: [f64; 6]| {
        let r = src
            .stiffness(&sec.section_id, model, &[e], &[LawOutput::Tangent])
            .unwrap();
        r[0].tangent.unwrap()[3][3]
    };
    let g = TENSION / ea;
    let stretch = [g, 0.0, 0.0, 0.0, 0.0, 0.0];
    let dk = k44(LawModel::Exact, stretch) - k44(LawModel::Trapeze, stretch);
    eprintln!(
        "tension alone: exact {f_exact:.6} Hz, trapeze {f_trap:.6} Hz, shaft {shaft:.6} Hz; \
         ΔK44/GJ_eff = {:.3e}",
        dk / gj_eff
    );
    assert!((dk / gj_eff).abs() < 1e-9, "{dk}");
    assert!(
        (f_exact / f_trap - 1.0).abs() < 1e-8,
        "{f_exact} vs {f_trap}"
    );
    assert!(
        (f_exact / shaft - 1.0).abs() < 3e-3,
        "exact {f_exact} vs shaft {shaft}"
    );

    // twisted: the closed form's twist rate, M1 = GJ_eff k + c3 k³ (docs/theory/nonlinear-laws.md §3.4)
    let c3 = 2.0e11 * (B.powi(5) * T + B * T.powi(5)) / 360.0;
    let mut k1 = m1 / gj_eff;
    for _ in 0..50 {
        k1 -= (gj_eff * k1 + c3 * k1.powi(3) - m1) / (gj_eff + 3.0 * c3 * k1 * k1);
    }
    let at = |k: f64| [g, 0.0, 0.0, k, 0.0, 0.0];
    let kt = k44(LawModel::Trapeze, at(k1));
    let dk1 = k44(LawModel::Exact, at(k1)) - kt;
    let dk_half = k44(LawModel::Exact, at(k1 / 2.0)) - k44(LawModel::Trapeze, at(k1 / 2.0));
    let rel = (fe * fe) / (ft * ft) - 1.0;
    eprintln!(
        "twisted (k1 = {k1:.4} rad/m): exact {fe:.6} Hz, trapeze {ft:.6} Hz; (f_e/f_t)² − 1 = \
         {rel:.4e}, ΔK44/K44 = {:.4e}; ΔK44 {dk1:.4e} at k1, {dk_half:.4e} at k1/2",
        dk1 / kt
    );
    assert!(
        (rel - dk1 / kt).abs() < 0.05 * (dk1 / kt).abs(),
        "(f_e/f_t)² − 1 = {rel:e} vs ΔK44/K44 = {:e}",
        dk1 / kt
    );
    assert!(
        (dk_half / dk1 - 0.25).abs() < 0.005,
        "ΔK44 {dk1:e} at k1, {dk_half:e} at k1/2"
    );
}

/// The strip with its mesh section given as two stations (`stations`, docs/scene-format.md "Blade
/// bodies"): `modes` resolves mesh stations like the runs do (each into its `K6` and mass, and in
/// `inline` and `outer` its trapeze law blended per Gauss point), so two copies of the section are the
/// section: the same torsion frequency to round-off in both modes, on the closed form `GJ + T·Ip/A` in
/// `inline` and on the Saint-Venant shaft in `linear` (the single-section test above checks those).
#[test]
fn mesh_stations_give_the_torsion_frequency_of_their_section_with_the_trapeze_term() {
    let tmp = temp_dir("modes-trapeze-stations");
    let cache = tmp.path().join("cache");
    let as_stations = |scene: &ValidScene| -> ValidScene {
        let mut v = serde_json::to_value(scene.clone().into_scene()).unwrap();
        let section = v["bodies"][0]["section"].take();
        v["bodies"][0].as_object_mut().unwrap().remove("section");
        v["bodies"][0]["stations"] = serde_json::json!([
            { "eta": 0.0, "section": section },
            { "eta": 1.0, "section": section },
        ]);
        ValidScene::from_json(&v.to_string()).unwrap()
    };
    for mode in ["inline", "linear"] {
        let plain = strip(mode);
        let f_plain = first_torsion(&plain, &cache, &tmp.path().join(format!("{mode}-plain")));
        let two = as_stations(&plain);
        let f_two = first_torsion(&two, &cache, &tmp.path().join(format!("{mode}-two")));
        eprintln!("{mode}: one section {f_plain:.6} Hz, two identical stations {f_two:.6} Hz");
        assert!(
            (f_two / f_plain - 1.0).abs() < 1e-9,
            "{mode}: stations {f_two} vs section {f_plain}"
        );
    }
}
