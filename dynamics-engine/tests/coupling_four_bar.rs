//! The comprehensive analysis of the seed's four-bar (`scenes/four-bar-comprehensive.json`: three square sections as 10x10 Q8
//! meshes, EDS, step control 1e-6): `outer` converges, `inline` reaches the outer-converged strains in one
//! pass, and the linear and nonlinear responses differ little, as the seed's conclusions say for square
//! sections. About 40 s in the test profile (four outer passes and two inline passes of 0.5 s).
mod common;
use common::{cached_options, run_shipped_in_mode, shipped_scene_in_mode};
use dynamics_engine::run::coupling::{relative_change, run_coupled_on};
use test_support::temp_dir;

/// The shipped scene of this test.
const SCENE: &str = "four-bar-comprehensive.json";

#[test]
fn outer_converges_and_inline_matches_it_on_the_four_bar() {
    let dir = temp_dir("fourbar");
    let outer = run_shipped_in_mode(SCENE, "outer", dir.path());
    let rep = outer.summary.coupling.as_ref().unwrap();
    let changes: Vec<f64> = rep["passes"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| p["change"].as_f64())
        .collect();
    eprintln!("outer: per-pass change {changes:?}");
    let tol = rep["tolerance"].as_f64().unwrap();
    assert_eq!(
        rep["converged"], true,
        "outer did not converge: {changes:?}"
    );
    // the fixed-point iteration contracts: every pass's change is smaller than the one before
    assert!(changes.windows(2).all(|w| w[1] < w[0]), "{changes:?}");
    let data = outer.coupling.as_ref().unwrap();
    let fin = data.passes.last().unwrap();
    let grid: Vec<f64> = data.passes[0].t[1..].to_vec();

    // inline on the outer run's grid: the difference is the coupling's alone
    let opts = cached_options(dir.path());
    let inl_same =
        run_coupled_on(&shipped_scene_in_mode(SCENE, "inline"), &opts, Some(&grid)).unwrap();
    let d_same = relative_change(fin, &inl_same.coupling.as_ref().unwrap().passes[0]);
    // inline under its own step control: the difference adds the integrator's error at tolerance 1e-6
    let inl = run_shipped_in_mode(SCENE, "inline", dir.path());
    let d_own = relative_change(fin, &inl.coupling.as_ref().unwrap().passes[0]);
    eprintln!(
        "inline vs outer: same grid {:?}; own grid {:?}",
        d_same, d_own
    );
    let v = inl.summary.coupling.as_ref().unwrap()["verification_max_rel_diff"]
        .as_f64()
        .unwrap();
    eprintln!("inline verification {v:e}");
    assert!(
        d_same.worst <= tol,
        "inline vs outer on one grid: {d_same:?}"
    );

    // linear (pass 1) against nonlinear: the seed (§4, conclusions) finds the responses "not deviating much"
    // for square sections; Exudyn 1.13.6 gives peak z_C = 2.830 mm for the linear four-bar (BENCHMARKS.md)
    let lv = &rep["linear_vs_nonlinear"]["sensors"];
    for k in [
        "z_C", "phi_D", "root1_F1", "root1_M1", "root1_M2", "mid2_M2",
    ] {
        let d = lv[k]["history_max_rel_diff"].as_f64().unwrap();
        eprintln!("{k}: linear vs nonlinear, largest history difference / linear peak = {d:.3e}");
        assert!(d < 0.05, "{k}: {d}");
    }
    // 3-D recovery at the converged state with the exact section field (the scene's `model: exact`): its
    // stress resultants are the exact law's forces, so they differ from the engine's trapeze forces by the
    // trapeze law's own error at these strains (O(|e|³), docs/theory/nonlinear-laws.md §2.4) plus the
    // second-order moment of the field's linear shear part; the linear field differs by the whole
    // nonlinear correction (2.0 % and 4.7 % of the largest force on this job). Measured 2.3e-5 and 2.6e-5 at
    // t = 0.25 s, 5.9e-5 and 7.5e-5 at the peak states (t = 0.234 and 0.236 s, larger strains), asserted 2e-4.
    // Two requests, each at t = 0.25 s and at its peak state (`peak`: the step of the largest eᵀf at the
    // station over the run).
    assert_eq!(outer.recoveries.len(), 4);
    for req in 0..2 {
        let mine: Vec<_> = outer
            .recoveries
            .iter()
            .filter(|r| r.request == req)
            .collect();
        assert_eq!(mine.len(), 2);
        let work = |r: &&dynamics_engine::output::recovery::RecoveryResult| -> f64 {
            (0..6).map(|c| r.state.strains[c] * r.state.forces[c]).sum()
        };
        let (timed, peak) = if mine[0].state.peak {
            (mine[1], mine[0])
        } else {
            (mine[0], mine[1])
        };
        assert!(peak.state.peak && !timed.state.peak);
        assert!(
            work(&peak) >= work(&timed),
            "request {req}: peak below t = 0.25 s"
        );
        eprintln!(
            "request {req}: peak at t = {} s, eᵀf {:.4e} (at 0.25 s: {:.4e})",
            peak.state.time,
            work(&peak),
            work(&timed)
        );
    }
    for r in &outer.recoveries {
        assert_eq!(r.output.model, shared::recovery::RecoveryModel::Exact);
        let res = r.output.resultants();
        let f = r.state.forces;
        let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let diff = (0..6).fold(0.0f64, |m, c| m.max((res[c] - f[c]).abs()));
        eprintln!(
            "recovery {} ({}): exact field vs engine forces {:.3e}",
            r.request,
            r.body,
            diff / scale
        );
        assert!(
            diff <= 2e-4 * scale,
            "recovery {}: {:.3e}",
            r.request,
            diff / scale
        );
    }
    let zl = lv["z_C"]["linear"]["max"].as_f64().unwrap();
    assert!(
        (zl - 2.830e-3).abs() < 2e-3 * 2.830e-3,
        "linear z_C peak {zl}"
    );
}
