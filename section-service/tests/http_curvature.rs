//! `options.curvature` over HTTP: on a curved mesh, `POST /v1/sections` with `"exact"` is its own
//! section (its own content-hash id) and serves the exact solve's numbers, which differ from the
//! default expansion's; both answers are the library's analysis of the same input, bit for bit.
mod http_support;

use http_support::*;
use serde_json::json;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_exact_curvature_option_is_its_own_section_with_its_own_numbers() {
    let (_tmp, dir) = cache_dir("curvature");
    let s = TestServer::start(config(&dir)).await;
    let mut mesh = rectangle(0.02, 0.01, 8, 4);
    mesh["initial_curvature"] = json!({ "k1": 5.0, "k2": 10.0, "k3": -8.0 });
    let typed: shared::Mesh = serde_json::from_value(mesh.clone()).unwrap();
    let mut answers = Vec::new();
    for options in [json!({}), json!({ "curvature": "exact" })] {
        let (st, answer) = s
            .post("/v1/sections", &json!({ "mesh": mesh, "options": options }))
            .await;
        assert_eq!(st, 201, "{answer}");
        let opts: shared::api::SectionOptions = serde_json::from_value(options).unwrap();
        let id = answer["section_id"].as_str().unwrap().to_string();
        assert_eq!(id, section_service::section_id(&typed, &opts).unwrap());
        let lib = section_service::analyze(&typed, &opts).unwrap();
        assert_eq!(
            answer["properties"]["timoshenko_stiffness"],
            serde_json::to_value(lib.properties.timoshenko_stiffness).unwrap()
        );
        answers.push((id, answer));
    }
    assert_ne!(answers[0].0, answers[1].0);
    let k6 = |a: &serde_json::Value| -> shared::Mat6 {
        serde_json::from_value(a["properties"]["timoshenko_stiffness"].clone()).unwrap()
    };
    let (d, e) = (k6(&answers[0].1), k6(&answers[1].1));
    // the shear rows move with the exact solve (first order in k here, k·h ≈ 0.1)
    let shear = (0..6).any(|j| (d[1][j] - e[1][j]).abs() > 1e-6 * (d[1][1] * d[j][j]).abs().sqrt());
    assert!(shear, "{d:?} vs {e:?}");
    assert_eq!(s.metric("vamflex_section_analyses_total").await, 2.0);
    s.stop().await;
}
