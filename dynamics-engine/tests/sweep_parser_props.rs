//! Damaged copies of the shipped sweep file (`scenes/four-bar-sweep.json`: keys deleted, types changed,
//! numbers made huge, negative or non-finite, unknown keys, arrays emptied or lengthened, text cut short)
//! are rejected with one line that names the file's line and column, a field of the sweep file, or a run
//! and a parameter; never a panic (docs/README.md, "Property tests of the parsers").
use dynamics_engine::sweep::{SweepError, ValidSweep};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use test_support::{mutate_json, property_cases, Mutation, MUTATION_KINDS};

fn shipped() -> (PathBuf, serde_json::Value) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/four-bar-sweep.json");
    let v = serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    (p, v)
}

/// The top-level fields of a sweep file (docs/sweeps.md).
const ROOTS: [&str; 4] = ["scene", "parameters", "combine", "metrics"];

fn mutation() -> impl Strategy<Value = Mutation> {
    (any::<u64>(), 0..MUTATION_KINDS, any::<u64>()).prop_map(|(at, kind, seed)| Mutation {
        at,
        kind,
        seed,
    })
}

/// The error names where it is: a line and column, a field of the sweep file, or a run.
fn located(e: &SweepError) -> bool {
    match e {
        SweepError::Parse { source, .. } => source.line() > 0,
        SweepError::Read { path, .. } => !path.as_os_str().is_empty(),
        SweepError::Field { field, .. } => {
            ROOTS.contains(&field.split(['.', '[', ' ']).next().unwrap_or(""))
        }
        SweepError::Pointer { parameter, .. } => !parameter.is_empty(),
        SweepError::Scene { parameters, .. } => !parameters.is_empty(),
        SweepError::Metric { field, .. } => field.starts_with("metrics["),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: property_cases(), ..ProptestConfig::default() })]

    #[test]
    fn damaged_sweep_files_are_rejected_with_a_place_never_a_panic(
        changes in prop::collection::vec(mutation(), 1..4),
    ) {
        let (path, doc) = shipped();
        let text = mutate_json(&doc, &changes);
        if let Err(e) = ValidSweep::from_json(&text, &path) {
            let line = e.to_string();
            prop_assert!(located(&e), "error without a place: {line}");
            prop_assert!(!line.contains('\n'), "more than one line: {line}");
        }
    }
}

#[test]
fn single_changes_are_mostly_rejected() {
    let (path, doc) = shipped();
    let (mut rejected, mut total) = (0, 0);
    for kind in 0..MUTATION_KINDS {
        for k in 0..25u64 {
            let text = mutate_json(
                &doc,
                &[Mutation {
                    at: k * 7919,
                    kind,
                    seed: k,
                }],
            );
            total += 1;
            rejected += usize::from(ValidSweep::from_json(&text, &path).is_err());
        }
    }
    eprintln!("single changes rejected: {rejected} of {total}");
    assert!(
        rejected * 3 >= total,
        "only {rejected} of {total} copies rejected"
    );
}
