//! The engine's two section sources — the section library in-process (default) and a real
//! `section-service` process over HTTP — give identical numbers for the same mesh.
//!
//! "Identical" is checked bit for bit: both sides run the same library function on the same mesh, and the
//! wire carries shortest round-trip decimal numbers, so any difference would be a real divergence (a
//! different cache key, mesh, options or law build).
use dynamics_engine::section_source::embedded::EmbeddedSource;
use dynamics_engine::section_source::http_client::{HttpConfig, HttpSource};
use dynamics_engine::section_source::{SectionRef, SectionSource, SourceError};
use section_service::mesh::{rectangle, ElementKind};
use shared::{LawModel, LawOutput, Material, Mesh};
use std::path::Path;
use test_support::{binary, temp_dir, Service};

/// Bars 2 and 3 of the seed's four-bar: Table 2 square (side 0.08485 m, E = 5.5555556e9 Pa, ν = −0.28,
/// ρ = 222.2222 kg/m³) as 10x10 Q8 elements.
fn bar2_mesh() -> Mesh {
    rectangle(
        0.08485,
        0.08485,
        10,
        10,
        ElementKind::Quad8,
        "table2",
        Material::Isotropic {
            E: 5.5555556e9,
            nu: -0.28,
            rho: 222.2222,
        },
    )
    .unwrap()
}

/// A service process with its cache in `dir/service-cache`, the HTTP source on it, and the embedded source
/// with its cache in `dir/engine-cache`.
fn both_sources(dir: &Path) -> (Service, HttpSource, EmbeddedSource) {
    let service = Service::start(
        &binary("section-service"),
        &dir.join("service-cache"),
        "127.0.0.1:0",
    );
    let http = HttpSource::new(HttpConfig::new(&service.url)).unwrap();
    let embedded = EmbeddedSource::open(&dir.join("engine-cache")).unwrap();
    (service, http, embedded)
}

fn states() -> Vec<[f64; 6]> {
    (0..40)
        .map(|k| {
            let t = k as f64 / 40.0;
            [
                1e-4 * (3.0 * t).sin(),
                2e-5 * t,
                -1e-5 * t,
                0.3 * (5.0 * t).cos(),
                0.2 * t,
                -0.25 * (2.0 * t).sin(),
            ]
        })
        .collect()
}

#[test]
fn embedded_and_service_give_identical_numbers() {
    let tmp = temp_dir("identical");
    let (service, http, embedded) = both_sources(tmp.path());
    let mesh = SectionRef::Mesh(bar2_mesh());
    let a = embedded.resolve(&mesh).unwrap();
    let b = http.resolve(&mesh).unwrap();
    assert_eq!(
        a.section_id, b.section_id,
        "one content hash for both paths"
    );
    assert_eq!(a.properties, b.properties);
    let e = states();
    for model in [LawModel::Linear, LawModel::Trapeze] {
        let outs = [LawOutput::Forces, LawOutput::Tangent, LawOutput::Secant];
        // equal answers, or the same error code (a build whose library lacks a model rejects it on both)
        let key = |r: Result<Vec<shared::api::StiffnessResult>, SourceError>| match r {
            Ok(v) => Ok(v),
            Err(SourceError::Section(info)) => Err(info.code),
            Err(e) => panic!("{e}"),
        };
        let ra = key(embedded.stiffness(&a.section_id, model, &e, &outs));
        let rb = key(http.stiffness(&b.section_id, model, &e, &outs));
        assert_eq!(ra, rb, "model {model:?}");
        if model == LawModel::Linear {
            assert!(ra.is_ok());
        }
    }
    // the closed-form law the engine evaluates itself: same constants when the service serves them
    if let (Some(ta), Some(tb)) = (&a.trapeze, &b.trapeze) {
        assert_eq!(ta.k6(), tb.k6());
        assert_eq!(ta.s_hat(), tb.s_hat());
    }
    // and the local evaluation agrees with the service's batched one (same closed form)
    assert!(
        a.trapeze.is_some(),
        "the embedded source builds the trapeze law"
    );
    if let (Some(t), Ok(rb)) = (
        &a.trapeze,
        http.stiffness(&b.section_id, LawModel::Trapeze, &e, &[LawOutput::Forces]),
    ) {
        use vamflex_law::ConstitutiveLaw;
        for (s, r) in e.iter().zip(&rb) {
            let f = t.forces(&shared::matrix::vec6_to_na(s));
            let g = r.forces.unwrap();
            for i in 0..6 {
                assert!((f[i] - g[i]).abs() <= 1e-12 * f.abs().max(), "{f} vs {g:?}");
            }
        }
    }
    // a known id resolves to the same section on both paths
    let by_id = http.resolve(&SectionRef::Id(a.section_id.clone())).unwrap();
    assert_eq!(by_id.properties, a.properties);
    let by_id = embedded
        .resolve(&SectionRef::Id(a.section_id.clone()))
        .unwrap();
    assert_eq!(by_id.properties, a.properties);
    drop(service);
}

#[test]
fn an_unreachable_service_is_a_clear_error() {
    // a port nobody listens on: bind, read the port, close
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut cfg = HttpConfig::new(format!("http://127.0.0.1:{port}"));
    cfg.limits.attempts = 3;
    cfg.backoff = std::time::Duration::from_millis(10);
    let http = HttpSource::new(cfg).unwrap();
    let err = http.resolve(&SectionRef::Mesh(bar2_mesh())).unwrap_err();
    match &err {
        SourceError::Unreachable(m) => {
            assert!(
                m.contains(&format!("127.0.0.1:{port}")) && m.contains("after 3 attempts"),
                "{m}"
            )
        }
        e => panic!("expected Unreachable, got {e}"),
    }
    assert_eq!(http.counters().retries, 2);
}

#[test]
fn a_bad_mesh_is_rejected_with_its_field_on_both_paths() {
    let tmp = temp_dir("badmesh");
    let (service, http, embedded) = both_sources(tmp.path());
    let mut mesh = bar2_mesh();
    mesh.elements[3].nodes[1] = 10_000;
    for src in [&http as &dyn SectionSource, &embedded] {
        match src.resolve(&SectionRef::Mesh(mesh.clone())) {
            Err(SourceError::Section(info)) => {
                // the service prefixes the request's `mesh.` and may point deeper into the element
                let f = info.field.unwrap_or_default();
                assert!(f.contains("elements[3].nodes"), "{}: {f}", src.describe())
            }
            other => panic!(
                "{}: expected a section error, got {other:?}",
                src.describe()
            ),
        }
    }
    drop(service);
}

/// Mesh coordinates survive the wire bit for bit (serde_json `float_roundtrip`): otherwise the service's
/// content hash of a mesh differs from the client's (the default parser was off by one ULP for 22 of the
/// 341 node coordinates of this mesh).
#[test]
fn mesh_numbers_survive_the_wire() {
    let m = bar2_mesh();
    let back: Mesh = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
    assert_eq!(m, back);
}

/// A replica that takes over a section it never saw (a proxy moved the id after the first replica died):
/// the client posts the mesh again on `404 unknown_section` and the answer is the one the first replica gave.
/// Modelled without a proxy: the service on the client's port is killed and a new one with an empty cache
/// starts on the same port.
#[test]
fn a_replica_that_never_saw_the_section_gets_the_mesh_again() {
    let tmp = temp_dir("takeover");
    let dir = tmp.path();
    let mut first = Service::start(&binary("section-service"), &dir.join("a"), "127.0.0.1:0");
    let addr = first.addr.clone();
    let mut cfg = HttpConfig::new(&first.url);
    cfg.backoff = std::time::Duration::from_millis(20);
    let http = HttpSource::new(cfg).unwrap();
    let mesh = bar2_mesh();
    let a = http.resolve(&SectionRef::Mesh(mesh.clone())).unwrap();
    // the id the client sends as its routing key is the one the service computed
    assert_eq!(
        shared::section_id(&mesh, &Default::default(), section_service::SOLVER_VERSION).unwrap(),
        a.section_id
    );
    let e = states();
    let before = http
        .stiffness(&a.section_id, LawModel::Linear, &e, &[LawOutput::Forces])
        .unwrap();
    first.kill();
    let second = Service::start(&binary("section-service"), &dir.join("b"), &addr);
    let after = http
        .stiffness(&a.section_id, LawModel::Linear, &e, &[LawOutput::Forces])
        .unwrap();
    assert_eq!(
        before, after,
        "the survivor's numbers are the first replica's"
    );
    let c = http.counters();
    assert_eq!(c.analyses, 2, "one analysis on each replica: {c:?}");
    // an id this client never posted stays an error (nothing to post again)
    match http.stiffness(&"0".repeat(64), LawModel::Linear, &e, &[LawOutput::Forces]) {
        Err(SourceError::Section(info)) => assert_eq!(info.code, "unknown_section"),
        r => panic!("expected unknown_section, got {r:?}"),
    }
    drop(second);
}
