//! `/api/voltage-sweeps` (issue 5): current vs supply voltage per motion with the dynamic
//! model, as paper A's forward, lateral and rotation figures (6.5, 10, 11, 12 V).

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::Deserialize;
use serde_json::{Value, json};
use utoipa::ToSchema;

use crate::error::{ApiError, ErrorBody, Result};
use crate::jobs::pool::Budgeted;
use crate::routes::ApiJson;
use crate::simulation::{ModelKind, SimRequest, voltage_sweep_watched};
use crate::state::AppState;

/// Most runs one sweep may ask for (motions × voltages).
const MAX_SWEEP_RUNS: usize = 64;

#[derive(Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateSweep {
    /// Bundled scenarios, one per motion (e.g. paper A's forward, lateral, rotation).
    #[serde(default)]
    pub scenarios: Vec<String>,
    /// Or one inline robot and trajectory.
    #[schema(value_type = Option<Object>)]
    pub robot: Option<Value>,
    #[schema(value_type = Option<Object>)]
    pub trajectory: Option<Value>,
    /// Supply voltages, V.
    pub voltages_v: Vec<f64>,
    /// Dynamic-model settings replacing the scenarios' (e.g. `{"control": "open_loop"}`).
    #[schema(value_type = Option<Object>)]
    pub dynamic: Option<crate::model::dynamic::DynamicOptions>,
    #[schema(value_type = Option<String>)]
    pub friction: Option<crate::model::FrictionModel>,
    pub sample_hz: Option<f64>,
}

/// Runs every motion at every voltage on the simulation threads and stores the result:
/// `{"id", "motions": [{"motion", "points": [{"supply_v", "steady_bus_current_a",
/// "mean_bus_current_a", "mean_abs_current_a", "peak_bus_current_a", "mean_input_power_w"}]}]}`.
#[utoipa::path(post, path = "/api/voltage-sweeps", tag = "runs", request_body = CreateSweep,
    responses((status = 201, description = "The sweep, stored", body = Object),
              (status = 404, description = "Unknown scenario", body = ErrorBody),
              (status = 422, description = "Invalid field; details.path locates it", body = ErrorBody)))]
pub async fn create_sweep(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<CreateSweep>,
) -> Result<(StatusCode, Json<Value>)> {
    let mut motions: Vec<(String, SimRequest)> = Vec::new();
    for (i, name) in body.scenarios.iter().enumerate() {
        let s = super::common::find_scenario(name, &format!("scenarios[{i}]"))?;
        motions.push((s.name.clone(), s.request()));
    }
    match (&body.robot, &body.trajectory) {
        (Some(robot), Some(trajectory)) => motions.push((
            "inline".into(),
            SimRequest {
                robot: robot.clone(),
                trajectory: trajectory.clone(),
                model: None,
                friction: None,
                supply_v: None,
                sample_hz: None,
                mode: None,
                dynamic: None,
            },
        )),
        (None, None) => {}
        (Some(_), None) => {
            return Err(ApiError::invalid(
                "trajectory",
                "an inline robot needs a trajectory",
            ));
        }
        (None, Some(_)) => {
            return Err(ApiError::invalid(
                "robot",
                "an inline trajectory needs a robot",
            ));
        }
    }
    if motions.is_empty() {
        return Err(ApiError::invalid(
            "scenarios",
            "give scenario names or a robot and a trajectory",
        ));
    }
    if body.voltages_v.is_empty() {
        return Err(ApiError::invalid(
            "voltages_v",
            "give at least one supply voltage",
        ));
    }
    if motions.len() * body.voltages_v.len() > MAX_SWEEP_RUNS {
        return Err(ApiError::invalid(
            "voltages_v",
            format!(
                "{} motions × {} voltages is more than the {MAX_SWEEP_RUNS} runs one sweep may hold",
                motions.len(),
                body.voltages_v.len()
            ),
        ));
    }
    for (_, r) in &mut motions {
        r.model = Some(ModelKind::Dynamic);
        if body.dynamic.is_some() {
            r.dynamic = body.dynamic;
        }
        r.friction = body.friction.or(r.friction);
        r.sample_hz = body.sample_hz.or(r.sample_hz);
    }
    let stored_request = serde_json::to_string(&json!({
        "motions": motions.iter().map(|(n, r)| json!({"motion": n, "request": r})).collect::<Vec<_>>(),
        "voltages_v": body.voltages_v,
    }))
    .map_err(|e| ApiError::Internal(e.into()))?;
    let voltages = body.voltages_v.clone();
    // On the long-work thread, within the time budget, stopped between voltages if the
    // client goes away: a sweep never holds a simulation thread that runs need.
    let budget = state.config.job_time_limit();
    let result = state
        .queue
        .heavy
        .run_budgeted(
            budget,
            move |watch| -> std::result::Result<Option<Vec<Value>>, ApiError> {
                let mut out = Vec::with_capacity(motions.len());
                for (i, (name, r)) in motions.iter().enumerate() {
                    let points = voltage_sweep_watched(r, &voltages, watch).map_err(|e| {
                        // Paths of an inline document stay as they are; a scenario's are its own.
                        ApiError::from(if name == "inline" {
                            e
                        } else {
                            e.prefixed(&format!("scenarios[{i}]"))
                        })
                    })?;
                    let Some(points) = points else {
                        return Ok(None);
                    };
                    out.push(json!({"motion": name, "points": points}));
                }
                Ok(Some(out))
            },
        )
        .await
        .map_err(|e| ApiError::Internal(e.into()))?;
    let result = match result {
        Budgeted::Done(Ok(Some(result))) => result,
        Budgeted::Done(Err(e)) => return Err(e),
        Budgeted::Done(Ok(None)) | Budgeted::OverBudget => {
            return Err(ApiError::over_budget("voltage sweep", budget));
        }
    };
    let id = uuid::Uuid::now_v7().to_string();
    let out = json!({"id": id, "voltages_v": body.voltages_v, "motions": result});
    let created_at = time::OffsetDateTime::now_utc()
        .format(&time::format_description::well_known::Rfc3339)
        .map_err(|e| ApiError::Internal(e.into()))?;
    sqlx::query(
        "INSERT INTO voltage_sweeps (id, created_at, request, result) VALUES ($1, $2, $3, $4)",
    )
    .bind(&id)
    .bind(&created_at)
    .bind(&stored_request)
    .bind(out.to_string())
    .execute(&state.db.writer)
    .await?;
    Ok((StatusCode::CREATED, Json(out)))
}

/// A stored voltage sweep.
#[utoipa::path(get, path = "/api/voltage-sweeps/{id}", tag = "runs", params(("id" = String, Path, description = "Sweep id")),
    responses((status = 200, body = Object), (status = 404, body = ErrorBody)))]
pub async fn get_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>> {
    let row: Option<(String,)> = sqlx::query_as("SELECT result FROM voltage_sweeps WHERE id = $1")
        .bind(&id)
        .fetch_optional(&state.db.reader)
        .await?;
    let (result,) = row.ok_or_else(|| ApiError::not_found("voltage sweep", &id))?;
    Ok(Json(
        serde_json::from_str(&result).map_err(|e| ApiError::Internal(e.into()))?,
    ))
}
