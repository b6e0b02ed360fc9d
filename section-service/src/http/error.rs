//! API errors: every non-2xx answer is `{ "error": { "code", "message", "field" } }` (docs/http-api.md),
//! never a bare status or a panic.
//!
//! Status policy: 400 = the body is not the JSON the route expects (syntax, types, missing or unknown fields;
//! `field` is the path where parsing failed), 401 = missing or wrong bearer token, 404 = unknown route or
//! section id, 413 = a size limit (body, mesh, batch), 422 = well-formed but invalid input (the section
//! library's validation), 501 = a feature this build does not implement, 503 = a time limit was hit (the work
//! continues and its result is cached), 500 = a failure of the service itself (cache I/O).
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use shared::{ErrorBody, ErrorInfo};

#[derive(Debug, Clone)]
pub struct ApiError {
    pub status: StatusCode,
    pub info: ErrorInfo,
    /// Seconds for a `Retry-After` header (503 of a full pool).
    pub retry_after: Option<u32>,
}

impl ApiError {
    pub fn new(
        status: StatusCode,
        code: &str,
        message: impl Into<String>,
        field: Option<&str>,
    ) -> Self {
        ApiError {
            status,
            info: ErrorInfo::new(code, message, field.map(str::to_string)),
            retry_after: None,
        }
    }

    /// The same error with a `Retry-After: secs` header.
    pub fn with_retry_after(mut self, secs: u32) -> Self {
        self.retry_after = Some(secs);
        self
    }

    pub fn not_found_section(id: &str) -> Self {
        ApiError::new(
            StatusCode::NOT_FOUND,
            "unknown_section",
            format!("no section with id '{id}' in this service's cache; POST its mesh to /v1/sections first"),
            Some("section_id"),
        )
    }

    pub fn internal(message: impl Into<String>) -> Self {
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", message, None)
    }

    /// A section-library error. Its `field` is relative to the object the library was given (the mesh for an
    /// analysis, the stiffness request for a law evaluation); `prefix` makes it a path in the request body.
    pub fn from_section(e: &crate::SectionError, prefix: &str) -> Self {
        let mut info = e.info().clone();
        if let Some(f) = &info.field {
            if !prefix.is_empty() && !f.starts_with(prefix) {
                info.field = Some(if f.starts_with('[') {
                    format!("{prefix}{f}")
                } else {
                    format!("{prefix}.{f}")
                });
            }
        }
        let status = match info.code.as_str() {
            "not_implemented" => StatusCode::NOT_IMPLEMENTED,
            crate::law::CANCELLED => StatusCode::SERVICE_UNAVAILABLE,
            _ => StatusCode::UNPROCESSABLE_ENTITY,
        };
        ApiError {
            status,
            info,
            retry_after: None,
        }
    }

    /// A JSON body that does not parse into the route's request type: 400 with the path where it failed.
    pub fn from_json(e: serde_path_to_error::Error<serde_json::Error>) -> Self {
        let mut path = e.path().to_string();
        let inner = e.into_inner();
        let msg = inner.to_string();
        // serde reports a missing field at the enclosing object: name the field itself. (An unknown field's
        // path already ends with its name.)
        for marker in ["missing field `", "unknown field `"] {
            if let Some(rest) = msg.strip_prefix(marker) {
                if let Some(name) = rest.split('`').next() {
                    let named = path == name || path.ends_with(&format!(".{name}"));
                    if !named {
                        path = if path == "." {
                            name.to_string()
                        } else {
                            format!("{path}.{name}")
                        };
                    }
                }
            }
        }
        let code = match inner.classify() {
            serde_json::error::Category::Syntax | serde_json::error::Category::Eof => {
                "malformed_json"
            }
            _ => "invalid_request",
        };
        let field = (path != ".").then_some(path.as_str());
        ApiError::new(StatusCode::BAD_REQUEST, code, msg.clone(), field)
    }
}

impl From<crate::cache::CacheError> for ApiError {
    fn from(e: crate::cache::CacheError) -> Self {
        ApiError::internal(e.to_string())
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut info = self.info;
        info.message = shared::error::shorten_numbers(&info.message);
        let body = serde_json::to_vec(&ErrorBody { error: info }).unwrap_or_else(|_| {
            br#"{"error":{"code":"internal","message":"error encoding"}}"#.to_vec()
        });
        let mut resp = (
            self.status,
            [(header::CONTENT_TYPE, "application/json")],
            body,
        )
            .into_response();
        if let Some(secs) = self.retry_after {
            resp.headers_mut()
                .insert(header::RETRY_AFTER, header::HeaderValue::from(secs));
        }
        resp
    }
}

/// For a body that failed with "trailing characters" inside a value (a fixed-size array given too many
/// items, e.g. a 7-component strain): the number of items the array at the error has before the error
/// position, and its total, when the array holds only numbers. `None` when it cannot tell.
fn array_overflow(bytes: &[u8], line: usize, column: usize) -> Option<(usize, usize)> {
    // Byte offset of (line, column), both 1-based.
    let mut offset = 0;
    for _ in 1..line {
        offset += bytes[offset..].iter().position(|&c| c == b'\n')? + 1;
    }
    let at = (offset + column).checked_sub(1)?.min(bytes.len());
    let numeric = |c: u8| c.is_ascii_digit() || b"+-.eE \t\r\n".contains(&c);
    // serde_json stops on the first character after the separator that should have been `]`: the items
    // before it are as many as the separators before it.
    let mut j = at;
    let mut before = 0;
    loop {
        j = j.checked_sub(1)?;
        match bytes[j] {
            b'[' => break,
            b',' => before += 1,
            c if numeric(c) => {}
            _ => return None,
        }
    }
    // Forwards to its `]`.
    let mut total = before + 1;
    let mut k = at;
    while k < bytes.len() && bytes[k] != b']' {
        match bytes[k] {
            b',' => total += 1,
            c if numeric(c) => {}
            _ => return None,
        }
        k += 1;
    }
    (k < bytes.len()).then_some((before, total))
}

/// Parse a JSON body into `T`, naming the failing field. The common case (a valid body) takes serde_json's
/// plain path; only a failing body is parsed again with path tracking, to name the field.
pub fn parse_json<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    if let Ok(v) = serde_json::from_slice(bytes) {
        return Ok(v);
    }
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.inner();
        let trailing = inner.to_string().starts_with("trailing characters");
        let counts = (trailing && path != ".")
            .then(|| array_overflow(bytes, inner.line(), inner.column()))
            .flatten();
        match counts {
            Some((want, got)) => ApiError::new(
                StatusCode::BAD_REQUEST,
                "invalid_request",
                format!("expected {want} components, got {got}"),
                Some(&path),
            ),
            None => ApiError::from_json(e),
        }
    })?;
    de.end().map_err(|e| {
        ApiError::new(
            StatusCode::BAD_REQUEST,
            "malformed_json",
            format!("trailing characters after the JSON value: {e}"),
            None,
        )
    })?;
    Ok(value)
}

/// Run `f` on tokio's blocking pool, off the async workers (analyses, law evaluation, JSON of large batches,
/// disk reads); a task that panicked is an internal error.
pub(crate) async fn off_workers<T, E>(
    f: impl FnOnce() -> Result<T, E> + Send + 'static,
) -> Result<T, ApiError>
where
    T: Send + 'static,
    E: Into<ApiError> + Send + 'static,
{
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?
        .map_err(Into::into)
}
