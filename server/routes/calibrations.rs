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

use std::collections::HashMap;
use std::convert::Infallible;
use std::sync::Arc;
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
use super::common::{Created, PageParams, check_label, page_limit, queued};
use crate::analysis::calibration::{self, CalibrationRequest, Monitor, Progress};
use crate::analysis::csvlog::ParsedLog;
use crate::db::calibrations::{self as store, CalibrationRow};
use crate::db::{codec, experiments};
use crate::error::{ApiError, ErrorBody, Result};
use crate::jobs::AbortOnDrop;
use crate::jobs::calibrations::Job;
use crate::model::error::ModelError;
use crate::series::logs::trajectory_from_experiment;
use crate::series::stored::log_from_series;
use crate::state::AppState;

/// Most calibrations queued or running at once in this process (429 beyond).
pub const MAX_ACTIVE: usize = 16;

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
    ApiJson(mut body): ApiJson<CalibrationRequest>,
) -> Result<Response> {
    if *state.shutdown.borrow() {
        return Err(ApiError::ShuttingDown);
    }
    check_label(body.label.as_deref(), "label")?;
    // Counted before any log is decoded (issue 30 item 1: 5 000 cases grew past 4.8 GB).
    let max_cases = crate::model::limits::MAX_CALIBRATION_CASES;
    if body.cases.len() > max_cases {
        return Err(ApiError::invalid(
            "cases",
            format!(
                "has {} cases; at most {max_cases} are accepted",
                body.cases.len()
            ),
        ));
    }
    // A case's motion from a stored log's commanded columns, as a run takes it
    // (`trajectory.from_experiment`, API.md Runs): resolved to the trajectory document
    // now, so the stored request says what was fitted.
    for (i, case) in body.cases.iter_mut().enumerate() {
        let Some(doc) = case
            .trajectory
            .as_ref()
            .filter(|t| t.get("from_experiment").is_some())
        else {
            continue;
        };
        let robot = match &case.robot {
            Value::String(name) => crate::scenarios::find(name)
                .map(|s| s.robot.clone())
                .or_else(|| crate::catalogue::find_robot(name).map(|r| r.robot)),
            other => Some(other.clone()),
        };
        let trajectory = trajectory_from_experiment(&state, doc, robot.as_ref())
            .await
            .map_err(|e| e.prefixed(&format!("cases[{i}]")))?;
        case.trajectory = Some(trajectory);
    }
    let problem = problem_of(&state, &body).await?;
    // A bad case or parameter is a 422 now, not a failed calibration later.
    let need = calibration::precheck_sized(&problem)?;
    // Its memory against the per-job budget, as a run's is (run_request::check_memory).
    let limit_mb = state.config.job_memory_limit_mb;
    let limit = (limit_mb.max(0.0) * 1024.0 * 1024.0) as u64;
    if need > limit {
        return Err(ApiError::Invalid {
            code: "over_memory_budget",
            message: format!(
                "cases: this calibration needs about {:.0} MiB (its logs, and a run's series \
                 and motion per case and thread), more than the server's {limit_mb} MiB per \
                 job (--job-memory-limit-mb); use fewer cases, a lower sample_hz or fewer \
                 options.threads",
                need as f64 / (1024.0 * 1024.0)
            ),
            details: serde_json::json!({
                "path": "cases",
                "estimated_bytes": need,
                "limit_bytes": limit,
            }),
        });
    }
    let id = uuid::Uuid::now_v7().to_string();
    let job = {
        let mut all = state.calibrations.lock();
        if all.len() >= MAX_ACTIVE {
            return Err(ApiError::QueueFull {
                limit: MAX_ACTIVE,
                retry_after_s: 5,
            });
        }
        let job = Arc::new(Job::new());
        all.insert(id.clone(), job.clone());
        job
    };
    let request = serde_json::to_string(&body).map_err(|e| ApiError::Internal(e.into()))?;
    if let Err(e) = store::insert(
        &state.db.writer,
        &id,
        body.label.as_deref(),
        &request,
        state.queue.lease(),
    )
    .await
    {
        state.calibrations.lock().remove(&id);
        return Err(e.into());
    }
    tokio::spawn(execute(state.clone(), id.clone(), job, problem));
    queued(format!("/api/calibrations/{id}"), id)
}

/// The fit a request asks for: the logs its cases name, decoded, and the problem built
/// from them (at a POST, and again for a calibration a stopped process left unfinished).
async fn problem_of(state: &AppState, body: &CalibrationRequest) -> Result<calibration::Problem> {
    // The logs the cases name, decoded on a simulation thread.
    let mut logs: HashMap<String, ParsedLog> = HashMap::new();
    for (path, id) in body.experiment_ids() {
        if logs.contains_key(&id) {
            continue;
        }
        let row = experiments::get(&state.db.reader, &id)
            .await?
            .ok_or_else(|| ApiError::NotFound {
                code: "not_found",
                message: format!("no experiment with id `{id}`"),
                details: json!({ "path": path, "id": id }),
            })?;
        let raw = experiments::load_raw(&state.db.reader, row.seq).await?;
        let log = state
            .queue
            .sims
            .run(move || codec::decode(raw).map(log_from_series))
            .await
            .map_err(|e| ApiError::Internal(e.into()))?
            .map_err(ApiError::Internal)?;
        logs.insert(id, log);
    }
    let problem = body.into_problem(|kind, name, path| match kind {
        "experiment" => logs
            .get(name)
            .cloned()
            .ok_or_else(|| ModelError::invalid(path, "the experiment was not loaded")),
        _ => Err(ModelError::invalid(
            path,
            "a log file is read by the command line only; upload it and give `experiment_id`",
        )),
    })?;
    Ok(problem)
}

/// Calibrations a stopped process left queued or running are fitted again from their
/// stored request (a fit always gives the same answer): nothing accepted is lost.
pub async fn resume_unfinished(state: &AppState) -> anyhow::Result<usize> {
    let unfinished = store::requeue_unfinished(&state.db.writer).await?;
    let count = unfinished.len();
    fit_again(state, unfinished).await?;
    Ok(count)
}

/// Starts fitting queued calibrations `(id, request)` in this process, from their stored
/// request; one whose log was deleted since fails.
async fn fit_again(state: &AppState, queued: Vec<(String, String)>) -> anyhow::Result<()> {
    for (id, request) in queued {
        let outcome = async {
            let body: CalibrationRequest = serde_json::from_str(&request).map_err(|e| {
                ApiError::Internal(anyhow::Error::new(e).context("a stored calibration"))
            })?;
            problem_of(state, &body).await
        }
        .await;
        match outcome {
            Ok(problem) => {
                let job = Arc::new(Job::new());
                state.calibrations.lock().insert(id.clone(), job.clone());
                tokio::spawn(execute(state.clone(), id, job, problem));
            }
            Err(e) => {
                // A log it names was deleted since: it cannot be fitted again.
                let error = serde_json::to_string(&e.to_object())?;
                let lease = Some(state.queue.lease());
                store::finish(&state.db.writer, &id, "failed", None, Some(&error), lease).await?;
            }
        }
    }
    Ok(())
}

/// Runs one calibration to its end and stores what came of it.
async fn execute(state: AppState, id: String, job: Arc<Job>, problem: calibration::Problem) {
    let outcome = run_job(&state, &id, &job, problem).await;
    if let Err(e) = outcome {
        tracing::error!(calibration = %id, error = ?e, "calibration could not be stored");
    }
    job.progress.send_modify(|s| s.finished = true);
    state.calibrations.lock().remove(&id);
}

async fn run_job(
    state: &AppState,
    id: &str,
    job: &Arc<Job>,
    problem: calibration::Problem,
) -> anyhow::Result<()> {
    if !store::start(&state.db.writer, id, state.queue.lease()).await? {
        return Ok(()); // cancelled while queued
    }
    let _renewal = AbortOnDrop(tokio::spawn(renew_lease(
        state.clone(),
        id.to_string(),
        job.clone(),
    )));
    let worker_job = job.clone();
    // On the long-work thread (nice 15), as mode plans and voltage sweeps: a fit of
    // hundreds of model runs never holds a thread that runs need (issue 16 item 2).
    let answer = state
        .queue
        .heavy
        .run(move || {
            let job = worker_job;
            let on_progress = |p: Progress| {
                job.progress.send_modify(|s| s.progress = Some(p));
            };
            let monitor = Monitor {
                on_progress: &on_progress,
                cancel: &job.cancel,
            };
            calibration::calibrate(&problem, &monitor)
        })
        .await;
    let progress = job
        .progress
        .borrow()
        .progress
        .and_then(|p| serde_json::to_string(&p).ok());
    if let Some(p) = &progress {
        store::set_progress(&state.db.writer, id, p).await?;
    }
    // Only while the fit is still this instance's (PostgreSQL): one taken over after this
    // instance stalled past its lease is stored by the instance that took it.
    let lease = Some(state.queue.lease());
    match answer {
        Ok(Ok(Some(result))) => {
            let text = serde_json::to_string(&result)?;
            store::finish(&state.db.writer, id, "done", Some(&text), None, lease).await?;
        }
        Ok(Ok(None)) => {
            store::finish(&state.db.writer, id, "cancelled", None, None, lease).await?;
        }
        Ok(Err(e)) => {
            let error = serde_json::to_string(&ApiError::from(e).to_object())?;
            store::finish(&state.db.writer, id, "failed", None, Some(&error), lease).await?;
        }
        Err(panicked) => {
            tracing::error!(calibration = %id, "the calibration panicked");
            let error = json!({"code": "internal", "message": panicked.to_string(), "details": {}});
            store::finish(
                &state.db.writer,
                id,
                "failed",
                None,
                Some(&error.to_string()),
                lease,
            )
            .await?;
        }
    }
    Ok(())
}

/// On a shared (PostgreSQL) store, renews a running fit's lease with its progress every
/// third of the lease (at most every second); a fit found no longer this instance's
/// (cancelled from another instance, or taken over) is stopped.
async fn renew_lease(state: AppState, id: String, job: Arc<Job>) {
    // SQLite: one server per file; the live job serves the progress and the fit's end
    // stores it, so there is nothing to renew or write meanwhile.
    if state.db.store == crate::db::Store::Sqlite {
        return;
    }
    let every = (state.queue.lease / 3).min(Duration::from_secs(1));
    loop {
        tokio::time::sleep(every).await;
        let progress = job
            .progress
            .borrow()
            .progress
            .and_then(|p| serde_json::to_string(&p).ok());
        let lease = state.queue.lease();
        match store::renew_lease(&state.db.writer, &id, lease, progress.as_deref()).await {
            Ok(true) => {}
            Ok(false) => {
                tracing::info!(calibration = %id, "the calibration is no longer this instance's: stopped");
                job.cancel.store(true, std::sync::atomic::Ordering::Relaxed);
                return;
            }
            Err(e) => {
                tracing::warn!(calibration = %id, error = %e, "renewing a calibration's lease failed")
            }
        }
    }
}

/// On a shared (PostgreSQL) store: every quarter lease (0.2 to 5 s), takes over the
/// calibrations whose instance died (their lease ran out) and fits them here, from their
/// stored request. Runs until shutdown.
pub fn spawn_take_over(state: &AppState) -> tokio::task::JoinHandle<()> {
    let state = state.clone();
    tokio::spawn(async move {
        let period = crate::jobs::shared::period(state.queue.lease);
        let error = crate::jobs::shared::worker_lost_error(&state, "calibration", None);
        let mut shutdown = state.shutdown.clone();
        loop {
            tokio::select! {
                _ = tokio::time::sleep(period) => {}
                _ = shutdown.wait_for(|s| *s) => return,
            }
            let taken = store::take_over_expired(
                &state.db.writer,
                state.queue.lease(),
                state.queue.max_attempts,
                &error,
            )
            .await;
            match taken {
                Ok(taken) => {
                    for (id, _) in &taken {
                        tracing::warn!(calibration = %id, "a calibration's lease ran out (its instance stopped): fitted here");
                    }
                    if let Err(e) = fit_again(&state, taken).await {
                        tracing::error!(error = %e, "a taken-over calibration could not be started");
                    }
                }
                Err(e) => {
                    tracing::warn!(error = %e, "looking for expired calibration leases failed")
                }
            }
        }
    })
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
