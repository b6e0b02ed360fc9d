//! Integration tests of the section service over real HTTP: each test starts the server
//! in-process on `127.0.0.1:0` (or the binary, for `kill -9`) with its own cache directory.
mod http_support;

use http_support::*;
use section_service::{section_id, trees, SOLVER_VERSION};
use serde_json::{json, Value};
use std::time::Duration;
use test_support::Service;

const B: f64 = 0.02;
const H: f64 = 0.01;

fn props_of(v: &Value) -> &Value {
    &v["properties"]
}

fn first_k6(answer: &Value) -> shared::Mat6 {
    serde_json::from_value(answer["properties"]["timoshenko_stiffness"].clone()).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn round_trip_of_every_route() {
    let (_tmp, dir) = cache_dir("roundtrip");
    let s = TestServer::start(config(&dir)).await;

    let (st, health) = s.get("/healthz").await;
    assert_eq!(st, 200);
    assert_eq!(health["status"], "ok");
    assert_eq!(health["solver_version"], SOLVER_VERSION);

    let (st, doc) = s.get("/openapi.json").await;
    assert_eq!(st, 200);
    for p in [
        "/v1/sections",
        "/v1/sections/{id}",
        "/v1/sections/{id}/stiffness",
        "/v1/sections/{id}/law",
        "/v1/sections/{id}/recover",
        "/healthz",
        "/metrics",
        "/openapi.json",
    ] {
        assert!(doc["paths"][p].is_object(), "openapi lacks {p}");
    }

    // POST: analysed now -> 201; the id is the content hash the library defines.
    let mesh = rectangle(B, H, 8, 4);
    let (st, first) = s.post("/v1/sections", &section_body(&mesh)).await;
    assert_eq!(st, 201, "{first}");
    let id = first["section_id"].as_str().unwrap().to_string();
    let typed: shared::Mesh = serde_json::from_value(mesh.clone()).unwrap();
    assert_eq!(id, section_id(&typed, &Default::default()).unwrap());
    check_rectangle_properties(props_of(&first), B, H);

    // The same mesh again, with keys in another order and default angles spelled out: same id, 200, and the
    // answer comes from the cache (one analysis in total, one hit).
    let mut spelled = mesh.clone();
    for e in spelled["elements"].as_array_mut().unwrap() {
        e["theta1_deg"] = json!(0.0);
    }
    let text = format!(
        r#"{{"options":{{}},"mesh":{{"materials":{},"elements":{},"nodes":{}}}}}"#,
        spelled["materials"], spelled["elements"], spelled["nodes"]
    );
    let (st, second) = s.post_raw("/v1/sections", text.into_bytes()).await;
    assert_eq!(st, 200);
    assert_eq!(second, first);
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 1.0);
    assert_eq!(s.metric("vamflex_section_cache_hits_total").await, 1.0);

    let (st, got) = s.get(&format!("/v1/sections/{id}")).await;
    assert_eq!(st, 200);
    assert_eq!(got, first);

    // Stiffness, linear model: f = K6·e, and for a doubly symmetric homogeneous rectangle pure extension gives
    // F1 = E·b·h·γ11 and nothing else (closed form; symmetry decouples extension).
    let g = 1e-3;
    let req = json!({ "model": "linear", "strains": [[g, 0, 0, 0, 0, 0], [0, 0, 0, 0.1, 0.2, -0.3]],
                      "outputs": ["forces", "secant"] });
    let (st, stiff) = s.post(&format!("/v1/sections/{id}/stiffness"), &req).await;
    assert_eq!(st, 200, "{stiff}");
    let results = stiff["results"].as_array().unwrap();
    assert_eq!(results.len(), 2);
    let f1 = results[0]["forces"][0].as_f64().unwrap();
    assert!(rel(f1, E * B * H * g) < 1e-9, "F1 {f1}");
    let forces0 = results[0]["forces"].as_array().unwrap();
    for (k, fk) in forces0.iter().enumerate().skip(1) {
        let fk = fk.as_f64().unwrap();
        assert!(
            fk.abs() < 1e-9 * f1.abs(),
            "F{} = {fk} under pure extension",
            k + 1
        );
    }
    assert!(
        results[0].get("tangent").is_none(),
        "only the requested outputs"
    );
    // secant·e = forces (docs/theory/nonlinear-laws.md), checked on the second state.
    let e2 = [0.0, 0.0, 0.0, 0.1, 0.2, -0.3];
    let sec = &results[1]["secant"];
    for i in 0..6 {
        let se: f64 = (0..6).map(|j| sec[i][j].as_f64().unwrap() * e2[j]).sum();
        let f = results[1]["forces"][i].as_f64().unwrap();
        assert!(
            (se - f).abs() <= 1e-12 * (1.0 + f.abs()),
            "row {i}: S·e {se} vs f {f}"
        );
    }

    // Law: the constant coefficients, consistent with the properties.
    let (st, law) = s.get(&format!("/v1/sections/{id}/law")).await;
    assert_eq!(st, 200);
    assert_eq!(
        law["timoshenko_stiffness"],
        first["properties"]["timoshenko_stiffness"]
    );
    assert_eq!(law["solver_version"], SOLVER_VERSION);
    let law: shared::law::LawResponse = serde_json::from_value(law).unwrap();
    let trapeze = vamflex_law::TrapezeLaw::try_from(
        law.trapeze
            .expect("the law route serves the trapeze constants"),
    )
    .expect("the served trapeze law loads");

    // Trapeze over HTTP: the identities of docs/theory/nonlinear-laws.md (secant·e = forces; secant(0) = K6), and the
    // law served by /law, evaluated here, gives the same forces as /stiffness.
    let e3 = [2e-3, 1e-4, -2e-4, 0.5, 0.8, -0.3];
    let req = json!({ "model": "trapeze", "strains": [e3, [0, 0, 0, 0, 0, 0]] });
    let (st, tz) = s.post(&format!("/v1/sections/{id}/stiffness"), &req).await;
    assert_eq!(st, 200, "{tz}");
    let r: shared::api::StiffnessResponse = serde_json::from_value(tz).unwrap();
    let (f, sec) = (r.results[0].forces.unwrap(), r.results[0].secant.unwrap());
    let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for i in 0..6 {
        let se: f64 = (0..6).map(|j| sec[i][j] * e3[j]).sum();
        // 1e-10 of the largest force: 2-point Gauss in t is exact for the quartic trapeze energy.
        assert!(
            (se - f[i]).abs() <= 1e-10 * fmax,
            "row {i}: S·e {se} vs f {}",
            f[i]
        );
    }
    assert_eq!(
        r.results[1].secant.unwrap(),
        first_k6(&first),
        "secant(0) = K6"
    );
    let local = trapeze.state(&nalgebra::Vector6::from_column_slice(&e3));
    for (i, (l, fi)) in local.forces.iter().zip(&f).enumerate() {
        assert!((l - fi).abs() <= 1e-12 * fmax, "local vs served F{}", i + 1);
    }

    // Exact over HTTP: strain states are cached per state; the same batch again is answered from the cache
    // with identical numbers.
    let req = json!({ "model": "exact", "strains": [[1e-3, 0, 0, 0.2, 0, 0], [0, 0, 0, 0, 0.3, 0]],
                      "outputs": ["forces", "tangent"] });
    let (st, ex1) = s.post(&format!("/v1/sections/{id}/stiffness"), &req).await;
    assert_eq!(st, 200, "{ex1}");
    let (st, ex2) = s.post(&format!("/v1/sections/{id}/stiffness"), &req).await;
    assert_eq!(st, 200);
    assert_eq!(ex1, ex2);
    assert_eq!(s.metric("vamflex_strain_cache_misses_total").await, 2.0);
    assert_eq!(s.metric("vamflex_strain_cache_hits_total").await, 2.0);

    // Recover under pure extension: σ11 = E·γ11 at every Gauss point of the isotropic rectangle
    // (closed form, 1e-9), and the stresses integrate back to F1 = E·b·h·γ11.
    let (st, rec) = s
        .post(
            &format!("/v1/sections/{id}/recover"),
            &json!({ "strains": [g, 0, 0, 0, 0, 0] }),
        )
        .await;
    assert_eq!(st, 200, "{rec}");
    let rec: shared::recovery::RecoverOutput = serde_json::from_value(rec).unwrap();
    let mut f1 = 0.0;
    for el in &rec.elements {
        for p in &el.gauss_points {
            assert!(
                rel(p.stress_beam[0], E * g) < 1e-9,
                "σ11 {}",
                p.stress_beam[0]
            );
            f1 += p.weight.unwrap() * p.stress_beam[0];
        }
    }
    assert!(rel(f1, E * B * H * g) < 1e-9, "∫σ11 {f1}");

    // Metrics: every route above was counted under its template.
    let m = s.metrics().await;
    for (route, status) in [
        ("/v1/sections", "201"),
        ("/v1/sections", "200"),
        ("/v1/sections/{id}", "200"),
        ("/v1/sections/{id}/law", "200"),
        ("/v1/sections/{id}/recover", "200"),
        ("/openapi.json", "200"),
    ] {
        let key = format!("vamflex_http_requests_total{{route=\"{route}\",status=\"{status}\"}}");
        assert_eq!(section_service::http::sample(&m, &key), Some(1.0), "{key}");
    }
    assert!(m.contains(
        "vamflex_http_request_duration_seconds_bucket{route=\"/v1/sections\",le=\"+Inf\"} 2"
    ));

    // The exact field over HTTP: named in the answer, with warping and traction at every point, and its
    // force resultant F1 = ∫t1 equal to the exact law's F1 served above for the same state (1e-9).
    let (st, rec) = s
        .post(
            &format!("/v1/sections/{id}/recover"),
            &json!({ "model": "exact", "strains": [1e-3, 0, 0, 0.2, 0, 0] }),
        )
        .await;
    assert_eq!(st, 200, "{rec}");
    let rec: shared::recovery::RecoverOutput = serde_json::from_value(rec).unwrap();
    assert_eq!(rec.model, shared::recovery::RecoveryModel::Exact);
    assert!(rec.elements[0].gauss_points[0].traction.is_some());
    let law_f1 = ex1["results"][0]["forces"][0].as_f64().unwrap();
    assert!(
        rel(rec.resultants()[0], law_f1) < 1e-9,
        "{} vs {law_f1}",
        rec.resultants()[0]
    );

    // The trapeze field over HTTP: named in the answer, its resultants (with the cubic correction it
    // reports) equal to the trapeze forces /stiffness served above for the same state, 1e-9 of the largest.
    let (st, rec) = s
        .post(
            &format!("/v1/sections/{id}/recover"),
            &json!({ "model": "trapeze", "strains": e3 }),
        )
        .await;
    assert_eq!(st, 200, "{rec}");
    let rec: shared::recovery::RecoverOutput = serde_json::from_value(rec).unwrap();
    assert_eq!(rec.model, shared::recovery::RecoveryModel::Trapeze);
    assert!(rec.correction_forces.is_some());
    let res = rec.resultants();
    for i in 0..6 {
        assert!(
            (res[i] - f[i]).abs() <= 1e-9 * fmax,
            "F{}: {} vs {}",
            i + 1,
            res[i],
            f[i]
        );
    }
    // A state beyond the laws' range: 422 naming the component, never a field of nulls.
    let (st, err) = s
        .post(
            &format!("/v1/sections/{id}/recover"),
            &json!({ "model": "trapeze", "strains": [0, 0, 0, 1e4, 0, 0] }),
        )
        .await;
    assert_eq!(st, 422, "{err}");
    assert_eq!(err["error"]["field"], "strains[3]", "{err}");
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn restarted_server_answers_from_its_cache() {
    let (_tmp, dir) = cache_dir("restart");
    let mut cfg = config(&dir);
    // Cache linear states too, so that the restart can be seen on the strain cache as well.
    cfg.strain_cache_models = vec![shared::LawModel::Linear];
    let mesh = rectangle(B, H, 6, 3);
    let strains = json!({ "model": "linear", "strains": [[1e-3, 0, 0, 0, 0, 0], [0, 1e-4, 0, 0.01, 0, 0]],
                          "outputs": ["forces", "tangent"] });
    let s = TestServer::start(cfg.clone()).await;
    let (st, first) = s.post("/v1/sections", &section_body(&mesh)).await;
    assert_eq!(st, 201);
    let id = first["section_id"].as_str().unwrap().to_string();
    let stiff_path = format!("/v1/sections/{id}/stiffness");
    let (st, stiff1) = s.post(&stiff_path, &strains).await;
    assert_eq!(st, 200);
    assert_eq!(s.metric("vamflex_strain_cache_misses_total").await, 2.0);
    let law_path = format!("/v1/sections/{id}/law");
    let (st, law1) = s.get(&law_path).await;
    assert_eq!(st, 200);
    s.stop().await;

    let s = TestServer::start(cfg).await;
    let (st, again) = s.post("/v1/sections", &section_body(&mesh)).await;
    assert_eq!(
        st, 200,
        "a restarted server must find the section in its cache"
    );
    assert_eq!(again, first);
    let (st, got) = s.get(&format!("/v1/sections/{id}")).await;
    assert_eq!(st, 200);
    assert_eq!(got, first);
    let (st, stiff2) = s.post(&stiff_path, &strains).await;
    assert_eq!(st, 200);
    assert_eq!(stiff2, stiff1);
    // Nothing was recomputed: no analysis, both states from the strain cache.
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 0.0);
    assert_eq!(s.metric("vamflex_strain_cache_hits_total").await, 2.0);
    assert_eq!(s.metric("vamflex_law_states_evaluated_total").await, 0.0);
    // The law's constants too come from the disk cache.
    let (st, law2) = s.get(&law_path).await;
    assert_eq!(st, 200);
    assert_eq!(law2, law1);
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 0.0);
    // A state not seen before needs the Section: rebuilt once from the canonical request in the cache.
    let (st, _) = s
        .post(
            &stiff_path,
            &json!({ "model": "linear", "strains": [[2e-3, 0, 0, 0, 0, 0]] }),
        )
        .await;
    assert_eq!(st, 200);
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 1.0);
    s.stop().await;
}

/// Flip one byte of a stored value through sled (the server is stopped, as a disk fault would be).
fn flip_stored_byte(dir: &std::path::Path, tree: &str, key: &[u8], at: usize) {
    // `stop()` returns when the server future has finished; a detached task that still holds the store can
    // release sled's file lock a moment later, so wait for the lock (bounded) instead of failing on it.
    let mut tries = 0;
    let db = loop {
        match sled::open(dir) {
            Ok(db) => break db,
            Err(e) if tries < 100 => {
                tries += 1;
                let _ = e;
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            Err(e) => panic!("cache still locked after 5 s: {e}"),
        }
    };
    let t = db.open_tree(tree).unwrap();
    let mut v = t.get(key).unwrap().expect("entry present").to_vec();
    let i = at.min(v.len() - 1);
    v[i] ^= 0x20;
    t.insert(key, v).unwrap();
    db.flush().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn corrupted_cache_values_are_detected_and_recomputed() {
    let (_tmp, dir) = cache_dir("corrupt");
    let mesh = rectangle(B, H, 6, 3);
    let s = TestServer::start(config(&dir)).await;
    let (st, first) = s.post("/v1/sections", &section_body(&mesh)).await;
    assert_eq!(st, 201);
    let id = first["section_id"].as_str().unwrap().to_string();
    s.stop().await;

    // 1. The stored answer is corrupt, the stored request intact: GET re-analyses and serves the same numbers.
    flip_stored_byte(&dir, trees::SECTIONS, id.as_bytes(), 40);
    let s = TestServer::start(config(&dir)).await;
    let (st, got) = s.get(&format!("/v1/sections/{id}")).await;
    assert_eq!(st, 200, "{got}");
    assert_eq!(got, first);
    assert_eq!(s.metric("vamflex_cache_corrupt_entries_total").await, 1.0);
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 1.0);
    s.stop().await;

    // 2. Both the answer and the request are corrupt: the id is unknown (never a corrupt answer), and posting
    //    the mesh again recomputes it (201) with the same numbers.
    flip_stored_byte(&dir, trees::SECTIONS, id.as_bytes(), 100);
    flip_stored_byte(&dir, trees::REQUESTS, id.as_bytes(), 30);
    let s = TestServer::start(config(&dir)).await;
    let (st, err) = s.get(&format!("/v1/sections/{id}")).await;
    assert_eq!(st, 404);
    assert_eq!(err["error"]["field"], "section_id");
    assert_eq!(s.metric("vamflex_cache_corrupt_entries_total").await, 2.0);
    let (st, again) = s.post("/v1/sections", &section_body(&mesh)).await;
    assert_eq!(st, 201);
    assert_eq!(again, first);
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 1.0);
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_posts_of_a_new_mesh_run_one_analysis() {
    let (_tmp, dir) = cache_dir("flight");
    let s = std::sync::Arc::new(TestServer::start(config(&dir)).await);
    // Large enough that the analysis is still running when all 32 requests have arrived.
    let body = section_body(&rectangle(B, H, 60, 30));
    let mut tasks = Vec::new();
    for _ in 0..32 {
        let s = s.clone();
        let body = body.clone();
        tasks.push(tokio::spawn(
            async move { s.post("/v1/sections", &body).await },
        ));
    }
    let mut answers = Vec::new();
    for t in tasks {
        answers.push(t.await.unwrap());
    }
    let created = answers.iter().filter(|(st, _)| *st == 201).count();
    let ok = answers.iter().filter(|(st, _)| *st == 200).count();
    assert_eq!(
        (created, ok),
        (1, 31),
        "one request creates the section, the others get it"
    );
    assert!(
        answers.iter().all(|(_, v)| *v == answers[0].1),
        "all 32 answers identical"
    );
    check_rectangle_properties(props_of(&answers[0].1), B, H);
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 1.0);
    let joined = s.metric("vamflex_section_analyses_joined_total").await;
    let hits = s.metric("vamflex_section_cache_hits_total").await;
    assert_eq!(joined + hits, 31.0, "joined {joined} + hits {hits}");
    assert_eq!(s.metric("vamflex_section_analyses_in_flight").await, 0.0);
    std::sync::Arc::try_unwrap(s).ok().unwrap().stop().await;
}

/// One bad request: method, path, body, expected status and error field (`None`: no field applies).
struct Bad {
    what: &'static str,
    path: String,
    body: Option<Vec<u8>>,
    token: Option<&'static str>,
    status: u16,
    field: Option<&'static str>,
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_inputs_get_clear_errors_and_the_server_stays_healthy() {
    let (_tmp, dir) = cache_dir("bad");
    let mut cfg = config(&dir);
    cfg.tokens = Some(vec!["s3cret-token".into()]);
    cfg.limits.max_body_bytes = 256 * 1024;
    cfg.limits.max_batch_linear = 1000;
    cfg.limits.max_mesh_nodes = 2000;
    let s = TestServer::start(cfg).await;
    const TOKEN: Option<&str> = Some("s3cret-token");
    let client = s.client.clone();
    let send = |b: &Bad| {
        let url = s.url(&b.path);
        let mut r = match &b.body {
            Some(body) => client
                .post(url)
                .header("content-type", "application/json")
                .body(body.clone()),
            None => client.get(url),
        };
        if let Some(t) = b.token {
            r = r.bearer_auth(t);
        }
        r.send()
    };
    let good_mesh = rectangle(B, H, 2, 1);
    let good_bytes = |f: &dyn Fn(&mut Value)| {
        let mut m = json!({ "mesh": good_mesh.clone() });
        f(&mut m);
        m.to_string().into_bytes()
    };
    let good = |f: &dyn Fn(&mut Value)| Some(good_bytes(f));
    // A section to address the id routes with.
    let r = send(&Bad {
        what: "setup",
        path: "/v1/sections".into(),
        body: good(&|_| {}),
        token: TOKEN,
        status: 201,
        field: None,
    })
    .await
    .unwrap();
    assert_eq!(r.status(), 201);
    let id = r.json::<Value>().await.unwrap()["section_id"]
        .as_str()
        .unwrap()
        .to_string();
    let stiff = format!("/v1/sections/{id}/stiffness");
    let unknown = "0".repeat(64);

    // One exact state in the strain cache, so that the bad exact batch below mixes a hit and a miss.
    let r = client
        .post(s.url(&stiff))
        .bearer_auth("s3cret-token")
        .json(
            &json!({ "model": "exact", "strains": [[1e-4, 0, 0, 0, 0, 0]], "outputs": ["forces"] }),
        )
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let raw = |s: &str| Some(s.as_bytes().to_vec());
    let post = |what, path: &str, body: Option<Vec<u8>>, status, field| Bad {
        what,
        path: path.to_string(),
        body,
        token: TOKEN,
        status,
        field,
    };
    let sec = "/v1/sections";
    let big_batch = json!({ "model": "linear", "strains": vec![[0.0; 6]; 1001] }).to_string();
    let many_nodes = {
        let m = rectangle(B, H, 50, 40); // 2091 nodes > 2000
        json!({ "mesh": m }).to_string()
    };
    let cases = vec![
        post(
            "malformed JSON",
            sec,
            raw(r#"{"mesh": {"nodes": [[0,0],"#),
            400,
            None,
        ),
        post("not an object", sec, raw("[1, 2, 3]"), 400, None),
        post("empty body", sec, raw(""), 400, None),
        post(
            "trailing garbage",
            sec,
            Some([good_bytes(&|_| {}), b"x".to_vec()].concat()),
            400,
            None,
        ),
        post("missing mesh", sec, raw("{}"), 400, Some("mesh")),
        post(
            "missing nodes",
            sec,
            good(&|m| {
                m["mesh"].as_object_mut().unwrap().remove("nodes");
            }),
            400,
            Some("mesh.nodes"),
        ),
        post(
            "nodes wrong type",
            sec,
            good(&|m| m["mesh"]["nodes"] = json!("abc")),
            400,
            Some("mesh.nodes"),
        ),
        post(
            "node with 3 coordinates",
            sec,
            good(&|m| m["mesh"]["nodes"][1] = json!([0.0, 1.0, 2.0])),
            400,
            Some("mesh.nodes[1]"),
        ),
        post(
            "NaN literal",
            sec,
            raw(&String::from_utf8(good_bytes(&|_| {}))
                .unwrap()
                .replacen("[-0.01", "[NaN", 1)),
            400,
            Some("mesh.nodes[0]"),
        ),
        post(
            "number out of range",
            sec,
            raw(&String::from_utf8(good_bytes(&|_| {}))
                .unwrap()
                .replacen("[-0.01", "[1e999", 1)),
            400,
            Some("mesh.nodes[0]"),
        ),
        post(
            "negative node index",
            sec,
            good(&|m| m["mesh"]["elements"][0]["nodes"][0] = json!(-1)),
            400,
            Some("mesh.elements[0].nodes[0]"),
        ),
        post(
            "unknown element field",
            sec,
            good(&|m| m["mesh"]["elements"][0]["colour"] = json!("red")),
            400,
            Some("mesh.elements[0].colour"),
        ),
        post(
            "unknown material kind",
            sec,
            good(&|m| m["mesh"]["materials"]["steel"]["kind"] = json!("plastic")),
            400,
            Some("mesh.materials.steel"),
        ),
        post(
            "material missing E",
            sec,
            good(&|m| {
                m["mesh"]["materials"]["steel"]
                    .as_object_mut()
                    .unwrap()
                    .remove("E");
            }),
            400,
            Some("mesh.materials.steel.E"),
        ),
        post(
            "unknown option",
            sec,
            good(&|m| m["options"] = json!({ "order": 2 })),
            400,
            Some("options.order"),
        ),
        post(
            "unknown material name",
            sec,
            good(&|m| m["mesh"]["elements"][1]["material"] = json!("titanium")),
            422,
            Some("mesh.elements[1].material"),
        ),
        post(
            "node index out of range",
            sec,
            good(&|m| m["mesh"]["elements"][0]["nodes"][2] = json!(99)),
            422,
            Some("mesh.elements[0].nodes"),
        ),
        post(
            "inverted element",
            sec,
            good(&|m| m["mesh"]["elements"][1]["nodes"] = json!([1, 4, 5, 2])),
            422,
            Some("mesh.elements[1].nodes"),
        ),
        post(
            "5-node element",
            sec,
            good(&|m| m["mesh"]["elements"][0]["nodes"] = json!([0, 1, 4, 3, 2])),
            422,
            Some("mesh.elements[0].nodes"),
        ),
        post(
            "negative modulus",
            sec,
            good(&|m| m["mesh"]["materials"]["steel"]["E"] = json!(-1.0)),
            422,
            Some("mesh.materials.steel.E"),
        ),
        post(
            "Poisson ratio 0.5",
            sec,
            good(&|m| m["mesh"]["materials"]["steel"]["nu"] = json!(0.5)),
            422,
            Some("mesh.materials.steel.nu"),
        ),
        post(
            "mesh over the node limit",
            sec,
            raw(&many_nodes),
            413,
            Some("mesh.nodes"),
        ),
        post(
            "body over the size limit",
            sec,
            Some(vec![b' '; 300 * 1024]),
            413,
            Some("body"),
        ),
        post(
            "unknown section id",
            &format!("/v1/sections/{unknown}/stiffness"),
            raw(r#"{"strains": [[0,0,0,0,0,0]]}"#),
            404,
            Some("section_id"),
        ),
        post(
            "malformed section id",
            "/v1/sections/not-a-hash/stiffness",
            raw(r#"{"strains": []}"#),
            404,
            Some("section_id"),
        ),
        post(
            "strain of length 5",
            &stiff,
            raw(r#"{"model":"linear","strains": [[0,0,0,0,0,0],[1,2,3,4,5]]}"#),
            400,
            Some("strains[1]"),
        ),
        post(
            "strain entry a string",
            &stiff,
            raw(r#"{"model":"linear","strains": [[0,0,"x",0,0,0]]}"#),
            400,
            Some("strains[0][2]"),
        ),
        post(
            "NaN strain",
            &stiff,
            raw(r#"{"model":"linear","strains": [[NaN,0,0,0,0,0]]}"#),
            400,
            Some("strains[0][0]"),
        ),
        post(
            "missing strains",
            &stiff,
            raw(r#"{"model":"linear"}"#),
            400,
            Some("strains"),
        ),
        post(
            "unknown model",
            &stiff,
            raw(r#"{"model":"quadratic","strains": []}"#),
            400,
            Some("model"),
        ),
        post(
            "unknown output",
            &stiff,
            raw(r#"{"model":"linear","strains": [], "outputs": ["energy"]}"#),
            400,
            Some("outputs[0]"),
        ),
        post(
            "no outputs",
            &stiff,
            raw(r#"{"model":"linear","strains": [[0,0,0,0,0,0]], "outputs": []}"#),
            422,
            Some("outputs"),
        ),
        // γ11 = 0.9 is beyond the laws' moderate-strain range (|fibre strain| <= 0.5).
        post(
            "trapeze strain out of range",
            &stiff,
            raw(r#"{"model":"trapeze","strains": [[0,0,0,0,0,0],[0.9,0,0,0,0,0]]}"#),
            422,
            Some("strains[1][0]"),
        ),
        // The first state is a cache hit, so the library sees only the second: the field must still name the
        // request's index.
        post(
            "exact strain out of range after a hit",
            &stiff,
            raw(
                r#"{"model":"exact","strains": [[1e-4,0,0,0,0,0],[0.9,0,0,0,0,0]],"outputs":["forces"]}"#,
            ),
            422,
            Some("strains[1][0]"),
        ),
        post(
            "batch over the limit",
            &stiff,
            raw(&big_batch),
            413,
            Some("strains"),
        ),
        post(
            "exact recovery from forces",
            &format!("/v1/sections/{id}/recover"),
            raw(r#"{"model":"exact","forces":[1,0,0,0,0,0]}"#),
            422,
            Some("forces"),
        ),
        post(
            "recover with an unknown model",
            &format!("/v1/sections/{id}/recover"),
            raw(r#"{"model":"cubic","strains":[0,0,0,0,0,0]}"#),
            400,
            Some("model"),
        ),
        post(
            "trapeze recover with forces",
            &format!("/v1/sections/{id}/recover"),
            raw(r#"{"model":"trapeze","forces":[1,0,0,0,0,0]}"#),
            422,
            Some("forces"),
        ),
        post(
            "recover with strains and forces",
            &format!("/v1/sections/{id}/recover"),
            raw(r#"{"strains":[0,0,0,0,0,0],"forces":[0,0,0,0,0,0]}"#),
            422,
            Some("strains"),
        ),
        Bad {
            what: "GET unknown section",
            path: format!("/v1/sections/{unknown}"),
            body: None,
            token: TOKEN,
            status: 404,
            field: Some("section_id"),
        },
        Bad {
            what: "GET law of unknown section",
            path: format!("/v1/sections/{unknown}/law"),
            body: None,
            token: TOKEN,
            status: 404,
            field: Some("section_id"),
        },
        Bad {
            what: "unknown route",
            path: "/v2/everything".into(),
            body: None,
            token: TOKEN,
            status: 404,
            field: None,
        },
        Bad {
            what: "wrong method",
            path: "/v1/sections".into(),
            body: None,
            token: TOKEN,
            status: 405,
            field: None,
        },
        Bad {
            what: "missing token",
            path: format!("/v1/sections/{id}"),
            body: None,
            token: None,
            status: 401,
            field: Some("authorization"),
        },
        Bad {
            what: "bad token",
            path: format!("/v1/sections/{id}"),
            body: None,
            token: Some("guess"),
            status: 401,
            field: Some("authorization"),
        },
        Bad {
            what: "bad token on POST",
            path: "/v1/sections".into(),
            body: good(&|_| {}),
            token: Some("s3cret-tokeN"),
            status: 401,
            field: Some("authorization"),
        },
    ];
    assert!(cases.len() >= 25);
    for b in &cases {
        let r = send(b).await.unwrap();
        let status = r.status().as_u16();
        let text = r.text().await.unwrap();
        assert_eq!(status, b.status, "{}: {text}", b.what);
        let body: Value = serde_json::from_str(&text)
            .unwrap_or_else(|_| panic!("{}: error body is not JSON: {text}", b.what));
        let err = &body["error"];
        assert!(
            err["code"].as_str().is_some_and(|c| !c.is_empty()),
            "{}: {text}",
            b.what
        );
        assert!(
            err["message"].as_str().is_some_and(|c| !c.is_empty()),
            "{}: {text}",
            b.what
        );
        if let Some(f) = b.field {
            let got = err["field"]
                .as_str()
                .unwrap_or_else(|| panic!("{}: no field in {text}", b.what));
            assert!(
                got.starts_with(f),
                "{}: field '{got}', expected '{f}'",
                b.what
            );
        }
    }
    // Still healthy, still serving the good section, and nothing bad was cached.
    let r = client
        .get(s.url("/healthz"))
        .bearer_auth("s3cret-token")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let r = client
        .get(s.url(&format!("/v1/sections/{id}")))
        .bearer_auth("s3cret-token")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let m = metrics_page(&client, &s.base, Some("s3cret-token")).await;
    assert_eq!(
        section_service::http::sample(&m, "vamflex_section_analyses_total"),
        Some(7.0),
        "setup + the six 422 meshes were analysed (and rejected); nothing else"
    );
    drop(client);
    s.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bounded_mixed_load_has_no_errors_and_no_mismatches() {
    let (_tmp, dir) = cache_dir("load");
    let s = std::sync::Arc::new(TestServer::start(config(&dir)).await);
    // 6 sections: 3 posted up front (cached), 3 first seen during the load (uncached, many posts racing).
    let sizes: Vec<(f64, f64, usize, usize)> = (0..6)
        .map(|i| {
            (
                0.01 + 0.002 * i as f64,
                0.005 + 0.001 * i as f64,
                4 + i,
                2 + i,
            )
        })
        .collect();
    let mut ids = Vec::new();
    for (i, (b, h, nx, ny)) in sizes.iter().enumerate() {
        let m: shared::Mesh = serde_json::from_value(rectangle(*b, *h, *nx, *ny)).unwrap();
        ids.push(section_id(&m, &Default::default()).unwrap());
        if i < 3 {
            let (st, _) = s
                .post("/v1/sections", &section_body(&rectangle(*b, *h, *nx, *ny)))
                .await;
            assert_eq!(st, 201);
        }
    }
    const CLIENTS: usize = 16;
    const PER_CLIENT: usize = 40;
    let mut tasks = Vec::new();
    for c in 0..CLIENTS {
        let s = s.clone();
        let sizes = sizes.clone();
        let ids = ids.clone();
        tasks.push(tokio::spawn(async move {
            let mut n = 0;
            for k in 0..PER_CLIENT {
                let i = (c * 7 + k * 3) % sizes.len();
                let (b, h, nx, ny) = sizes[i];
                match k % 3 {
                    0 => {
                        let (st, v) = s.post("/v1/sections", &section_body(&rectangle(b, h, nx, ny))).await;
                        assert!(st == 200 || st == 201, "POST {st} {v}");
                        assert_eq!(v["section_id"], ids[i].as_str());
                        check_rectangle_properties(&v["properties"], b, h);
                    }
                    1 => {
                        let (st, v) = s.get(&format!("/v1/sections/{}", ids[i])).await;
                        // Uncached sections are unknown until some client has posted them.
                        if i < 3 || st == 200 {
                            assert_eq!(st, 200, "{v}");
                            assert_eq!(v["section_id"], ids[i].as_str());
                            check_rectangle_properties(&v["properties"], b, h);
                        } else {
                            assert_eq!(st, 404);
                        }
                    }
                    _ => {
                        let g = 1e-4 * (1 + k) as f64;
                        let req = json!({ "model": "linear", "strains": [[g, 0, 0, 0, 0, 0]], "outputs": ["forces"] });
                        let (st, v) = s.post(&format!("/v1/sections/{}/stiffness", ids[i]), &req).await;
                        if i < 3 || st == 200 {
                            assert_eq!(st, 200, "{v}");
                            // F1 = E·b·h·γ11 for this section and this state: a mismatched response fails here.
                            let f1 = v["results"][0]["forces"][0].as_f64().unwrap();
                            assert!(rel(f1, E * b * h * g) < 1e-9, "F1 {f1} for section {i}, γ11 {g}");
                        } else {
                            assert_eq!(st, 404);
                        }
                    }
                }
                n += 1;
            }
            n
        }));
    }
    let mut done = 0;
    for t in tasks {
        done += t.await.unwrap();
    }
    assert_eq!(done, CLIENTS * PER_CLIENT, "every request answered");
    // Each section analysed once, whatever the interleaving.
    let analyses = s.metric("vamflex_section_analyses_total").await;
    assert_eq!(analyses, 6.0);
    let m = s.metrics().await;
    for code in ["400", "413", "422", "500", "503"] {
        assert!(
            !m.contains(&format!("status=\"{code}\"")),
            "unexpected {code} in\n{m}"
        );
    }
    std::sync::Arc::try_unwrap(s).ok().unwrap().stop().await;
}

/// The real binary: a section answered with 201 survives `kill -9` right after the answer.
#[test]
fn binary_survives_kill_9() {
    let (_tmp, dir) = cache_dir("kill9");
    let bin = std::path::Path::new(env!("CARGO_BIN_EXE_section-service"));
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let client = reqwest::Client::builder().no_proxy().build().unwrap();
    let body = section_body(&rectangle(B, H, 5, 3));
    let mut service = Service::start(bin, &dir, "127.0.0.1:0");
    let base = service.url.clone();
    let first: Value = rt.block_on(async {
        let r = client
            .post(format!("{base}/v1/sections"))
            .json(&body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 201);
        r.json().await.unwrap()
    });
    service.kill(); // SIGKILL
    std::thread::sleep(Duration::from_millis(100));
    let mut service = Service::start(bin, &dir, "127.0.0.1:0");
    let base = service.url.clone();
    rt.block_on(async {
        let r = client
            .post(format!("{base}/v1/sections"))
            .json(&body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "the section must have survived kill -9");
        assert_eq!(r.json::<Value>().await.unwrap(), first);
        let m = metrics_page(&client, &base, None).await;
        assert_eq!(
            section_service::http::sample(&m, "vamflex_section_analyses_total"),
            Some(0.0)
        );
    });
    service.kill();
}

/// (hits of the in-memory tier, states evaluated by the law)
async fn hot_counts(s: &TestServer) -> (f64, f64) {
    (
        s.metric("vamflex_fragment_cache_hits_total").await,
        s.metric("vamflex_law_states_evaluated_total").await,
    )
}

/// The in-memory tier of serialized results (`http::fragments`) answers with exactly the bytes the uncached
/// path computes, and only for exactly the same input bits. Reference: a server with both cache tiers
/// disabled, which formats every number from the law's result (serde_json, `float_roundtrip`).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hot_fragments_match_fresh_answers_and_never_share_entries() {
    let (_tmp, dir) = cache_dir("fragments");
    let mesh = rectangle(B, H, 6, 3);
    let s = TestServer::start(config(&dir)).await;
    let (st, first) = s.post("/v1/sections", &section_body(&mesh)).await;
    assert_eq!(st, 201);
    let id = first["section_id"].as_str().unwrap().to_string();
    let path = format!("/v1/sections/{id}/stiffness");
    let x = 1e-3f64;
    let a = [x, 1e-4, -2e-4, 0.3, 0.5, -0.2];
    let mut a_up = a;
    a_up[0] = f64::from_bits(x.to_bits() + 1); // one ulp apart
    let zero = [0.0f64; 6];
    let mut neg_zero = zero;
    neg_zero[5] = -0.0;
    let b = [-2e-3, 0.0, 3e-4, -0.1, 0.2, 0.4];
    let batch = |states: &[[f64; 6]]| json!({ "model": "trapeze", "strains": states });

    let (st, cold) = s.post_bytes(&path, &batch(&[a, zero])).await;
    assert_eq!(st, 200);
    assert_eq!(hot_counts(&s).await, (0.0, 2.0));
    let (st, warm) = s.post_bytes(&path, &batch(&[a, zero])).await;
    assert_eq!(st, 200);
    assert_eq!(
        hot_counts(&s).await,
        (2.0, 2.0),
        "the second batch is two hits"
    );
    assert_eq!(cold, warm);
    // 1 ulp and the sign of zero are other inputs: misses, evaluated by the law.
    let (st, other) = s.post_bytes(&path, &batch(&[a_up, neg_zero])).await;
    assert_eq!(st, 200);
    assert_eq!(
        hot_counts(&s).await,
        (2.0, 4.0),
        "a 1-ulp or -0.0 state never hits"
    );
    // A batch mixing hits and a miss, in request order.
    let (st, mixed) = s.post_bytes(&path, &batch(&[zero, b, a])).await;
    assert_eq!(st, 200);
    assert_eq!(hot_counts(&s).await, (4.0, 5.0));
    // Exact states: computed, then from memory, then (after a restart) from disk and promoted again.
    let exact = json!({ "model": "exact", "strains": [[1e-3, 0, 0, 0.2, 0, 0]], "outputs": ["forces", "tangent"] });
    let (st, ex_cold) = s.post_bytes(&path, &exact).await;
    assert_eq!(st, 200);
    let (st, ex_warm) = s.post_bytes(&path, &exact).await;
    assert_eq!(st, 200);
    assert_eq!(s.metric("vamflex_fragment_cache_hits_total").await, 5.0);
    assert_eq!(ex_cold, ex_warm);
    s.stop().await;
    let s = TestServer::start(config(&dir)).await;
    let (st, ex_disk) = s.post_bytes(&path, &exact).await;
    assert_eq!(st, 200);
    assert_eq!(s.metric("vamflex_strain_cache_hits_total").await, 1.0);
    assert_eq!(s.metric("vamflex_fragment_cache_hits_total").await, 0.0);
    let (st, ex_promoted) = s.post_bytes(&path, &exact).await;
    assert_eq!(st, 200);
    assert_eq!(s.metric("vamflex_fragment_cache_hits_total").await, 1.0);
    assert_eq!(ex_disk, ex_cold);
    assert_eq!(ex_promoted, ex_cold);
    s.stop().await;

    // The reference: no cache tier at all.
    let mut cfg = config(&dir);
    cfg.fragment_cache_bytes = 0;
    cfg.strain_cache_models = vec![];
    let s = TestServer::start(cfg).await;
    let fresh = |body: Value| {
        let s = &s;
        let path = &path;
        async move {
            let (st, bytes) = s.post_bytes(path, &body).await;
            assert_eq!(st, 200);
            bytes
        }
    };
    for (name, served, body) in [
        ("warm", &warm, batch(&[a, zero])),
        ("1 ulp / -0.0", &other, batch(&[a_up, neg_zero])),
        ("mixed", &mixed, batch(&[zero, b, a])),
        ("exact from memory", &ex_warm, exact.clone()),
        ("exact from disk", &ex_disk, exact.clone()),
    ] {
        let reference = fresh(body).await;
        // Number by number, bit for bit (the JSON round-trips f64 exactly), and then byte for byte.
        let got: shared::api::StiffnessResponse = serde_json::from_slice(served).unwrap();
        let want: shared::api::StiffnessResponse = serde_json::from_slice(&reference).unwrap();
        assert_eq!(got.results.len(), want.results.len(), "{name}");
        for (g, w) in got.results.iter().zip(&want.results) {
            let bits = |r: &shared::api::StiffnessResult| -> Vec<u64> {
                let mut v: Vec<u64> = r.forces.iter().flatten().map(|x| x.to_bits()).collect();
                for m in [&r.tangent, &r.secant].into_iter().flatten() {
                    v.extend(m.as_flattened().iter().map(|x| x.to_bits()));
                }
                v
            };
            assert_eq!(bits(g), bits(w), "{name}");
            assert_eq!(
                (g.forces.is_some(), g.tangent.is_some(), g.secant.is_some()),
                (w.forces.is_some(), w.tangent.is_some(), w.secant.is_some()),
                "{name}"
            );
        }
        assert_eq!(served, &reference, "{name}: bytes");
    }
    assert_eq!(s.metric("vamflex_fragment_cache_hits_total").await, 0.0);
    s.stop().await;
}

/// A graded bicubic (Q16) mesh through the service: created, then served from the cache with the same
/// numbers, with the closed-form area, mass and EA of the rectangle (exact for Q16: the Poisson
/// contraction of uniform extension is linear in (x2, x3)) and 16-node elements in the mesh statistics.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_graded_quad16_mesh_is_analysed_and_cached() {
    use section_service::mesh::{rectangle_graded, ElementKind};
    let (_tmp, dir) = cache_dir("quad16");
    let material = shared::Material::Isotropic {
        E,
        nu: NU,
        rho: RHO,
    };
    let mesh = rectangle_graded(B, H, 4, 2, ElementKind::Quad16, 0.8, "steel", material).unwrap();
    let body = section_body(&serde_json::to_value(&mesh).unwrap());
    let s = TestServer::start(config(&dir)).await;
    let (st, first) = s.post("/v1/sections", &body).await;
    assert_eq!(st, 201, "{first}");
    check_rectangle_properties(props_of(&first), B, H);
    assert_eq!(props_of(&first)["mesh_stats"]["element_types"]["quad16"], 8);
    let (st, again) = s.post("/v1/sections", &body).await;
    assert_eq!(st, 200);
    assert_eq!(again, first);
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 1.0);
    s.stop().await;
}

/// `/recover` of an initially twisted and curved section with the nonlinear models: the answer names the
/// model, and its resultants equal the forces `/stiffness` serves for the same model and state (the
/// curved laws, `docs/theory/nonlinear-laws.md` §2.6): `exact` to 1e-4 of the largest component (the
/// linear correction's second-order moment arm), `trapeze` (with its `correction_forces`) to 1e-9.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn recover_serves_the_curved_nonlinear_fields() {
    let (_tmp, dir) = cache_dir("curved_nonlinear");
    let s = TestServer::start(config(&dir)).await;
    let mut mesh = rectangle(B, H, 8, 4);
    mesh["initial_curvature"] = json!({ "k1": 20.0, "k3": 15.0 });
    let (st, sec) = s.post("/v1/sections", &section_body(&mesh)).await;
    assert_eq!(st, 201, "{sec}");
    let id = sec["section_id"].as_str().unwrap().to_string();
    let e = [1e-3, 2e-4, -1e-4, 0.2, 0.1, -0.15];
    for (model, tol) in [("exact", 1e-4), ("trapeze", 1e-9)] {
        let (st, law) = s
            .post(
                &format!("/v1/sections/{id}/stiffness"),
                &json!({ "model": model, "strains": [e], "outputs": ["forces"] }),
            )
            .await;
        assert_eq!(st, 200, "{law}");
        let (st, rec) = s
            .post(
                &format!("/v1/sections/{id}/recover"),
                &json!({ "model": model, "strains": e }),
            )
            .await;
        assert_eq!(st, 200, "{rec}");
        assert_eq!(rec["model"], model);
        let rec: shared::recovery::RecoverOutput = serde_json::from_value(rec).unwrap();
        let res = rec.resultants();
        let f: Vec<f64> = (0..6)
            .map(|i| law["results"][0]["forces"][i].as_f64().unwrap())
            .collect();
        for i in 0..6 {
            let scale = if i < 3 { &f[..3] } else { &f[3..] }
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                (res[i] - f[i]).abs() < tol * scale,
                "{model} {i}: field {} vs law {}",
                res[i],
                f[i]
            );
        }
    }
    s.stop().await;
}
