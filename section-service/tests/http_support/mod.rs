//! Helpers of the HTTP integration tests: a real server on an ephemeral loopback port (in-process through
//! `section_service::http::serve`), a client, rectangle meshes and metric readers.
#![allow(dead_code)]

use section_service::http::{self, Config};
use serde_json::{json, Value};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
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

    pub async fn post(&self, path: &str, body: &Value) -> (u16, Value) {
        let r = self
            .client
            .post(self.url(path))
            .json(body)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap())
    }

    pub async fn post_raw(&self, path: &str, body: Vec<u8>) -> (u16, Value) {
        let r = self
            .client
            .post(self.url(path))
            .header("content-type", "application/json")
            .body(body)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap())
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
        let r = self.client.get(self.url(path)).send().await.unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap())
    }

    pub async fn metrics(&self) -> String {
        self.client
            .get(self.url("/metrics"))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap()
    }

    pub async fn metric(&self, name: &str) -> f64 {
        let text = self.metrics().await;
        http::sample(&text, name).unwrap_or_else(|| panic!("metric {name} missing"))
    }
}

pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("vamflex-http-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

pub fn config(dir: &Path) -> Config {
    let mut c = Config::new(dir);
    c.max_concurrent_analyses = 2;
    c
}

/// Steel-like isotropic material of the rectangle meshes.
pub const E: f64 = 2.0e11;
pub const NU: f64 = 0.3;
pub const RHO: f64 = 7800.0;

/// A `b` x `h` rectangle centred on the origin, `nx` x `ny` counter-clockwise 4-node quadrilaterals of one
/// isotropic material, as the mesh JSON of architecture.md §3.
pub fn rectangle(b: f64, h: f64, nx: usize, ny: usize) -> Value {
    let mut nodes = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            nodes.push(json!([
                -b / 2.0 + b * i as f64 / nx as f64,
                -h / 2.0 + h * j as f64 / ny as f64
            ]));
        }
    }
    let n = |i: usize, j: usize| j * (nx + 1) + i;
    let mut elements = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            elements.push(json!({
                "nodes": [n(i, j), n(i + 1, j), n(i + 1, j + 1), n(i, j + 1)],
                "material": "steel"
            }));
        }
    }
    json!({
        "nodes": nodes,
        "elements": elements,
        "materials": { "steel": { "kind": "isotropic", "E": E, "nu": NU, "rho": RHO } }
    })
}

pub fn section_body(mesh: &Value) -> Value {
    json!({ "mesh": mesh })
}

/// Relative difference.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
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
