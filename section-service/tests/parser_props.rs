//! Property tests of the section library's input parsers: Mesh JSON (`mesh_from_json`, then `validate`),
//! strain batches (`strains_from_json`, then `check_strains` on an analysed section) and Gmsh `.msh` v4
//! (`parse_msh`, then `validate`). Damaged copies of valid inputs never panic, and every error is an input
//! error naming a field: a path into the document (`nodes[3]`, `elements[2].nodes`, `materials.steel.E`,
//! `strains[4][1]`), the document itself (`mesh`, `strains`) for text that is not JSON, or the file line
//! (`line 12`) for Gmsh. VABS input and BECAS folders (`parse_vabs`, `parse_becas`): damaged copies of the
//! files in `tests/data/vabs` and `tests/data/becas` never panic, every error has a line and column
//! inside the text, and what is accepted is a valid mesh that survives the VABS write → read round trip.
//!
//! 2000 cases per parser by default; `PROPTEST_CASES=100000 cargo test --release -p section-service
//! --test parser_props` runs 10^5 (docs/README.md, "Property tests of the parsers").
use proptest::prelude::*;
use section_service::files::{parse_becas, parse_vabs, write_vabs, BecasFiles, FormatError};
use section_service::mesh::{mesh_from_json, parse_msh, validate, GroupAssignment};
use section_service::nonlinear::{check_strains, strains_from_json};
use section_service::{analyze, Section, SectionError};
use shared::api::SectionOptions;
use shared::Material;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::OnceLock;
use test_support::{cut_at_seed, mutate_json, rectangle_json, Mutation, MUTATION_KINDS};

/// The cases of a run: `PROPTEST_CASES`, else 2000; failures are not written into the source tree.
fn config() -> ProptestConfig {
    ProptestConfig {
        cases: test_support::property_cases(),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

fn mutation() -> impl Strategy<Value = Mutation> {
    (any::<u64>(), 0..MUTATION_KINDS, any::<u64>()).prop_map(|(at, kind, seed)| Mutation {
        at,
        kind,
        seed,
    })
}

/// The error is an input error whose field starts with one of `roots` (a path, the document, a line).
fn names_a_field(e: &SectionError, roots: &[&str]) -> Result<(), TestCaseError> {
    let field = e.info().field.clone().unwrap_or_default();
    let root = field.split(['.', '[']).next().unwrap_or("");
    prop_assert!(
        roots
            .iter()
            .any(|r| root == *r || (r.ends_with([' ', '_']) && root.starts_with(r))),
        "error without a field path: {e}"
    );
    prop_assert!(!e.info().message.is_empty(), "{e}");
    Ok(())
}

/// Two small valid meshes: four bilinear cells of one material, and an orthotropic two-material one.
fn meshes() -> &'static [serde_json::Value] {
    static M: OnceLock<Vec<serde_json::Value>> = OnceLock::new();
    M.get_or_init(|| {
        let a = rectangle_json(0.1, 0.05, 2, 2);
        let mut b = rectangle_json(0.2, 0.1, 3, 1);
        b["materials"]["ply"] = serde_json::json!({
            "kind": "orthotropic", "E1": 1.4e11, "E2": 1e10, "E3": 1e10, "G12": 5e9, "G13": 5e9,
            "G23": 3e9, "nu12": 0.3, "nu13": 0.3, "nu23": 0.4, "rho": 1600
        });
        b["elements"][1]["material"] = serde_json::json!("ply");
        b["elements"][1]["theta3_deg"] = serde_json::json!(30.0);
        vec![a, b]
    })
}

const MESH_ROOTS: [&str; 5] = ["mesh", "nodes", "elements", "materials", "unknown_"];

#[test]
fn the_seed_inputs_are_valid() {
    for m in meshes() {
        let mesh = mesh_from_json(&m.to_string()).unwrap();
        validate(&mesh).unwrap();
    }
    let s = strains_from_json(&strain_doc().to_string()).unwrap();
    check_strains(section(), &s).unwrap();
    for (name, text) in msh_files() {
        let mesh = parse_msh(text, msh_materials(), &msh_groups())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        validate(&mesh).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

/// The section the strain states are checked against (its radius bounds the curvatures).
fn section() -> &'static Section {
    static S: OnceLock<Section> = OnceLock::new();
    S.get_or_init(|| {
        let mesh = mesh_from_json(&meshes()[0].to_string()).unwrap();
        analyze(&mesh, &SectionOptions::default()).unwrap()
    })
}

/// A strain batch in the HTTP body shape: small states, one of each kind.
fn strain_doc() -> serde_json::Value {
    serde_json::json!({ "strains": [
        [0, 0, 0, 0, 0, 0], [1e-3, 0, 0, 0, 0, 0], [0, 2e-4, -1e-4, 0.01, 0.02, -0.03],
        [-5e-4, 0, 0, 0, 0.1, 0]
    ]})
}

/// The Gmsh fixtures of `tests/data`.
fn msh_files() -> &'static [(String, String)] {
    static F: OnceLock<Vec<(String, String)>> = OnceLock::new();
    F.get_or_init(|| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
        let mut v: Vec<(String, String)> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "msh"))
            .map(|p| {
                (
                    p.file_name().unwrap().to_string_lossy().into_owned(),
                    std::fs::read_to_string(&p).unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    })
}

/// Materials for the fixtures' physical groups, by the groups' names (`soft`, `hard`, `alu`).
fn msh_materials() -> BTreeMap<String, Material> {
    let iso = |e: f64| Material::Isotropic {
        E: e,
        nu: 0.3,
        rho: 1000.0,
    };
    BTreeMap::from([
        ("soft".into(), iso(1e9)),
        ("hard".into(), iso(1e11)),
        ("alu".into(), iso(7e10)),
    ])
}

fn msh_groups() -> BTreeMap<String, GroupAssignment> {
    BTreeMap::new()
}

/// A damaged copy of `text`: each change replaces a whitespace-separated token (by a huge, negative,
/// non-numeric or empty token), deletes or repeats a line, or cuts the text.
fn mutate_msh(text: &str, changes: &[Mutation]) -> String {
    const TOKENS: [&str; 10] = [
        "1e308",
        "-1",
        "0",
        "NaN",
        "x",
        "\"",
        "18446744073709551616",
        "4.2",
        "-0",
        "$EndNodes",
    ];
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cut = None;
    for m in changes {
        if lines.is_empty() {
            break;
        }
        let i = (m.at % lines.len() as u64) as usize;
        match m.kind % 4 {
            0 => {
                let mut toks: Vec<String> = lines[i].split_whitespace().map(String::from).collect();
                if !toks.is_empty() {
                    let j = (m.seed % toks.len() as u64) as usize;
                    toks[j] = TOKENS[(m.seed / 7 % TOKENS.len() as u64) as usize].into();
                    lines[i] = toks.join(" ");
                }
            }
            1 => {
                lines.remove(i);
            }
            2 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            _ => cut = Some(m.seed),
        }
    }
    let mut out = lines.join("\n");
    if let Some(seed) = cut {
        cut_at_seed(&mut out, seed);
    }
    out
}

/// The VABS files of `tests/data/vabs`.
fn vabs_files() -> &'static [String] {
    static F: OnceLock<Vec<String>> = OnceLock::new();
    F.get_or_init(|| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/vabs");
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        names.sort();
        names
            .iter()
            .map(|p| std::fs::read_to_string(p).unwrap())
            .collect()
    })
}

/// The hand-written BECAS folder.
fn becas_files() -> &'static BecasFiles {
    static F: OnceLock<BecasFiles> = OnceLock::new();
    F.get_or_init(|| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/becas/s3_square_q4");
        let read = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
        BecasFiles {
            n2d: read("N2D.in"),
            e2d: read("E2D.in"),
            emat: read("EMAT.in"),
            matprops: read("MATPROPS.in"),
        }
    })
}

/// A reader error points into `text` (a line that exists, or the last one; a column ≥ 1) and says what.
fn placed(e: &FormatError, text: &str) -> Result<(), TestCaseError> {
    let lines = text.lines().count().max(1);
    prop_assert!(
        e.line >= 1 && e.line <= lines,
        "line {} of {lines}: {e}",
        e.line
    );
    prop_assert!(e.column >= 1, "{e}");
    prop_assert!(!e.message.is_empty() && !e.code.is_empty(), "{e}");
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn damaged_vabs_files_are_rejected_at_a_place_never_a_panic(
        which in any::<prop::sample::Index>(),
        changes in prop::collection::vec(mutation(), 1..4),
    ) {
        let text = mutate_msh(&vabs_files()[which.index(vabs_files().len())], &changes);
        match parse_vabs(&text) {
            Err(e) => placed(&e, &text)?,
            Ok(mesh) => {
                prop_assert!(validate(&mesh).is_ok());
                let again = parse_vabs(&write_vabs(&mesh).unwrap()).unwrap();
                prop_assert_eq!(again, mesh);
            }
        }
    }

    #[test]
    fn damaged_becas_files_are_rejected_at_a_place_never_a_panic(
        file in 0..4usize,
        changes in prop::collection::vec(mutation(), 1..4),
    ) {
        let mut files = becas_files().clone();
        let text = match file {
            0 => &mut files.n2d,
            1 => &mut files.e2d,
            2 => &mut files.emat,
            _ => &mut files.matprops,
        };
        *text = mutate_msh(text, &changes);
        match parse_becas(&files) {
            Err(e) => {
                let text = match e.file.key() {
                    "n2d" => &files.n2d,
                    "e2d" => &files.e2d,
                    "emat" => &files.emat,
                    _ => &files.matprops,
                };
                placed(&e.source, text)?
            }
            Ok(mesh) => prop_assert!(validate(&mesh).is_ok()),
        }
    }

    #[test]
    fn damaged_mesh_json_is_rejected_with_a_field_never_a_panic(
        which in any::<prop::sample::Index>(),
        changes in prop::collection::vec(mutation(), 1..4),
    ) {
        let text = mutate_json(&meshes()[which.index(meshes().len())], &changes);
        match mesh_from_json(&text) {
            Err(e) => names_a_field(&e, &MESH_ROOTS)?,
            Ok(mesh) => {
                if let Err(e) = validate(&mesh) {
                    names_a_field(&e, &MESH_ROOTS)?;
                }
            }
        }
    }

    #[test]
    fn damaged_strain_batches_are_rejected_with_a_field_never_a_panic(
        body in any::<bool>(),
        changes in prop::collection::vec(mutation(), 1..4),
    ) {
        // both shapes: the bare array and the HTTP body
        let doc = if body { strain_doc() } else { strain_doc()["strains"].clone() };
        let text = mutate_json(&doc, &changes);
        match strains_from_json(&text) {
            Err(e) => names_a_field(&e, &["strains"])?,
            Ok(states) => {
                if let Err(e) = check_strains(section(), &states) {
                    names_a_field(&e, &["strains"])?;
                }
            }
        }
    }

    #[test]
    fn damaged_gmsh_files_are_rejected_with_a_field_never_a_panic(
        which in any::<prop::sample::Index>(),
        changes in prop::collection::vec(mutation(), 1..4),
    ) {
        let (_, text) = &msh_files()[which.index(msh_files().len())];
        let text = mutate_msh(text, &changes);
        match parse_msh(&text, msh_materials(), &msh_groups()) {
            Err(e) => names_a_field(&e, &["line "])?,
            Ok(mesh) => {
                if let Err(e) = validate(&mesh) {
                    names_a_field(&e, &MESH_ROOTS)?;
                }
            }
        }
    }
}

/// The generators damage: with one change per copy, a good share of the copies must be rejected (a
/// generator of harmless changes would make the properties above vacuous).
#[test]
fn single_changes_are_mostly_rejected() {
    let rejected_json = |text: &str| mesh_from_json(text).and_then(|m| validate(&m)).is_err();
    let rejected_msh = |text: &str| {
        parse_msh(text, msh_materials(), &msh_groups())
            .and_then(|m| validate(&m))
            .is_err()
    };
    let (mut json_rej, mut msh_rej, mut total) = (0, 0, 0);
    for kind in 0..MUTATION_KINDS {
        for k in 0..25u64 {
            let m = [Mutation {
                at: k * 7919,
                kind,
                seed: k * 31 + 3,
            }];
            total += 1;
            json_rej += usize::from(rejected_json(&mutate_json(&meshes()[(k % 2) as usize], &m)));
            let (_, text) = &msh_files()[(k as usize) % msh_files().len()];
            msh_rej += usize::from(rejected_msh(&mutate_msh(text, &m)));
        }
    }
    eprintln!(
        "single changes rejected: mesh JSON {json_rej} of {total}, Gmsh {msh_rej} of {total}"
    );
    assert!(
        json_rej * 3 >= total,
        "mesh JSON: only {json_rej} of {total}"
    );
    assert!(msh_rej * 5 >= total, "Gmsh: only {msh_rej} of {total}");
}
