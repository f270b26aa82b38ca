//! The HTTP API of API.md: one module per resource, merged under `/api`. Every route is
//! registered through utoipa-axum's `routes!`, so `GET /api/openapi.json` lists exactly
//! what the router serves.

pub mod cache;
pub mod calibrations;
pub mod comparisons;
pub mod csvbody;
pub mod decisions;
pub mod decoded;
pub mod downsample;
pub mod experiments;
pub mod figures;
pub mod health;
pub mod lru;
pub mod runs;
pub mod scenarios;
pub mod schemas;
pub mod sweeps;
pub mod validations;
pub mod web;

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
    let (router, openapi) = api_router().with_state(state.clone()).split_for_parts();
    let openapi = OpenApiJson(Arc::new(
        openapi
            .to_pretty_json()
            .expect("the OpenAPI document serialises"),
    ));
    let request_id = axum::http::HeaderName::from_static("x-request-id");
    router
        .fallback(web::fallback)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(Extension(openapi))
        .layer(DefaultBodyLimit::max(state.config.body_limit))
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
}

/// The routes with their OpenAPI description, before the state is given.
pub fn api_router() -> OpenApiRouter<AppState> {
    OpenApiRouter::with_openapi(ApiDoc::openapi())
        .routes(routes!(scenarios::list_scenarios))
        .routes(routes!(scenarios::get_scenario))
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
        .routes(routes!(decisions::get_mode_plan))
        .routes(routes!(decisions::post_sizing))
        .routes(routes!(sweeps::create_sweep))
        .routes(routes!(sweeps::get_sweep))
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
        parse_json(&bytes).map(ApiJson)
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
        ApiError::invalid(&path, e.inner().to_string())
    })
}
