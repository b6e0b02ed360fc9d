//! Bounded work and error details of the HTTP service, against a real `section-service serve` process
//! (docs/http-api.md, "Limits" and "Errors"): per-model batch limits, the response-size bound, 415 for
//! bodies that are not JSON, cancellation of `exact` work at the deadline and when the client goes away
//! (measured in the server's CPU time), single flight of identical `exact` states, the bounded `exact`
//! pool, the range checks of `/recover`, field paths of parse errors, and what clients see for requests
//! the HTTP layer rejects before routing.
mod http_support;

use http_support::{metric, rectangle};
use serde_json::{json, Value};
use std::io::Write;
use std::net::TcpStream;
use std::time::{Duration, Instant};
use test_support::{Service, TempDir};

fn start(extra: &[&str]) -> (TempDir, Service) {
    let tmp = test_support::temp_dir("http-limits");
    let svc = Service::start_with(
        std::path::Path::new(env!("CARGO_BIN_EXE_section-service")),
        &tmp.path().join("cache"),
        "127.0.0.1:0",
        extra,
    );
    (tmp, svc)
}

fn client() -> reqwest::Client {
    reqwest::Client::builder().no_proxy().build().unwrap()
}

async fn post(c: &reqwest::Client, url: &str, body: &Value) -> (u16, Value) {
    let r = c.post(url).json(body).send().await.unwrap();
    let st = r.status().as_u16();
    (st, r.json().await.unwrap())
}

/// POST an `exact` batch of `strains` (all outputs).
async fn post_exact(
    c: &reqwest::Client,
    url: &str,
    strains: impl serde::Serialize,
) -> (u16, Value) {
    post(c, url, &json!({ "model": "exact", "strains": strains })).await
}

/// POST a rectangle section and return its id.
async fn section(c: &reqwest::Client, svc: &Service, nx: usize, ny: usize) -> String {
    let (st, v) = post(
        c,
        &format!("{}/v1/sections", svc.url),
        &json!({ "mesh": rectangle(0.1, 0.2, nx, ny) }),
    )
    .await;
    assert!(st == 200 || st == 201, "{v}");
    v["section_id"].as_str().unwrap().to_string()
}

/// A service started with the `extra` flags, a client, and the id of an `nx` x `ny` rectangle section
/// posted to it.
async fn with_section(
    extra: &[&str],
    nx: usize,
    ny: usize,
) -> (TempDir, Service, reqwest::Client, String) {
    let (tmp, svc) = start(extra);
    let c = client();
    let id = section(&c, &svc, nx, ny).await;
    (tmp, svc, c, id)
}

fn error_of(v: &Value) -> (&str, &str, Option<&str>) {
    let e = &v["error"];
    (
        e["code"]
            .as_str()
            .unwrap_or_else(|| panic!("no envelope: {v}")),
        e["message"].as_str().unwrap(),
        e["field"].as_str(),
    )
}

/// `n` distinct strain states of moderate size (all within the laws' range for a 0.1 x 0.2 section).
fn distinct_states(n: usize, seed: f64) -> Vec<[f64; 6]> {
    (0..n)
        .map(|i| {
            let t = seed + i as f64 * 1e-3;
            [
                1e-3 * t.sin(),
                1e-4 * t.cos(),
                0.0,
                0.05 * t.cos(),
                0.1 * t.sin(),
                0.02,
            ]
        })
        .collect()
}

/// User + system CPU seconds of a process so far (`/proc/PID/stat`, fields 14 and 15 in clock ticks of
/// 1/100 s, the value of USER_HZ on Linux).
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let after = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = after.split_whitespace().collect();
    // after ") ": field 3 (state) is f[0], so utime (14) is f[11] and stime (15) f[12].
    (f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap()) / 100.0
}

/// The longest JSON of one state's result (docs/http-api.md): 24 characters per number, the brackets,
/// commas and field names, and the comma between states. Written out here from the format itself.
fn bound_per_state(forces: bool, tangent: bool, secant: bool) -> usize {
    let vec6 = 1 + 6 * 24 + 5 + 1;
    let mat6 = 1 + 6 * vec6 + 5 + 1;
    let mut n = 2 + 1; // braces, separator
    if forces {
        n += r#""forces":"#.len() + vec6 + 1;
    }
    if tangent {
        n += r#""tangent":"#.len() + mat6 + 1;
    }
    if secant {
        n += r#""secant":"#.len() + mat6 + 1;
    }
    n
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn batch_limits_are_per_model_and_the_answer_size_is_bounded() {
    let (_tmp, svc, c, id) =
        with_section(&["--max-batch-exact", "3", "--max-response-mib", "1"], 4, 4).await;
    let url = format!("{}/v1/sections/{id}/stiffness", svc.url);

    // exact: 4 states > 3 -> 413 naming the field, the model and the limit; trapeze takes the same batch.
    let four = distinct_states(4, 0.0);
    let (st, v) = post(&c, &url, &json!({ "model": "exact", "strains": four })).await;
    assert_eq!(st, 413, "{v}");
    let (code, msg, field) = error_of(&v);
    assert_eq!((code, field), ("batch_too_large", Some("strains")));
    assert!(msg.contains("at most 3") && msg.contains("exact"), "{msg}");
    let (st, v) = post(&c, &url, &json!({ "model": "trapeze", "strains": four })).await;
    assert_eq!(st, 200, "{v}");

    // Response bound: 1 MiB. All outputs: 2011 bytes per state at most.
    let per_all = bound_per_state(true, true, true);
    assert_eq!(per_all, 2011);
    let fit = ((1usize << 20) - 16) / per_all;
    let zeros = |n: usize| vec![[0.0f64; 6]; n];
    let (st, v) = post(
        &c,
        &url,
        &json!({ "model": "linear", "strains": zeros(fit + 1) }),
    )
    .await;
    assert_eq!(st, 413, "{v}");
    let (code, msg, field) = error_of(&v);
    assert_eq!((code, field), ("response_too_large", Some("strains")));
    assert!(
        msg.contains("1048576") && msg.contains(&format!("at most {fit} states")),
        "{msg}"
    );
    let r = c
        .post(&url)
        .json(&json!({ "model": "linear", "strains": distinct_states(fit, 1.0) }))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let body = r.bytes().await.unwrap();
    assert!(body.len() <= 16 + fit * per_all, "{} bytes", body.len());
    let results: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(results["results"].as_array().unwrap().len(), fit);
    // Fewer outputs: forces alone fit about 11x more states.
    let per_forces = bound_per_state(true, false, false);
    let fit_forces = ((1usize << 20) - 16) / per_forces;
    assert!(fit_forces > 10 * fit);
    let req = |n| json!({ "model": "linear", "strains": zeros(n), "outputs": ["forces"] });
    assert_eq!(post(&c, &url, &req(fit_forces)).await.0, 200);
    assert_eq!(post(&c, &url, &req(fit_forces + 1)).await.0, 413);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn posts_that_are_not_json_get_415() {
    let (_tmp, svc) = start(&[]);
    let c = client();
    let body = json!({ "mesh": rectangle(0.1, 0.2, 2, 1) }).to_string();
    let url = format!("{}/v1/sections", svc.url);
    for ct in [
        Some("text/plain"),
        None,
        Some("application/x-www-form-urlencoded"),
    ] {
        let mut r = c.post(&url).body(body.clone());
        if let Some(ct) = ct {
            r = r.header("content-type", ct);
        }
        let r = r.send().await.unwrap();
        assert_eq!(r.status(), 415, "{ct:?}");
        let v: Value = r.json().await.unwrap();
        let (code, _, field) = error_of(&v);
        assert_eq!(
            (code, field),
            ("unsupported_media_type", Some("content-type"))
        );
    }
    let r = c
        .post(&url)
        .header("content-type", "Application/JSON; charset=utf-8")
        .body(body.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 201);
    let id: Value = r.json().await.unwrap();
    let id = id["section_id"].as_str().unwrap();
    for route in ["stiffness", "recover"] {
        let r = c
            .post(format!("{}/v1/sections/{id}/{route}", svc.url))
            .header("content-type", "text/plain")
            .body(r#"{"strains":[[0,0,0,0,0,0]]}"#)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 415, "{route}");
    }
}

/// Post `states` as one `exact` batch on a raw connection and return it (the caller decides when to
/// read or to close it).
fn raw_exact_request(addr: &str, id: &str, states: &[[f64; 6]]) -> TcpStream {
    let body = json!({ "model": "exact", "strains": states }).to_string();
    let mut s = TcpStream::connect(addr).unwrap();
    write!(
        s,
        "POST /v1/sections/{id}/stiffness HTTP/1.1\r\nHost: {addr}\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    s
}

/// CPU seconds the server burns during `window` after `t`, sampled from `/proc`.
fn cpu_during(pid: u32, window: Duration) -> f64 {
    let a = cpu_seconds(pid);
    std::thread::sleep(window);
    cpu_seconds(pid) - a
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exact_work_stops_at_the_deadline_and_when_the_client_goes_away() {
    let (_tmp, svc, c, id) =
        with_section(&["--timeout-s", "2", "--max-batch-exact", "5000"], 8, 8).await;
    let url = format!("{}/v1/sections/{id}/stiffness", svc.url);
    // Cost of one exact state on this mesh (all outputs: five solves each), to size a batch that needs
    // well over the time limit.
    let (st, v) = post_exact(&c, &url, distinct_states(1, 99.0)).await;
    assert_eq!(st, 200, "{v}");
    let t0 = Instant::now();
    let (st, v) = post_exact(&c, &url, distinct_states(4, 100.0)).await;
    assert_eq!(st, 200, "{v}");
    let per_state = t0.elapsed().as_secs_f64() / 4.0;
    let n = ((12.0 / per_state) as usize).clamp(60, 5000);
    let cancelled0 = metric(&c, &svc.url, "vamflex_exact_evaluations_cancelled_total").await;

    // The deadline: a 503 after about 1 s, then no more CPU work for this batch.
    let t0 = Instant::now();
    let (st, v) = post_exact(&c, &url, distinct_states(n, 0.0)).await;
    let waited = t0.elapsed().as_secs_f64();
    assert_eq!(st, 503, "{v}");
    assert_eq!(error_of(&v).0, "timeout");
    assert!(waited < 4.0, "503 after {waited:.2} s");
    std::thread::sleep(Duration::from_millis(300));
    let burnt = cpu_during(svc.pid(), Duration::from_secs(2));
    eprintln!("exact batch of {n} states ({per_state:.4} s each): CPU in the 2 s after the 503: {burnt:.2} s");
    assert!(burnt < 0.3, "{burnt:.2} CPU-s in the 2 s after the 503");
    assert!(metric(&c, &svc.url, "vamflex_exact_evaluations_cancelled_total").await > cancelled0);

    // The client goes away: a fresh service with a long limit, a batch abandoned after 0.5 s.
    drop(svc);
    let (_tmp2, svc) = start(&["--timeout-s", "60", "--max-batch-exact", "5000"]);
    let id = section(&c, &svc, 8, 8).await;
    let url = format!("{}/v1/sections/{id}/stiffness", svc.url);
    let (st, v) = post_exact(&c, &url, distinct_states(1, 99.0)).await;
    assert_eq!(st, 200, "{v}");
    let s = raw_exact_request(&svc.addr, &id, &distinct_states(n, 7.0));
    std::thread::sleep(Duration::from_millis(500));
    let busy = cpu_during(svc.pid(), Duration::from_millis(500));
    assert!(
        busy > 0.1,
        "the batch was not running ({busy:.2} CPU-s in 0.5 s)"
    );
    drop(s);
    std::thread::sleep(Duration::from_millis(500));
    let burnt = cpu_during(svc.pid(), Duration::from_secs(2));
    eprintln!(
        "CPU in the 2 s after the client closed: {burnt:.2} s (running: {busy:.2} per 0.5 s)"
    );
    assert!(burnt < 0.3, "{burnt:.2} CPU-s after the client went away");
    let c = client();
    assert_eq!(
        metric(&c, &svc.url, "vamflex_exact_evaluations_cancelled_total").await,
        1.0
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn identical_exact_requests_evaluate_each_state_once() {
    let (_tmp, svc, c, id) = with_section(&[], 6, 6).await;
    let url = format!("{}/v1/sections/{id}/stiffness", svc.url);
    let states = distinct_states(3, 3.0);
    let body = json!({ "model": "exact", "strains": states });
    let evaluated0 = metric(&c, &svc.url, "vamflex_law_states_evaluated_total").await;
    let joined0 = metric(&c, &svc.url, "vamflex_exact_states_joined_total").await;
    let answers = futures_join(&c, &url, &body, 32).await;
    for (st, bytes) in &answers {
        assert_eq!(*st, 200, "{}", String::from_utf8_lossy(bytes));
        assert_eq!(bytes, &answers[0].1, "every answer is the same bytes");
    }
    let evaluated = metric(&c, &svc.url, "vamflex_law_states_evaluated_total").await - evaluated0;
    let joined = metric(&c, &svc.url, "vamflex_exact_states_joined_total").await - joined0;
    eprintln!("32 identical requests of 3 states: {evaluated} evaluations, {joined} states joined");
    assert_eq!(evaluated, 3.0, "one evaluation per distinct state");
    assert!(joined >= 3.0, "no request waited for another's evaluation");
    assert_eq!(
        metric(&c, &svc.url, "vamflex_exact_states_in_flight").await,
        0.0
    );
    // The answer is the library's.
    let v: Value = serde_json::from_slice(&answers[0].1).unwrap();
    assert_eq!(v["results"].as_array().unwrap().len(), 3);
}

/// `k` concurrent POSTs of `body`: (status, body bytes) of each.
async fn futures_join(
    c: &reqwest::Client,
    url: &str,
    body: &Value,
    k: usize,
) -> Vec<(u16, Vec<u8>)> {
    let tasks: Vec<_> = (0..k)
        .map(|_| {
            let r = c.post(url).json(body).send();
            tokio::spawn(async move {
                let r = r.await.unwrap();
                let st = r.status().as_u16();
                (st, r.bytes().await.unwrap().to_vec())
            })
        })
        .collect();
    let mut out = Vec::new();
    for t in tasks {
        out.push(t.await.unwrap());
    }
    out
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_exact_pool_answers_503_with_retry_after() {
    let (_tmp, svc, c, id) =
        with_section(&["--exact-workers", "1", "--exact-queue", "0"], 8, 8).await;
    let url = format!("{}/v1/sections/{id}/stiffness", svc.url);
    let long = tokio::spawn({
        let c = c.clone();
        let url = url.clone();
        async move { post_exact(&c, &url, distinct_states(60, 0.0)).await }
    });
    let t0 = Instant::now();
    while metric(&c, &svc.url, "vamflex_exact_states_in_flight").await == 0.0 {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the long batch never started"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let other = json!({ "model": "exact", "strains": distinct_states(2, 50.0) });
    let r = c.post(&url).json(&other).send().await.unwrap();
    let status = r.status().as_u16();
    let retry = r
        .headers()
        .get("retry-after")
        .map(|v| v.to_str().unwrap().to_string());
    let v: Value = r.json().await.unwrap();
    assert!(
        !long.is_finished(),
        "the long batch finished before the probe; make it longer"
    );
    assert_eq!(status, 503, "{v}");
    assert_eq!(error_of(&v).0, "busy");
    assert_eq!(retry.as_deref(), Some("1"));
    let (st, v) = long.await.unwrap();
    assert_eq!(st, 200, "{v}");
    // Once the pool is free the same batch is served.
    assert_eq!(post(&c, &url, &other).await.0, 200);
    assert_eq!(
        metric(&c, &svc.url, "vamflex_exact_batches_rejected_total").await,
        1.0
    );
}

fn no_long_numbers(msg: &str) {
    let longest = msg
        .split(|c: char| !c.is_ascii_digit())
        .map(str::len)
        .max()
        .unwrap_or(0);
    assert!(longest <= 20, "a {longest}-digit number in: {msg}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn recover_checks_its_range_and_errors_name_their_fields() {
    let (_tmp, svc, c, id) = with_section(&[], 4, 4).await;
    let url = format!("{}/v1/sections/{id}/recover", svc.url);
    // Every case is out of range: the code is `strain_out_of_range`, the field the offending component.
    let cases = [
        (json!({ "strains": [1e300, 0, 0, 0, 0, 0] }), "strains[0]"),
        (json!({ "strains": [0, 0, 0, 0, 0, 1e300] }), "strains[5]"),
        (json!({ "strains": [0.6, 0, 0, 0, 0, 0] }), "strains[0]"),
        (json!({ "forces": [1e300, 0, 0, 0, 0, 0] }), "forces"),
        (
            json!({ "strains": [1e-3, 0, 0, 0, 0, 0], "strain_derivatives": [0, 0, 0, 1e300, 0, 0] }),
            "strain_derivatives[3]",
        ),
    ];
    for (body, field) in cases {
        let (st, v) = post(&c, &url, &body).await;
        assert_eq!(st, 422, "{body}: {v}");
        let (code, msg, got_field) = error_of(&v);
        assert_eq!(
            (code, got_field),
            ("strain_out_of_range", Some(field)),
            "{body}: {v}"
        );
        no_long_numbers(msg);
    }
    // In range: 200 with finite numbers only (a null would fail to parse as f64 here).
    let (st, v) = post(&c, &url, &json!({ "forces": [1e3, 0, 0, 0, 10.0, 0] })).await;
    assert_eq!(st, 200, "{v}");
    let out: shared::recovery::RecoverOutput = serde_json::from_value(v).unwrap();
    assert!(out.elements.iter().all(|e| e
        .gauss_points
        .iter()
        .all(|p| p.stress_beam.iter().all(|x| x.is_finite()))));

    // Parse errors: the field path is not doubled, a 7-component strain is a field error, and no message
    // prints a 300-digit number.
    let stiff = format!("{}/v1/sections/{id}/stiffness", svc.url);
    let raw = |url: &str, body: &str| {
        let r = c
            .post(url)
            .header("content-type", "application/json")
            .body(body.to_string())
            .send();
        async move {
            let r = r.await.unwrap();
            (r.status().as_u16(), r.json::<Value>().await.unwrap())
        }
    };
    let sections = format!("{}/v1/sections", svc.url);
    let mesh = rectangle(0.1, 0.2, 2, 1);
    let with_options = json!({ "mesh": mesh, "options": { "fast": true } }).to_string();
    let mut bad_node = json!({ "mesh": mesh });
    bad_node["mesh"]["elements"][0]["nodes"][0] = json!(1e300);
    let parse_cases = [
        (
            url.as_str(),
            r#"{"x": 1}"#.to_string(),
            "x",
            "invalid_request",
            None,
        ),
        (
            sections.as_str(),
            with_options,
            "options.fast",
            "invalid_request",
            None,
        ),
        (
            stiff.as_str(),
            r#"{"model":"linear","strains":[[1,2,3,4,5,6,7]]}"#.to_string(),
            "strains[0]",
            "invalid_request",
            Some("expected 6 components, got 7"),
        ),
        (
            stiff.as_str(),
            "{\"model\":\"linear\",\"strains\":[[0,0,0,0,0,0],\n [ 1, 2 ,3,4,5,6 , 7, 8]]}"
                .to_string(),
            "strains[1]",
            "invalid_request",
            Some("expected 6 components, got 8"),
        ),
        (
            sections.as_str(),
            bad_node.to_string(),
            "mesh.elements[0].nodes[0]",
            "invalid_request",
            None,
        ),
        (
            stiff.as_str(),
            r#"{"model":"trapeze","strains":[[1e300,0,0,0,0,0]]}"#.to_string(),
            "strains[0][0]",
            "strain_out_of_range",
            None,
        ),
    ];
    for (u, body, field, code, message) in parse_cases {
        let (st, v) = raw(u, &body).await;
        assert!(st == 400 || st == 422, "{body}: {st} {v}");
        let (got_code, msg, got_field) = error_of(&v);
        assert_eq!((got_code, got_field), (code, Some(field)), "{body}: {v}");
        if let Some(m) = message {
            assert_eq!(msg, m);
        }
        no_long_numbers(msg);
    }
    // An id segment that is not UTF-8 once decoded: the JSON 404 of an unknown section.
    let r = c
        .get(format!("{}/v1/sections/%FF%FE/law", svc.url))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 404);
    let v: Value = r.json().await.unwrap();
    assert_eq!(error_of(&v).2, Some("section_id"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn healthz_is_open_and_metrics_need_the_token() {
    let tmp = test_support::temp_dir("http-limits-token");
    let tokens = tmp.path().join("tokens");
    std::fs::write(&tokens, "t0ken\n").unwrap();
    let svc = Service::start_with(
        std::path::Path::new(env!("CARGO_BIN_EXE_section-service")),
        &tmp.path().join("cache"),
        "127.0.0.1:0",
        &["--token-file", tokens.to_str().unwrap()],
    );
    let c = client();
    let r = c.get(format!("{}/healthz", svc.url)).send().await.unwrap();
    assert_eq!(r.status(), 200);
    let v: Value = r.json().await.unwrap();
    assert_eq!(v["status"], "ok");
    for path in ["/metrics", "/openapi.json", "/v1/sections/00/law"] {
        let r = c.get(format!("{}{path}", svc.url)).send().await.unwrap();
        assert_eq!(r.status(), 401, "{path}");
    }
    let r = c
        .get(format!("{}/metrics", svc.url))
        .bearer_auth("t0ken")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
}
