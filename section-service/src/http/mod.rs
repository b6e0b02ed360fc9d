//! The HTTP service of docs/http-api.md: axum on tokio, one process, one sled cache, many clients.
//!
//! Connections are served by [`server`] (read timeouts, connection limit, drain on shutdown). Layers,
//! outermost first: request body deadline → metrics and the request log (every request is counted, timed
//! and logged by route template, errors included; [`reqlog`]) → bearer-token auth (when tokens are
//! configured) → body-size limit → router. The handlers do the CPU-heavy work (JSON of large batches,
//! analyses, law evaluation) on the blocking pool, so the async workers keep answering `/healthz` and
//! cache hits while a large mesh is being analysed.
//!
//! Entry points: [`AppState::new`] then [`serve_state`] (used by `section-service serve`, which opens the
//! cache before it binds the port), [`serve`] (both in one, for the integration tests, which bind
//! `127.0.0.1:0`) and [`router`].
mod auth;
mod error;
mod exact_pool;
mod first_head;
mod fragments;
mod handlers;
mod metrics;
mod openapi;
pub mod reqlog;
pub mod server;
mod store;

use crate::cache::{Cache, CacheConfig, OnDamage};
use axum::extract::{DefaultBodyLimit, MatchedPath, Request, State};
use axum::middleware::Next;
use axum::response::Response;
use axum::routing::{get, post};
use axum::Router;
use shared::LawModel;
use std::future::Future;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

pub use auth::load_tokens;
pub use error::ApiError;
pub use metrics::sample;
pub use reqlog::{init_logging, LogFormat};
pub use server::ConnectionLimits;
pub use store::Analyzer;

/// Size, work and time limits (docs/http-api.md, "Limits"). Beyond a size limit the answer is 413 naming
/// the field and the limit; beyond the time limit 503.
#[derive(Debug, Clone)]
pub struct Limits {
    /// Largest request body, bytes. A 100 000-state batch is about 13 MB of JSON.
    pub max_body_bytes: usize,
    pub max_mesh_nodes: usize,
    pub max_mesh_elements: usize,
    /// Largest number of strain states in one `/stiffness` request, per model: `linear` and `trapeze`
    /// cost microseconds per state, `exact` milliseconds (a Newton solve on the warping).
    pub max_batch_linear: usize,
    pub max_batch_trapeze: usize,
    pub max_batch_exact: usize,
    /// Largest `/stiffness` answer, bytes, as bounded before any work: every number counts its longest
    /// JSON form (24 characters), so a batch is refused when its answer *could* exceed this, whatever
    /// digits the results turn out to have.
    pub max_response_bytes: usize,
    /// Longest a request waits for an analysis or a law evaluation. An `exact` evaluation is cancelled
    /// when it passes (or when the client goes away); an analysis goes on and is cached.
    pub request_timeout: Duration,
    /// `exact` batches computed at once (each spreads its states over all cores).
    pub exact_workers: usize,
    /// `exact` batches allowed to wait for a worker; beyond, 503 with `Retry-After`.
    pub exact_queue: usize,
}

impl Limits {
    /// The batch limit of `model`.
    pub fn max_batch(&self, model: LawModel) -> usize {
        match model {
            LawModel::Linear => self.max_batch_linear,
            LawModel::Trapeze => self.max_batch_trapeze,
            LawModel::Exact => self.max_batch_exact,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        let cores = std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(2);
        Limits {
            max_body_bytes: 256 << 20,
            max_mesh_nodes: 1_000_000,
            max_mesh_elements: 1_000_000,
            max_batch_linear: 100_000,
            max_batch_trapeze: 100_000,
            max_batch_exact: 1_000,
            max_response_bytes: 256 << 20,
            request_timeout: Duration::from_secs(600),
            exact_workers: cores,
            exact_queue: 4 * cores,
        }
    }
}

/// Everything `serve` needs.
#[derive(Clone)]
pub struct Config {
    pub cache_dir: PathBuf,
    /// Accepted bearer tokens; `None` = open service (meant for loopback).
    pub tokens: Option<Vec<String>>,
    pub limits: Limits,
    /// Read timeouts, connection bound and shutdown drain of the connection layer.
    pub connections: ConnectionLimits,
    pub cache: CacheConfig,
    /// What to do when the cache directory holds a store that cannot be opened.
    pub on_damaged_cache: OnDamage,
    /// Models whose strain-state results are cached per state on disk (sled). A disk lookup costs about as
    /// much as evaluating the closed-form `linear` and `trapeze` laws, so by default only `exact` (Newton
    /// solves) is cached there; the in-memory tier (`fragment_cache_bytes`) serves every model.
    pub strain_cache_models: Vec<LawModel>,
    /// JSON answers kept in memory (a few kB each).
    pub memory_answers: usize,
    /// Bound of the in-memory hot tier of strain-state results (serialized JSON per state, every model;
    /// [`fragments::FragmentCache`]), bytes; 0 disables it. One state with all three outputs is ~1.7 kB.
    pub fragment_cache_bytes: usize,
    /// Analysed `Section` objects kept in memory (they hold the warping fields; the law routes need them).
    pub memory_sections: usize,
    pub max_concurrent_analyses: usize,
    /// The analysis served; `crate::analyze` unless replaced (e.g. to benchmark the HTTP layer alone).
    pub analyzer: Analyzer,
}

impl Config {
    pub fn new(cache_dir: impl Into<PathBuf>) -> Self {
        Config {
            cache_dir: cache_dir.into(),
            tokens: None,
            limits: Limits::default(),
            connections: ConnectionLimits::default(),
            cache: CacheConfig::default(),
            on_damaged_cache: OnDamage::default(),
            strain_cache_models: vec![LawModel::Exact],
            memory_answers: 16_384,
            fragment_cache_bytes: 64 << 20,
            memory_sections: 32,
            max_concurrent_analyses: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(2),
            analyzer: Arc::new(crate::analyze),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Cache(#[from] crate::cache::CacheError),
    #[error("server: {0}")]
    Io(#[from] std::io::Error),
}

/// Shared state of the handlers: one `Arc`, because axum clones the state for every request (router and
/// each middleware layer), and one reference count bounced between the workers costs less than four.
#[derive(Clone)]
pub struct AppState(Arc<Shared>);

/// What [`AppState`] shares (reached through `Deref`: `state.store`, `state.metrics`, ...).
pub struct Shared {
    pub store: Arc<store::Store>,
    pub metrics: Arc<metrics::Metrics>,
    pub config: Arc<Config>,
    /// Hot tier of the strain-state cache (all models), in front of the sled tier (`strain_cache_models`).
    pub fragments: Arc<fragments::FragmentCache>,
    /// `exact` states being evaluated, for single flight, and the bounded pool that evaluates them.
    pub exact: Arc<exact_pool::ExactWork>,
}

impl std::ops::Deref for AppState {
    type Target = Shared;
    fn deref(&self) -> &Shared {
        &self.0
    }
}

impl AppState {
    /// Open the cache (applying [`Config::on_damaged_cache`]) and build the shared state. Blocking: call it
    /// before binding the port, or off the async workers.
    pub fn new(config: Config) -> Result<AppState, ServeError> {
        let (cache, aside) = Cache::open_or_set_aside(
            &config.cache_dir,
            config.cache.clone(),
            config.on_damaged_cache,
        )?;
        if let Some((moved_to, why)) = aside {
            tracing::error!(
                cache = %config.cache_dir.display(),
                set_aside_to = %moved_to.display(),
                reason = %why,
                "DAMAGED CACHE SET ASIDE: starting with an empty cache; the old store is kept for inspection"
            );
        }
        let cache = Arc::new(cache);
        let metrics = Arc::new(metrics::Metrics::default());
        let store = Arc::new(store::Store::new(
            cache,
            metrics.clone(),
            config.analyzer.clone(),
            config.memory_answers,
            config.memory_sections,
            config.max_concurrent_analyses,
            config.limits.request_timeout,
        ));
        Ok(AppState(Arc::new(Shared {
            store,
            metrics,
            fragments: Arc::new(fragments::FragmentCache::new(config.fragment_cache_bytes)),
            exact: Arc::new(exact_pool::ExactWork::new(
                config.limits.exact_workers,
                config.limits.exact_queue,
            )),
            config: Arc::new(config),
        })))
    }
}

/// The router with all routes and layers.
pub fn router(state: AppState) -> Router {
    let body_limit = state.config.limits.max_body_bytes;
    Router::new()
        .route("/v1/sections", post(handlers::post_section))
        .route("/v1/sections/{id}", get(handlers::get_section))
        .route("/v1/sections/{id}/stiffness", post(handlers::stiffness))
        .route("/v1/sections/{id}/law", get(handlers::law))
        .route("/v1/sections/{id}/recover", post(handlers::recover))
        .route("/healthz", get(handlers::healthz))
        .route("/metrics", get(handlers::metrics))
        .route("/openapi.json", get(handlers::openapi))
        .fallback(handlers::not_found)
        .method_not_allowed_fallback(handlers::method_not_allowed)
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            auth::require_token,
        ))
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            record_metrics,
        ))
        .with_state(state)
}

async fn record_metrics(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let matched = req
        .extensions()
        .get::<MatchedPath>()
        .map(|m| m.as_str().to_string());
    let route = matched
        .as_deref()
        .map(metrics::Metrics::route_index)
        .unwrap_or(metrics::ROUTES.len() - 1);
    let request_id = reqlog::request_id(req.headers().get("x-request-id"));
    let method = req.method().clone();
    // The routes under `/v1/sections/{id}` name their section in the path; `POST /v1/sections` learns it
    // from the store.
    let path_section = matched
        .as_deref()
        .filter(|m| m.starts_with("/v1/sections/{id}"))
        .and_then(|_| req.uri().path().split('/').nth(3))
        .filter(|id| id.len() <= 64 && id.bytes().all(|b| b.is_ascii_alphanumeric()))
        .map(str::to_string);
    let t0 = Instant::now();
    let (mut resp, notes) = reqlog::with_notes(next.run(req)).await;
    let elapsed = t0.elapsed();
    state.metrics.record(route, resp.status().as_u16(), elapsed);
    if let Ok(v) = axum::http::HeaderValue::from_str(&request_id) {
        resp.headers_mut().insert("x-request-id", v);
    }
    let section_id = path_section.or(notes.section_id);
    tracing::info!(
        request_id,
        method = %method,
        route = matched.as_deref().unwrap_or("unmatched"),
        status = resp.status().as_u16(),
        latency_ms = elapsed.as_secs_f64() * 1e3,
        section_id = section_id.as_deref(),
        cache = notes.cache,
        "request"
    );
    resp
}

/// Serve on `listener` until `shutdown` resolves, then flush the cache. Opens the cache first (on the
/// blocking pool); see [`serve_state`] to open it before binding.
pub async fn serve(
    listener: tokio::net::TcpListener,
    config: Config,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    let state = tokio::task::spawn_blocking(move || AppState::new(config))
        .await
        .map_err(|e| std::io::Error::other(e.to_string()))??;
    serve_state(listener, state, shutdown).await
}

/// Serve `state` on `listener` until `shutdown` resolves; then stop accepting, drain in-flight requests
/// (bounded by [`ConnectionLimits::drain_timeout`]) and flush the cache.
pub async fn serve_state(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> Result<(), ServeError> {
    let app = router(state.clone());
    server::run(listener, app, &state.config.connections, shutdown).await;
    let cache = state.store.cache.clone();
    tokio::task::spawn_blocking(move || cache.flush())
        .await
        .map_err(|e| std::io::Error::other(e.to_string()))??;
    Ok(())
}
