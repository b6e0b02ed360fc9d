//! Prometheus text metrics (`GET /metrics`, exposition format 0.0.4): request counts by route and status,
//! latency histograms by route, cache hits and misses, analyses run and in flight.
//!
//! Everything is a relaxed atomic: the counters are read by scrapes, never used for control flow.
use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

/// Routes as matched by the router (the `{id}` template, not the id), plus `other` for 404s.
pub const ROUTES: [&str; 9] = [
    "/v1/sections",
    "/v1/sections/{id}",
    "/v1/sections/{id}/stiffness",
    "/v1/sections/{id}/law",
    "/v1/sections/{id}/recover",
    "/healthz",
    "/metrics",
    "/openapi.json",
    "other",
];

const STATUSES: [u16; 14] = [
    200, 201, 400, 401, 404, 405, 413, 415, 422, 500, 501, 503, 504, 0,
];

/// Upper bounds of the latency buckets, seconds.
const BUCKETS: [f64; 14] = [
    0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 1.0, 5.0, 30.0,
];

#[derive(Default)]
struct RouteStats {
    by_status: [AtomicU64; STATUSES.len()],
    /// Cumulative bucket counts are computed at render time; here each request lands in one bucket.
    buckets: [AtomicU64; BUCKETS.len() + 1],
    sum_micros: AtomicU64,
}

#[derive(Default)]
pub struct Metrics {
    routes: [RouteStats; ROUTES.len()],
    /// Section answers served from the in-memory or on-disk cache.
    pub section_cache_hits: AtomicU64,
    /// Section lookups that had to analyse (or wait for an analysis in flight).
    pub section_cache_misses: AtomicU64,
    /// Section analyses started (one per single-flight leader).
    pub analyses: AtomicU64,
    pub analyses_in_flight: AtomicU64,
    pub analysis_errors: AtomicU64,
    /// Requests that joined an analysis already in flight instead of starting one (also those whose cache
    /// lookup missed while that flight was finishing, and which then took its result from memory).
    pub analyses_joined: AtomicU64,
    pub strain_cache_hits: AtomicU64,
    pub strain_cache_misses: AtomicU64,
    /// Strain states evaluated by the law (cache misses and uncached models).
    pub law_states: AtomicU64,
}

impl Metrics {
    pub fn route_index(route: &str) -> usize {
        ROUTES
            .iter()
            .position(|r| *r == route)
            .unwrap_or(ROUTES.len() - 1)
    }

    pub fn record(&self, route: usize, status: u16, elapsed: Duration) {
        let r = &self.routes[route];
        let si = STATUSES
            .iter()
            .position(|s| *s == status)
            .unwrap_or(STATUSES.len() - 1);
        r.by_status[si].fetch_add(1, Ordering::Relaxed);
        let secs = elapsed.as_secs_f64();
        let bi = BUCKETS
            .iter()
            .position(|b| secs <= *b)
            .unwrap_or(BUCKETS.len());
        r.buckets[bi].fetch_add(1, Ordering::Relaxed);
        r.sum_micros
            .fetch_add(elapsed.as_micros() as u64, Ordering::Relaxed);
    }

    /// The exposition text. `extra` are gauges owned by others (cache size, corrupt entries).
    pub fn render(&self, extra: &[(&str, &str, &str, f64)]) -> String {
        let mut s = String::with_capacity(8192);
        s.push_str(
            "# HELP vamflex_http_requests_total HTTP requests by route template and status.\n",
        );
        s.push_str("# TYPE vamflex_http_requests_total counter\n");
        for (ri, route) in ROUTES.iter().enumerate() {
            for (si, st) in STATUSES.iter().enumerate() {
                let n = self.routes[ri].by_status[si].load(Ordering::Relaxed);
                if n > 0 {
                    let st = if *st == 0 {
                        "other".to_string()
                    } else {
                        st.to_string()
                    };
                    let _ = writeln!(
                        s,
                        "vamflex_http_requests_total{{route=\"{route}\",status=\"{st}\"}} {n}"
                    );
                }
            }
        }
        s.push_str(
            "# HELP vamflex_http_request_duration_seconds Request latency by route template.\n",
        );
        s.push_str("# TYPE vamflex_http_request_duration_seconds histogram\n");
        for (ri, route) in ROUTES.iter().enumerate() {
            let r = &self.routes[ri];
            let mut cum = 0u64;
            for (bi, le) in BUCKETS.iter().enumerate() {
                cum += r.buckets[bi].load(Ordering::Relaxed);
                let _ = writeln!(
                    s,
                    "vamflex_http_request_duration_seconds_bucket{{route=\"{route}\",le=\"{le}\"}} {cum}"
                );
            }
            cum += r.buckets[BUCKETS.len()].load(Ordering::Relaxed);
            let _ = writeln!(
                s,
                "vamflex_http_request_duration_seconds_bucket{{route=\"{route}\",le=\"+Inf\"}} {cum}"
            );
            let sum = r.sum_micros.load(Ordering::Relaxed) as f64 * 1e-6;
            let _ = writeln!(
                s,
                "vamflex_http_request_duration_seconds_sum{{route=\"{route}\"}} {sum}"
            );
            let _ = writeln!(
                s,
                "vamflex_http_request_duration_seconds_count{{route=\"{route}\"}} {cum}"
            );
        }
        let counters: [(&str, &str, &AtomicU64, &str); 9] = [
            (
                "vamflex_section_cache_hits_total",
                "Section answers served from the cache (memory or disk).",
                &self.section_cache_hits,
                "counter",
            ),
            (
                "vamflex_section_cache_misses_total",
                "Section lookups not in the cache.",
                &self.section_cache_misses,
                "counter",
            ),
            (
                "vamflex_section_analyses_total",
                "Section analyses run (single flight: one per uncached section).",
                &self.analyses,
                "counter",
            ),
            (
                "vamflex_section_analyses_in_flight",
                "Section analyses running now.",
                &self.analyses_in_flight,
                "gauge",
            ),
            (
                "vamflex_section_analysis_errors_total",
                "Section analyses that failed (input errors included).",
                &self.analysis_errors,
                "counter",
            ),
            (
                "vamflex_section_analyses_joined_total",
                "Requests that waited for an analysis already in flight.",
                &self.analyses_joined,
                "counter",
            ),
            (
                "vamflex_strain_cache_hits_total",
                "Strain states answered from the cache.",
                &self.strain_cache_hits,
                "counter",
            ),
            (
                "vamflex_strain_cache_misses_total",
                "Strain states of cached models not in the cache.",
                &self.strain_cache_misses,
                "counter",
            ),
            (
                "vamflex_law_states_evaluated_total",
                "Strain states evaluated by the sectional law.",
                &self.law_states,
                "counter",
            ),
        ];
        for (name, help, v, kind) in counters {
            let _ = writeln!(
                s,
                "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {}",
                v.load(Ordering::Relaxed)
            );
        }
        for (name, help, kind, v) in extra {
            let _ = writeln!(s, "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {v}");
        }
        s
    }
}

/// Parse one unlabelled sample (or a labelled one given with its labels) out of exposition text: for tests
/// and the load generator.
pub fn sample(text: &str, name_with_labels: &str) -> Option<f64> {
    text.lines().filter(|l| !l.starts_with('#')).find_map(|l| {
        let (k, v) = l.rsplit_once(' ')?;
        (k == name_with_labels).then(|| v.parse().ok())?
    })
}
