//! Helpers of the HTTP integration tests: a real server on an ephemeral loopback port (in-process through
//! `section_service::http::serve`), a client, cache directories and metric readers (also for a
//! `section-service serve` process: [`metrics_page`], [`metric`]). The rectangle meshes
//! (`rectangle`: b x h, nx x ny 4-node quadrilaterals of steel) and `rel` are the test-support crate's.
#![allow(dead_code)]

use section_service::http::{self, Config};
use serde_json::{json, Value};
use std::io::Read;
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
pub use test_support::{rectangle_json as rectangle, rel};
use test_support::{TempDir, E_STEEL, NU_STEEL, RHO_STEEL};
use tokio::sync::oneshot;

pub struct TestServer {
    pub addr: SocketAddr,
    pub base: String,
    pub client: reqwest::Client,
    stop: Option<oneshot::Sender<()>>,
    handle: Option<tokio::task::JoinHandle<Result<(), http::ServeError>>>,
}

impl TestServer {
    pub async fn start(config: Config) -> TestServer {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let (tx, rx) = oneshot::channel();
        let handle = tokio::spawn(http::serve(listener, config, async move {
            let _ = rx.await;
        }));
        let s = TestServer {
            addr,
            base: format!("http://{addr}"),
            client: reqwest::Client::builder().no_proxy().build().unwrap(),
            stop: Some(tx),
            handle: Some(handle),
        };
        // Wait until the cache is open and the router answers.
        for _ in 0..200 {
            if let Ok(r) = s.client.get(s.url("/healthz")).send().await {
                if r.status().as_u16() != 0 {
                    return s;
                }
            }
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
        }
        panic!("server did not come up");
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    /// Graceful stop; returns when the cache is flushed and closed (so the directory can be reopened).
    pub async fn stop(mut self) {
        let client = std::mem::replace(&mut self.client, reqwest::Client::new());
        drop(client);
        let _ = self.stop.take().unwrap().send(());
        self.handle.take().unwrap().await.unwrap().unwrap();
    }

    /// Send `request` and return the status with the JSON body.
    async fn json_answer(request: reqwest::RequestBuilder) -> (u16, Value) {
        let r = request.send().await.unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap())
    }

    pub async fn post(&self, path: &str, body: &Value) -> (u16, Value) {
        Self::json_answer(self.client.post(self.url(path)).json(body)).await
    }

    pub async fn post_raw(&self, path: &str, body: Vec<u8>) -> (u16, Value) {
        Self::json_answer(
            self.client
                .post(self.url(path))
                .header("content-type", "application/json")
                .body(body),
        )
        .await
    }

    /// POST and return the answer's raw bytes (for byte-level comparisons).
    pub async fn post_bytes(&self, path: &str, body: &Value) -> (u16, Vec<u8>) {
        let r = self
            .client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        (status, r.bytes().await.unwrap().to_vec())
    }

    pub async fn get(&self, path: &str) -> (u16, Value) {
        Self::json_answer(self.client.get(self.url(path))).await
    }

    pub async fn metrics(&self) -> String {
        metrics_page(&self.client, &self.base, None).await
    }

    pub async fn metric(&self, name: &str) -> f64 {
        metric(&self.client, &self.base, name).await
    }
}

/// The `/metrics` page of the service at `base`, asked for with the bearer `token` when given.
pub async fn metrics_page(client: &reqwest::Client, base: &str, token: Option<&str>) -> String {
    let mut request = client.get(format!("{base}/metrics"));
    if let Some(token) = token {
        request = request.bearer_auth(token);
    }
    request.send().await.unwrap().text().await.unwrap()
}

/// The value of the sample `name` on the `/metrics` page of the service at `base`; panics if it is absent.
pub async fn metric(client: &reqwest::Client, base: &str, name: &str) -> f64 {
    let text = metrics_page(client, base, None).await;
    http::sample(&text, name).unwrap_or_else(|| panic!("metric {name} missing"))
}

/// A cache directory that does not exist yet (the server creates it), inside a temporary directory that
/// is removed when the first element is dropped: keep it alive for the whole test.
pub fn cache_dir(name: &str) -> (TempDir, PathBuf) {
    let tmp = test_support::temp_dir(&format!("http-{name}"));
    let dir = tmp.path().join("cache");
    (tmp, dir)
}

pub fn config(dir: &Path) -> Config {
    let mut c = Config::new(dir);
    c.max_concurrent_analyses = 2;
    c
}

/// Steel-like isotropic material of the rectangle meshes.
pub const E: f64 = E_STEEL;
pub const NU: f64 = NU_STEEL;
pub const RHO: f64 = RHO_STEEL;

pub fn section_body(mesh: &Value) -> Value {
    json!({ "mesh": mesh })
}

/// Check the closed-form properties of a homogeneous isotropic `b` x `h` rectangle centred on the origin:
/// area `b·h`, mass per length `ρ·b·h` and axial stiffness `E·b·h` (exact for any mesh of bilinear
/// elements: the Poisson contraction of uniform extension is linear in (x2, x3), which they represent).
pub fn check_rectangle_properties(props: &Value, b: f64, h: f64) {
    let area = props["area"].as_f64().unwrap();
    assert!(rel(area, b * h) < 1e-12, "area {area} vs b·h {}", b * h);
    let m = props["mass_per_length"].as_f64().unwrap();
    assert!(rel(m, RHO * b * h) < 1e-12, "mass/length {m} vs ρbh");
    let ea = props["timoshenko_stiffness"][0][0].as_f64().unwrap();
    // Tolerance 1e-9: the value comes out of a 6x6 compliance inversion.
    assert!(rel(ea, E * b * h) < 1e-9, "EA {ea} vs E·b·h {}", E * b * h);
}

/// How a raw-socket reader treats a connection reset.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum OnReset {
    /// A reset is a close (the peer went away either way).
    Closed,
    /// A reset fails the test (an answer followed by a reset may never reach the client).
    Panic,
}

/// Read from `s` until the peer closes the connection or `limit` passes. Returns what was read and the time
/// at which the connection was seen closed (`None`: still open at `limit`).
pub fn read_until_closed(
    s: &mut TcpStream,
    limit: Duration,
    on_reset: OnReset,
) -> (Vec<u8>, Option<Duration>) {
    let t0 = Instant::now();
    let mut out = Vec::new();
    let mut buf = [0u8; 8192];
    loop {
        let left = limit.saturating_sub(t0.elapsed());
        if left.is_zero() {
            return (out, None);
        }
        s.set_read_timeout(Some(left.min(Duration::from_millis(200))))
            .unwrap();
        match s.read(&mut buf) {
            Ok(0) => return (out, Some(t0.elapsed())),
            Ok(n) => out.extend_from_slice(&buf[..n]),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) if on_reset == OnReset::Panic => {
                panic!("read failed after {} bytes: {e}", out.len())
            }
            Err(_) => return (out, Some(t0.elapsed())),
        }
    }
}
