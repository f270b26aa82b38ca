//! `/api/calibrations` (API.md Calibrations, MODEL.md 10): a fit runs on a simulation
//! thread, not on the request; its progress (iteration, cost) is streamed over SSE; it can
//! be cancelled; request and result are stored in SQLite.
//!
//! The fits running in this process are listed in a process-wide registry keyed by their
//! UUID (their cancel flag and a `watch` of their progress). On SQLite (one server per
//! file) the unfinished ones are fitted again at start, and a row that the store says is
//! queued or running but that no fit of this process holds is reported, and stored, as
//! failed. On PostgreSQL the instance fitting a calibration holds a lease on its row and
//! renews it with the progress; any instance shows and cancels it, and one whose instance
//! died is taken over by another when the lease runs out (`spawn_take_over`).

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::sse::Event;
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde_json::{Value, json};
use utoipa::ToSchema;

use super::ApiJson;
use super::common::{Created, PageParams, page_limit, queued};
use crate::analysis::calibration::CalibrationRequest;
use crate::db::calibrations::{self as store, CalibrationRow};
use crate::error::{ApiError, ErrorBody, Result};
use crate::state::AppState;

fn not_found(id: &str) -> ApiError {
    ApiError::not_found("calibration", id)
}

/// Queue a calibration.
#[utoipa::path(post, path = "/api/calibrations", tag = "calibrations",
    request_body(content = Object, description = "`{cases: [{experiment_id | measured: {mean_abs_current_a: [...], uncertainty_a}, robot: {...} | \"scenario\", trajectory?: {...} | \"scenario\", model?, friction?, sample_hz?, supply_v?, dynamic?, label?, holdout?}], parameters: [{path, min, max, start?, belongs_to?: floor | motor | wheel_type | robot | case, group?: [case indices], shared?, prior?: {mean, sd, source?}}], ties?: [\"a.path = b.path\"], objective: \"waveform\" | \"means\" | {waveform: w, means: w}, model?, friction?, options?: {validation: {max_lag_s, remove_offset, idle_window_s, filter_window_s, supply_v, current_sign}, decimate, log_mean_uncertainty_a, max_iterations, threads}, label?}`"),
    responses(
        (status = 202, description = "Queued", body = Created, headers(("Location" = String, description = "/api/calibrations/{id}"))),
        (status = 400, description = "Not JSON", body = ErrorBody),
        (status = 404, description = "Unknown experiment (`details.path` = `cases[i].experiment_id`)", body = ErrorBody),
        (status = 422, description = "Invalid field; `details.path` locates it", body = ErrorBody),
        (status = 429, description = "Too many calibrations at once", body = ErrorBody),
        (status = 503, description = "Shutting down", body = ErrorBody)))]
pub async fn create_calibration(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<CalibrationRequest>,
) -> Result<Response> {
    if *state.shutdown.borrow() {
        return Err(ApiError::ShuttingDown);
    }
    let id = crate::jobs::calibrations::submit(&state.jobs(), body).await?;
    queued(format!("/api/calibrations/{id}"), id)
}

/// What `GET /api/calibrations/{id}` answers: the row, and the result's fields when done.
async fn view(state: &AppState, row: CalibrationRow) -> Result<Value> {
    let mut row = row;
    let live = state.calibrations.get(&row.id);
    if matches!(row.status.as_str(), "queued" | "running")
        && live.is_none()
        && state.db.store == crate::db::Store::Sqlite
    {
        // No fit of this process holds it: a restart interrupted it. (On PostgreSQL
        // another instance may be fitting it; one that died loses its lease, and the
        // calibration is taken over: `take_over_expired`.)
        let error = json!({"code": "interrupted", "message": "the server stopped during the calibration; submit it again", "details": {}}).to_string();
        store::finish(
            &state.db.writer,
            &row.id,
            "failed",
            None,
            Some(&error),
            None,
        )
        .await?;
        row = store::get(&state.db.reader, &row.id)
            .await?
            .ok_or_else(|| not_found(&row.id))?;
    }
    let parse = |s: &Option<String>| -> Value {
        s.as_deref()
            .and_then(|t| serde_json::from_str(t).ok())
            .unwrap_or(Value::Null)
    };
    let progress = match &live {
        Some(job) => job
            .progress
            .borrow()
            .progress
            .map_or(Value::Null, |p| json!(p)),
        None => parse(&row.progress),
    };
    let mut out = json!({
        "id": row.id,
        "status": row.status,
        "label": row.label,
        "created_at": row.created_at,
        "started_at": row.started_at,
        "finished_at": row.finished_at,
        "progress": progress,
        "error": parse(&row.error),
        "request": parse(&Some(row.request.clone())),
    });
    if let (Value::Object(result), Some(object)) = (parse(&row.result), out.as_object_mut()) {
        for (k, v) in result {
            object.insert(k, v);
        }
    }
    Ok(out)
}

/// A calibration: status, progress, and when done the fitted values with their standard
/// errors and intervals, the correlation matrix, warnings, per-case metrics before and
/// after and the fitted robots.
#[utoipa::path(get, path = "/api/calibrations/{id}", tag = "calibrations",
    params(("id" = String, Path, description = "Calibration id")),
    responses(
        (status = 200, description = "`{id, status, label, created_at, started_at, finished_at, progress: {iteration, cost, evaluations} | null, error, request, parameters: [{path, case?, belongs_to, of, cases, value, start, std_error, ci95: [lo, hi], at_bound, min, max, prior?}], correlation: [[...]], condition_number, rank, combinations: [{expression, parameters, coefficients, value, std_error}], warnings, verdict: ok | failed, verdict_reasons, cases: [{name, experiment_id, holdout, before, after, robot, warnings}], iterations, evaluations, cost: {start, end}, prior_cost, residuals, sigma, termination}`", body = Object),
        (status = 404, description = "No such calibration", body = ErrorBody)))]
pub async fn get_calibration(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::Json<Value>> {
    let row = store::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| not_found(&id))?;
    Ok(axum::Json(view(&state, row).await?))
}

#[derive(Serialize, ToSchema)]
pub struct CalibrationPage {
    #[schema(value_type = Vec<Object>)]
    pub items: Vec<Value>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

/// The calibrations, newest first; each item is what `GET /api/calibrations/{id}` gives.
#[utoipa::path(get, path = "/api/calibrations", tag = "calibrations", params(PageParams),
    responses((status = 200, body = CalibrationPage), (status = 400, description = "Bad parameter", body = ErrorBody)))]
pub async fn list_calibrations(
    State(state): State<AppState>,
    params: std::result::Result<Query<PageParams>, QueryRejection>,
) -> Result<axum::Json<CalibrationPage>> {
    let Query(params) = params.map_err(|e| ApiError::bad_query("", e.body_text()))?;
    let limit = page_limit(params.limit, 20, 100)?;
    // A cursor is the id of the previous page's last item.
    let cursor = super::common::uuid_cursor(params.cursor.as_deref())?;
    let found = store::list(&state.db.reader, cursor, limit + 1).await?;
    let more = found.len() as i64 > limit;
    let mut items = Vec::with_capacity(found.len());
    let mut last = None;
    for row in found.into_iter().take(limit as usize) {
        last = Some(row.id.clone());
        items.push(view(&state, row).await?);
    }
    Ok(axum::Json(CalibrationPage {
        items,
        next_cursor: if more { last } else { None },
    }))
}

/// Stop a queued or running calibration (409 once it has finished).
#[utoipa::path(post, path = "/api/calibrations/{id}/cancel", tag = "calibrations",
    params(("id" = String, Path, description = "Calibration id")),
    responses(
        (status = 202, description = "Cancelling: a running fit stops at its next model evaluation", body = Object),
        (status = 404, description = "No such calibration", body = ErrorBody),
        (status = 409, description = "Already finished", body = ErrorBody)))]
pub async fn cancel_calibration(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response> {
    let row = store::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| not_found(&id))?;
    let live = state.calibrations.get(&id);
    let shared = state.db.store == crate::db::Store::Postgres;
    let unfinished = matches!(row.status.as_str(), "queued" | "running");
    match &live {
        _ if unfinished && (live.is_some() || shared) => {
            if let Some(job) = &live {
                job.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
            }
            // A queued one never starts: mark it now. One another instance fits (shared
            // store) stops at that instance's next lease renewal, which finds it ended.
            store::finish(&state.db.writer, &id, "cancelled", None, None, None)
                .await
                .map(|_| ())?;
        }
        _ => {
            let row = store::get(&state.db.reader, &id)
                .await?
                .ok_or_else(|| not_found(&id))?;
            let status = view(&state, row).await?["status"].clone();
            return Err(ApiError::Conflict {
                code: "calibration_finished",
                message: format!(
                    "the calibration is {}",
                    status.as_str().unwrap_or("finished")
                ),
                details: json!({ "id": id, "status": status }),
            });
        }
    }
    let row = store::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| not_found(&id))?;
    Ok((StatusCode::ACCEPTED, axum::Json(view(&state, row).await?)).into_response())
}

/// Delete a finished calibration (409 while it is queued or running: cancel it first).
#[utoipa::path(delete, path = "/api/calibrations/{id}", tag = "calibrations",
    params(("id" = String, Path, description = "Calibration id")),
    responses(
        (status = 204, description = "Deleted"),
        (status = 404, description = "No such calibration", body = ErrorBody),
        (status = 409, description = "Queued or running", body = ErrorBody)))]
pub async fn delete_calibration(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode> {
    let row = store::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| not_found(&id))?;
    // A cancelled fit may still be stopping: its row is final and may go.
    if matches!(row.status.as_str(), "queued" | "running") && state.calibrations.get(&id).is_some()
    {
        return Err(ApiError::Conflict {
            code: "calibration_running",
            message: "the calibration is queued or running: cancel it first".into(),
            details: json!({ "id": id }),
        });
    }
    if store::delete(&state.db.writer, &id).await? {
        Ok(StatusCode::NO_CONTENT)
    } else {
        Err(not_found(&id))
    }
}

/// Server-Sent Events: `progress` (`{id, status, iteration, cost, evaluations}`) as the
/// fit goes, then one `done`, `failed` or `cancelled` whose data is the calibration.
#[utoipa::path(get, path = "/api/calibrations/{id}/events", tag = "calibrations",
    params(("id" = String, Path, description = "Calibration id")),
    responses(
        (status = 200, description = "`text/event-stream`", content_type = "text/event-stream"),
        (status = 404, description = "No such calibration", body = ErrorBody)))]
pub async fn calibration_events(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response> {
    // Subscribe before reading the row, so no change falls in between.
    let mut changes = state.calibrations.get(&id).map(|j| j.progress.subscribe());
    store::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| not_found(&id))?;
    let (tx, rx) = tokio::sync::mpsc::channel::<std::result::Result<Event, Infallible>>(16);
    let mut shutdown = state.shutdown.clone();
    tokio::spawn(async move {
        if let Some(changes) = &mut changes {
            loop {
                let snapshot = *changes.borrow_and_update();
                if snapshot.finished {
                    break;
                }
                let data = json!({
                    "id": id,
                    "status": "running",
                    "iteration": snapshot.progress.map(|p| p.iteration),
                    "cost": snapshot.progress.map(|p| p.cost),
                    "evaluations": snapshot.progress.map(|p| p.evaluations),
                });
                if tx
                    .send(Ok(Event::default()
                        .event("progress")
                        .data(data.to_string())))
                    .await
                    .is_err()
                {
                    return;
                }
                tokio::select! {
                    changed = changes.changed() => if changed.is_err() { break },
                    _ = shutdown.changed() => return,
                    _ = tx.closed() => return,
                }
            }
        }
        // The job has finished (or was not running here): its stored state, once written.
        // On a shared (PostgreSQL) store a fit of another instance is followed through
        // its row, which that instance's lease renewals keep up to date.
        let shared = state.db.store == crate::db::Store::Postgres;
        let mut last_progress: Option<String> = None;
        let mut waited = 0;
        loop {
            let Ok(Some(row)) = store::get(&state.db.reader, &id).await else {
                return;
            };
            let here = state.calibrations.get(&id).is_some();
            let unfinished = matches!(row.status.as_str(), "queued" | "running");
            if !unfinished || (!here && !shared) {
                let Ok(v) = view(&state, row).await else {
                    return;
                };
                let kind = match v["status"].as_str() {
                    Some("done") => "done",
                    Some("cancelled") => "cancelled",
                    _ => "failed",
                };
                let _ = tx
                    .send(Ok(Event::default().event(kind).data(v.to_string())))
                    .await;
                return;
            }
            if !here && row.progress.is_some() && row.progress != last_progress {
                let p: Value = row
                    .progress
                    .as_deref()
                    .and_then(|t| serde_json::from_str(t).ok())
                    .unwrap_or(Value::Null);
                let data = json!({
                    "id": id, "status": row.status, "iteration": p["iteration"],
                    "cost": p["cost"], "evaluations": p["evaluations"],
                });
                let event = Event::default().event("progress").data(data.to_string());
                if tx.send(Ok(event)).await.is_err() {
                    return;
                }
                last_progress = row.progress;
            }
            waited += 1;
            if here && waited > 200 {
                return; // finished here 5 s ago and still not stored: give up
            }
            let pause = Duration::from_millis(if here { 25 } else { 250 });
            tokio::select! {
                _ = tokio::time::sleep(pause) => {}
                _ = shutdown.changed() => return,
                _ = tx.closed() => return,
            }
        }
    });
    Ok(super::common::event_stream_response(rx))
}
