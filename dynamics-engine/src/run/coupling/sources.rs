//! The sections of a coupled run: the source the options ask for (`--service URL` or the embedded library
//! with its cache) and every body's section resolved through it, identical sections analysed once.
use super::super::error::RunError;
use super::super::RunOptions;
use crate::model::M6;
use crate::model::{BeamStations, StationLaw};
use crate::output::Skipped;
use crate::scene::{Body, BodyLaw, CouplingMode, Scene, SceneError, Section, ValidScene};
use crate::section_source::embedded::EmbeddedSource;
use crate::section_source::http_client::{HttpConfig, HttpSource};
use crate::section_source::{ResolvedSection, SectionRef, SectionSource, SourceError};
use shared::matrix::mat6_to_na;
use std::sync::Arc;
use vamflex_law::LinearLaw;

/// The source the options ask for: `--service URL` or the embedded library with its cache.
pub fn open_source(opts: &RunOptions) -> Result<Box<dyn SectionSource>, RunError> {
    match &opts.service {
        Some(url) => {
            let mut config = HttpConfig::new(url);
            config.limits = opts.service_limits;
            Ok(Box::new(
                HttpSource::new(config).map_err(RunError::OpenSource)?,
            ))
        }
        None => {
            let dir = opts
                .cache_dir
                .clone()
                .unwrap_or_else(|| std::path::PathBuf::from(".vamflex-cache"));
            Ok(Box::new(
                EmbeddedSource::open(&dir).map_err(RunError::OpenSource)?,
            ))
        }
    }
}

/// One body's section after resolution.
#[derive(Clone)]
pub(super) struct BodySection {
    pub resolved: Option<ResolvedSection>,
    /// The zero-strain law (`K6`) and the mass.
    pub linear: BodyLaw,
}

/// A rejected section is bad input at `field`; any other source failure is a failed query.
fn source_err(field: &str, e: SourceError) -> RunError {
    match e {
        SourceError::Section(info) => RunError::Section {
            field: field.into(),
            info,
        },
        source => RunError::Query {
            what: field.into(),
            source,
        },
    }
}

/// Body `b`'s section through `source` when it is a mesh or a `section_id` (`None`: inline); `field` is
/// its scene path.
fn resolve_one(
    source: &dyn SectionSource,
    field: &str,
    b: &Body,
) -> Result<Option<ResolvedSection>, RunError> {
    if let Some(parsed) = b.section_mesh() {
        let mesh = parsed.map_err(|source| RunError::Mesh {
            field: format!("{field}.mesh"),
            source,
        })?;
        Ok(Some(
            source
                .resolve(&SectionRef::Mesh(mesh))
                .map_err(|e| source_err(&format!("{field}.mesh"), e))?,
        ))
    } else if let Some(id) = &b.section.section_id {
        Ok(Some(source.resolve(&SectionRef::Id(id.clone())).map_err(
            |e| source_err(&format!("{field}.section_id"), e),
        )?))
    } else {
        Ok(None)
    }
}

/// Body `b`'s zero-strain law `K6` and mass: the resolved section's, or the inline 6x6s.
fn linear_law(field: String, b: &Body, r: Option<&ResolvedSection>) -> Result<BodyLaw, RunError> {
    // the builder gives the Gauss points of a body with stations the stations' laws; this is its
    // nominal one
    if let Some(l) = crate::scene::nominal_law(b) {
        return Ok(l);
    }
    match (r, &b.section.stiffness, &b.section.mass) {
        (Some(r), _, _) => Ok(BodyLaw {
            law: Arc::new(LinearLaw { k6: r.k6() }),
            mass: r.mass(),
        }),
        (None, Some(k), Some(m)) => Ok(BodyLaw {
            law: Arc::new(LinearLaw { k6: mat6_to_na(k) }),
            mass: mat6_to_na(m),
        }),
        _ => Err(SceneError::new(
            field,
            "give inline 'stiffness' + 'mass', 'mesh', or 'section_id'",
        )
        .into()),
    }
}

/// The resolved stations of one body: their laws (the closed-form trapeze law of a resolved station
/// when the source serves one, the 6x6 of an inline one) and masses, and per station its section id
/// (`None`: inline) and zero-strain stiffness.
#[derive(Clone)]
pub(super) struct StationSet {
    pub laws: BeamStations,
    pub ids: Vec<Option<String>>,
    pub k6: Vec<M6>,
}

/// The scene with every mesh or `section_id` station resolved through `source` into an inline section
/// (its `K6` and mass; `None` when the scene has no such station), per body its [`StationSet`] (`None`
/// for a body without resolved stations) and per body the report entries of its stations (empty for
/// the others).
#[allow(clippy::type_complexity)]
pub(super) fn resolve_stations(
    scene: &ValidScene,
    source: &dyn SectionSource,
) -> Result<
    (
        Option<ValidScene>,
        Vec<Option<StationSet>>,
        Vec<Vec<serde_json::Value>>,
    ),
    RunError,
> {
    let mut out = scene.clone().into_scene();
    let mut sets = vec![None; scene.bodies.len()];
    let mut info = vec![Vec::new(); scene.bodies.len()];
    let mut any = false;
    for (i, b) in scene.bodies.iter().enumerate() {
        let Some(list) = &b.stations else { continue };
        if list.iter().all(|s| s.section.stiffness.is_some()) {
            continue;
        }
        any = true;
        let mut st = StationSet {
            laws: BeamStations {
                eta: Vec::new(),
                laws: Vec::new(),
                mass: Vec::new(),
            },
            ids: Vec::new(),
            k6: Vec::new(),
        };
        for (k, s) in list.iter().enumerate() {
            let field = format!("bodies[{i}].stations[{k}].section");
            let curvature = b.initial_curvature_at(s.eta);
            let r = if let Some(parsed) = b.station_mesh(&s.section, s.eta) {
                let mesh = parsed.map_err(|source| RunError::Mesh {
                    field: format!("{field}.mesh"),
                    source,
                })?;
                Some(
                    source
                        .resolve(&SectionRef::Mesh(mesh))
                        .map_err(|e| source_err(&format!("{field}.mesh"), e))?,
                )
            } else if let Some(id) = &s.section.section_id {
                Some(
                    source
                        .resolve(&SectionRef::Id(id.clone()))
                        .map_err(|e| source_err(&format!("{field}.section_id"), e))?,
                )
            } else {
                None
            };
            st.laws.eta.push(s.eta);
            match r {
                Some(r) => {
                    st.laws.mass.push(r.mass());
                    st.k6.push(r.k6());
                    st.laws.laws.push(match &r.trapeze {
                        Some(t) => StationLaw::Law(t.clone()),
                        None => StationLaw::Linear(r.k6()),
                    });
                    info[i].push(serde_json::json!({
                        "eta": s.eta, "section_id": r.section_id,
                        "from": if s.section.mesh.is_some() { "mesh" } else { "section_id" },
                        // what the analysis took from the reference line (null: none)
                        "initial_curvature": if s.section.mesh.is_some() { curvature } else { None },
                        "mass_per_length": r.properties.mass_per_length,
                        "timoshenko_stiffness_diagonal":
                            (0..6).map(|c| r.properties.timoshenko_stiffness[c][c]).collect::<Vec<_>>(),
                    }));
                    st.ids.push(Some(r.section_id.clone()));
                    out.bodies[i]
                        .stations
                        .as_mut()
                        .expect("a body with stations")[k]
                        .section = Section {
                        stiffness: Some(r.properties.timoshenko_stiffness),
                        mass: Some(r.properties.mass_matrix),
                        source: Some(format!("section {}", r.section_id)),
                        ..Section::default()
                    };
                }
                None => {
                    let k6 = s.section.stiffness.as_ref().map(mat6_to_na);
                    st.laws
                        .laws
                        .push(StationLaw::Linear(k6.unwrap_or_default()));
                    st.k6.push(k6.unwrap_or_default());
                    st.laws
                        .mass
                        .push(s.section.mass.as_ref().map(mat6_to_na).unwrap_or_default());
                    st.ids.push(None);
                    info[i].push(serde_json::json!({ "eta": s.eta, "from": "inline" }));
                }
            }
        }
        sets[i] = Some(st);
    }
    if !any {
        return Ok((None, sets, info));
    }
    Ok((Some(ValidScene::resolved_copy(out)?), sets, info))
}

/// Resolve every body's section through `source` (identical sections once); returns the sections and
/// their entries of the report's `sections`. `stations` holds per body the report entries of its
/// resolved stations (`resolve_stations`; empty or missing for the others).
pub(super) fn resolve_all(
    scene: &Scene,
    source: &dyn SectionSource,
    skipped: &mut Vec<Skipped>,
    stations: &[Vec<serde_json::Value>],
) -> Result<(Vec<BodySection>, Vec<serde_json::Value>), RunError> {
    let mut out = Vec::new();
    let mut info = Vec::new();
    let mut seen: Vec<(String, String)> = Vec::new();
    for (i, b) in scene.bodies.iter().enumerate() {
        let field = format!("bodies[{i}].section");
        let r = resolve_one(source, &field, b)?;
        let linear = linear_law(field, b, r.as_ref())?;
        match &r {
            Some(r) => {
                if let Some((first, _)) = seen.iter().find(|(_, id)| *id == r.section_id) {
                    skipped.push(Skipped {
                        what: format!("section analysis of body '{}'", b.name),
                        why: format!(
                            "identical to the section of body '{first}' (content hash {}): analysed once",
                            &r.section_id[..12]
                        ),
                    });
                } else {
                    seen.push((b.name.clone(), r.section_id.clone()));
                }
                info.push(serde_json::json!({
                    "body": b.name, "section_id": r.section_id,
                    "from": if b.section.mesh.is_some() { "mesh" } else { "section_id" },
                    "area": r.properties.area, "mass_per_length": r.properties.mass_per_length,
                    "timoshenko_stiffness_diagonal":
                        (0..6).map(|k| r.properties.timoshenko_stiffness[k][k]).collect::<Vec<_>>(),
                }));
            }
            // a body whose stations were resolved: its stations' laws couple (`Coupled::inline`,
            // `Coupled::outer`), its entry lists them
            None if stations.get(i).is_some_and(|s| !s.is_empty()) => {
                info.push(serde_json::json!({ "body": b.name, "from": "stations",
                                              "stations": stations[i] }));
            }
            None => {
                if scene.coupling.mode != CouplingMode::Linear {
                    skipped.push(Skipped {
                        what: format!("nonlinear law of body '{}'", b.name),
                        why: "inline section: no mesh to derive S_NL from; it keeps its 6x6".into(),
                    });
                }
                info.push(serde_json::json!({ "body": b.name, "from": "inline" }));
            }
        }
        out.push(BodySection {
            resolved: r,
            linear,
        });
    }
    Ok((out, info))
}
