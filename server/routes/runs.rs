//! `/api/runs`: create (from a scenario or an inline robot and trajectory), list, get,
//! series (JSON or CSV, downsampled), events (SSE), cancel, delete.

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, RawQuery, State};
use axum::http::StatusCode;
use axum::response::Response;
use axum::response::sse::Event;
use serde::{Deserialize, Serialize};
use serde_json::json;
use serde_json::value::RawValue;
use utoipa::{IntoParams, ToSchema};

use super::ApiJson;
use super::common::{Created, page_limit, parse_query, queued, seq_cursor};
use crate::db::runs;
use crate::error::{ApiError, ErrorBody, Result};
use crate::jobs::EventKind;
use crate::run_request::{CreateRun, StoredRequest, check_memory, resolve, validate};
use crate::series::answer::{Format, RunSeries, SeriesJson, SeriesQuery, Source, answer};
use crate::series::stored::run_source;
use crate::state::AppState;

/// A run (API.md `GET /api/runs/{id}`).
#[derive(Serialize, ToSchema)]
pub struct RunView {
    pub id: String,
    #[schema(value_type = crate::schemas::RunStatusSchema)]
    pub status: String,
    /// 0..1; an estimate while running (elapsed over expected time).
    pub progress: f64,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub label: Option<String>,
    pub scenario: Option<String>,
    pub comparison_id: Option<String>,
    /// The parameter sweep the run belongs to (`GET /api/sweeps/{id}`); null otherwise.
    pub sweep_id: Option<String>,
    /// Attempts so far (more than 1 when a restart re-ran it).
    pub attempts: i64,
    /// Time the simulation took on its thread (simulate, summarise, encode the series), ms.
    pub compute_ms: Option<f64>,
    /// The resolved request: robot, trajectory and overrides.
    #[schema(value_type = Object)]
    pub request: Box<RawValue>,
    #[schema(value_type = Option<crate::error::ErrorObject>)]
    pub error: Option<Box<RawValue>>,
    #[schema(value_type = Option<crate::analysis::summary::Summary>)]
    pub summary: Option<Box<RawValue>>,
    /// What the run used: model, friction, supply_v, sample_hz, samples, architecture, warnings.
    #[schema(value_type = Option<Object>)]
    pub result: Option<Box<RawValue>>,
}

fn raw(text: String) -> Box<RawValue> {
    RawValue::from_string(text)
        .unwrap_or_else(|_| RawValue::from_string("null".into()).expect("null is JSON"))
}

impl From<runs::RunRow> for RunView {
    fn from(r: runs::RunRow) -> RunView {
        RunView {
            id: r.id,
            status: r.status,
            progress: r.progress,
            created_at: r.created_at,
            started_at: r.started_at,
            finished_at: r.finished_at,
            label: r.label,
            scenario: r.scenario,
            comparison_id: r.comparison_id,
            sweep_id: r.sweep_id,
            attempts: r.attempts,
            compute_ms: r.compute_ms,
            request: raw(r.request),
            error: r.error.map(raw),
            summary: r.summary.map(raw),
            result: r.result_meta.map(raw),
        }
    }
}

/// Queue a run.
#[utoipa::path(post, path = "/api/runs", tag = "runs", request_body = CreateRun,
    responses(
        (status = 202, description = "Queued", body = Created, headers(("Location" = String, description = "/api/runs/{id}"))),
        (status = 400, description = "Not JSON", body = ErrorBody),
        (status = 404, description = "Unknown scenario", body = ErrorBody),
        (status = 413, description = "Body too large", body = ErrorBody),
        (status = 415, description = "Not application/json", body = ErrorBody),
        (status = 422, description = "Invalid field; details.path locates it", body = ErrorBody),
        (status = 429, description = "Queue full; see Retry-After", body = ErrorBody),
    ))]
pub async fn create_run(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<CreateRun>,
) -> Result<Response> {
    if *state.shutdown.borrow() {
        return Err(ApiError::ShuttingDown);
    }
    let mut body = body;
    // A trajectory taken from a stored log (issue 12): its commanded series.
    if let Some(t) = &body.trajectory
        && t.get("from_experiment").is_some()
    {
        // The robot the speeds map through: a document, or a catalogue or scenario name.
        let scenario_robot = body
            .scenario
            .as_deref()
            .and_then(crate::scenarios::find)
            .map(|s| s.robot);
        let robot = crate::run_request::requested_robot(
            body.robot.as_ref(),
            body.robot_overrides.as_ref(),
            scenario_robot.as_ref(),
        )?;
        let commanded = crate::series::logs::trajectory_from_experiment(
            state.series_store(),
            t,
            robot.as_ref(),
        )
        .await?;
        body.trajectory = Some(commanded);
    }
    let request = resolve(&body)?;
    // Validation is cheap: a bad robot is a 422 now, not a failed run later.
    let prepared = validate(&request)?;
    check_memory(&prepared, state.config.job_memory_limit_mb)?;
    // Its stored series (columns of f64: half the memory estimate) charged to the quota
    // before it is accepted (issue 30 item 2).
    crate::security::check_quota(
        &state.guard,
        &state.db,
        crate::run_request::estimated_bytes(&prepared) / 2,
    )
    .await?;
    let stored = serde_json::to_string(&StoredRequest {
        scenario: body.scenario.as_deref(),
        label: body.label.as_deref(),
        sim: &request,
    })
    .map_err(|e| ApiError::Internal(e.into()))?;
    let id = uuid::Uuid::now_v7().to_string();
    state.queue.reserve(1)?;
    let new = runs::NewRun {
        id: id.clone(),
        label: body.label.clone().map(String::from),
        scenario: body.scenario.clone(),
        comparison_id: None,
        request: stored,
    };
    if let Err(e) = state.intake.submit(new).await {
        state.queue.release(1);
        return Err(e.into());
    }
    state.queue.notify(1);
    queued(format!("/api/runs/{id}"), id)
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ListParams {
    /// Only runs with this status.
    pub status: Option<String>,
    /// Only runs with this label.
    pub label: Option<String>,
    /// Page size, 1..=500 (default 50).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
    /// Runs of parameter sweeps: `include` (default, every run), `exclude` (only runs
    /// submitted on their own or by a comparison) or `only`.
    #[param(inline, value_type = Option<SweepRunsParam>)]
    pub sweeps: Option<String>,
}

/// The values of `sweeps` (for the OpenAPI document).
#[derive(ToSchema)]
#[schema(rename_all = "lowercase")]
#[allow(dead_code)]
pub enum SweepRunsParam {
    Include,
    Exclude,
    Only,
}

fn sweep_runs_param(value: Option<&str>) -> Result<runs::SweepRuns> {
    match value {
        None | Some("include") => Ok(runs::SweepRuns::Include),
        Some("exclude") => Ok(runs::SweepRuns::Exclude),
        Some("only") => Ok(runs::SweepRuns::Only),
        Some(_) => Err(ApiError::bad_query(
            "sweeps",
            "sweeps must be one of include, exclude, only",
        )),
    }
}

#[derive(Serialize, ToSchema)]
pub struct RunPage {
    pub items: Vec<RunView>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

const STATUSES: [&str; 5] = ["queued", "running", "done", "failed", "cancelled"];

/// List runs, newest first.
#[utoipa::path(get, path = "/api/runs", tag = "runs", params(ListParams),
    responses((status = 200, body = RunPage), (status = 400, description = "Bad parameter", body = ErrorBody)))]
pub async fn list_runs(
    State(state): State<AppState>,
    params: std::result::Result<Query<ListParams>, QueryRejection>,
) -> Result<axum::Json<RunPage>> {
    let Query(params) = params.map_err(|e| ApiError::bad_query("", e.body_text()))?;
    if let Some(s) = params.status.as_deref()
        && !STATUSES.contains(&s)
    {
        return Err(ApiError::bad_query(
            "status",
            format!("status must be one of {}", STATUSES.join(", ")),
        ));
    }
    let sweep_runs = sweep_runs_param(params.sweeps.as_deref())?;
    let limit = page_limit(params.limit, 50, 500)?;
    let before = seq_cursor(params.cursor.as_deref())?;
    let rows = runs::list(
        &state.db.reader,
        params.status.as_deref(),
        params.label.as_deref(),
        sweep_runs,
        before,
        limit + 1,
    )
    .await?;
    let more = rows.len() as i64 > limit;
    let rows: Vec<runs::RunRow> = rows.into_iter().take(limit as usize).collect();
    let next_cursor = if more {
        rows.last().map(|r| r.seq.to_string())
    } else {
        None
    };
    Ok(axum::Json(RunPage {
        items: rows.into_iter().map(RunView::from).collect(),
        next_cursor,
    }))
}

/// One run.
#[utoipa::path(get, path = "/api/runs/{id}", tag = "runs", params(("id" = String, Path, description = "Run id")),
    responses((status = 200, body = RunView), (status = 404, description = "Unknown id", body = ErrorBody)))]
pub async fn get_run(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::Json<RunView>> {
    let row = runs::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("run", &id))?;
    Ok(axum::Json(row.into()))
}

/// Delete a run and its series (not while it runs: cancel it first).
#[utoipa::path(delete, path = "/api/runs/{id}", tag = "runs", params(("id" = String, Path, description = "Run id")),
    responses((status = 204, description = "Deleted"), (status = 404, body = ErrorBody),
              (status = 409, description = "Running, or part of a comparison", body = ErrorBody)))]
pub async fn delete_run(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode> {
    match runs::delete(&state.db.writer, &id).await? {
        runs::Delete::Deleted { was_queued, sweep } => {
            state.forget_run(&id);
            if was_queued {
                state.queue.release_run(sweep);
            }
            Ok(StatusCode::NO_CONTENT)
        }
        runs::Delete::NotFound => Err(ApiError::not_found("run", &id)),
        runs::Delete::Running => Err(ApiError::Conflict {
            code: "run_running",
            message: "the run is running; cancel it first".into(),
            details: json!({ "id": id, "status": "running" }),
        }),
        runs::Delete::InComparison(c) => Err(ApiError::Conflict {
            code: "run_in_comparison",
            message: format!("the run belongs to comparison {c}; delete the comparison"),
            details: json!({ "id": id, "comparison_id": c }),
        }),
    }
}

/// Cancel a queued or running run.
#[utoipa::path(post, path = "/api/runs/{id}/cancel", tag = "runs", params(("id" = String, Path, description = "Run id")),
    responses((status = 200, body = RunView), (status = 404, body = ErrorBody),
              (status = 409, description = "Already finished", body = ErrorBody)))]
pub async fn cancel_run(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::Json<RunView>> {
    let outcome = runs::cancel(&state.db.writer, &id).await?;
    match &outcome {
        runs::Cancel::WasQueued { sweep } => state.queue.release_run(*sweep),
        runs::Cancel::WasRunning => {
            // Stopped at its next sample (the dynamic model) if this process runs it.
            state.queue.interrupt(&id);
        }
        runs::Cancel::NotFound => return Err(ApiError::not_found("run", &id)),
        runs::Cancel::Finished(status) => {
            return Err(ApiError::Conflict {
                code: "run_finished",
                message: format!("the run is already {status}"),
                details: json!({ "id": id, "status": status }),
            });
        }
    }
    if let Some(row) = runs::get(&state.db.writer, &id).await? {
        state.queue.publish(&id, EventKind::Cancelled);
        return Ok(axum::Json(row.into()));
    }
    Err(ApiError::not_found("run", &id))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct SeriesParams {
    /// `json` (default) or `csv`.
    #[param(value_type = Option<String>)]
    pub format: Option<Format>,
    /// At most this many samples (at least the ends and every column's extremes), within
    /// the window when one is given.
    pub max_points: Option<usize>,
    /// Only samples at t ≥ `from_s`, s (a zoom window; the window's first and last samples
    /// are kept by `max_points`).
    pub from_s: Option<f64>,
    /// Only samples at t ≤ `to_s`, s. With both, `from_s` must not exceed `to_s`: a rule
    /// between two parameters that OpenAPI cannot state (400 `bad_query` at `from_s`).
    pub to_s: Option<f64>,
    /// Only these columns, comma separated (`t_s,p_w`), in the series' order; JSON only.
    /// `e_j` adds the energy drawn since t = 0, J (∫ p_w dt, trapezoidal over every
    /// sample, whatever the window: a quasi-static run's last value is its
    /// `summary.total.energy_j`; a dynamic run's `p_w` is the bus power, and its last value
    /// is then close to `supply.bus_energy_j`, which the model integrates over its own
    /// steps). An unknown name is a 400 at `columns`.
    pub columns: Option<String>,
}

/// The time series of a finished run.
#[utoipa::path(get, path = "/api/runs/{id}/series", tag = "runs",
    params(("id" = String, Path, description = "Run id"), SeriesParams),
    responses(
        (status = 200, description = "JSON (`SeriesJson`) or CSV with a header row", 
         content((SeriesJson = "application/json"), (String = "text/csv"))),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
        (status = 409, description = "Not done yet", body = ErrorBody)))]
pub async fn get_series(
    State(state): State<AppState>,
    Path(id): Path<String>,
    RawQuery(query): RawQuery,
) -> Result<Response> {
    let params: SeriesParams = parse_query(query.as_deref())?;
    let query = SeriesQuery::new(params.format, params.max_points, params.from_s, params.to_s)?;
    // A done run stays done until deleted, and a deletion forgets it here: a run seen done
    // before needs no database lookup (the common case of a dashboard re-reading a run).
    let seq = match state.series_cache.done_seq(&id) {
        Some(seq) => seq,
        None => {
            let epoch = state.series_cache.epoch();
            let (seq, status) = runs::seq_of(&state.db.reader, &id)
                .await?
                .ok_or_else(|| ApiError::not_found("run", &id))?;
            if status != "done" {
                return Err(ApiError::Conflict {
                    code: "run_not_done",
                    message: format!("the run is {status}; its series exists once it is done"),
                    details: json!({ "id": id, "status": status }),
                });
            }
            state.series_cache.remember_done(&id, seq, epoch);
            seq
        }
    };
    let decoded_key = format!("run:{id}");
    let run = RunSeries::new(
        id,
        seq,
        params.columns.as_deref(),
        state.series_cache.clone(),
        &query,
    )?;
    if let Some(cached) = run.cached(&query) {
        return Ok(cached);
    }
    // A series kept decoded in memory (one a worker has just computed, or one decoded for a
    // zoom window) is read from there; otherwise from the store.
    let source = run_source(state.series_store(), seq, &decoded_key).await?;
    let source = Source::Run {
        run,
        source,
        decoded: state.decoded.clone(),
        decoded_key,
    };
    answer(source, query).await
}

/// Server-Sent Events: `status` first, then `progress` while running, then one final
/// `done`, `failed` or `cancelled` whose data is the run.
#[utoipa::path(get, path = "/api/runs/{id}/events", tag = "runs", params(("id" = String, Path, description = "Run id")),
    responses((status = 200, description = "text/event-stream", content_type = "text/event-stream"),
              (status = 404, body = ErrorBody)))]
pub async fn run_events(State(state): State<AppState>, Path(id): Path<String>) -> Result<Response> {
    // Subscribe before reading the state, so no event falls in between.
    let mut events = state.queue.subscribe();
    let first = runs::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("run", &id))?;
    let (tx, rx) = tokio::sync::mpsc::channel::<std::result::Result<Event, Infallible>>(16);
    let mut shutdown = state.shutdown.clone();
    tokio::spawn(async move {
        let mut row = first;
        let mut last_progress = -1.0;
        loop {
            if let Some(kind) = final_event(&row.status) {
                let data = serde_json::to_string(&RunView::from(row)).unwrap_or_default();
                let _ = tx.send(Ok(Event::default().event(kind).data(data))).await;
                return;
            }
            if row.progress != last_progress {
                last_progress = row.progress;
                let data = json!({"id": row.id, "status": row.status, "progress": row.progress})
                    .to_string();
                if tx
                    .send(Ok(Event::default().event("progress").data(data)))
                    .await
                    .is_err()
                {
                    return;
                }
            }
            // Wait for news of this run (or re-read every second in case events were lost).
            let deadline = tokio::time::sleep(Duration::from_secs(1));
            tokio::pin!(deadline);
            loop {
                tokio::select! {
                    event = events.recv() => match event {
                        Ok(e) if e.run_id == row.id => break,
                        Ok(_) => continue,
                        Err(tokio::sync::broadcast::error::RecvError::Lagged(_)) => break,
                        Err(_) => return,
                    },
                    _ = &mut deadline => break,
                    _ = shutdown.changed() => return,
                    _ = tx.closed() => return,
                }
            }
            row = match runs::get(&state.db.reader, &row.id).await {
                Ok(Some(r)) => r,
                _ => return,
            };
        }
    });
    Ok(super::common::event_stream_response(rx))
}

fn final_event(status: &str) -> Option<&'static str> {
    match status {
        "done" => Some("done"),
        "failed" => Some("failed"),
        "cancelled" => Some("cancelled"),
        _ => None,
    }
}
