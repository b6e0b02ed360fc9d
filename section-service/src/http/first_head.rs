//! The first request head of every connection, read and checked before hyper sees it, so that a request
//! hyper would refuse while parsing (before any route runs) gets the JSON error envelope like every other
//! error (docs/http-api.md, "Requests refused before routing").
//!
//! The head is parsed with httparse, the parser hyper itself uses, under the same bounds hyper is configured
//! with in [`super::server`]; the checks after parsing are those hyper makes (target length, URI syntax,
//! `Content-Length`, `Transfer-Encoding`), plus one it does not make: a request with both `Content-Length`
//! and `Transfer-Encoding` is refused (hyper would let the latter win). A head that passes is replayed to
//! hyper byte for byte by [`Replay`], followed by the socket itself. A head that fails is answered through
//! hyper too, fed a synthetic request ([`REJECTED_REQUEST`]), so no response is serialised here.
use super::error::ApiError;
use axum::http::{Method, StatusCode, Uri};
use std::io;
use std::pin::Pin;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, ReadBuf};

/// Largest request head (request line and header lines), bytes. It is hyper's default read-buffer bound;
/// [`super::server`] sets it on hyper explicitly, so later requests of a kept-alive connection face the
/// same bound.
pub const MAX_HEAD_BYTES: usize = 8192 + 4096 * 100;
/// Most header lines in one request head (hyper's default, also set on hyper explicitly).
pub const MAX_HEADERS: usize = 100;
/// Longest request target, bytes: hyper's own fixed bound, beyond which it answers 414.
pub const MAX_TARGET_BYTES: usize = u16::MAX as usize - 1;
/// Largest `Content-Length` hyper can represent (the two values above it are its internal markers).
const MAX_CONTENT_LENGTH: u64 = u64::MAX - 2;

/// The request hyper is given on a connection whose first head was refused: the smallest valid request
/// that makes hyper answer once and close.
pub const REJECTED_REQUEST: &[u8] =
    b"GET /__rejected HTTP/1.1\r\nHost: rejected\r\nConnection: close\r\n\r\n";

/// Bytes read per `read` call at first; the buffer doubles from there up to [`MAX_HEAD_BYTES`].
const FIRST_READ: usize = 8192;

/// After the answer to a refused head, how long (and how many bytes) the rest of what the client sends is
/// read and dropped before the socket is closed. Closing a socket with unread data makes the kernel send a
/// reset, which can destroy the answer in the client's receive buffer before it is read.
const LINGER: Duration = Duration::from_secs(1);
const LINGER_BYTES: usize = 1 << 20;

/// Why a first request head is refused: the answer's status, error code, message and field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rejection {
    pub status: StatusCode,
    pub code: &'static str,
    pub message: String,
    /// `request_line`, `path`, `headers`, `content-length` or `transfer-encoding`.
    pub field: &'static str,
}

impl Rejection {
    fn bad(field: &'static str, message: impl Into<String>) -> Self {
        Rejection {
            status: StatusCode::BAD_REQUEST,
            code: "malformed_request",
            message: message.into(),
            field,
        }
    }

    fn target_too_long(at_least: usize) -> Self {
        Rejection {
            status: StatusCode::URI_TOO_LONG,
            code: "uri_too_long",
            message: format!(
                "the request target has {at_least} bytes or more; at most {MAX_TARGET_BYTES} are accepted"
            ),
            field: "path",
        }
    }

    fn head_too_large(message: String) -> Self {
        Rejection {
            status: StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE,
            code: "headers_too_large",
            message,
            field: "headers",
        }
    }

    /// The error answer (the JSON envelope).
    pub fn to_api_error(&self) -> ApiError {
        ApiError::new(
            self.status,
            self.code,
            self.message.clone(),
            Some(self.field),
        )
    }
}

/// What a buffer holding the start of a connection's stream says about its first request head.
#[derive(Debug, PartialEq, Eq)]
pub enum Head {
    /// Not complete yet, and no error so far.
    Partial,
    /// Complete and acceptable.
    Complete,
    Rejected(Rejection),
}

/// A header value for a message: lossy UTF-8, at most 40 characters, quoted and escaped.
fn shown(value: &[u8]) -> String {
    let text = String::from_utf8_lossy(value);
    let cut: String = text.chars().take(40).collect();
    if cut.len() < text.len() {
        format!("{cut:?}...")
    } else {
        format!("{cut:?}")
    }
}

/// Whether the request line (the first non-empty line of `buf`) has a method, a target and something
/// after them, separated by spaces.
fn has_three_parts(buf: &[u8]) -> bool {
    let start = buf
        .iter()
        .position(|&b| b != b'\r' && b != b'\n')
        .unwrap_or(buf.len());
    let line = buf[start..].split(|&b| b == b'\n').next().unwrap_or(&[]);
    line.split(|&b| b == b' ').filter(|p| !p.is_empty()).count() >= 3
}

/// A `Content-Length` value as hyper reads it: ASCII digits only (no sign, no spaces, no list).
fn content_length(value: &[u8]) -> Option<u64> {
    if value.is_empty() {
        return None;
    }
    value.iter().try_fold(0u64, |n, &b| {
        if b.is_ascii_digit() {
            n.checked_mul(10)?.checked_add(u64::from(b - b'0'))
        } else {
            None
        }
    })
}

/// Check the start of a stream (`buf`, at most [`MAX_HEAD_BYTES`] are looked at) for a first request head
/// that hyper would accept.
pub fn check_head(buf: &[u8]) -> Head {
    let buf = &buf[..buf.len().min(MAX_HEAD_BYTES)];
    let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
    let mut req = httparse::Request::new(&mut headers);
    let parsed = req.parse(buf);
    let bad_line = || {
        Rejection::bad(
            "request_line",
            "the request line is not an HTTP/1.x request line",
        )
    };
    match parsed {
        Ok(httparse::Status::Partial) if buf.len() < MAX_HEAD_BYTES => Head::Partial,
        Ok(httparse::Status::Partial) => Head::Rejected(match (req.method, req.path) {
            // Still inside the target after the whole bound: the target alone is over its limit.
            (Some(m), None) => Rejection::target_too_long(MAX_HEAD_BYTES - m.len() - 1),
            (None, _) => bad_line(),
            (Some(_), Some(_)) => Rejection::head_too_large(format!(
                "the request head is larger than {MAX_HEAD_BYTES} bytes"
            )),
        }),
        Err(httparse::Error::TooManyHeaders) => Head::Rejected(Rejection::head_too_large(format!(
            "more than {MAX_HEADERS} header lines"
        ))),
        // After the method, a bad byte is either in the target or where the version should start.
        Err(httparse::Error::Token) if req.method.is_some() && has_three_parts(buf) => {
            Head::Rejected(Rejection::bad(
                "path",
                "the request target holds a byte that is not allowed in a URI",
            ))
        }
        Err(httparse::Error::HeaderName | httparse::Error::HeaderValue) => {
            Head::Rejected(Rejection::bad("headers", "a header line is malformed"))
        }
        Err(httparse::Error::NewLine) if req.version.is_some() => {
            Head::Rejected(Rejection::bad("headers", "a header line is malformed"))
        }
        Err(_) => Head::Rejected(bad_line()),
        Ok(httparse::Status::Complete(_)) => match check_complete(&req) {
            Ok(()) => Head::Complete,
            Err(r) => Head::Rejected(r),
        },
    }
}

/// The checks hyper makes on a head httparse has accepted, and the framing conflict it lets through.
fn check_complete(req: &httparse::Request<'_, '_>) -> Result<(), Rejection> {
    let (Some(method), Some(path), Some(version)) = (req.method, req.path, req.version) else {
        return Err(Rejection::bad("request_line", "incomplete request line"));
    };
    // httparse lets bytes >= 0x80 into the target; only its bytes are looked at here.
    let target = path.as_bytes();
    if target.len() > MAX_TARGET_BYTES {
        return Err(Rejection::target_too_long(target.len()));
    }
    if Method::from_bytes(method.as_bytes()).is_err() {
        return Err(Rejection::bad("request_line", "the method is not a token"));
    }
    if let Err(e) = Uri::try_from(target) {
        return Err(Rejection::bad(
            "path",
            format!("the request target is not a valid URI ({e}); bytes that are not UTF-8 must be percent-encoded"),
        ));
    }
    let mut length: Option<u64> = None;
    let mut transfer_encoding: Option<&[u8]> = None;
    for h in req.headers.iter() {
        if h.name.eq_ignore_ascii_case("content-length") {
            let n = content_length(h.value).ok_or_else(|| {
                Rejection::bad(
                    "content-length",
                    format!(
                        "Content-Length {} is not a non-negative integer",
                        shown(h.value)
                    ),
                )
            })?;
            if n > MAX_CONTENT_LENGTH {
                return Err(Rejection::bad(
                    "content-length",
                    format!("Content-Length {n} is larger than any body this service reads"),
                ));
            }
            match length {
                Some(prev) if prev != n => {
                    return Err(Rejection::bad(
                        "content-length",
                        format!("two different Content-Length values: {prev} and {n}"),
                    ))
                }
                _ => length = Some(n),
            }
        } else if h.name.eq_ignore_ascii_case("transfer-encoding") {
            if version == 0 {
                return Err(Rejection::bad(
                    "transfer-encoding",
                    "an HTTP/1.0 request cannot use Transfer-Encoding",
                ));
            }
            // As in hyper, the last Transfer-Encoding line decides.
            transfer_encoding = Some(h.value);
        }
    }
    if let Some(te) = transfer_encoding {
        let last = te.rsplit(|&b| b == b',').next().unwrap_or(te);
        if !last.trim_ascii().eq_ignore_ascii_case(b"chunked") {
            return Err(Rejection::bad(
                "transfer-encoding",
                format!("Transfer-Encoding {} does not end with chunked", shown(te)),
            ));
        }
        if length.is_some() {
            // Two framings of one body: whichever a proxy in front picked, the other reading smuggles a
            // request. RFC 9112 lets a server refuse the message.
            return Err(Rejection::bad(
                "content-length",
                "Content-Length and Transfer-Encoding in one request",
            ));
        }
    }
    Ok(())
}

/// What reading the first request head of a connection gave.
#[derive(Debug)]
pub enum FirstHead {
    /// A complete, acceptable head: these bytes (the head, and whatever followed it in the same reads) are
    /// to be replayed before the rest of the stream.
    Good(Vec<u8>),
    /// A head that hyper would refuse.
    Bad(Rejection),
    /// No complete head within `timeout`, or the client closed or failed first: close without an answer.
    Gone,
}

/// Read from `io` until its first request head is complete, found bad, or `timeout` has passed.
pub async fn read_first_head<T: AsyncRead + Unpin>(io: &mut T, timeout: Duration) -> FirstHead {
    let deadline = tokio::time::Instant::now() + timeout;
    let mut buf: Vec<u8> = Vec::new();
    loop {
        let start = buf.len();
        let room = FIRST_READ.max(start).min(MAX_HEAD_BYTES - start);
        buf.resize(start + room, 0);
        let n = match tokio::time::timeout_at(deadline, io.read(&mut buf[start..])).await {
            Ok(Ok(n)) if n > 0 => n,
            _ => return FirstHead::Gone,
        };
        buf.truncate(start + n);
        // A head can only end, or go wrong in a way worth reporting early, at a line end; parsing again
        // only then keeps a client that trickles bytes from making the parse quadratic.
        if !buf[start..].contains(&b'\n') && buf.len() < MAX_HEAD_BYTES {
            continue;
        }
        match check_head(&buf) {
            Head::Partial => {}
            Head::Complete => return FirstHead::Good(buf),
            Head::Rejected(r) => return FirstHead::Bad(r),
        }
    }
}

/// After the answer to a refused head: close the sending side, then read and drop what the client still
/// sends (bounded by [`LINGER`] and [`LINGER_BYTES`]) so that the close does not reset the connection
/// before the client has read the answer.
pub async fn linger<T: AsyncRead + AsyncWrite + Unpin>(mut io: T) {
    use tokio::io::AsyncWriteExt;
    if io.shutdown().await.is_err() {
        return;
    }
    let _ = tokio::time::timeout(LINGER, async {
        let mut sink = [0u8; 8192];
        let mut total = 0;
        while total < LINGER_BYTES {
            match io.read(&mut sink).await {
                Ok(0) | Err(_) => break,
                Ok(n) => total += n,
            }
        }
    })
    .await;
}

/// An IO that reads `prefix` first, then (`then_stream`) from `io`, or else reports the end of the stream;
/// writes go to `io`. The prefix is handed out once and freed; the rest of the stream is not copied.
pub struct Replay<T> {
    prefix: Vec<u8>,
    pos: usize,
    then_stream: bool,
    io: T,
}

impl<T> Replay<T> {
    /// `prefix`, then the stream `io`.
    pub fn new(prefix: Vec<u8>, io: T) -> Self {
        Replay {
            prefix,
            pos: 0,
            then_stream: true,
            io,
        }
    }

    /// `prefix`, then the end of the stream; `io` only receives writes.
    pub fn only(prefix: &[u8], io: T) -> Self {
        Replay {
            prefix: prefix.to_vec(),
            pos: 0,
            then_stream: false,
            io,
        }
    }

    pub fn into_inner(self) -> T {
        self.io
    }
}

impl<T: AsyncRead + Unpin> AsyncRead for Replay<T> {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        if this.pos < this.prefix.len() {
            let n = (this.prefix.len() - this.pos).min(buf.remaining());
            buf.put_slice(&this.prefix[this.pos..this.pos + n]);
            this.pos += n;
            if this.pos == this.prefix.len() {
                this.prefix = Vec::new();
                this.pos = 0;
            }
            return Poll::Ready(Ok(()));
        }
        if this.then_stream {
            Pin::new(&mut this.io).poll_read(cx, buf)
        } else {
            Poll::Ready(Ok(()))
        }
    }
}

impl<T: AsyncWrite + Unpin> AsyncWrite for Replay<T> {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write(cx, buf)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        Pin::new(&mut self.get_mut().io).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.io.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_flush(cx)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.get_mut().io).poll_shutdown(cx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rejected(head: &[u8]) -> Rejection {
        match check_head(head) {
            Head::Rejected(r) => r,
            other => panic!("{:?}: {other:?}", String::from_utf8_lossy(head)),
        }
    }

    #[test]
    fn good_heads_pass_and_partial_heads_wait() {
        for head in [
            &b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n"[..],
            b"\r\nGET /healthz HTTP/1.0\r\n\r\n",
            b"POST /v1/sections HTTP/1.1\r\nContent-Length: 2\r\ncontent-length: 2\r\n\r\n{}",
            b"POST /v1/sections HTTP/1.1\r\nTransfer-Encoding: gzip, Chunked\r\n\r\n",
            b"GET /v1/sections/%FF/law HTTP/1.1\r\n\r\n",
        ] {
            assert_eq!(
                check_head(head),
                Head::Complete,
                "{:?}",
                String::from_utf8_lossy(head)
            );
        }
        for head in [
            &b""[..],
            b"GE",
            b"GET /healthz HTTP/1.1\r\nHost: x\r\n",
            b"GET /a",
        ] {
            assert_eq!(
                check_head(head),
                Head::Partial,
                "{:?}",
                String::from_utf8_lossy(head)
            );
        }
    }

    #[test]
    fn each_refusal_names_its_field_and_status() {
        let long_target = format!("GET /{} HTTP/1.1\r\n\r\n", "a".repeat(MAX_TARGET_BYTES));
        let huge_target = format!("GET /{}", "a".repeat(MAX_HEAD_BYTES));
        let many = format!(
            "GET / HTTP/1.1\r\n{}\r\n",
            (0..=MAX_HEADERS)
                .map(|i| format!("X-{i}: v\r\n"))
                .collect::<String>()
        );
        let large = format!("GET / HTTP/1.1\r\nX-Big: {}", "v".repeat(MAX_HEAD_BYTES));
        let cases: Vec<(Vec<u8>, u16, &str)> = vec![
            (long_target.into_bytes(), 414, "path"),
            (huge_target.into_bytes(), 414, "path"),
            (many.into_bytes(), 431, "headers"),
            (large.into_bytes(), 431, "headers"),
            (b"HELLO THERE\r\n\r\n".to_vec(), 400, "request_line"),
            (b"GET / HTTP/2.0\r\n\r\n".to_vec(), 400, "request_line"),
            (
                b"GET /v1/sections/\xff HTTP/1.1\r\n\r\n".to_vec(),
                400,
                "path",
            ),
            (b"GET /\x7f HTTP/1.1\r\n\r\n".to_vec(), 400, "path"),
            (b"GET /a\x01b HTTP/1.1\r\n\r\n".to_vec(), 400, "path"),
            (b"GET /healthz\r\n\r\n".to_vec(), 400, "request_line"),
            (
                b"GET / HTTP/1.1\r\nBad Name: v\r\n\r\n".to_vec(),
                400,
                "headers",
            ),
            (
                b"GET / HTTP/1.1\r\nA: b\r\n c\r\n\r\n".to_vec(),
                400,
                "headers",
            ),
            (
                b"GET / HTTP/1.1\r\nA: b\x01c\r\n\r\n".to_vec(),
                400,
                "headers",
            ),
            (
                b"POST / HTTP/1.1\r\nContent-Length: -5\r\n\r\n".to_vec(),
                400,
                "content-length",
            ),
            (
                b"POST / HTTP/1.1\r\nContent-Length: 5, 5\r\n\r\n".to_vec(),
                400,
                "content-length",
            ),
            (
                b"POST / HTTP/1.1\r\nContent-Length: 99999999999999999999\r\n\r\n".to_vec(),
                400,
                "content-length",
            ),
            (
                b"POST / HTTP/1.1\r\nContent-Length: 18446744073709551615\r\n\r\n".to_vec(),
                400,
                "content-length",
            ),
            (
                b"POST / HTTP/1.1\r\nContent-Length: 2\r\nContent-Length: 3\r\n\r\n".to_vec(),
                400,
                "content-length",
            ),
            (
                b"POST / HTTP/1.1\r\nContent-Length: 2\r\nTransfer-Encoding: chunked\r\n\r\n"
                    .to_vec(),
                400,
                "content-length",
            ),
            (
                b"POST / HTTP/1.1\r\nTransfer-Encoding: chunked, gzip\r\n\r\n".to_vec(),
                400,
                "transfer-encoding",
            ),
            (
                b"POST / HTTP/1.0\r\nTransfer-Encoding: chunked\r\n\r\n".to_vec(),
                400,
                "transfer-encoding",
            ),
        ];
        for (head, status, field) in cases {
            let r = rejected(&head);
            let what = String::from_utf8_lossy(&head[..head.len().min(60)]).into_owned();
            assert_eq!(
                (r.status.as_u16(), r.field),
                (status, field),
                "{what:?}: {}",
                r.message
            );
        }
    }

    #[test]
    fn messages_quote_short_values() {
        let r = rejected(b"POST / HTTP/1.1\r\nContent-Length: abc\r\n\r\n");
        assert_eq!(
            r.message,
            "Content-Length \"abc\" is not a non-negative integer"
        );
        let long = format!(
            "POST / HTTP/1.1\r\nContent-Length: {}\r\n\r\n",
            "x".repeat(100)
        );
        assert!(rejected(long.as_bytes())
            .message
            .contains(&format!("\"{}\"...", "x".repeat(40))));
    }

    #[tokio::test]
    async fn the_replay_gives_the_prefix_then_the_stream() {
        let mut io = Replay::new(b"abc".to_vec(), &b"def"[..]);
        let mut out = Vec::new();
        io.read_to_end(&mut out).await.unwrap();
        assert_eq!(out, b"abcdef");
        let mut only = Replay::only(b"abc", &b"def"[..]);
        let mut out = Vec::new();
        only.read_to_end(&mut out).await.unwrap();
        assert_eq!(out, b"abc");
    }
}
