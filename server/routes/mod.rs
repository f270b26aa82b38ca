//! The HTTP API of API.md: one module per resource, merged under `/api`. Every route is
//! registered through utoipa-axum's `routes!`, so `GET /api/openapi.json` lists exactly
//! what the router serves.

mod calibrations;
mod common;
mod comparisons;
mod decisions;
mod experiments;
mod figures;
mod health;
mod param_sweeps;
mod plans;
mod robots;
mod runs;
mod scenarios;
mod sweeps;
mod validations;
mod web;

use std::sync::Arc;

use axum::extract::{DefaultBodyLimit, FromRequest, Request};
use axum::http::{HeaderMap, header};
use axum::response::IntoResponse;
use axum::{Extension, Router};
use bytes::Bytes;
use serde::de::DeserializeOwned;
use serde_json::json;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::TraceLayer;
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use crate::error::{ApiError, ErrorBody};
use crate::state::AppState;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "omnisim",
        description = "Current, power and energy of four-wheel skid-steer, Mecanum and omni robots (API.md)."
    ),
    components(schemas(ErrorBody))
)]
struct ApiDoc;

/// The OpenAPI document, rendered once at start.
#[derive(Clone)]
pub struct OpenApiJson(pub Arc<String>);

/// The whole application: API routes, JSON fallbacks, body limit, request ids, tracing.
pub fn router(state: AppState) -> Router {
    let (router, mut openapi) = api_router().with_state(state.clone()).split_for_parts();
    crate::schemas::add_document_limits(&mut openapi);
    complete_responses(&mut openapi);
    let mut openapi = serde_json::to_value(&openapi).expect("the OpenAPI document serialises");
    crate::schemas::tighten(&mut openapi);
    let contract = QueryContract::from_doc(&openapi);
    let openapi = OpenApiJson(Arc::new(
        serde_json::to_string_pretty(&openapi).expect("the OpenAPI document serialises"),
    ));
    // Matched routes only (the fallbacks take no parameters to check).
    let router = router.route_layer(axum::middleware::from_fn_with_state(
        contract,
        query_contract,
    ));
    let request_id = axum::http::HeaderName::from_static("x-request-id");
    router
        .fallback(web::fallback)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(Extension(openapi))
        // gzip or br when the client asks (issue 15: light pages). The default predicate
        // leaves out Server-Sent Events (text/event-stream stays unbuffered), images and
        // bodies under 32 bytes; brotli at quality 4, so a streamed CSV stays streamed.
        .layer(tower_http::compression::CompressionLayer::new())
        .layer(DefaultBodyLimit::max(state.config.body_limit))
        // Host, Origin, token, rate, quota: inside the request id and the trace, so a
        // refused request is logged with its id like any other.
        .layer(axum::middleware::from_fn_with_state(
            crate::security::GuardState {
                guard: state.guard.clone(),
                db: state.db.clone(),
            },
            crate::security::guard,
        ))
        .layer(PropagateRequestIdLayer::new(request_id.clone()))
        .layer(TraceLayer::new_for_http().make_span_with(|req: &Request| {
            let id = req
                .headers()
                .get("x-request-id")
                .and_then(|v| v.to_str().ok())
                .unwrap_or("-");
            tracing::info_span!("request", id, method = %req.method(), uri = %req.uri())
        }))
        .layer(SetRequestIdLayer::new(request_id, MakeRequestUuid))
        // 414/431 with the error body, before anything reads the request.
        .layer(axum::middleware::from_fn(crate::security::request_size))
        // Outermost: every answer, refused ones too, carries the security headers.
        .layer(axum::middleware::from_fn(crate::security::headers))
}

/// The routes with their OpenAPI description, before the state is given.
pub fn api_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(scenarios::list_scenarios))
        .routes(routes!(scenarios::get_scenario))
        .routes(routes!(robots::list_robots))
        .routes(routes!(robots::get_robot))
        .routes(routes!(robots::robot_from_urdf))
        .routes(routes!(robots::list_motors))
        .routes(routes!(robots::get_motor))
        .routes(routes!(runs::create_run, runs::list_runs))
        .routes(routes!(runs::get_run, runs::delete_run))
        .routes(routes!(runs::get_series))
        .routes(routes!(runs::run_events))
        .routes(routes!(runs::cancel_run))
        .routes(routes!(figures::get_run_figure))
        .routes(routes!(figures::get_comparison_figure))
        .routes(routes!(figures::get_experiment_figure))
        .routes(routes!(figures::get_validation_figure))
        .routes(routes!(
            comparisons::create_comparison,
            comparisons::list_comparisons
        ))
        .routes(routes!(
            comparisons::get_comparison,
            comparisons::delete_comparison
        ))
        .routes(routes!(decisions::post_cost))
        .routes(routes!(decisions::post_decision))
        .routes(routes!(decisions::get_system))
        .routes(routes!(decisions::post_mode_plan))
        .routes(routes!(
            decisions::post_energy_plan,
            plans::list_energy_plans
        ))
        .routes(routes!(
            decisions::get_energy_plan,
            plans::delete_energy_plan
        ))
        .routes(routes!(plans::energy_plan_events))
        .routes(routes!(decisions::get_mode_plan))
        .routes(routes!(decisions::list_mode_plans))
        .routes(routes!(decisions::cancel_mode_plan))
        .routes(routes!(decisions::post_sizing))
        .routes(routes!(sweeps::create_sweep))
        .routes(routes!(sweeps::get_sweep))
        .routes(routes!(sweeps::cancel_sweep))
        .routes(routes!(
            param_sweeps::create_param_sweep,
            param_sweeps::list_param_sweeps
        ))
        .routes(routes!(
            param_sweeps::get_param_sweep,
            param_sweeps::delete_param_sweep
        ))
        .routes(routes!(param_sweeps::get_param_sweep_table))
        .routes(routes!(param_sweeps::cancel_param_sweep))
        .routes(routes!(
            experiments::create_experiment,
            experiments::list_experiments
        ))
        .routes(routes!(
            experiments::get_experiment,
            experiments::delete_experiment
        ))
        .routes(routes!(experiments::preview_experiment))
        .routes(routes!(experiments::get_file))
        .routes(routes!(experiments::get_experiment_series))
        .routes(routes!(
            validations::create_validation,
            validations::list_validations
        ))
        .routes(routes!(validations::get_validation))
        .routes(routes!(validations::get_validation_series))
        .routes(routes!(validations::architectures_report))
        .routes(routes!(
            calibrations::create_calibration,
            calibrations::list_calibrations
        ))
        .routes(routes!(
            calibrations::get_calibration,
            calibrations::delete_calibration
        ))
        .routes(routes!(calibrations::cancel_calibration))
        .routes(routes!(calibrations::calibration_events))
        .routes(routes!(health::health))
        .routes(routes!(openapi_json))
}

/// This document.
#[utoipa::path(get, path = "/api/openapi.json", tag = "meta",
    responses((status = 200, description = "The OpenAPI 3.1 document of every route", content_type = "application/json")))]
async fn openapi_json(Extension(doc): Extension<OpenApiJson>) -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "application/json")],
        doc.0.as_str().to_owned(),
    )
}

/// Adds to every operation of the document the statuses the layers in front of the
/// handlers can answer, so that it lists all a client can get: 400 for an unknown or
/// malformed query parameter (`query_contract`), 401 without a valid token, 403 for a
/// refused `Host`/`Origin` or a read token writing, 404 for an unknown id, 400/413/415/422
/// for a body (408 for one too slow), 414/431 for a request target or headers over their
/// limits, 429 for the write rate or the per-address connection cap, 503 for the
/// server-wide connection cap or the memory budget, 507 for the storage quota.
fn complete_responses(doc: &mut utoipa::openapi::OpenApi) {
    use utoipa::openapi::{Content, Ref, RefOr, ResponseBuilder};
    let error = |description: &str| {
        RefOr::T(
            ResponseBuilder::new()
                .description(description)
                .content(
                    "application/json",
                    Content::new(Some(Ref::from_schema_name("ErrorBody"))),
                )
                .build(),
        )
    };
    for (path, item) in doc.paths.paths.iter_mut() {
        let operations = [
            ("get", item.get.as_mut()),
            ("post", item.post.as_mut()),
            ("put", item.put.as_mut()),
            ("patch", item.patch.as_mut()),
            ("delete", item.delete.as_mut()),
        ];
        for (method, operation) in operations {
            let Some(op) = operation else { continue };
            let has_body = op.request_body.is_some();
            let responses = &mut op.responses.responses;
            let mut add = |code: &str, description: &str| {
                responses
                    .entry(code.to_string())
                    .or_insert_with(|| error(description));
            };
            add(
                "400",
                "A malformed request: bytes that are not HTTP/1.1 (`malformed_request`), an unknown or malformed query parameter (`details.path` names it), or a body that is not JSON",
            );
            if path != "/api/health" {
                add(
                    "401",
                    "No access token, or not a valid one (the server has tokens)",
                );
            }
            add(
                "403",
                "The `Host` is not one of the server's names, the `Origin` of a write is another site's, or a read token writes",
            );
            if path.contains('{') {
                add("404", "No such resource");
            }
            add("414", "The request target (path and query) is over 16 KiB");
            add(
                "431",
                "Over 100 header fields or 32 KiB of headers (over 256 KiB the connection is closed after the answer)",
            );
            if has_body {
                add("413", "The body is larger than the limit");
                add("415", "The body is not of a media type the route takes");
                add(
                    "422",
                    "Well-formed but invalid (`details.path` names the field)",
                );
            }
            if has_body {
                add(
                    "408",
                    "The body arrived slower than `--min-body-rate` after `--body-grace-s` (`body_too_slow`); the connection is closed",
                );
            }
            if method != "get" {
                add(
                    "429",
                    "More writes than `--write-rate-per-min` allows, or this address holds `--max-connections-per-ip` connections (`too_many_connections`); `Retry-After`",
                );
            } else {
                add(
                    "429",
                    "This address holds `--max-connections-per-ip` connections (`too_many_connections`, `Retry-After`)",
                );
            }
            add(
                "503",
                "The server holds `--max-connections` connections (`too_many_connections`), its memory budget has no room for an upload or calibration (`--memory-budget-mb`: `memory_busy`), or it is shutting down; `Retry-After` when retrying helps",
            );
            if crate::security::stores(&axum::http::Method::POST, path) && method == "post" {
                add(
                    "507",
                    "The store is at its quota (`--max-store-bytes`); nothing was stored",
                );
            }
        }
    }
}

/// How a declared query parameter's value must read.
#[derive(Debug, Clone, Copy, PartialEq)]
enum QueryKind {
    Integer,
    Number,
    Boolean,
    Text,
}

/// The query parameters each operation declares, from the OpenAPI document.
#[derive(Clone, Default)]
pub struct QueryContract(Arc<std::collections::HashMap<Operation, Vec<(String, QueryKind)>>>);

/// `(METHOD, path template)`.
type Operation = (String, String);

impl QueryContract {
    fn from_doc(value: &serde_json::Value) -> QueryContract {
        let mut map = std::collections::HashMap::new();
        for (path, item) in value["paths"].as_object().into_iter().flatten() {
            for (method, op) in item.as_object().into_iter().flatten() {
                let params = op["parameters"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .filter(|p| p["in"] == "query")
                    .filter_map(|p| {
                        let name = p["name"].as_str()?.to_string();
                        let types: Vec<&str> = match &p["schema"]["type"] {
                            serde_json::Value::String(t) => vec![t.as_str()],
                            serde_json::Value::Array(ts) => {
                                ts.iter().filter_map(|t| t.as_str()).collect()
                            }
                            _ => Vec::new(),
                        };
                        let kind = if types.contains(&"integer") {
                            QueryKind::Integer
                        } else if types.contains(&"number") {
                            QueryKind::Number
                        } else if types.contains(&"boolean") {
                            QueryKind::Boolean
                        } else {
                            QueryKind::Text
                        };
                        Some((name, kind))
                    })
                    .collect();
                map.insert((method.to_ascii_uppercase(), path.clone()), params);
            }
        }
        QueryContract(Arc::new(map))
    }
}

/// The same rule for query parameters on every route: one the route does not declare
/// is 400, and so is a value that is not of the declared type, with `details.path`
/// naming the parameter. (Ranges and meanings stay with the handlers.)
async fn query_contract(
    axum::extract::State(contract): axum::extract::State<QueryContract>,
    matched: Option<axum::extract::MatchedPath>,
    req: Request,
    next: axum::middleware::Next,
) -> axum::response::Response {
    // A path segment that does not decode to UTF-8 would get axum's plain-text 400.
    if !decodes_to_utf8(req.uri().path()) {
        return ApiError::BadRequest {
            code: "bad_path",
            message: "the path does not percent-decode to UTF-8".into(),
            details: json!({ "path": req.uri().path() }),
        }
        .into_response();
    }
    if let (Some(matched), Some(query)) = (&matched, req.uri().query()) {
        let method = if req.method() == axum::http::Method::HEAD {
            "GET".to_string()
        } else {
            req.method().as_str().to_string()
        };
        if let Some(declared) = contract.0.get(&(method, matched.as_str().to_string())) {
            for (name, value) in form_urlencoded::parse(query.as_bytes()) {
                let Some((_, kind)) = declared.iter().find(|(n, _)| *n == name) else {
                    let takes = if declared.is_empty() {
                        "this route takes none".to_string()
                    } else {
                        let names: Vec<&str> = declared.iter().map(|(n, _)| n.as_str()).collect();
                        format!("this route takes {}", names.join(", "))
                    };
                    return ApiError::bad_query(
                        &name,
                        format!("unknown query parameter `{name}`: {takes}"),
                    )
                    .into_response();
                };
                let ok = match kind {
                    QueryKind::Integer => {
                        value.trim().parse::<i64>().is_ok() || value.trim().parse::<u64>().is_ok()
                    }
                    QueryKind::Number => value.trim().parse::<f64>().is_ok(),
                    QueryKind::Boolean => matches!(value.as_ref(), "true" | "false"),
                    QueryKind::Text => true,
                };
                if !ok {
                    let expected = match kind {
                        QueryKind::Integer => "an integer",
                        QueryKind::Number => "a number",
                        _ => "`true` or `false`",
                    };
                    return ApiError::bad_query(
                        &name,
                        format!("query parameter `{name}` must be {expected}, not `{value}`"),
                    )
                    .into_response();
                }
            }
        }
    }
    next.run(req).await
}

fn decodes_to_utf8(path: &str) -> bool {
    let bytes = path.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = |b: u8| (b as char).to_digit(16);
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2])) {
                out.push((h * 16 + l) as u8);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    std::str::from_utf8(&out).is_ok()
}

async fn no_route(req: Request) -> ApiError {
    ApiError::NotFound {
        code: "no_route",
        message: format!("no route {} {}", req.method(), req.uri().path()),
        details: json!({ "path": req.uri().path() }),
    }
}

async fn method_not_allowed() -> ApiError {
    ApiError::MethodNotAllowed
}

/// A JSON body with our error format: 415 unless `application/json`, 413 beyond the body
/// limit, 400 when it is not JSON (with line and column), 422 with the JSON path of a
/// field of the wrong shape.
pub struct ApiJson<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJson<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, Self::Rejection> {
        let bytes = json_body(req, state).await?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// [`ApiJson`], deserialised straight from the text rather than through a `Value`, so
/// that objects keep the order their members were written in (a sweep's grid paths).
pub struct ApiJsonOrdered<T>(pub T);

impl<T: DeserializeOwned> FromRequest<AppState> for ApiJsonOrdered<T> {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &AppState) -> Result<Self, Self::Rejection> {
        let bytes = json_body(req, state).await?;
        // Not JSON at all: the same 400 (line, column) as everywhere.
        parse_json::<serde::de::IgnoredAny>(&bytes)?;
        let mut de = serde_json::Deserializer::from_slice(&bytes);
        serde_path_to_error::deserialize(&mut de)
            .map(ApiJsonOrdered)
            .map_err(|e| {
                let path = e.path().to_string();
                let path = if path == "." { String::new() } else { path };
                ApiError::invalid(&path, e.inner().to_string())
            })
    }
}

/// The bytes of a JSON body: 415 unless `application/json`, 413 beyond the body limit.
async fn json_body(req: Request, state: &AppState) -> Result<Bytes, ApiError> {
    {
        if !is_json(req.headers()) {
            return Err(ApiError::UnsupportedMediaType {
                message: "the body must be JSON with `Content-Type: application/json`".into(),
                expected: "application/json",
            });
        }
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| {
            if rejection.status() == axum::http::StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::TooLarge {
                    limit_bytes: state.config.body_limit,
                }
            } else {
                ApiError::BadRequest {
                    code: "unreadable_body",
                    message: rejection.body_text(),
                    details: json!({}),
                }
            }
        })?;
        Ok(bytes)
    }
}

fn is_json(headers: &HeaderMap) -> bool {
    let Some(value) = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
    else {
        return false;
    };
    let mime = value
        .split(';')
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    mime == "application/json" || (mime.starts_with("application/") && mime.ends_with("+json"))
}

/// Parses a JSON body: 400 if not JSON, 422 if of the wrong shape.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, ApiError> {
    let value: serde_json::Value =
        serde_json::from_slice(bytes).map_err(|e| ApiError::BadRequest {
            code: "malformed_json",
            message: format!("the body is not valid JSON: {e}"),
            details: json!({ "line": e.line(), "column": e.column() }),
        })?;
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let message = crate::error::plain_serde_message(&e.inner().to_string());
        match message.strip_prefix("must ") {
            // "robot.mass_kg must be a number"; the field's own entry says "must be a number".
            Some(_) if !path.is_empty() => ApiError::Invalid {
                code: "invalid_field",
                details: json!({ "path": path, "errors": [{"path": path, "message": message}] }),
                message: format!("{path} {message}"),
            },
            _ => ApiError::invalid(&path, message),
        }
    })
}
