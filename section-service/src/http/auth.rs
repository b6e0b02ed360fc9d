//! Optional bearer-token authentication. Without a token file the service is open (bind it to loopback);
//! with one, every request needs `Authorization: Bearer <token>` with one of the file's tokens, else 401,
//! except `GET /healthz`: a liveness probe should not need the secret, and the answer tells nothing but
//! that the process serves (status, solver version, analyses in flight). `/metrics` stays behind the token.
use super::{ApiError, AppState};
use axum::extract::{Request, State};
use axum::http::{header, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::path::Path;

/// Tokens of a token file: one per line; blank lines and lines starting with `#` are ignored.
pub fn load_tokens(path: &Path) -> Result<Vec<String>, String> {
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("token file {}: {e}", path.display()))?;
    let tokens: Vec<String> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(str::to_string)
        .collect();
    if tokens.is_empty() {
        return Err(format!("token file {} holds no token", path.display()));
    }
    Ok(tokens)
}

/// The one route answered without a token (liveness).
pub const OPEN_PATH: &str = "/healthz";

/// Comparison whose time does not depend on where the first differing byte is.
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

pub async fn require_token(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let Some(tokens) = &state.config.tokens else {
        return next.run(req).await;
    };
    if req.uri().path() == OPEN_PATH {
        return next.run(req).await;
    }
    let given = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim);
    let ok = given.is_some_and(|g| tokens.iter().any(|t| same(t.as_bytes(), g.as_bytes())));
    if ok {
        return next.run(req).await;
    }
    let message = if given.is_some() {
        "the bearer token is not valid for this service"
    } else {
        "this service needs an 'Authorization: Bearer <token>' header"
    };
    let mut resp = ApiError::new(
        StatusCode::UNAUTHORIZED,
        "unauthorized",
        message,
        Some("authorization"),
    )
    .into_response();
    resp.headers_mut().insert(
        header::WWW_AUTHENTICATE,
        header::HeaderValue::from_static("Bearer"),
    );
    resp
}
