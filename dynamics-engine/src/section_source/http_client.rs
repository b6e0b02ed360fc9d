//! The section service over HTTP (`--service URL`, docs/http-api.md), with a blocking `ureq` client
//! (no async runtime and no server stack in the engine).
//!
//! - `resolve`: `POST /v1/sections` (mesh) or `GET /v1/sections/{id}`, then `GET /v1/sections/{id}/law` for
//!   the closed-form trapeze law (absent if the service does not serve it).
//! - `stiffness`: `POST /v1/sections/{id}/stiffness` in batches of at most [`HttpConfig::batch`] states (`exact`: [`HttpConfig::exact_batch`]).
//! - `recover`: `POST /v1/sections/{id}/recover`.
//!
//! Failure policy: connection errors, timeouts and 5xx answers (a service restarting, overloaded or killed)
//! are retried with exponential backoff (`backoff · 2^k`, capped at [`HttpConfig::max_backoff`]), within the
//! [`ServiceLimits`] of the query: a connect timeout, a timeout per attempt and a deadline per query, and at
//! most [`ServiceLimits::attempts`] attempts. Each retry prints one line on stderr (what failed, attempt k of
//! n, the wait). 4xx answers are the caller's fault and are returned at once with the service's
//! `{ code, message, field }`. When the attempts or the deadline run out, the error names the method and
//! URL, the last failure, the attempts made and the limits in force.
//!
//! Replicas (docs/scale-out.md): every request about a section carries its id in the `x-section-id` header
//! ([`shared::SECTION_ID_HEADER`]; for the first `POST` of a mesh the id is computed here, with the same
//! hash and solver version as the service), so a proxy that hashes on it sends one section's requests to one
//! replica. When a replica dies, the proxy sends its sections elsewhere and the survivor answers
//! `404 unknown_section` for an id it never saw: the client then posts the mesh again (it keeps the meshes it
//! posted) and repeats the request once.
use super::{ResolvedSection, SectionRef, SectionSource, SourceCounters, SourceError};
use serde::de::DeserializeOwned;
use serde::Serialize;
use shared::api::{
    SectionRequest, SectionResponse, StiffnessRequest, StiffnessResponse, StiffnessResult,
};
use shared::recovery::{RecoverInput, RecoverOutput};
use shared::{ErrorBody, LawModel, LawOutput, Vec6};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use vamflex_law::{TrapezeLaw, TrapezeLawData};

/// How long the client waits for the service and how often it tries (docs/cli.md, "Waiting for the
/// service"): the `--service-*` flags of `dynamics-engine run`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServiceLimits {
    /// Establishing the TCP connection of one attempt.
    pub connect_timeout: Duration,
    /// One attempt, from connecting to the last byte of the answer. The service says nothing while it
    /// analyses a mesh, so this is also the longest silence the client accepts.
    pub request_timeout: Duration,
    /// One query, all its attempts and waits included: no attempt starts after it, and an attempt's
    /// timeout is cut to what is left of it.
    pub deadline: Duration,
    /// Attempts per query (first try included).
    pub attempts: u32,
}

impl Default for ServiceLimits {
    /// 5 s to connect, 120 s per attempt (a 10^5-element mesh analyses in about 10 s), 300 s per query,
    /// 6 attempts: a restarting service is waited for through ~8 s of backoff, a silent one is given up
    /// after 300 s.
    fn default() -> Self {
        ServiceLimits {
            connect_timeout: Duration::from_secs(5),
            request_timeout: Duration::from_secs(120),
            deadline: Duration::from_secs(300),
            attempts: 6,
        }
    }
}

impl std::fmt::Display for ServiceLimits {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "connect timeout {}, timeout per attempt {}, deadline per query {}",
            secs(self.connect_timeout),
            secs(self.request_timeout),
            secs(self.deadline)
        )
    }
}

/// `request` with the whole exchange (connect, send, wait, read) bounded by `limit`.
fn within<B>(request: ureq::RequestBuilder<B>, limit: Duration) -> ureq::RequestBuilder<B> {
    request.config().timeout_global(Some(limit)).build()
}

/// A duration for a message: `2 s`, `0.25 s`.
fn secs(d: Duration) -> String {
    format!("{} s", (d.as_secs_f64() * 1000.0).round() / 1000.0)
}

/// Client settings.
#[derive(Debug, Clone)]
pub struct HttpConfig {
    /// Base URL, e.g. `http://127.0.0.1:8080`.
    pub url: String,
    /// Strain states per `/stiffness` request of the `linear` and `trapeze` models.
    pub batch: usize,
    /// Strain states per `exact` request: the service's default `--max-batch-exact` (each state is a
    /// nonlinear section solve, so the service accepts far fewer per request).
    pub exact_batch: usize,
    /// Timeouts, deadline and attempts.
    pub limits: ServiceLimits,
    /// First retry delay; doubled for each further retry up to [`HttpConfig::max_backoff`].
    pub backoff: Duration,
    pub max_backoff: Duration,
    /// Print one line on stderr per retry (what failed, attempt k of n, the wait).
    pub report_retries: bool,
}

impl HttpConfig {
    pub fn new(url: impl Into<String>) -> Self {
        HttpConfig {
            url: url.into().trim_end_matches('/').to_string(),
            batch: 50_000,
            exact_batch: 1_000,
            limits: ServiceLimits::default(),
            backoff: Duration::from_millis(250),
            max_backoff: Duration::from_secs(4),
            report_retries: true,
        }
    }

    /// The wait before retry `k` (1 for the first retry).
    fn wait_before(&self, k: u32) -> Duration {
        self.backoff
            .saturating_mul(2u32.saturating_pow(k.saturating_sub(1)))
            .min(self.max_backoff)
    }
}

/// The two methods the section routes use.
#[derive(Debug, Clone, Copy)]
enum Method {
    Get,
    Post,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::Get => "GET",
            Method::Post => "POST",
        })
    }
}

/// The HTTP source (module doc).
pub struct HttpSource {
    config: HttpConfig,
    agent: ureq::Agent,
    analyses: AtomicU64,
    cache_hits: AtomicU64,
    states: AtomicU64,
    requests: AtomicU64,
    retries: AtomicU64,
    /// The meshes this client posted, by the id the service gave them: posted again when a replica that
    /// does not know the id answers 404 (module doc).
    posted: Mutex<HashMap<String, shared::Mesh>>,
}

enum Failure {
    /// Worth retrying (connection, timeout, 5xx).
    Transient(String),
    /// Final (4xx or a body this client cannot read).
    Final(SourceError),
}

impl HttpSource {
    pub fn new(config: HttpConfig) -> Result<Self, SourceError> {
        if !(config.url.starts_with("http://") || config.url.starts_with("https://")) {
            return Err(SourceError::Unreachable(format!(
                "--service '{}': expected an http:// URL",
                config.url
            )));
        }
        // Status codes are answers, not transport errors: the policy below sorts them.
        let mut builder = ureq::Agent::config_builder()
            .timeout_connect(Some(config.limits.connect_timeout))
            .timeout_global(Some(config.limits.request_timeout))
            .http_status_as_error(false);
        let host = config.url.split("://").nth(1).unwrap_or("");
        if host.starts_with("127.") || host.starts_with("localhost") || host.starts_with("[::1]") {
            // a loopback service is never reached through an HTTP proxy from the environment
            builder = builder.proxy(None);
        }
        let agent: ureq::Agent = builder.build().into();
        Ok(HttpSource {
            config,
            agent,
            analyses: AtomicU64::new(0),
            cache_hits: AtomicU64::new(0),
            states: AtomicU64::new(0),
            requests: AtomicU64::new(0),
            retries: AtomicU64::new(0),
            posted: Mutex::new(HashMap::new()),
        })
    }

    /// One query with retries (module doc); returns the status and the body of a 2xx answer.
    /// `section_id` goes into the routing header.
    fn call<B: Serialize>(
        &self,
        method: Method,
        path: &str,
        section_id: &str,
        body: Option<&B>,
    ) -> Result<(u16, Vec<u8>), SourceError> {
        let url = format!("{}{}", self.config.url, path);
        // serialize once: a retry resends the same bytes
        let payload = match body {
            Some(b) => Some(
                serde_json::to_vec(b)
                    .map_err(|e| SourceError::Protocol(format!("encoding: {e}")))?,
            ),
            None => None,
        };
        let limits = self.config.limits;
        let attempts = limits.attempts.max(1);
        let start = Instant::now();
        let mut tried = 0;
        let mut last = String::new();
        let mut cut_by_deadline = false;
        while tried < attempts {
            let left = limits.deadline.saturating_sub(start.elapsed());
            if left.is_zero() {
                cut_by_deadline = true;
                break;
            }
            tried += 1;
            self.requests.fetch_add(1, Ordering::Relaxed);
            let limit = limits.request_timeout.min(left);
            match self.once(method, &url, section_id, payload.as_deref(), limit) {
                Ok(r) => return Ok(r),
                Err(Failure::Final(e)) => return Err(e),
                Err(Failure::Transient(why)) => last = why,
            }
            if tried == attempts {
                break;
            }
            let left = limits.deadline.saturating_sub(start.elapsed());
            let wait = self.config.wait_before(tried);
            if wait >= left {
                cut_by_deadline = true;
                break;
            }
            if self.config.report_retries {
                shared::cli_output::eprint_line(&format!(
                    "dynamics-engine: {method} {url}: {last}; attempt {tried} of {attempts}, retrying in {}",
                    secs(wait)
                ));
            }
            self.retries.fetch_add(1, Ordering::Relaxed);
            std::thread::sleep(wait);
        }
        let why = if cut_by_deadline {
            format!(
                "the deadline of {} per query was reached",
                secs(limits.deadline)
            )
        } else {
            "attempts used up".to_string()
        };
        Err(SourceError::Unreachable(format!(
            "{method} {url}: {last} (after {tried} attempts in {}; {why}; {limits})",
            secs(start.elapsed())
        )))
    }

    /// One attempt, given at most `limit` in all.
    fn once(
        &self,
        method: Method,
        url: &str,
        section_id: &str,
        payload: Option<&[u8]>,
        limit: Duration,
    ) -> Result<(u16, Vec<u8>), Failure> {
        let transport = |e: ureq::Error| Failure::Transient(self.transport_error(&e, limit));
        let sent = match (method, payload) {
            (Method::Get, _) => within(self.agent.get(url), limit)
                .header(shared::SECTION_ID_HEADER, section_id)
                .call(),
            (Method::Post, Some(p)) => within(self.agent.post(url), limit)
                .header("content-type", "application/json")
                .header(shared::SECTION_ID_HEADER, section_id)
                .send(p),
            (Method::Post, None) => within(self.agent.post(url), limit)
                .header(shared::SECTION_ID_HEADER, section_id)
                .send_empty(),
        };
        let mut resp = sent.map_err(transport)?;
        let status = resp.status();
        // A tangent batch answer can exceed the default 10 MB read limit; the service bounds its answers.
        let bytes = resp
            .body_mut()
            .with_config()
            .limit(u64::MAX)
            .read_to_vec()
            .map_err(|e| {
                Failure::Transient(format!(
                    "reading the answer: {}",
                    self.transport_error(&e, limit)
                ))
            })?;
        if status.is_success() {
            return Ok((status.as_u16(), bytes));
        }
        if status.is_server_error() {
            return Err(Failure::Transient(format!(
                "status {status}: {}",
                String::from_utf8_lossy(&bytes[..bytes.len().min(300)])
            )));
        }
        Err(Failure::Final(
            match serde_json::from_slice::<ErrorBody>(&bytes) {
                Ok(b) => SourceError::Section(b.error),
                Err(_) => SourceError::Protocol(format!(
                    "status {status}: {}",
                    String::from_utf8_lossy(&bytes[..bytes.len().min(300)])
                )),
            },
        ))
    }

    /// What went wrong with the transport, in words that name the limit that fired.
    fn transport_error(&self, e: &ureq::Error, limit: Duration) -> String {
        match e {
            ureq::Error::Timeout(ureq::Timeout::Connect) => format!(
                "no connection within {} (connect timeout)",
                secs(self.config.limits.connect_timeout)
            ),
            ureq::Error::Timeout(_) => format!("no complete answer within {}", secs(limit)),
            ureq::Error::Io(io) => format!("{io}"),
            e => e.to_string(),
        }
    }

    fn parse<T: DeserializeOwned>(bytes: &[u8], what: &str) -> Result<T, SourceError> {
        serde_json::from_slice(bytes).map_err(|e| SourceError::Protocol(format!("{what}: {e}")))
    }

    /// `POST /v1/sections` with the client-computed id in the routing header; counts an analysis (201) or a
    /// cache hit (200).
    fn post_mesh(&self, mesh: &shared::Mesh) -> Result<SectionResponse, SourceError> {
        let req = SectionRequest {
            mesh: mesh.clone(),
            options: Default::default(),
        };
        let route = section_service::section_id(&req.mesh, &req.options)
            .map_err(|e| SourceError::Protocol(format!("section id: {e}")))?;
        let (status, body) = self.call(Method::Post, "/v1/sections", &route, Some(&req))?;
        if status == 201 {
            self.analyses.fetch_add(1, Ordering::Relaxed);
        } else {
            self.cache_hits.fetch_add(1, Ordering::Relaxed);
        }
        Self::parse(&body, "section answer")
    }

    /// Runs `query` about section `id`; if the service does not know the id (a replica that took over from
    /// one that died) and this client posted the mesh, posts it again and runs `query` once more.
    fn on_section<T>(
        &self,
        id: &str,
        query: impl Fn() -> Result<T, SourceError>,
    ) -> Result<T, SourceError> {
        match query() {
            Err(SourceError::Section(info)) if info.code == "unknown_section" => {
                let mesh = self
                    .posted
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .get(id)
                    .cloned();
                match mesh {
                    Some(mesh) => {
                        self.post_mesh(&mesh)?;
                        query()
                    }
                    None => Err(SourceError::Section(info)),
                }
            }
            r => r,
        }
    }

    fn fetch_trapeze(&self, id: &str) -> Result<Option<Arc<TrapezeLaw>>, SourceError> {
        let (_, body) = self.on_section(id, || {
            self.call::<()>(Method::Get, &format!("/v1/sections/{id}/law"), id, None)
        })?;
        let v: serde_json::Value = Self::parse(&body, "law answer")?;
        match v.get("trapeze") {
            None | Some(serde_json::Value::Null) => Ok(None),
            Some(t) => {
                let data: TrapezeLawData = serde_json::from_value(t.clone())
                    .map_err(|e| SourceError::Protocol(format!("law answer 'trapeze': {e}")))?;
                let law = TrapezeLaw::try_from(data)
                    .map_err(|e| SourceError::Protocol(format!("law answer 'trapeze': {e:?}")))?;
                Ok(Some(Arc::new(law)))
            }
        }
    }
}

impl SectionSource for HttpSource {
    fn resolve(&self, section: &SectionRef) -> Result<ResolvedSection, SourceError> {
        let answer: SectionResponse = match section {
            SectionRef::Mesh(mesh) => {
                let answer = self.post_mesh(mesh)?;
                self.posted
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .insert(answer.section_id.clone(), mesh.clone());
                answer
            }
            SectionRef::Id(id) => {
                let (_, body) =
                    self.call::<()>(Method::Get, &format!("/v1/sections/{id}"), id, None)?;
                self.cache_hits.fetch_add(1, Ordering::Relaxed);
                Self::parse(&body, "section answer")?
            }
        };
        let trapeze = self.fetch_trapeze(&answer.section_id)?;
        Ok(ResolvedSection {
            section_id: answer.section_id,
            properties: answer.properties,
            trapeze,
        })
    }

    fn stiffness(
        &self,
        section_id: &str,
        model: LawModel,
        strains: &[Vec6],
        outputs: &[LawOutput],
    ) -> Result<Vec<StiffnessResult>, SourceError> {
        let mut out = Vec::with_capacity(strains.len());
        let batch = match model {
            LawModel::Exact => self.config.exact_batch,
            _ => self.config.batch,
        }
        .max(1);
        for (k, chunk) in strains.chunks(batch).enumerate() {
            let req = StiffnessRequest {
                model,
                strains: chunk.to_vec(),
                outputs: outputs.to_vec(),
            };
            let (_, body) = self
                .on_section(section_id, || {
                    self.call(
                        Method::Post,
                        &format!("/v1/sections/{section_id}/stiffness"),
                        section_id,
                        Some(&req),
                    )
                })
                .map_err(|e| match e {
                    // re-base the service's `strains[i]` on the caller's slice
                    SourceError::Section(mut info) => {
                        if let Some(f) = &info.field {
                            if let Some(rest) = f.strip_prefix("strains[") {
                                if let Some((i, tail)) = rest.split_once(']') {
                                    if let Ok(i) = i.parse::<usize>() {
                                        info.field =
                                            Some(format!("strains[{}]{tail}", i + k * batch));
                                    }
                                }
                            }
                        }
                        SourceError::Section(info)
                    }
                    e => e,
                })?;
            let r: StiffnessResponse = Self::parse(&body, "stiffness answer")?;
            if r.results.len() != chunk.len() {
                return Err(SourceError::Protocol(format!(
                    "stiffness answer has {} results for {} states",
                    r.results.len(),
                    chunk.len()
                )));
            }
            out.extend(r.results);
        }
        self.states
            .fetch_add(strains.len() as u64, Ordering::Relaxed);
        Ok(out)
    }

    fn recover(
        &self,
        section_id: &str,
        input: &RecoverInput,
    ) -> Result<RecoverOutput, SourceError> {
        let (_, body) = self.on_section(section_id, || {
            self.call(
                Method::Post,
                &format!("/v1/sections/{section_id}/recover"),
                section_id,
                Some(input),
            )
        })?;
        Self::parse(&body, "recover answer")
    }

    fn counters(&self) -> SourceCounters {
        SourceCounters {
            analyses: self.analyses.load(Ordering::Relaxed),
            cache_hits: self.cache_hits.load(Ordering::Relaxed),
            deduplicated: 0,
            states_queried: self.states.load(Ordering::Relaxed),
            requests: self.requests.load(Ordering::Relaxed),
            retries: self.retries.load(Ordering::Relaxed),
        }
    }

    fn describe(&self) -> String {
        format!("service {}", self.config.url)
    }
}
