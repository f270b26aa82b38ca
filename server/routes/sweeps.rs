//! `/api/voltage-sweeps` (issue 5): current vs supply voltage per motion with the dynamic
//! model, as paper A's forward, lateral and rotation figures (6.5, 10, 11, 12 V).

use axum::Json;
use axum::extract::{Path, State};
use axum::response::Response;
use serde::Deserialize;
use serde_json::Value;
use utoipa::ToSchema;

use crate::db::long_jobs::VOLTAGE_SWEEP;
use crate::error::{ApiError, ErrorBody, Result};
use crate::jobs::long::{Motion, VoltageSweepJob};
use crate::model::limits::check_request_number;
use crate::routes::ApiJson;
use crate::routes::common::{
    Created, JobParams, Params, cancel_long_job, long_job_view, queue_long_job,
};
use crate::simulation::{ModelKind, SimRequest};
use crate::state::AppState;

/// Most runs one sweep may ask for (motions × voltages).
const MAX_SWEEP_RUNS: usize = crate::model::limits::MAX_VOLTAGE_SWEEP_RUNS;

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

/// Runs every motion at every voltage as a queued long job and stores the result:
/// `{"id", "motions": [{"motion", "points": [{"supply_v", "steady_bus_current_a",
/// "mean_bus_current_a", "mean_abs_current_a", "peak_bus_current_a", "mean_input_power_w"}]}]}`.
#[utoipa::path(post, path = "/api/voltage-sweeps", tag = "runs", request_body = CreateSweep, params(JobParams),
    responses((status = 201, description = "The sweep, stored", body = Object),
              (status = 202, description = "With `wait=false`: queued; follow `GET /api/voltage-sweeps/{id}`", body = Created),
              (status = 429, description = "Too many long jobs waiting", body = ErrorBody),
              (status = 503, description = "The server is shutting down; the job stays queued and runs after the next start", body = ErrorBody),
              (status = 404, description = "Unknown scenario", body = ErrorBody),
              (status = 422, description = "Invalid field; details.path locates it", body = ErrorBody)))]
pub async fn create_sweep(
    State(state): State<AppState>,
    Params(params): Params<JobParams>,
    ApiJson(body): ApiJson<CreateSweep>,
) -> Result<Response> {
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
    // Checked before queueing, so a bad document is a 422 at its path even with
    // `wait=false`; the sweep itself runs on the long-work thread (jobs/long.rs).
    let mut check = crate::model::error::Checker::default();
    for (k, v) in body.voltages_v.iter().enumerate() {
        check_request_number("supply_v", &format!("voltages_v[{k}]"), *v, &mut check);
    }
    check.finish().map_err(ApiError::from)?;
    for (i, (name, r)) in motions.iter().enumerate() {
        let prefix = |e: ApiError| {
            if name == "inline" {
                e
            } else {
                e.prefixed(&format!("scenarios[{i}]"))
            }
        };
        let mut prepared = crate::simulation::prepare(r).map_err(|e| prefix(ApiError::from(e)))?;
        crate::run_request::check_memory(&prepared, state.config.job_memory_limit_mb)
            .map_err(prefix)?;
        // Each point is a dynamic run at its voltage: one the model would refuse (too many
        // steps) is a 422 now, not a failed job later (issue 30 item 3).
        for v in &body.voltages_v {
            prepared.supply_v = *v;
            crate::simulation::check_dynamic(&prepared).map_err(|e| prefix(ApiError::from(e)))?;
        }
    }
    let job = VoltageSweepJob {
        motions: motions
            .into_iter()
            .map(|(motion, request)| Motion { motion, request })
            .collect(),
        voltages_v: body.voltages_v,
    };
    let request = serde_json::to_string(&job).map_err(|e| ApiError::Internal(e.into()))?;
    queue_long_job(
        &state,
        VOLTAGE_SWEEP,
        &request,
        "/api/voltage-sweeps",
        params.wait.unwrap_or(true),
    )
    .await
}

/// A stored voltage sweep: the sweep once done; before, its status and progress.
#[utoipa::path(get, path = "/api/voltage-sweeps/{id}", tag = "runs", params(("id" = String, Path, description = "Sweep id")),
    responses((status = 200, description = "The sweep once done; before, `{id, status, progress, attempts, created_at, started_at, finished_at, error}`", body = Object), (status = 404, body = ErrorBody)))]
pub async fn get_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>> {
    long_job_view(&state, VOLTAGE_SWEEP, "voltage sweep", &id).await
}

/// Cancel a queued or running voltage sweep.
#[utoipa::path(post, path = "/api/voltage-sweeps/{id}/cancel", tag = "runs", params(("id" = String, Path, description = "Sweep id")),
    responses((status = 202, description = "`{id, status: \"cancelled\"}`", body = Object),
              (status = 404, body = ErrorBody),
              (status = 409, description = "It had ended", body = ErrorBody)))]
pub async fn cancel_sweep(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response> {
    cancel_long_job(&state, VOLTAGE_SWEEP, "voltage sweep", &id).await
}
