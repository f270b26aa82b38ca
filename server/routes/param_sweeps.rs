//! `/api/sweeps` (issue 18 item 3, issue 16 item 2): a base run request and a grid (the
//! cartesian product of values at paths into it) or a seeded random sample of ranges,
//! expanded into ordinary queued runs of low priority. Every expanded request is checked
//! before anything is stored, and the sweep is stored with all its runs in one
//! transaction; workers claim interactive runs first, so a sweep never makes a run
//! submitted by hand wait. A restart loses nothing: the sweep's runs are queued rows.

use axum::extract::{Path, RawQuery, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use serde_json::value::RawValue;
use serde_json::{Value, json};
use utoipa::{IntoParams, ToSchema};

use super::ApiJsonOrdered;
use crate::db::sweeps;
use crate::error::{ApiError, ErrorBody, Result};
use crate::pool::Budgeted;
use crate::run_request::StoredRequest;
use crate::state::AppState;
use crate::sweep::{Table, TableInput, build_table, table_csv};
use crate::sweep_request::{CreateParamSweep, expand_until, planned_runs};

#[derive(Serialize, ToSchema)]
pub struct SweepCreated {
    pub id: String,
    /// How many runs were queued.
    pub runs: usize,
    /// Always `queued`.
    pub status: String,
}

/// Queue a parameter sweep.
#[utoipa::path(post, path = "/api/sweeps", tag = "sweeps", request_body = CreateParamSweep,
    responses(
        (status = 202, description = "Queued with all its runs", body = SweepCreated,
         headers(("Location" = String, description = "/api/sweeps/{id}"))),
        (status = 404, description = "Unknown scenario in `base`", body = ErrorBody),
        (status = 422, description = "Invalid field, a run the core refuses (`details.path` at the grid value, `details.run`, `details.values`), or more than 100 000 runs", body = ErrorBody),
        (status = 429, description = "The sweep runs' queue is full; see Retry-After", body = ErrorBody),
    ))]
pub async fn create_param_sweep(
    State(state): State<AppState>,
    ApiJsonOrdered(body): ApiJsonOrdered<CreateParamSweep>,
) -> Result<Response> {
    if *state.shutdown.borrow() {
        return Err(ApiError::ShuttingDown);
    }
    // The sizes first, cheaply, on this thread: a 10¹⁰-run grid is refused before any
    // expansion.
    let n = planned_runs(&body)?;
    let request_text = serde_json::to_string(&json!({
        "base": body.base,
        "grid": body.grid.as_ref().map(|g| ordered_json(&g.0)),
        "random": body.random.as_ref().map(|r| json!({
            "n": r.n,
            "ranges": ordered_json(&r.ranges.0),
            "seed": r.seed.unwrap_or(0),
        })),
        "store_series": body.store_series.unwrap_or(false),
        "label": body.label,
    }))
    .map_err(|e| ApiError::Internal(e.into()))?;
    // Expanding, checking and serialising up to 100 000 requests is long work: on the
    // long-work thread, within the job budget, stopped if the client goes away.
    let budget = state.config.job_time_limit();
    let memory_limit_mb = state.config.job_memory_limit_mb;
    let prepared = state
        .queue
        .heavy
        .run_budgeted(budget, move |watch| -> Result<Option<Prepared>> {
            let Some(expanded) = expand_until(&body, &|| watch.is_cancelled(), memory_limit_mb)?
            else {
                return Ok(None);
            };
            let serialised = |e: serde_json::Error| ApiError::Internal(e.into());
            let new_runs = expanded
                .runs
                .iter()
                .map(|(values, request)| {
                    Ok(sweeps::NewSweepRun {
                        id: uuid::Uuid::now_v7().to_string(),
                        label: expanded.label.clone(),
                        scenario: expanded.scenario.clone(),
                        request: serde_json::to_string(&StoredRequest {
                            scenario: expanded.scenario.as_deref(),
                            label: expanded.label.as_deref(),
                            sim: request,
                        })
                        .map_err(serialised)?,
                        values: serde_json::to_string(values).map_err(serialised)?,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            // What the sweep writes: each run's row (its request and values, and about
            // 2 KiB of summary once done), and its series when they are stored.
            let rows_bytes: u64 = new_runs
                .iter()
                .map(|r| (r.request.len() + r.values.len() + SUMMARY_BYTES) as u64)
                .sum();
            Ok(Some(Prepared {
                paths: serde_json::to_string(&expanded.paths).map_err(serialised)?,
                label: expanded.label,
                store_series: expanded.store_series,
                new_runs,
                store_bytes: rows_bytes.saturating_add(expanded.series_bytes),
            }))
        })
        .await
        .map_err(|e| ApiError::Internal(e.into()))?;
    let prepared = match prepared {
        Budgeted::Done(Ok(Some(p))) => p,
        Budgeted::Done(Err(e)) => return Err(e),
        Budgeted::Done(Ok(None)) | Budgeted::OverBudget => {
            return Err(ApiError::over_budget("sweep expansion", budget));
        }
    };
    debug_assert_eq!(prepared.new_runs.len(), n);
    // Charged before it is accepted: a sweep just under the quota stored 8.29× it.
    crate::security::check_quota(&state.guard, &state.db, prepared.store_bytes).await?;
    let id = uuid::Uuid::now_v7().to_string();
    state.queue.reserve_sweep(n)?;
    let stored = sweeps::insert(
        &state.db.writer,
        &sweeps::NewSweep {
            id: &id,
            label: prepared.label.as_deref(),
            request: &request_text,
            paths: &prepared.paths,
            store_series: prepared.store_series,
        },
        &prepared.new_runs,
    )
    .await;
    if let Err(e) = stored {
        state.queue.release_sweep(n);
        return Err(e.into());
    }
    state.queue.notify(n);
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, format!("/api/sweeps/{id}"))],
        axum::Json(SweepCreated {
            id,
            runs: n,
            status: "queued".into(),
        }),
    )
        .into_response())
}

/// A sweep ready to store: its runs serialised as the queue keeps them.
struct Prepared {
    paths: String,
    label: Option<String>,
    store_series: bool,
    new_runs: Vec<sweeps::NewSweepRun>,
    /// What storing it and its results will take, bytes (estimated).
    store_bytes: u64,
}

/// A run's stored summary, bytes (about 2 KiB for four motors), charged per sweep run.
const SUMMARY_BYTES: usize = 2048;

/// An ordered map as a JSON object (serde_json's map would sort it: the order is kept in
/// the text instead, which is what is stored).
fn ordered_json<V: Serialize>(entries: &[(String, V)]) -> Box<RawValue> {
    let mut text = String::from("{");
    for (k, (key, value)) in entries.iter().enumerate() {
        if k > 0 {
            text.push(',');
        }
        text.push_str(&serde_json::to_string(key).unwrap_or_default());
        text.push(':');
        text.push_str(&serde_json::to_string(value).unwrap_or_default());
    }
    text.push('}');
    RawValue::from_string(text)
        .unwrap_or_else(|_| RawValue::from_string("{}".into()).expect("an empty object is JSON"))
}

/// A sweep's status from its runs' counts.
fn status_of(c: &sweeps::Counts, cancelled: bool) -> &'static str {
    if c.queued > 0 || c.running > 0 {
        if c.running == 0 && c.finished() == 0 {
            "queued"
        } else {
            "running"
        }
    } else if cancelled {
        "cancelled"
    } else if c.done == 0 && c.failed > 0 {
        "failed"
    } else {
        "done"
    }
}

/// A sweep without its rows (`GET /api/sweeps` items).
#[derive(Serialize, ToSchema)]
pub struct SweepView {
    pub id: String,
    pub created_at: String,
    pub label: Option<String>,
    /// `queued` (no run started), `running`, `done` (every run finished, some may have
    /// failed: see `failed`), `failed` (every run failed), `cancelled`.
    pub status: String,
    /// Finished runs (done, failed or cancelled) over all runs.
    pub progress: f64,
    pub runs: i64,
    pub queued: i64,
    pub running: i64,
    pub done: i64,
    pub failed: i64,
    pub cancelled: i64,
    pub store_series: bool,
    /// The varied paths, in the request's order.
    pub paths: Vec<String>,
    /// The request as received.
    #[schema(value_type = Object)]
    pub request: Box<RawValue>,
    /// One per run, in expansion order (left out with `rows=false`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows: Option<Vec<SweepRowView>>,
}

#[derive(Serialize, ToSchema)]
pub struct SweepRowView {
    pub run_id: String,
    #[schema(value_type = crate::schemas::RunStatusSchema)]
    pub status: String,
    /// Path → the run's value.
    #[schema(value_type = Object)]
    pub values: serde_json::Map<String, Value>,
    /// The run's SUMMARY once done.
    #[schema(value_type = Option<crate::analysis::summary::Summary>)]
    pub summary: Option<Box<RawValue>>,
    /// The error of a failed run.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<crate::error::ErrorObject>)]
    pub error: Option<Box<RawValue>>,
}

fn raw(text: String) -> Box<RawValue> {
    RawValue::from_string(text)
        .unwrap_or_else(|_| RawValue::from_string("null".into()).expect("null is JSON"))
}

fn paths_of(row: &sweeps::SweepRow) -> Vec<String> {
    serde_json::from_str(&row.paths).unwrap_or_default()
}

fn values_of(paths: &[String], values: Option<&str>) -> Vec<Value> {
    let values: Vec<Value> = values
        .and_then(|v| serde_json::from_str(v).ok())
        .unwrap_or_default();
    paths
        .iter()
        .enumerate()
        .map(|(k, _)| values.get(k).cloned().unwrap_or(Value::Null))
        .collect()
}

async fn view(state: &AppState, row: sweeps::SweepRow, with_rows: bool) -> Result<SweepView> {
    let counts = sweeps::counts(&state.db.reader, &row.id).await?;
    let paths = paths_of(&row);
    let rows = if with_rows {
        let runs = sweeps::runs_of(&state.db.reader, &row.id).await?;
        Some(
            runs.into_iter()
                .map(|r| SweepRowView {
                    values: paths
                        .iter()
                        .cloned()
                        .zip(values_of(&paths, r.sweep_values.as_deref()))
                        .collect(),
                    run_id: r.id,
                    status: r.status,
                    summary: r.summary.map(raw),
                    error: r.error.map(raw),
                })
                .collect(),
        )
    } else {
        None
    };
    // Runs deleted one by one no longer count.
    let total = counts.total();
    Ok(SweepView {
        status: status_of(&counts, row.cancelled_at.is_some()).into(),
        progress: if total > 0 {
            counts.finished() as f64 / total as f64
        } else {
            1.0
        },
        runs: row.runs,
        queued: counts.queued,
        running: counts.running,
        done: counts.done,
        failed: counts.failed,
        cancelled: counts.cancelled,
        store_series: row.store_series,
        paths,
        request: raw(row.request),
        id: row.id,
        created_at: row.created_at,
        label: row.label,
        rows,
    })
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct SweepParams {
    /// Include the rows (default true); `false` gives the status and counts alone.
    pub rows: Option<bool>,
}

/// A sweep: status, progress, counts and one row per run.
#[utoipa::path(get, path = "/api/sweeps/{id}", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep id"), SweepParams),
    responses((status = 200, body = SweepView), (status = 404, body = ErrorBody)))]
pub async fn get_param_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
    RawQuery(query): RawQuery,
) -> Result<axum::Json<SweepView>> {
    let params: SweepParams = super::common::parse_query(query.as_deref())?;
    let row = sweeps::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    Ok(axum::Json(
        view(&state, row, params.rows.unwrap_or(true)).await?,
    ))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct ListParams {
    /// Page size, 1..=500 (default 50).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

#[derive(Serialize, ToSchema)]
pub struct SweepPage {
    /// Newest first, without rows.
    pub items: Vec<SweepView>,
    pub next_cursor: Option<String>,
}

/// List sweeps, newest first (without their rows).
#[utoipa::path(get, path = "/api/sweeps", tag = "sweeps", params(ListParams),
    responses((status = 200, body = SweepPage), (status = 400, description = "Bad parameter", body = ErrorBody)))]
pub async fn list_param_sweeps(
    State(state): State<AppState>,
    RawQuery(query): RawQuery,
) -> Result<axum::Json<SweepPage>> {
    let params: ListParams = super::common::parse_query(query.as_deref())?;
    let limit = super::common::page_limit(params.limit, 50, 500)?;
    let cursor = super::common::uuid_cursor(params.cursor.as_deref())?;
    let rows = sweeps::list(&state.db.reader, cursor, limit + 1).await?;
    let more = rows.len() as i64 > limit;
    let mut items = Vec::new();
    for row in rows.into_iter().take(limit as usize) {
        items.push(view(&state, row, false).await?);
    }
    let next_cursor = if more {
        items.last().map(|s| s.id.clone())
    } else {
        None
    };
    Ok(axum::Json(SweepPage { items, next_cursor }))
}

/// Cancel a sweep: its queued runs are cancelled, its running ones stopped.
#[utoipa::path(post, path = "/api/sweeps/{id}/cancel", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep id")),
    responses((status = 200, description = "The sweep, without rows", body = SweepView),
              (status = 404, body = ErrorBody),
              (status = 409, description = "Every run has already finished", body = ErrorBody)))]
pub async fn cancel_param_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::Json<SweepView>> {
    let cancelled = sweeps::cancel(&state.db.writer, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    if cancelled.queued == 0 && cancelled.running.is_empty() {
        return Err(ApiError::Conflict {
            code: "sweep_finished",
            message: "every run of the sweep has already finished".into(),
            details: json!({ "id": id }),
        });
    }
    state.queue.release_sweep(cancelled.queued as usize);
    for run in &cancelled.running {
        state.queue.interrupt(run);
        state.queue.publish(run, crate::jobs::EventKind::Cancelled);
    }
    let row = sweeps::get(&state.db.writer, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    Ok(axum::Json(view(&state, row, false).await?))
}

/// Delete a sweep with its runs (running ones are stopped) and their series.
#[utoipa::path(delete, path = "/api/sweeps/{id}", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep id")),
    responses((status = 204, description = "Deleted"), (status = 404, body = ErrorBody)))]
pub async fn delete_param_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode> {
    let deleted = sweeps::delete(&state.db.writer, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    for run in &deleted.run_ids {
        state.queue.interrupt(run);
        state.forget_run(run);
    }
    state.queue.release_sweep(deleted.queued as usize);
    Ok(StatusCode::NO_CONTENT)
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
pub struct TableParams {
    /// `json` (default) or `csv`.
    #[param(value_type = Option<String>)]
    pub format: Option<crate::series::answer::Format>,
}

/// The results table of a sweep, as JSON (`Table`) or CSV.
#[utoipa::path(get, path = "/api/sweeps/{id}/table", tag = "sweeps",
    params(("id" = String, Path, description = "Sweep id"), TableParams),
    responses(
        (status = 200, description = "JSON (`Table`) or CSV with a header row",
         content((Table = "application/json"), (String = "text/csv"))),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn get_param_sweep_table(
    State(state): State<AppState>,
    Path(id): Path<String>,
    RawQuery(query): RawQuery,
) -> Result<Response> {
    let params: TableParams = super::common::parse_query(query.as_deref())?;
    let format = params.format.unwrap_or_default();
    let row = sweeps::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("sweep", &id))?;
    let paths = paths_of(&row);
    let runs = sweeps::runs_of(&state.db.reader, &id).await?;
    let body = tokio::task::spawn_blocking(move || -> Result<Vec<u8>> {
        let inputs: Vec<TableInput<'_>> = runs
            .iter()
            .map(|r| TableInput {
                run_id: &r.id,
                status: &r.status,
                values: values_of(&paths, r.sweep_values.as_deref()),
                summary: r.summary.as_deref(),
            })
            .collect();
        let table = build_table(&paths, &inputs);
        if format.is_csv() {
            Ok(table_csv(&table).into_bytes())
        } else {
            crate::series::encode::to_json(&table)
        }
    })
    .await
    .map_err(|e| ApiError::Internal(e.into()))??;
    Ok(crate::series::encode::series_response(format, body))
}
