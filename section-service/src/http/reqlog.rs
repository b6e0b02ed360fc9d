//! Structured logs (docs/http-api.md, "Logs"): the subscriber set up by `section-service serve`, and one
//! event per request with its id, method, route template, status, latency, section id and cache tier.
//!
//! The section id and the tier are known deep inside the store; they reach the request's event through a
//! task-local record that the store fills in ([`note_section`], [`note_cache`]) while the request's future
//! runs. Outside a request (tests calling the store directly) the notes are dropped.
use std::cell::RefCell;
use std::future::Future;
use std::sync::atomic::{AtomicU64, Ordering};

/// Format of the log lines on stderr.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogFormat {
    /// One human-readable line per event.
    #[default]
    Text,
    /// One JSON object per line, the event's fields at the top level.
    Json,
}

/// Install the global subscriber: events at `info` and above, none from the storage engine's internals
/// (`sled`: what matters of its failures reaches our own events), unless `RUST_LOG` says otherwise (its
/// `EnvFilter` syntax, e.g. `RUST_LOG=section_service=debug,sled=warn`). A second call does nothing.
pub fn init_logging(format: LogFormat) {
    use tracing_subscriber::EnvFilter;
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("info,sled=off"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()));
    let _ = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder
            .json()
            .flatten_event(true)
            .with_current_span(false)
            .try_init(),
    };
}

/// What the store learnt about a request.
#[derive(Debug, Default)]
pub struct Notes {
    pub section_id: Option<String>,
    /// Where the answer came from: `memory`, `disk`, `analysis` (this request ran it) or `joined` (it
    /// waited for another request's analysis).
    pub cache: Option<&'static str>,
}

tokio::task_local! {
    static NOTES: RefCell<Notes>;
}

/// Record the section id of the current request (the first one noted wins).
pub fn note_section(id: &str) {
    let _ = NOTES.try_with(|n| {
        let mut n = n.borrow_mut();
        if n.section_id.is_none() {
            n.section_id = Some(id.to_string());
        }
    });
}

/// Record where the current request's section answer came from (the last one noted wins).
pub fn note_cache(tier: &'static str) {
    let _ = NOTES.try_with(|n| n.borrow_mut().cache = Some(tier));
}

/// Run `f` with an empty record, and return its output with what was noted.
pub async fn with_notes<F: Future>(f: F) -> (F::Output, Notes) {
    NOTES
        .scope(RefCell::new(Notes::default()), async move {
            let out = f.await;
            let notes = NOTES.with(|n| n.take());
            (out, notes)
        })
        .await
}

/// The id of a request: the client's `x-request-id` when it is a short token of visible ASCII, else a
/// fresh one (`r` and a process-wide counter in hex).
pub fn request_id(given: Option<&axum::http::HeaderValue>) -> String {
    static NEXT: AtomicU64 = AtomicU64::new(1);
    if let Some(v) = given.and_then(|v| v.to_str().ok()) {
        if !v.is_empty() && v.len() <= 64 && v.bytes().all(|b| b.is_ascii_graphic()) {
            return v.to_string();
        }
    }
    format!("r{:x}", NEXT.fetch_add(1, Ordering::Relaxed))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn request_ids_are_taken_from_the_client_only_when_they_are_sane() {
        let ok = axum::http::HeaderValue::from_static("abc-123");
        assert_eq!(request_id(Some(&ok)), "abc-123");
        let spaced = axum::http::HeaderValue::from_static("a b");
        assert!(request_id(Some(&spaced)).starts_with('r'));
        let long = axum::http::HeaderValue::from_str(&"x".repeat(65)).unwrap();
        assert!(request_id(Some(&long)).starts_with('r'));
        assert_ne!(request_id(None), request_id(None));
    }

    #[tokio::test]
    async fn notes_reach_the_scope_and_only_it() {
        note_section("outside"); // no scope: dropped, no panic
        let ((), n) = with_notes(async {
            note_section("abc");
            note_section("def");
            tokio::task::yield_now().await;
            note_cache("disk");
        })
        .await;
        assert_eq!(n.section_id.as_deref(), Some("abc"));
        assert_eq!(n.cache, Some("disk"));
    }
}
