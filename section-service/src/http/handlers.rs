//! Route handlers of architecture.md §3. Request bodies are read as bytes and parsed here (on the blocking
//! pool when large) so that every parse error becomes a 400 naming the field.
use super::error::{parse_json, ApiError};
use super::AppState;
use crate::cache::{self, SOLVER_VERSION};
use crate::law;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use shared::api::{SectionRequest, StiffnessRequest, StiffnessResponse, StiffnessResult};
use shared::api_extra::{LawResponse, RecoverRequest};
use shared::{LawModel, LawOutput, Vec6};
use std::sync::atomic::Ordering;
use std::sync::OnceLock;
use std::time::Instant;

/// Bodies above this size are parsed on the blocking pool.
const INLINE_PARSE_BYTES: usize = 64 * 1024;

fn json_response(status: StatusCode, body: impl Into<axum::body::Body>) -> Response {
    (
        status,
        [(header::CONTENT_TYPE, "application/json")],
        body.into(),
    )
        .into_response()
}

fn body_bytes(body: Result<Bytes, BytesRejection>, state: &AppState) -> Result<Bytes, ApiError> {
    body.map_err(|r| {
        if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
            ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "body_too_large",
                format!(
                    "request body larger than the limit of {} bytes",
                    state.config.limits.max_body_bytes
                ),
                Some("body"),
            )
        } else {
            ApiError::new(
                StatusCode::BAD_REQUEST,
                "unreadable_body",
                r.body_text(),
                Some("body"),
            )
        }
    })
}

/// Run `f` inline for small inputs, on the blocking pool for large ones.
async fn maybe_blocking<T: Send + 'static>(
    size: usize,
    f: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    if size <= INLINE_PARSE_BYTES {
        f()
    } else {
        tokio::task::spawn_blocking(f)
            .await
            .map_err(|e| ApiError::internal(e.to_string()))?
    }
}

/// Section ids are 64 lower-case hex digits; anything else cannot be in the cache.
fn check_id(id: &str) -> Result<(), ApiError> {
    if id.len() == 64
        && id
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
    {
        Ok(())
    } else {
        Err(ApiError::not_found_section(id))
    }
}

pub async fn post_section(
    State(state): State<AppState>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let body = body_bytes(body, &state)?;
    let limits = state.config.limits.clone();
    let (id, request) = maybe_blocking(body.len(), move || {
        let request: SectionRequest = parse_json(&body)?;
        let mesh = &request.mesh;
        if mesh.nodes.len() > limits.max_mesh_nodes {
            return Err(ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "mesh_too_large",
                format!(
                    "{} nodes; this service accepts at most {}",
                    mesh.nodes.len(),
                    limits.max_mesh_nodes
                ),
                Some("mesh.nodes"),
            ));
        }
        if mesh.elements.len() > limits.max_mesh_elements {
            return Err(ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "mesh_too_large",
                format!(
                    "{} elements; this service accepts at most {}",
                    mesh.elements.len(),
                    limits.max_mesh_elements
                ),
                Some("mesh.elements"),
            ));
        }
        let id = cache::section_id(&request.mesh, &request.options)
            .map_err(|e| ApiError::internal(e.to_string()))?;
        Ok((id, request))
    })
    .await?;
    let (answer, created) = state.store.get_or_create(&id, request).await?;
    let status = if created {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    let mut resp = json_response(status, answer);
    if let Ok(v) = HeaderValue::from_str(&format!("/v1/sections/{id}")) {
        resp.headers_mut().insert(header::LOCATION, v);
    }
    Ok(resp)
}

pub async fn get_section(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    check_id(&id)?;
    match state.store.get_answer(&id).await? {
        Some(a) => Ok(json_response(StatusCode::OK, a)),
        None => Err(ApiError::not_found_section(&id)),
    }
}

/// Evaluate the law at `strains`, whose entry `k` is entry `index(k)` of the request's `strains`: the library
/// names a bad state `strains[k]` of the slice it was given, which is mapped back to the request's index.
/// (The library parallelises large batches itself.)
fn evaluate_states(
    section: &crate::Section,
    model: LawModel,
    strains: &[Vec6],
    outputs: &[LawOutput],
    index: impl Fn(usize) -> usize,
) -> Result<Vec<StiffnessResult>, ApiError> {
    law::evaluate(section, model, strains, outputs).map_err(|e| {
        let mut err = ApiError::from_section(&e, "");
        if let Some(f) = &err.info.field {
            if let Some(rest) = f.strip_prefix("strains[") {
                if let Some((k, tail)) = rest.split_once(']') {
                    if let Ok(k) = k.parse::<usize>() {
                        err.info.field = Some(format!("strains[{}]{tail}", index(k)));
                    }
                }
            }
        }
        err
    })
}

/// Batches of the closed-form laws up to this size are evaluated on the async worker: handing them to the
/// blocking pool costs more (thread wake-ups) than the microseconds of work.
const INLINE_STATES: usize = 64;

pub async fn stiffness(
    State(state): State<AppState>,
    Path(id): Path<String>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    check_id(&id)?;
    let body = body_bytes(body, &state)?;
    let t_parse = Instant::now();
    let request: StiffnessRequest = maybe_blocking(body.len(), move || parse_json(&body)).await?;
    let parse_s = t_parse.elapsed().as_secs_f64();
    if request.outputs.is_empty() {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "no_outputs",
            "'outputs' must name at least one of \"forces\", \"tangent\", \"secant\"",
            Some("outputs"),
        ));
    }
    let max_batch = state.config.limits.max_batch;
    if request.strains.len() > max_batch {
        return Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            "batch_too_large",
            format!(
                "{} strain states; this service accepts at most {max_batch} per request",
                request.strains.len()
            ),
            Some("strains"),
        ));
    }
    if !state.store.known(&id).await? {
        return Err(ApiError::not_found_section(&id));
    }
    let t_compute = Instant::now();
    let StiffnessRequest {
        model,
        strains,
        outputs,
    } = request;
    // Cached states are looked up first: a batch that hits entirely needs no `Section` (and so no
    // re-analysis after a restart).
    let cached_model = state.config.strain_cache_models.contains(&model);
    let (strains, outputs, found) = if cached_model {
        let st = state.clone();
        let id = id.clone();
        tokio::task::spawn_blocking(move || {
            let found = st.store.cache.get_strains(&id, model, &outputs, &strains)?;
            Ok::<_, ApiError>((strains, outputs, Some(found)))
        })
        .await
        .map_err(|e| ApiError::internal(e.to_string()))??
    } else {
        (strains, outputs, None)
    };
    let misses = match &found {
        Some(f) => f.iter().filter(|r| r.is_none()).count(),
        None => strains.len(),
    };
    let section = if misses > 0 {
        match state.store.section(&id).await? {
            Some(s) => Some(s),
            None => return Err(ApiError::not_found_section(&id)),
        }
    } else {
        None
    };
    let st = state.clone();
    let inline = strains.len() <= INLINE_STATES && (misses == 0 || model != LawModel::Exact);
    let work = move || -> Result<(Vec<u8>, f64, f64), ApiError> {
        let m = &st.metrics;
        let results = match (found, section) {
            (Some(found), section) => {
                let miss: Vec<usize> = (0..strains.len()).filter(|i| found[*i].is_none()).collect();
                m.strain_cache_hits
                    .fetch_add((strains.len() - miss.len()) as u64, Ordering::Relaxed);
                m.strain_cache_misses
                    .fetch_add(miss.len() as u64, Ordering::Relaxed);
                let mut results: Vec<StiffnessResult> =
                    found.into_iter().map(Option::unwrap_or_default).collect();
                if let Some(section) = section {
                    let miss_states: Vec<Vec6> = miss.iter().map(|i| strains[*i]).collect();
                    let computed =
                        evaluate_states(&section, model, &miss_states, &outputs, |k| miss[k])?;
                    m.law_states.fetch_add(miss.len() as u64, Ordering::Relaxed);
                    st.store
                        .cache
                        .put_strains(&id, model, &outputs, &miss_states, &computed)?;
                    for (i, r) in miss.into_iter().zip(computed) {
                        results[i] = r;
                    }
                }
                results
            }
            (None, Some(section)) => {
                m.law_states
                    .fetch_add(strains.len() as u64, Ordering::Relaxed);
                evaluate_states(&section, model, &strains, &outputs, |k| k)?
            }
            (None, None) => Vec::new(),
        };
        let compute_s = t_compute.elapsed().as_secs_f64();
        let t_ser = Instant::now();
        let bytes = serde_json::to_vec(&StiffnessResponse { results })
            .map_err(|e| ApiError::internal(e.to_string()))?;
        Ok((bytes, compute_s, t_ser.elapsed().as_secs_f64()))
    };
    let (bytes, compute_s, ser_s) = if inline {
        work()?
    } else {
        let timeout = state.config.limits.request_timeout;
        match tokio::time::timeout(timeout, tokio::task::spawn_blocking(work)).await {
            Err(_) => {
                return Err(ApiError::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    "timeout",
                    format!(
                        "the evaluation did not finish within {:.0} s",
                        timeout.as_secs_f64()
                    ),
                    None,
                ))
            }
            Ok(joined) => joined.map_err(|e| ApiError::internal(e.to_string()))??,
        }
    };
    let mut resp = json_response(StatusCode::OK, bytes);
    // The split of the request's server time, for clients and the benchmark (W3C Server-Timing, ms).
    let timing = format!(
        "parse;dur={:.3}, compute;dur={:.3}, serialize;dur={:.3}",
        parse_s * 1e3,
        compute_s * 1e3,
        ser_s * 1e3
    );
    if let Ok(v) = HeaderValue::from_str(&timing) {
        resp.headers_mut().insert("server-timing", v);
    }
    Ok(resp)
}

pub async fn law(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    check_id(&id)?;
    // Building the trapeze constants costs extra solves with the section's factorization: once per section
    // (then cached on disk), off the async workers.
    let key = id.clone();
    let answer = state
        .store
        .law_answer(&id, move |section| {
            let trapeze = law::trapeze_law(&section).map_err(|e| ApiError::from_section(&e, ""))?;
            let p = &section.properties;
            let answer = LawResponse {
                section_id: key,
                solver_version: SOLVER_VERSION.to_string(),
                local_models: vec![LawModel::Linear, LawModel::Trapeze],
                timoshenko_stiffness: p.timoshenko_stiffness,
                classical_stiffness: p.classical_stiffness,
                trapeze: Some((*trapeze).clone()),
            };
            serde_json::to_vec(&answer).map_err(|e| ApiError::internal(e.to_string()))
        })
        .await?;
    match answer {
        Some(bytes) => Ok(json_response(StatusCode::OK, bytes)),
        None => Err(ApiError::not_found_section(&id)),
    }
}

pub async fn recover(
    State(state): State<AppState>,
    Path(id): Path<String>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    check_id(&id)?;
    let body = body_bytes(body, &state)?;
    if !state.store.known(&id).await? {
        return Err(ApiError::not_found_section(&id));
    }
    let request: RecoverRequest = parse_json(&body)?;
    if request.strains.is_some() == request.forces.is_some() {
        return Err(ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "strains_or_forces",
            "give exactly one of 'strains' and 'forces'",
            Some("strains"),
        ));
    }
    let section = match state.store.section(&id).await? {
        Some(s) => s,
        None => return Err(ApiError::not_found_section(&id)),
    };
    // Recovery visits every Gauss point and node of the mesh: off the async workers.
    let input = shared::recovery::RecoverInput {
        strains: request.strains,
        forces: request.forces,
        strain_derivatives: request.strain_derivatives,
    };
    let bytes = tokio::task::spawn_blocking(move || {
        let out = crate::recovery::recover(&section, &input)
            .map_err(|e| ApiError::from_section(&e, ""))?;
        serde_json::to_vec(&out).map_err(|e| ApiError::internal(e.to_string()))
    })
    .await
    .map_err(|e| ApiError::internal(e.to_string()))??;
    Ok(json_response(StatusCode::OK, bytes))
}

pub async fn healthz(State(state): State<AppState>) -> Response {
    let body = serde_json::json!({
        "status": "ok",
        "solver_version": SOLVER_VERSION,
        "analyses_in_flight": state.metrics.analyses_in_flight.load(Ordering::Relaxed),
    });
    json_response(StatusCode::OK, body.to_string())
}

pub async fn metrics(State(state): State<AppState>) -> Response {
    let c = &state.store.cache;
    let text = state.metrics.render(&[
        (
            "vamflex_cache_corrupt_entries_total",
            "Cache values whose checksum failed: dropped and recomputed, never served.",
            "counter",
            c.corrupt_entries() as f64,
        ),
        (
            "vamflex_strain_cache_evictions_total",
            "Strain-state entries evicted (least recently used first).",
            "counter",
            c.evictions() as f64,
        ),
        (
            "vamflex_strain_cache_bytes",
            "Bytes (keys + values) of the cached strain states.",
            "gauge",
            c.strain_bytes() as f64,
        ),
    ]);
    (
        StatusCode::OK,
        [(header::CONTENT_TYPE, "text/plain; version=0.0.4")],
        text,
    )
        .into_response()
}

pub async fn openapi() -> Response {
    static DOC: OnceLock<Bytes> = OnceLock::new();
    let doc = DOC.get_or_init(|| Bytes::from(super::openapi::document().to_string()));
    json_response(StatusCode::OK, doc.clone())
}

pub async fn not_found() -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "no_route",
        "no such route; see /openapi.json",
        None,
    )
}

pub async fn method_not_allowed() -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method_not_allowed",
        "method not allowed on this route; see /openapi.json",
        None,
    )
}
