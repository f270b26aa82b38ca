//! Stored energy-optimal plans (issue 27 item 4, API.md "Energy-optimal motion"): the list,
//! the progress of one as Server-Sent Events, and `DELETE` (a queued or running plan is
//! cancelled, an ended one is deleted). `POST` and `GET .../{id}` are in `decisions`.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::StatusCode;
use axum::response::sse::Event;
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa::ToSchema;

use super::common::{PageParams, cancel_long_job, page_limit, seq_cursor};
use crate::db::long_jobs::{self, ENERGY_PLAN};
use crate::error::{ApiError, ErrorBody, Result};
use crate::jobs::long;
use crate::state::AppState;

/// One stored plan in the list: what it asked and, once done, its headline figures.
#[derive(Debug, Serialize, ToSchema)]
pub struct PlanListItem {
    pub id: String,
    /// queued | running | done | failed | cancelled.
    pub status: String,
    pub progress: f64,
    pub created_at: String,
    pub finished_at: Option<String>,
    /// The robot document's `name`, if it has one.
    pub robot: Option<String>,
    /// The path's segment count (0 for none).
    pub segments: usize,
    /// The same for plans on the same path (its mode, start and segments): a hash, to
    /// group the plans of several robots on one path.
    pub path_key: String,
    /// The requested budget, s (none: T*).
    pub requested_time_s: Option<f64>,
    /// Once done: the plan's bus energy, J, time, s, T*, s, and saving, %.
    pub energy_j: Option<f64>,
    pub time_s: Option<f64>,
    pub t_star_s: Option<f64>,
    pub saving_pct: Option<f64>,
    /// Once failed: the error's message.
    pub error: Option<String>,
}

#[derive(Debug, Serialize, ToSchema)]
pub struct PlanPage {
    pub items: Vec<PlanListItem>,
    pub next_cursor: Option<String>,
}

/// The parts of a stored request and answer the list shows (serde skips the rest, so the
/// trajectories are scanned, not built).
#[derive(Deserialize)]
struct RequestHead {
    #[serde(default)]
    robot: Value,
    #[serde(default)]
    path: PathHead,
    time_s: Option<f64>,
}

#[derive(Deserialize, Default)]
struct PathHead {
    #[serde(default)]
    mode: Value,
    #[serde(default)]
    start: Value,
    #[serde(default)]
    segments: Vec<Value>,
}

impl PathHead {
    /// FNV-1a of the path's geometry as JSON text (object keys sorted by serde_json).
    fn key(&self) -> String {
        let text = json!([self.mode, self.start, self.segments]).to_string();
        let hash = text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        });
        format!("{hash:016x}")
    }
}

#[derive(Deserialize)]
struct AnswerHead {
    energy_j: f64,
    time_s: f64,
    t_star_s: f64,
    saving_pct: f64,
}

/// The stored energy plans, newest first.
#[utoipa::path(get, path = "/api/plans/energy", tag = "decisions", params(PageParams),
    responses((status = 200, description = "`{items: [{id, status, progress, created_at, finished_at, robot, segments, requested_time_s, energy_j, time_s, t_star_s, saving_pct, error}], next_cursor}`", body = PlanPage),
              (status = 400, body = ErrorBody)))]
pub async fn list_energy_plans(
    State(state): State<AppState>,
    params: std::result::Result<Query<PageParams>, QueryRejection>,
) -> Result<axum::Json<PlanPage>> {
    let Query(params) = params.map_err(|e| ApiError::bad_query("", e.body_text()))?;
    let limit = page_limit(params.limit, 20, 100)?;
    let before = seq_cursor(params.cursor.as_deref())?;
    let found = long_jobs::list_kind(&state.db.reader, ENERGY_PLAN, before, limit + 1).await?;
    let more = found.len() as i64 > limit;
    let next_cursor = if more {
        found.get(limit as usize - 1).map(|j| j.seq.to_string())
    } else {
        None
    };
    let items = found
        .into_iter()
        .take(limit as usize)
        .map(|job| {
            let request: Option<RequestHead> = serde_json::from_str(&job.request).ok();
            let answer: Option<AnswerHead> = job
                .answer
                .as_deref()
                .and_then(|a| serde_json::from_str(a).ok());
            let error = job
                .error
                .as_deref()
                .and_then(|e| serde_json::from_str::<Value>(e).ok())
                .and_then(|e| e["message"].as_str().map(str::to_string));
            PlanListItem {
                id: job.id,
                status: job.status,
                progress: job.progress,
                created_at: job.created_at,
                finished_at: job.finished_at,
                robot: request
                    .as_ref()
                    .and_then(|r| r.robot["name"].as_str().map(str::to_string)),
                segments: request.as_ref().map_or(0, |r| r.path.segments.len()),
                path_key: request.as_ref().map_or_else(String::new, |r| r.path.key()),
                requested_time_s: request.as_ref().and_then(|r| r.time_s),
                energy_j: answer.as_ref().map(|a| a.energy_j),
                time_s: answer.as_ref().map(|a| a.time_s),
                t_star_s: answer.as_ref().map(|a| a.t_star_s),
                saving_pct: answer.as_ref().map(|a| a.saving_pct),
                error,
            }
        })
        .collect();
    Ok(axum::Json(PlanPage { items, next_cursor }))
}

/// `DELETE`: a queued or running plan is cancelled (202, the optimiser stops within
/// milliseconds), an ended one is deleted with its answer (204).
#[utoipa::path(delete, path = "/api/plans/energy/{id}", tag = "decisions", params(("id" = String, Path, description = "Energy plan id")),
    responses((status = 202, description = "It was queued or running: `{id, status: \"cancelled\"}`", body = Object),
              (status = 204, description = "It had ended: deleted"),
              (status = 404, body = ErrorBody)))]
pub async fn delete_energy_plan(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response> {
    let row = long_jobs::get(&state.db.reader, &id, ENERGY_PLAN)
        .await?
        .ok_or_else(|| ApiError::not_found("energy plan", &id))?;
    if matches!(row.status.as_str(), "queued" | "running") {
        match cancel_long_job(&state, ENERGY_PLAN, "energy plan", &id).await {
            Ok(r) => return Ok(r),
            // It ended in between: delete it as an ended one.
            Err(ApiError::Conflict { .. }) => {}
            Err(e) => return Err(e),
        }
    }
    if long_jobs::delete_ended(&state.db.writer, &id, ENERGY_PLAN).await? {
        Ok(StatusCode::NO_CONTENT.into_response())
    } else {
        Err(ApiError::not_found("energy plan", &id))
    }
}

/// How often the stream re-reads a plan it does not run (or that lost its end event).
const POLL_EVERY: Duration = Duration::from_millis(250);

/// Server-Sent Events: `progress` `{id, status, progress}` while it is queued or running,
/// then one `done` (the plan), `failed` (`{id, status, error}`) or `cancelled`.
#[utoipa::path(get, path = "/api/plans/energy/{id}/events", tag = "decisions",
    params(("id" = String, Path, description = "Energy plan id")),
    responses((status = 200, description = "`text/event-stream`", content_type = "text/event-stream"),
              (status = 404, body = ErrorBody)))]
pub async fn energy_plan_events(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response> {
    // Subscribe before reading the row, so an end in between is not missed.
    let mut ended = state.long_jobs.subscribe();
    let first = long_jobs::get(&state.db.reader, &id, ENERGY_PLAN).await?;
    if first.is_none()
        && long::stored_answer(&state.jobs(), &id, ENERGY_PLAN)
            .await?
            .is_none()
    {
        return Err(ApiError::not_found("energy plan", &id));
    }
    let (tx, rx) = tokio::sync::mpsc::channel::<std::result::Result<Event, Infallible>>(16);
    let mut shutdown = state.shutdown.clone();
    tokio::spawn(async move {
        let mut last: Option<(String, f64)> = None;
        loop {
            let row = match long_jobs::get(&state.db.reader, &id, ENERGY_PLAN).await {
                Ok(r) => r,
                Err(_) => return,
            };
            let status = row
                .as_ref()
                .map_or("done", |r| r.status.as_str())
                .to_string();
            if !matches!(status.as_str(), "queued" | "running") {
                let data = match status.as_str() {
                    "done" => match long::stored_answer(&state.jobs(), &id, ENERGY_PLAN).await {
                        Ok(Some(v)) => v,
                        _ => return,
                    },
                    _ => row.as_ref().map(long::status_view).unwrap_or(Value::Null),
                };
                let kind = match status.as_str() {
                    "done" => "done",
                    "cancelled" => "cancelled",
                    _ => "failed",
                };
                let _ = tx
                    .send(Ok(Event::default().event(kind).data(data.to_string())))
                    .await;
                return;
            }
            let progress = state
                .long_jobs
                .progress_of(&id)
                .or(row.as_ref().map(|r| r.progress))
                .unwrap_or(0.0);
            if last.as_ref() != Some(&(status.clone(), progress)) {
                let data = json!({"id": id, "status": status, "progress": progress});
                if tx
                    .send(Ok(Event::default()
                        .event("progress")
                        .data(data.to_string())))
                    .await
                    .is_err()
                {
                    return;
                }
                last = Some((status, progress));
            }
            tokio::select! {
                // Ours, another's (read again: cheap) or lagged; closed: the server stops.
                got = ended.recv() => if let Err(tokio::sync::broadcast::error::RecvError::Closed) = got {
                    return;
                },
                _ = tokio::time::sleep(POLL_EVERY) => {}
                _ = shutdown.changed() => return,
                _ = tx.closed() => return,
            }
        }
    });
    Ok(super::common::event_stream_response(rx))
}
