//! The connection layer: the accept loop, per-connection HTTP/1.1 with read timeouts, the connection limit
//! and the graceful drain on shutdown (docs/http-api.md, "Limits and timeouts" and "Shutdown").
//!
//! Why not `axum::serve`: it has no header or body read timeout and no connection limit, so a client that
//! opens sockets and never finishes a request holds them (and file descriptors) for ever.
//!
//! The first request head of each connection is read and checked here ([`super::first_head`]) before hyper
//! is given the connection, so that a head hyper would refuse with an empty answer gets the JSON envelope.
use super::first_head::{self, FirstHead, Replay};
use axum::response::IntoResponse;
use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Semaphore;
use tower_http::timeout::RequestBodyDeadlineLayer;

/// Time limits and the connection bound of the connection layer.
#[derive(Debug, Clone)]
pub struct ConnectionLimits {
    /// A connection must deliver a complete request head within this time of becoming ready for one: of
    /// being accepted, or of the previous answer on a kept-alive connection (so this is also the idle
    /// timeout of keep-alive). Otherwise it is closed without an answer.
    pub header_timeout: Duration,
    /// The whole request body must arrive within this time of the request head; otherwise the answer is
    /// 400 `unreadable_body` and the connection is closed.
    pub body_timeout: Duration,
    /// Largest number of open connections; `None` = derived from the file-descriptor limit
    /// ([`default_max_connections`]). Further clients wait in the listen backlog.
    pub max_connections: Option<usize>,
    /// On shutdown, how long in-flight requests may take to finish before their connections are dropped.
    pub drain_timeout: Duration,
}

impl Default for ConnectionLimits {
    fn default() -> Self {
        ConnectionLimits {
            header_timeout: Duration::from_secs(10),
            body_timeout: Duration::from_secs(60),
            max_connections: None,
            drain_timeout: Duration::from_secs(30),
        }
    }
}

/// Descriptors kept free for everything that is not a client connection: the listener, stdio, the
/// runtime's event queue, sled's files and the ones it opens while it writes a snapshot.
pub const DESCRIPTOR_HEADROOM: u64 = 32;

/// At most one "connection limit reached" warning per period.
const LIMIT_WARNING_PERIOD: Duration = Duration::from_secs(10);

/// The soft `RLIMIT_NOFILE` of this process (`None` where there is no such limit or it cannot be read).
pub fn descriptor_limit() -> Option<u64> {
    #[cfg(unix)]
    {
        let mut lim = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit only writes the struct it is given.
        let rc = unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut lim) };
        if rc == 0 && lim.rlim_cur != libc::RLIM_INFINITY {
            // `rlim_t` is not `u64` on every Unix.
            #[allow(clippy::unnecessary_cast)]
            return Some(lim.rlim_cur as u64);
        }
    }
    None
}

/// The connection bound used when none is configured: the descriptor limit minus
/// [`DESCRIPTOR_HEADROOM`] (at least 4), at most 16 384.
pub fn default_max_connections(descriptors: Option<u64>) -> usize {
    let d = descriptors.unwrap_or(16_384 + DESCRIPTOR_HEADROOM);
    d.saturating_sub(DESCRIPTOR_HEADROOM).clamp(4, 16_384) as usize
}

/// The connection bound in force: `requested` (or the default) but never above what the descriptor limit
/// leaves (a bound that the process cannot honour would turn into failed `accept` calls).
pub fn effective_max_connections(requested: Option<usize>, descriptors: Option<u64>) -> usize {
    let ceiling = default_max_connections(descriptors);
    match requested {
        Some(n) => n.clamp(1, ceiling),
        None => ceiling,
    }
}

/// Serve `app` on `listener` until `shutdown` resolves; then stop accepting, let in-flight requests finish
/// (at most `limits.drain_timeout`) and return.
pub async fn run(
    listener: tokio::net::TcpListener,
    app: Router,
    limits: &ConnectionLimits,
    shutdown: impl Future<Output = ()> + Send + 'static,
) {
    let descriptors = descriptor_limit();
    let max = effective_max_connections(limits.max_connections, descriptors);
    if let Some(n) = limits.max_connections.filter(|&n| n > max) {
        tracing::warn!(
            requested = n,
            max_connections = max,
            descriptor_limit = descriptors,
            "connection limit lowered to fit the file-descriptor limit"
        );
    }
    tracing::info!(
        max_connections = max,
        descriptor_limit = descriptors,
        header_timeout_s = limits.header_timeout.as_secs_f64(),
        body_timeout_s = limits.body_timeout.as_secs_f64(),
        "connection limits"
    );
    let slots = Arc::new(Semaphore::new(max));
    let graceful = GracefulShutdown::new();
    let service = tower::ServiceBuilder::new()
        .layer(RequestBodyDeadlineLayer::new(limits.body_timeout))
        .service(app);
    let mut http = hyper::server::conn::http1::Builder::new();
    // The head bounds are hyper's defaults, set here so that they are the ones `first_head` checks.
    http.timer(TokioTimer::new())
        .header_read_timeout(Some(limits.header_timeout))
        .max_buf_size(first_head::MAX_HEAD_BYTES)
        .max_headers(first_head::MAX_HEADERS)
        .keep_alive(true);
    // A refused connection is fed one synthetic request and then the end of the stream; hyper must answer
    // it instead of taking that end for a client gone mid-request.
    let mut refusing = http.clone();
    refusing.half_close(true);
    let http = Arc::new(http);
    let refusing = Arc::new(refusing);
    let header_timeout = limits.header_timeout;
    tokio::pin!(shutdown);
    // The limit-reached warning is rate limited: under a flood of idle clients the bound is reached again
    // after every header timeout.
    let mut last_warning: Option<std::time::Instant> = None;
    let mut unreported = 0u64;
    loop {
        let slot = match slots.clone().try_acquire_owned() {
            Ok(s) => s,
            Err(_) => {
                unreported += 1;
                if last_warning.is_none_or(|t| t.elapsed() >= LIMIT_WARNING_PERIOD) {
                    last_warning = Some(std::time::Instant::now());
                    tracing::warn!(
                        max_connections = max,
                        times = unreported,
                        "connection limit reached: new clients wait until a connection closes \
                         (idle ones are closed after the header timeout)"
                    );
                    unreported = 0;
                }
                tokio::select! {
                    s = slots.clone().acquire_owned() => s.expect("the semaphore is never closed"),
                    _ = &mut shutdown => break,
                }
            }
        };
        let accepted = tokio::select! {
            r = listener.accept() => r,
            _ = &mut shutdown => break,
        };
        let tcp = match accepted {
            Ok((tcp, _peer)) => tcp,
            Err(e) => {
                // A connection reset before it was accepted concerns that client only; anything else
                // (out of descriptors, of memory) is retried after a pause instead of spinning.
                if !matches!(
                    e.kind(),
                    std::io::ErrorKind::ConnectionAborted
                        | std::io::ErrorKind::ConnectionReset
                        | std::io::ErrorKind::Interrupted
                ) {
                    tracing::error!(error = %e, "accept failed; retrying in 100 ms");
                    tokio::time::sleep(Duration::from_millis(100)).await;
                }
                continue;
            }
        };
        // An answer is written in one `writev`; with Nagle's algorithm on, a write while an earlier segment
        // is still unacknowledged waits for the client's (delayed) ACK, which is pure latency for a
        // request/response protocol.
        let _ = tcp.set_nodelay(true);
        // Taken now, so that a connection still reading its first head when the drain starts is waited
        // for (at most the header timeout) and then answered like any other.
        let watcher = graceful.watcher();
        let http = http.clone();
        let refusing = refusing.clone();
        let service = service.clone();
        tokio::spawn(async move {
            let mut tcp = tcp;
            match first_head::read_first_head(&mut tcp, header_timeout).await {
                FirstHead::Good(head) => {
                    let conn = http.serve_connection(
                        TokioIo::new(Replay::new(head, tcp)),
                        TowerToHyperService::new(service),
                    );
                    if let Err(e) = watcher.watch(conn).await {
                        tracing::debug!(error = %e, "connection closed with an error");
                    }
                }
                FirstHead::Bad(rejection) => {
                    reject(&refusing, tcp, rejection).await;
                    drop(watcher);
                }
                FirstHead::Gone => drop(watcher),
            }
            drop(slot);
        });
    }
    drop(listener);
    let open = max - slots.available_permits();
    tracing::info!(
        open_connections = open,
        drain_timeout_s = limits.drain_timeout.as_secs_f64(),
        "shutting down: no new connections, draining in-flight requests"
    );
    if tokio::time::timeout(limits.drain_timeout, graceful.shutdown())
        .await
        .is_err()
    {
        tracing::warn!(
            open_connections = max - slots.available_permits(),
            "drain timeout: remaining connections dropped"
        );
    }
}

/// Answer a connection whose first head was refused: hyper is fed [`first_head::REJECTED_REQUEST`] and
/// answers it with the refusal's JSON envelope and `Connection: close`; then the connection is closed.
async fn reject(
    http: &hyper::server::conn::http1::Builder,
    tcp: tokio::net::TcpStream,
    rejection: first_head::Rejection,
) {
    tracing::info!(
        status = rejection.status.as_u16(),
        code = rejection.code,
        field = rejection.field,
        "request refused before routing"
    );
    let error = rejection.to_api_error();
    let answer = hyper::service::service_fn(move |_| {
        let mut resp = error.clone().into_response();
        resp.headers_mut().insert(
            axum::http::header::CONNECTION,
            axum::http::HeaderValue::from_static("close"),
        );
        std::future::ready(Ok::<_, std::convert::Infallible>(resp))
    });
    let io = TokioIo::new(Replay::only(first_head::REJECTED_REQUEST, tcp));
    match http.serve_connection(io, answer).without_shutdown().await {
        Ok(parts) => first_head::linger(parts.io.into_inner().into_inner()).await,
        Err(e) => tracing::debug!(error = %e, "refused connection closed with an error"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn connection_bound_leaves_descriptor_headroom() {
        // The faulty-world case: 64 descriptors leave 32 connections.
        assert_eq!(default_max_connections(Some(64)), 32);
        assert_eq!(default_max_connections(Some(1024)), 992);
        assert_eq!(default_max_connections(Some(10)), 4);
        assert_eq!(default_max_connections(Some(1 << 20)), 16_384);
        assert_eq!(default_max_connections(None), 16_384);
        assert_eq!(effective_max_connections(Some(8), Some(64)), 8);
        assert_eq!(effective_max_connections(Some(500), Some(64)), 32);
        assert_eq!(effective_max_connections(Some(0), Some(64)), 1);
    }
}
