//! Sections as the service holds them: the on-disk cache (`crate::cache`), two in-memory LRUs (the JSON
//! answers, small and many; the analysed `Section` objects, large and few) and single flight, so that
//! concurrent requests for the same uncached section run one analysis.
//!
//! Lookup order for a section id: answer LRU → disk answer → (for the law routes) `Section` LRU → re-analysis
//! from the canonical request stored on disk. Analyses run on the blocking pool, at most
//! `max_concurrent_analyses` at a time, so that the async workers keep answering health checks and hits.
use super::error::{off_workers, ApiError};
use super::metrics::Metrics;
use super::reqlog::{note_cache, note_section};
use crate::analysis::Section;
use crate::cache::Cache;
use axum::body::Bytes;
use shared::api::{SectionRequest, SectionResponse};
use std::collections::HashMap;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use tokio::sync::{watch, Semaphore};

/// The analysis function served (the real one is `crate::analyze`; see `Config::analyzer`).
pub type Analyzer = Arc<
    dyn Fn(&shared::Mesh, &shared::api::SectionOptions) -> Result<Section, crate::SectionError>
        + Send
        + Sync,
>;

/// A small LRU: a hash map with an access tick; eviction scans for the oldest (inserts of new keys only).
pub struct Lru<V> {
    cap: usize,
    tick: u64,
    map: HashMap<String, (V, u64)>,
}

impl<V: Clone> Lru<V> {
    pub fn new(cap: usize) -> Self {
        Lru {
            cap: cap.max(1),
            tick: 0,
            map: HashMap::new(),
        }
    }
    pub fn get(&mut self, k: &str) -> Option<V> {
        self.tick += 1;
        let t = self.tick;
        self.map.get_mut(k).map(|(v, at)| {
            *at = t;
            v.clone()
        })
    }
    pub fn insert(&mut self, k: String, v: V) {
        self.tick += 1;
        if !self.map.contains_key(&k) && self.map.len() >= self.cap {
            if let Some(old) = self
                .map
                .iter()
                .min_by_key(|(_, (_, t))| *t)
                .map(|(k, _)| k.clone())
            {
                self.map.remove(&old);
            }
        }
        self.map.insert(k, (v, self.tick));
    }
}

/// What an analysis produces: the JSON answer and the in-memory section.
#[derive(Clone)]
pub struct Analysed {
    pub answer: Bytes,
    /// Always present in a flight's result; `None` when a caller that needs only the answer found it in
    /// memory on the re-check (see `analyse`).
    pub section: Option<Arc<Section>>,
}

type FlightResult = Option<Result<Analysed, ApiError>>;

pub struct Store {
    pub cache: Arc<Cache>,
    pub metrics: Arc<Metrics>,
    analyzer: Analyzer,
    answers: Mutex<Lru<Bytes>>,
    sections: Mutex<Lru<Arc<Section>>>,
    /// `/law` answers (a few kB each, like the section answers).
    laws: Mutex<Lru<Bytes>>,
    inflight: Mutex<HashMap<String, watch::Receiver<FlightResult>>>,
    permits: Arc<Semaphore>,
    timeout: std::time::Duration,
}

/// Removes the in-flight entry when the analysis task ends, whether it succeeded, failed or panicked.
struct FlightGuard {
    store: Arc<Store>,
    id: String,
}

impl Drop for FlightGuard {
    fn drop(&mut self) {
        lock(&self.store.inflight).remove(&self.id);
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Store {
    pub fn new(
        cache: Arc<Cache>,
        metrics: Arc<Metrics>,
        analyzer: Analyzer,
        memory_answers: usize,
        memory_sections: usize,
        max_concurrent_analyses: usize,
        timeout: std::time::Duration,
    ) -> Self {
        Store {
            cache,
            metrics,
            analyzer,
            answers: Mutex::new(Lru::new(memory_answers)),
            sections: Mutex::new(Lru::new(memory_sections)),
            laws: Mutex::new(Lru::new(memory_answers)),
            inflight: Mutex::new(HashMap::new()),
            permits: Arc::new(Semaphore::new(max_concurrent_analyses.max(1))),
            timeout,
        }
    }

    /// The cached answer of `id`, from memory or disk (a corrupt disk entry counts as absent).
    pub async fn cached_answer(self: &Arc<Self>, id: &str) -> Result<Option<Bytes>, ApiError> {
        if let Some(a) = lock(&self.answers).get(id) {
            note_cache("memory");
            return Ok(Some(a));
        }
        let me = self.clone();
        let key = id.to_string();
        let disk = off_workers(move || me.cache.get_section(&key)).await?;
        Ok(disk.map(|v| {
            note_cache("disk");
            let b = Bytes::from(v);
            lock(&self.answers).insert(id.to_string(), b.clone());
            b
        }))
    }

    /// The `/law` answer of `id`: memory, then disk, else built by `build` from the section (re-analysed from
    /// the stored request if need be) and stored. `None` if the id is unknown.
    pub async fn law_answer(
        self: &Arc<Self>,
        id: &str,
        build: impl FnOnce(Arc<Section>) -> Result<Vec<u8>, ApiError> + Send + 'static,
    ) -> Result<Option<Bytes>, ApiError> {
        if let Some(a) = lock(&self.laws).get(id) {
            note_cache("memory");
            self.metrics
                .section_cache_hits
                .fetch_add(1, Ordering::Relaxed);
            return Ok(Some(a));
        }
        let me = self.clone();
        let key = id.to_string();
        let disk = off_workers(move || me.cache.get_law(&key)).await?;
        if let Some(v) = disk {
            note_cache("disk");
            self.metrics
                .section_cache_hits
                .fetch_add(1, Ordering::Relaxed);
            let b = Bytes::from(v);
            lock(&self.laws).insert(id.to_string(), b.clone());
            return Ok(Some(b));
        }
        self.metrics
            .section_cache_misses
            .fetch_add(1, Ordering::Relaxed);
        let Some(section) = self.section(id).await? else {
            return Ok(None);
        };
        let me = self.clone();
        let key = id.to_string();
        let b = off_workers(move || -> Result<Bytes, ApiError> {
            let bytes = build(section)?;
            me.cache.put_law(&key, &bytes)?;
            Ok(Bytes::from(bytes))
        })
        .await?;
        lock(&self.laws).insert(id.to_string(), b.clone());
        Ok(Some(b))
    }

    /// Whether `id` is a section this service can answer for (its answer or its request is cached).
    pub async fn known(self: &Arc<Self>, id: &str) -> Result<bool, ApiError> {
        if self.cached_answer(id).await?.is_some() || lock(&self.sections).get(id).is_some() {
            return Ok(true);
        }
        Ok(self.stored_request(id).await?.is_some())
    }

    /// `POST /v1/sections`: the answer for `request` with id `id`, and whether this request created it.
    pub async fn get_or_create(
        self: &Arc<Self>,
        id: &str,
        request: SectionRequest,
    ) -> Result<(Bytes, bool), ApiError> {
        note_section(id);
        if let Some(a) = self.cached_answer(id).await? {
            self.metrics
                .section_cache_hits
                .fetch_add(1, Ordering::Relaxed);
            return Ok((a, false));
        }
        self.metrics
            .section_cache_misses
            .fetch_add(1, Ordering::Relaxed);
        let (a, leader) = self.analyse(id, request, false).await?;
        Ok((a.answer, leader))
    }

    /// `GET /v1/sections/{id}`: the cached answer; if only the canonical request survived (the answer was
    /// corrupt), it is re-analysed. `None` if the id is unknown.
    pub async fn get_answer(self: &Arc<Self>, id: &str) -> Result<Option<Bytes>, ApiError> {
        if let Some(a) = self.cached_answer(id).await? {
            self.metrics
                .section_cache_hits
                .fetch_add(1, Ordering::Relaxed);
            return Ok(Some(a));
        }
        self.metrics
            .section_cache_misses
            .fetch_add(1, Ordering::Relaxed);
        match self.stored_request(id).await? {
            Some(req) => Ok(Some(self.analyse(id, req, false).await?.0.answer)),
            None => Ok(None),
        }
    }

    /// The analysed section of `id` (for the law routes): from memory, else re-analysed from the stored
    /// request. `None` if the id is unknown.
    pub async fn section(self: &Arc<Self>, id: &str) -> Result<Option<Arc<Section>>, ApiError> {
        if let Some(s) = lock(&self.sections).get(id) {
            return Ok(Some(s));
        }
        match self.stored_request(id).await? {
            Some(req) => Ok(self.analyse(id, req, true).await?.0.section),
            None => Ok(None),
        }
    }

    async fn stored_request(
        self: &Arc<Self>,
        id: &str,
    ) -> Result<Option<SectionRequest>, ApiError> {
        let me = self.clone();
        let key = id.to_string();
        off_workers(move || me.cache.get_request(&key)).await
    }

    /// Run (or join) the analysis of `id`. Returns the result and whether this call started it.
    ///
    /// The analysis runs in its own task, so a client that disconnects does not cancel it (the others
    /// waiting, and the cache, still get the result). Failed analyses are not cached.
    async fn analyse(
        self: &Arc<Self>,
        id: &str,
        request: SectionRequest,
        need_section: bool,
    ) -> Result<(Analysed, bool), ApiError> {
        let (mut rx, leader) = {
            let mut map = lock(&self.inflight);
            match map.get(id) {
                Some(rx) => (rx.clone(), false),
                None => {
                    // A flight that ended between the caller's cache check and here has already published its
                    // result to memory (before leaving `inflight`): use it rather than analyse again. It
                    // counts as having joined that flight (`get_or_create` and `get_answer` counted a cache
                    // miss before; `section`, for the law routes, counts neither).
                    if need_section {
                        if let Some(s) = lock(&self.sections).get(id) {
                            let answer = lock(&self.answers).get(id).unwrap_or_default();
                            self.metrics.analyses_joined.fetch_add(1, Ordering::Relaxed);
                            return Ok((
                                Analysed {
                                    answer,
                                    section: Some(s),
                                },
                                false,
                            ));
                        }
                    } else if let Some(answer) = lock(&self.answers).get(id) {
                        self.metrics.analyses_joined.fetch_add(1, Ordering::Relaxed);
                        return Ok((
                            Analysed {
                                answer,
                                section: None,
                            },
                            false,
                        ));
                    }
                    let (tx, rx) = watch::channel(None);
                    map.insert(id.to_string(), rx.clone());
                    let guard = FlightGuard {
                        store: self.clone(),
                        id: id.to_string(),
                    };
                    let me = self.clone();
                    let id = id.to_string();
                    tokio::spawn(async move {
                        let r = me.run_analysis(&id, request).await;
                        let _ = tx.send(Some(r));
                        drop(guard);
                    });
                    (rx, true)
                }
            }
        };
        if leader {
            note_cache("analysis");
        } else {
            note_cache("joined");
            self.metrics.analyses_joined.fetch_add(1, Ordering::Relaxed);
        }
        let waited = tokio::time::timeout(self.timeout, rx.wait_for(Option::is_some)).await;
        match waited {
            Err(_) => Err(ApiError::new(
                axum::http::StatusCode::SERVICE_UNAVAILABLE,
                "timeout",
                format!(
                    "the analysis did not finish within {:.0} s; it continues, and its result will be cached: retry later",
                    self.timeout.as_secs_f64()
                ),
                None,
            )),
            Ok(Err(_)) => Err(ApiError::internal("the analysis task ended without a result")),
            Ok(Ok(v)) => match v.as_ref().expect("waited for Some") {
                Ok(a) => Ok((a.clone(), leader)),
                Err(e) => Err(e.clone()),
            },
        }
    }

    async fn run_analysis(
        self: &Arc<Self>,
        id: &str,
        request: SectionRequest,
    ) -> Result<Analysed, ApiError> {
        let _permit = self
            .permits
            .clone()
            .acquire_owned()
            .await
            .map_err(|e| ApiError::internal(e.to_string()))?;
        self.metrics.analyses.fetch_add(1, Ordering::Relaxed);
        self.metrics
            .analyses_in_flight
            .fetch_add(1, Ordering::Relaxed);
        let me = self.clone();
        let key = id.to_string();
        let r = tokio::task::spawn_blocking(move || -> Result<Analysed, ApiError> {
            let section = (me.analyzer)(&request.mesh, &request.options)
                .map_err(|e| ApiError::from_section(&e, "mesh"))?;
            let answer = serde_json::to_vec(&SectionResponse {
                section_id: key.clone(),
                properties: section.properties.clone(),
            })
            .map_err(|e| ApiError::internal(e.to_string()))?;
            me.cache.put_section(&key, &request, &answer)?;
            Ok(Analysed {
                answer: Bytes::from(answer),
                section: Some(Arc::new(section)),
            })
        })
        .await
        .map_err(|e| ApiError::internal(format!("analysis task failed: {e}")))
        .and_then(|r| r);
        self.metrics
            .analyses_in_flight
            .fetch_sub(1, Ordering::Relaxed);
        match &r {
            Ok(a) => {
                lock(&self.answers).insert(id.to_string(), a.answer.clone());
                if let Some(s) = &a.section {
                    lock(&self.sections).insert(id.to_string(), s.clone());
                }
            }
            Err(_) => {
                self.metrics.analysis_errors.fetch_add(1, Ordering::Relaxed);
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::Lru;

    #[test]
    fn lru_evicts_the_least_recently_used() {
        let mut l = Lru::new(2);
        l.insert("a".into(), 1);
        l.insert("b".into(), 2);
        assert_eq!(l.get("a"), Some(1)); // a is now more recent than b
        l.insert("c".into(), 3);
        assert_eq!(l.get("b"), None);
        assert_eq!(l.get("a"), Some(1));
        assert_eq!(l.get("c"), Some(3));
        l.insert("a".into(), 10); // replacing does not evict
        assert_eq!(l.get("c"), Some(3));
        assert_eq!(l.get("a"), Some(10));
    }
}
