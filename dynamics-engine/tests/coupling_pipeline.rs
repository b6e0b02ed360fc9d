//! The `outer` passes in a pipeline (two evaluation threads: pass k + 1 a few steps behind pass k on the
//! other core, docs/theory/coupling.md §3) write what the passes run one after the other write, byte for
//! byte: the series, the steps, the surfaces and the 3-D recovery, and in `summary.json` every count of
//! every pass. The oracle is the same scene run with one evaluation thread, where the passes run in
//! series. Three couplings of the headline scene (`scenes/four-bar-comprehensive.json`) take the three
//! ways through the pipeline:
//! - its own tolerance 1e-4: four passes, pass 2 beside pass 1 with the guess that all bars are
//!   nonlinear, pass 5 held back because the changes predict that pass 4 converges (it does);
//! - tolerance 1e-5: the same prediction, but pass 4's change 3.2e-5 does not converge, so the held-back
//!   pass 5 runs behind the finished pass 4;
//! - tolerance 0.05: bar 1's predicted correction (0.029) stays under it, so pass 2's guess was wrong,
//!   and pass 2 runs again in series.
//!
//! About 20 s in the test profile (six runs of the headline job, two of them with five passes, and two on a
//! coarse given grid).
mod common;
use common::cached_options;
use dynamics_engine::run::run_to_dir;
use dynamics_engine::scene::ValidScene;
use dynamics_engine::set_evaluation_threads;
use std::path::Path;
use std::sync::Mutex;
use test_support::temp_dir;

/// The evaluation threads are a process-wide setting: the tests of this file take turns.
static THREADS: Mutex<()> = Mutex::new(());

fn headline_with_tolerance(tol: f64) -> ValidScene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/four-bar-comprehensive.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
    v["coupling"]["tolerance"] = tol.into();
    ValidScene::from_json(&v.to_string()).unwrap()
}

/// `summary.json` without what legitimately differs: wall times, and the source's own counters (the
/// first run analyses the sections, the later ones find them in the cache; a pipelined pass queries its
/// secants one sample time at a time, so it makes more requests, and a discarded pass's states count
/// too). Each pass's own `states_queried` stays.
fn comparable(dir: &Path) -> (serde_json::Value, u64) {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    fn strip(v: &mut serde_json::Value) {
        match v {
            serde_json::Value::Object(m) => {
                m.remove("wall_time_s");
                m.values_mut().for_each(strip);
            }
            serde_json::Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut v);
    let c = v["coupling"].as_object_mut().unwrap();
    let requests = c.remove("requests").unwrap().as_u64().unwrap();
    for k in ["source", "analyses", "cache_hits", "states_queried"] {
        c.remove(k);
    }
    (v, requests)
}

/// Every file under `a` equals the one under `b` byte for byte, but `summary.json`.
fn same_files(a: &Path, b: &Path, what: &str) {
    let mut n = 0;
    let mut stack = vec![std::path::PathBuf::new()];
    while let Some(rel) = stack.pop() {
        for e in std::fs::read_dir(a.join(&rel)).unwrap() {
            let e = e.unwrap();
            let r = rel.join(e.file_name());
            if e.file_type().unwrap().is_dir() {
                stack.push(r);
            } else if r != Path::new("summary.json") {
                let (x, y) = (std::fs::read(a.join(&r)), std::fs::read(b.join(&r)));
                assert!(
                    x.unwrap() == y.unwrap_or_default(),
                    "{what}: {} differs",
                    r.display()
                );
                n += 1;
            }
        }
    }
    assert!(n >= 3, "{what}: only {n} files compared");
}

#[test]
fn pipelined_passes_write_the_bytes_of_serial_ones() {
    let _turn = THREADS.lock().unwrap_or_else(|p| p.into_inner());
    let tmp = temp_dir("pipeline");
    let opts = cached_options(&tmp.path().join("cache"));
    // (tolerance, passes expected, sections with secant queries)
    for (tol, passes, sections) in [(1e-4, 4, 2), (1e-5, 5, 2), (0.05, 3, 1)] {
        let scene = headline_with_tolerance(tol);
        let dir = |name: &str| tmp.path().join(format!("{name}-{tol:e}"));
        set_evaluation_threads(2);
        run_to_dir(&scene, &dir("two"), &opts).unwrap();
        set_evaluation_threads(1);
        run_to_dir(&scene, &dir("one"), &opts).unwrap();
        let what = format!("tolerance {tol:e}");
        same_files(&dir("two"), &dir("one"), &what);
        let ((two, requests_two), (one, requests_one)) =
            (comparable(&dir("two")), comparable(&dir("one")));
        assert_eq!(two, one, "{what}: summary.json");
        let recorded = one["coupling"]["passes"].as_array().unwrap();
        assert_eq!(recorded.len(), passes, "{what}");
        assert_eq!(one["coupling"]["converged"], true, "{what}");
        // serial: one secant request per queried section and pass 2+; pipelined: one per section and
        // sample time of the passes that followed another (at 0.05 the discarded pass 2 made them), so
        // the pipeline did run
        assert_eq!(requests_one, sections * (passes as u64 - 1), "{what}");
        let samples = recorded[0]["steps"].as_u64().unwrap() + 1;
        assert!(requests_two > samples, "{what}: {requests_two} requests");
    }
}

/// On a given grid (`run_coupled_on`) of 20 steps, coarse enough that Newton fails on some of them and pass 1
/// refines the grid there (38 steps), so that pass 2 follows times that are not the given ones: the pipelined
/// passes still give the serial ones' series and pass records.
#[test]
fn pipelined_passes_on_a_given_grid_equal_serial_ones() {
    let _turn = THREADS.lock().unwrap_or_else(|p| p.into_inner());
    use dynamics_engine::run::coupling::run_coupled_on;
    let tmp = temp_dir("pipeline-grid");
    let opts = cached_options(&tmp.path().join("cache"));
    let scene = headline_with_tolerance(1e-4);
    let grid: Vec<f64> = (1..=GRID_STEPS)
        .map(|k| 0.5 * k as f64 / GRID_STEPS as f64)
        .collect();
    let run = |threads| {
        set_evaluation_threads(threads);
        run_coupled_on(&scene, &opts, Some(&grid)).unwrap()
    };
    let (two, one) = (run(2), run(1));
    let passes = |o: &dynamics_engine::run::RunOutput| {
        let mut v = o.summary.coupling.clone().unwrap()["passes"].clone();
        for p in v.as_array_mut().unwrap() {
            p.as_object_mut().unwrap().remove("wall_time_s");
        }
        v
    };
    let recorded = passes(&one);
    eprintln!("given grid: {recorded}");
    let steps = recorded[0]["steps"].as_u64().unwrap() as usize;
    assert!(steps > GRID_STEPS, "pass 1 refined nothing: {steps} steps");
    assert_eq!(passes(&two), recorded);
    assert_eq!(two.failure, one.failure);
    assert_eq!(two.series.t.len(), one.series.t.len());
    for (a, b) in two.series.values.iter().zip(&one.series.values) {
        assert!(a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}

/// Steps of the given grid of `pipelined_passes_on_a_given_grid_equal_serial_ones`.
const GRID_STEPS: usize = 20;
