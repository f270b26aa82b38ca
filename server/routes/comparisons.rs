//! `/api/comparisons`: one trajectory, several robots and driving modes; one run per
//! (robot, mode) the robot can drive, and the table with reduction percentages relative to
//! the first row, `(P_a − P_b)/P_a · 100` (MODEL.md 7).

use std::collections::HashMap;

use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use serde_json::{Value, json};
use utoipa::ToSchema;

use super::ApiJson;
use super::common::{PageParams, page_limit};
use crate::analysis::summary::Summary;
use crate::db::{comparisons, runs};
use crate::error::{ApiError, ErrorBody, Result};
use crate::model::robot::Robot;
use crate::run_request::{self, CreateComparison, StoredRequest};
use crate::simulation::SimRequest;
use crate::state::AppState;

#[derive(Serialize, ToSchema)]
pub struct ComparisonCreated {
    pub id: String,
    /// One run per row, in table order.
    pub runs: Vec<String>,
}

#[derive(Serialize, ToSchema)]
pub struct ComparisonRowView {
    pub run_id: String,
    /// The robot's scenario name, its `name`, or `robots[i]`.
    pub robot: String,
    pub architecture: String,
    pub mode: String,
    #[schema(value_type = crate::schemas::RunStatusSchema)]
    pub status: String,
    pub total_mean_power_w: Option<f64>,
    pub energy_j: Option<f64>,
    pub total_mean_abs_current_a: Option<f64>,
    /// The run's cost value (paper B).
    pub cost: Option<f64>,
    /// Reduction of `total_mean_power_w` relative to the first row, %.
    pub reduction_pct: Option<f64>,
    /// The model the run uses (`quasi_static` or `dynamic`).
    #[schema(value_type = Option<String>)]
    pub model: Option<String>,
    /// The friction law the run really uses (after a fall-back, MODEL.md 3).
    #[schema(value_type = Option<String>)]
    pub friction: Option<String>,
    /// The friction law the comparison asked for this row.
    #[schema(value_type = Option<String>)]
    pub requested_friction: Option<String>,
    /// Why `friction` differs from `requested_friction` (an omni robot under `seed` falls
    /// back to `contact`); absent when it does not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_note: Option<String>,
    /// Output sample rate of the run, Hz.
    pub sample_hz: Option<f64>,
}

#[derive(Serialize, ToSchema)]
pub struct ComparisonView {
    pub id: String,
    /// `queued`, `running`, `done`, or `failed` when a run failed or was cancelled.
    pub status: String,
    pub created_at: String,
    pub label: Option<String>,
    pub rows: Vec<ComparisonRowView>,
    /// Per metric, run id → `(first − row)/first · 100` for every finished row, relative
    /// to the first row (`baseline_run_id`).
    #[schema(value_type = Object)]
    pub reduction_pct: Value,
    /// Which of `model`, `friction`, `mode` and `sample_hz` are not the same in every row
    /// (empty when the rows are comparable on all four).
    pub differs: Vec<String>,
}

/// What a row's run uses: model, friction law (requested and effective) and sample rate,
/// read from its stored request with the defaults `simulation::prepare` applies.
struct RowSettings {
    model: String,
    friction: String,
    requested_friction: String,
    friction_note: Option<String>,
    sample_hz: f64,
}

fn row_settings(request: &str) -> Option<RowSettings> {
    let request: SimRequest = serde_json::from_str(request).ok()?;
    let robot = Robot::from_json(&request.robot).ok()?;
    let requested = request.friction.unwrap_or_default();
    let (used, note) = crate::model::friction::effective_model(&robot, requested);
    let model = serde_json::to_value(request.model.unwrap_or_default()).ok()?;
    Some(RowSettings {
        model: model.as_str()?.to_string(),
        friction: used.as_str().to_string(),
        requested_friction: requested.as_str().to_string(),
        friction_note: note,
        sample_hz: request
            .sample_hz
            .unwrap_or(crate::simulation::DEFAULT_SAMPLE_HZ),
    })
}

/// The settings that are not the same in every row.
fn differing(rows: &[ComparisonRowView]) -> Vec<String> {
    let mut out = Vec::new();
    let Some(first) = rows.first() else {
        return out;
    };
    if rows.iter().any(|r| r.model != first.model) {
        out.push("model".to_string());
    }
    if rows.iter().any(|r| r.friction != first.friction) {
        out.push("friction".to_string());
    }
    if rows.iter().any(|r| r.mode != first.mode) {
        out.push("mode".to_string());
    }
    if rows.iter().any(|r| r.sample_hz != first.sample_hz) {
        out.push("sample_hz".to_string());
    }
    out
}

/// Queue a comparison.
#[utoipa::path(post, path = "/api/comparisons", tag = "comparisons", request_body = CreateComparison,
    responses(
        (status = 202, description = "Queued", body = ComparisonCreated),
        (status = 400, body = ErrorBody), (status = 404, description = "Unknown scenario", body = ErrorBody),
        (status = 413, body = ErrorBody), (status = 415, body = ErrorBody),
        (status = 422, description = "Invalid field; details.path locates it", body = ErrorBody),
        (status = 429, description = "Queue full", body = ErrorBody)))]
pub async fn create_comparison(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<CreateComparison>,
) -> Result<Response> {
    if *state.shutdown.borrow() {
        return Err(ApiError::ShuttingDown);
    }
    let planned = run_request::plan_comparison(&body, state.config.job_memory_limit_mb)?;
    let id = uuid::Uuid::now_v7().to_string();
    let request_text = json!({
        "scenario": body.scenario, "trajectory": body.trajectory, "robots": body.robots,
        "modes": body.modes, "supply_v": body.supply_v, "sample_hz": body.sample_hz,
        "model": body.model, "friction": body.friction, "label": body.label,
    })
    .to_string();
    let mut new_runs = Vec::with_capacity(planned.len());
    for p in &planned {
        let request = serde_json::to_string(&StoredRequest {
            scenario: None,
            label: body.label.as_deref(),
            sim: &p.request,
        })
        .map_err(|e| ApiError::Internal(e.into()))?;
        new_runs.push(runs::NewRun {
            id: uuid::Uuid::now_v7().to_string(),
            label: body.label.clone().map(String::from),
            scenario: None,
            comparison_id: Some(id.clone()),
            request,
        });
    }
    state.queue.reserve(new_runs.len())?;
    let stored: Result<(), sqlx::Error> = async {
        let mut tx = state.db.writer.begin().await?;
        comparisons::insert(&mut tx, &id, body.label.as_deref(), &request_text).await?;
        for (position, (run, p)) in new_runs.iter().zip(&planned).enumerate() {
            runs::insert(&mut tx, run).await?;
            let row = comparisons::RowRef {
                position: position as i64,
                run_id: run.id.clone(),
                robot: p.robot.clone(),
                architecture: p.architecture.clone(),
                mode: p.mode.as_str().to_string(),
            };
            comparisons::insert_row(&mut tx, &id, &row).await?;
        }
        tx.commit().await
    }
    .await;
    if let Err(e) = stored {
        state.queue.release(new_runs.len());
        return Err(e.into());
    }
    state.queue.notify(new_runs.len());
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, format!("/api/comparisons/{id}"))],
        axum::Json(ComparisonCreated {
            id,
            runs: new_runs.into_iter().map(|r| r.id).collect(),
        }),
    )
        .into_response())
}

/// A comparison's table.
#[utoipa::path(get, path = "/api/comparisons/{id}", tag = "comparisons",
    params(("id" = String, Path, description = "Comparison id")),
    responses((status = 200, body = ComparisonView), (status = 404, body = ErrorBody)))]
pub async fn get_comparison(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::Json<ComparisonView>> {
    let comparison = comparisons::get(&state.db.reader, &id)
        .await?
        .ok_or_else(|| ApiError::not_found("comparison", &id))?;
    Ok(axum::Json(view(&state, comparison).await?))
}

#[derive(Serialize, ToSchema)]
pub struct ComparisonPage {
    pub items: Vec<ComparisonView>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

/// List comparisons with their tables, newest first.
#[utoipa::path(get, path = "/api/comparisons", tag = "comparisons", params(PageParams),
    responses((status = 200, body = ComparisonPage), (status = 400, description = "Bad parameter", body = ErrorBody)))]
pub async fn list_comparisons(
    State(state): State<AppState>,
    params: std::result::Result<Query<PageParams>, QueryRejection>,
) -> Result<axum::Json<ComparisonPage>> {
    let Query(params) = params.map_err(|e| ApiError::bad_query("", e.body_text()))?;
    let limit = page_limit(params.limit, 20, 100)?;
    // A cursor is the id of the previous page's last item.
    let cursor = super::common::uuid_cursor(params.cursor.as_deref())?;
    let found = comparisons::list(&state.db.reader, cursor, limit + 1).await?;
    let more = found.len() as i64 > limit;
    let mut items = Vec::with_capacity(found.len());
    for comparison in found.into_iter().take(limit as usize) {
        items.push(view(&state, comparison).await?);
    }
    let next_cursor = if more {
        items.last().map(|c| c.id.clone())
    } else {
        None
    };
    Ok(axum::Json(ComparisonPage { items, next_cursor }))
}

/// The table of a stored comparison, from its runs as they are now.
async fn view(state: &AppState, comparison: comparisons::ComparisonRow) -> Result<ComparisonView> {
    let id = comparison.id.clone();
    let refs = comparisons::rows(&state.db.reader, &id).await?;
    let runs: HashMap<String, runs::RunRow> = runs::by_comparison(&state.db.reader, &id)
        .await?
        .into_iter()
        .map(|r| (r.id.clone(), r))
        .collect();
    let mut rows = Vec::with_capacity(refs.len());
    for r in refs {
        let run = runs.get(&r.run_id);
        let summary: Option<Summary> = run
            .and_then(|run| run.summary.as_deref())
            .and_then(|s| serde_json::from_str(s).ok());
        let settings = run.and_then(|run| row_settings(&run.request));
        rows.push(ComparisonRowView {
            run_id: r.run_id,
            robot: r.robot,
            architecture: r.architecture,
            mode: r.mode,
            status: run.map_or_else(|| "cancelled".to_string(), |r| r.status.clone()),
            total_mean_power_w: summary.as_ref().map(|s| s.total.mean_power_w),
            energy_j: summary.as_ref().map(|s| s.total.energy_j),
            total_mean_abs_current_a: summary.as_ref().map(|s| s.total.mean_abs_current_a),
            cost: summary.as_ref().map(|s| s.cost.value),
            reduction_pct: None,
            model: settings.as_ref().map(|s| s.model.clone()),
            friction: settings.as_ref().map(|s| s.friction.clone()),
            requested_friction: settings.as_ref().map(|s| s.requested_friction.clone()),
            friction_note: settings.as_ref().and_then(|s| s.friction_note.clone()),
            sample_hz: settings.as_ref().map(|s| s.sample_hz),
        });
    }
    let reduction_pct = reductions(&mut rows);
    let differs = differing(&rows);
    Ok(ComparisonView {
        id: comparison.id,
        status: overall_status(&rows),
        created_at: comparison.created_at,
        label: comparison.label,
        rows,
        reduction_pct,
        differs,
    })
}

/// `(a − b)/a · 100`, or none when the baseline is zero or a value is missing.
fn reduction(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if a != 0.0 => Some((a - b) / a * 100.0),
        _ => None,
    }
}

fn reductions(rows: &mut [ComparisonRowView]) -> Value {
    let Some(first) = rows.first() else {
        return json!({});
    };
    let baseline = (
        first.total_mean_power_w,
        first.energy_j,
        first.total_mean_abs_current_a,
        first.cost,
    );
    let mut out = json!({
        "baseline_run_id": first.run_id,
        "total_mean_power_w": {}, "energy_j": {}, "total_mean_abs_current_a": {}, "cost": {},
    });
    for row in rows.iter_mut() {
        let metrics = [
            (
                "total_mean_power_w",
                reduction(baseline.0, row.total_mean_power_w),
            ),
            ("energy_j", reduction(baseline.1, row.energy_j)),
            (
                "total_mean_abs_current_a",
                reduction(baseline.2, row.total_mean_abs_current_a),
            ),
            ("cost", reduction(baseline.3, row.cost)),
        ];
        row.reduction_pct = metrics[0].1;
        for (name, value) in metrics {
            if let Some(v) = value {
                out[name][row.run_id.as_str()] = json!(v);
            }
        }
    }
    out
}

fn overall_status(rows: &[ComparisonRowView]) -> String {
    let count = |s: &str| rows.iter().filter(|r| r.status == s).count();
    let (queued, running, done) = (count("queued"), count("running"), count("done"));
    if done == rows.len() {
        "done"
    } else if queued == rows.len() {
        "queued"
    } else if queued + running > 0 {
        "running"
    } else {
        "failed"
    }
    .to_string()
}

/// Delete a comparison and its runs.
#[utoipa::path(delete, path = "/api/comparisons/{id}", tag = "comparisons",
    params(("id" = String, Path, description = "Comparison id")),
    responses((status = 204, description = "Deleted"), (status = 404, body = ErrorBody)))]
pub async fn delete_comparison(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<StatusCode> {
    match comparisons::delete(&state.db.writer, &id).await? {
        Some(deleted) => {
            // The runs went with the comparison: forget what memory keeps of them.
            for run in &deleted.run_ids {
                state.queue.interrupt(run);
                state.forget_run(run);
            }
            state.queue.release(deleted.queued as usize);
            Ok(StatusCode::NO_CONTENT)
        }
        None => Err(ApiError::not_found("comparison", &id)),
    }
}
