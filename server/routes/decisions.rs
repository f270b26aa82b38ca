//! Paper B's analysis over HTTP (issue 6, API.md "Decisions"): the cost of a finished
//! run, the fuzzy driving-mode decision and its default system, the per-segment mode
//! planner, and paper A's torque sizing.

use axum::Json;
use axum::extract::{Path, State};
use axum::response::Response;
use serde::Deserialize;
use serde_json::{Value, json};
use utoipa::ToSchema;

use crate::analysis::cost::{CostForm, CostWeights, cost};
use crate::analysis::decision::{DEFAULT_MARGIN, decide};
use crate::analysis::fuzzy::FuzzySystem;
use crate::db::long_jobs::MODE_PLAN;
use crate::error::{ApiError, ErrorBody, Result};
use crate::model::sizing::{SizingInput, size};
use crate::planning::ModePlanRequest;
use crate::routes::ApiJson;
use crate::routes::common::{
    Created, JobParams, Params, cancel_long_job, long_job_view, queue_long_job,
};
use crate::series::stored::load_done_series;
use crate::state::AppState;

#[derive(Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CostRequest {
    pub run_id: String,
    /// Default: 1 each.
    #[serde(default)]
    #[schema(value_type = Object)]
    pub weights: Option<CostWeights>,
    /// `integral` (default: ∫|I| dt in A·s) or `sample_sum` (paper B's sum of samples).
    #[serde(default)]
    #[schema(value_type = String)]
    pub form: Option<CostForm>,
}

/// Paper B's cost of a finished run, term by term (MODEL.md 8).
#[utoipa::path(post, path = "/api/cost", tag = "decisions", request_body = CostRequest,
    responses((status = 200, description = "`{value, terms: {current, rotations, time_s}, weights, form}`", body = crate::schemas::CostAnswerSchema),
              (status = 404, body = ErrorBody), (status = 409, description = "The run is not done", body = ErrorBody),
              (status = 422, body = ErrorBody)))]
pub async fn post_cost(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<CostRequest>,
) -> Result<Json<Value>> {
    let weights = body.weights.unwrap_or_default();
    for (name, w) in [
        ("current", weights.current),
        ("rotations", weights.rotations),
        ("time", weights.time),
    ] {
        if !(w.is_finite() && w >= 0.0) {
            return Err(ApiError::invalid(
                &format!("weights.{name}"),
                format!("must be a finite number ≥ 0, got {w}"),
            ));
        }
    }
    let s = load_done_series(state.series_store(), &body.run_id, "run_id").await?;
    let c = cost(&s, weights, body.form.unwrap_or_default());
    let mut v = serde_json::to_value(c).map_err(|e| ApiError::Internal(e.into()))?;
    v["run_id"] = json!(body.run_id);
    Ok(Json(v))
}

#[derive(Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct DecisionRequest {
    /// Desired precision in [0, 1].
    pub precision: Option<f64>,
    /// Energy consumption in [0, 1] (low = little energy).
    pub energy: Option<f64>,
    /// Desired maneuverability in [0, 1].
    pub maneuverability: Option<f64>,
    /// Driving time in [0, 1] (low = short).
    pub time: Option<f64>,
    /// Inputs of a user-supplied system by name (beside or instead of the four above).
    #[serde(default)]
    #[schema(value_type = Object)]
    pub inputs: Option<std::collections::BTreeMap<String, f64>>,
    /// Replaces paper B's fuzzy system (same shape as `GET /api/decisions/system`). Beyond
    /// its shape the server checks what a schema cannot state: every clause names a
    /// variable and term of the system, names are unique, each universe is `[min, max]`
    /// with min < max and holds its terms' points, which do not decrease (422 at the path).
    #[serde(default)]
    #[schema(value_type = Option<crate::analysis::fuzzy::FuzzySystem>)]
    pub system: Option<Value>,
    /// The recommendation is `undecided` when the outputs differ by less (default 0.05).
    #[serde(default)]
    pub margin: Option<f64>,
}

/// The fuzzy driving-mode decision (MODEL.md 8): both outputs, the recommendation and
/// each rule's firing strength. Inputs outside their universe are a 422, not a clamp.
#[utoipa::path(post, path = "/api/decisions", tag = "decisions", request_body = DecisionRequest,
    responses((status = 200, description = "`{differential_drive, omni_drive, recommendation, margin, rules: [{id, strength}]}`", body = crate::analysis::decision::Decision),
              (status = 422, body = ErrorBody)))]
pub async fn post_decision(ApiJson(body): ApiJson<DecisionRequest>) -> Result<Json<Value>> {
    let system = match &body.system {
        Some(v) => FuzzySystem::from_json(v).map_err(|e| ApiError::from(e.prefixed("system")))?,
        None => FuzzySystem::paper_b(),
    };
    let mut inputs: Vec<(String, f64)> = [
        ("precision", body.precision),
        ("energy", body.energy),
        ("maneuverability", body.maneuverability),
        ("time", body.time),
    ]
    .into_iter()
    .filter_map(|(n, v)| v.map(|v| (n.to_string(), v)))
    .collect();
    for (n, v) in body.inputs.iter().flatten() {
        inputs.retain(|(m, _)| m != n);
        inputs.push((n.clone(), *v));
    }
    let d = decide(&system, &inputs, body.margin.unwrap_or(DEFAULT_MARGIN))?;
    Ok(Json(
        serde_json::to_value(d).map_err(|e| ApiError::Internal(e.into()))?,
    ))
}

/// Paper B's fuzzy system as data (MODEL.md 8), to read or to edit and send back.
#[utoipa::path(get, path = "/api/decisions/system", tag = "decisions",
    responses((status = 200, description = "The default Mamdani system", body = crate::analysis::fuzzy::FuzzySystem)))]
pub async fn get_system() -> Json<FuzzySystem> {
    Json(FuzzySystem::paper_b())
}

#[derive(Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModePlanBody {
    /// A bundled scenario for robot and trajectory (or give both).
    pub scenario: Option<String>,
    /// A robot document (give it with `trajectory`, or a `scenario`).
    #[schema(value_type = Option<Object>)]
    pub robot: Option<Value>,
    #[schema(value_type = Option<Object>)]
    pub trajectory: Option<Value>,
    /// Desired precision in [0, 1].
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub precision: f64,
    /// Desired maneuverability in [0, 1].
    #[schema(minimum = 0.0, maximum = 1.0)]
    pub maneuverability: f64,
    #[schema(value_type = Option<String>)]
    pub friction: Option<crate::model::FrictionModel>,
    pub supply_v: Option<f64>,
    pub sample_hz: Option<f64>,
    /// The cost's weights, each ≥ 0 (default 1 each).
    #[schema(value_type = Option<Object>)]
    pub weights: Option<CostWeights>,
    /// Replaces paper B's fuzzy system (as `DecisionRequest.system`).
    #[schema(value_type = Option<crate::analysis::fuzzy::FuzzySystem>)]
    pub system: Option<Value>,
    pub margin: Option<f64>,
}

/// Plans the driving mode segment by segment (issue 6) as a queued long job and stores
/// the plan: per-segment table, the mixed-mode trajectory, and the pure plans.
#[utoipa::path(post, path = "/api/mode-plans", tag = "decisions", request_body = ModePlanBody, params(JobParams),
    responses((status = 201, description = "`{id, segments, plans: {differential, omni, mixed}, mixed_trajectory, ...}`", body = Object),
              (status = 202, description = "With `wait=false`: queued; follow `GET /api/mode-plans/{id}`", body = Created),
              (status = 429, description = "Too many long jobs waiting", body = ErrorBody),
              (status = 503, description = "The server is shutting down; the job stays queued and runs after the next start", body = ErrorBody),
              (status = 404, description = "Unknown scenario", body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn post_mode_plan(
    State(state): State<AppState>,
    Params(params): Params<JobParams>,
    ApiJson(body): ApiJson<ModePlanBody>,
) -> Result<Response> {
    let (robot, trajectory) = match (&body.scenario, &body.robot, &body.trajectory) {
        (Some(name), robot, trajectory) => {
            let s = super::common::find_scenario(name, "scenario")?;
            (
                robot.clone().unwrap_or(s.robot),
                trajectory.clone().unwrap_or(s.trajectory),
            )
        }
        (None, Some(r), Some(t)) => (r.clone(), t.clone()),
        (None, None, _) => {
            return Err(ApiError::invalid(
                "robot",
                "give `robot` and `trajectory`, or a `scenario`",
            ));
        }
        (None, Some(_), None) => {
            return Err(ApiError::invalid(
                "trajectory",
                "give `robot` and `trajectory`, or a `scenario`",
            ));
        }
    };
    let request = ModePlanRequest {
        robot,
        trajectory,
        precision: body.precision,
        maneuverability: body.maneuverability,
        friction: body.friction,
        supply_v: body.supply_v,
        sample_hz: body.sample_hz,
        weights: body.weights,
        system: body.system,
        margin: body.margin,
    };
    let stored_request =
        serde_json::to_string(&request).map_err(|e| ApiError::Internal(e.into()))?;
    // Queued for the long-work thread (jobs/long.rs), never on the runs' threads.
    queue_long_job(
        &state,
        MODE_PLAN,
        &stored_request,
        "/api/mode-plans",
        params.wait.unwrap_or(true),
    )
    .await
}

/// `GET /api/mode-plans` parameters.
#[derive(Debug, serde::Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ModePlanListParams {
    /// Page size, 1..=200 (default 50).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// One mode plan in the list: what it was asked for, without its tables.
#[derive(Debug, serde::Serialize, utoipa::ToSchema)]
pub struct ModePlanItem {
    pub id: String,
    /// queued, running, done, failed or cancelled.
    pub status: String,
    pub created_at: String,
    /// The request's preferences, in [0, 1].
    pub precision: Option<f64>,
    pub maneuverability: Option<f64>,
    /// The robot's architecture (mecanum, omni).
    pub architecture: Option<String>,
    /// The path's segment count.
    pub segments: Option<usize>,
}

#[derive(Debug, serde::Serialize, utoipa::ToSchema)]
pub struct ModePlanPage {
    pub items: Vec<ModePlanItem>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

/// Stored mode plans, newest first (issue 29 item 8: plans can be reopened).
#[utoipa::path(get, path = "/api/mode-plans", tag = "decisions", params(ModePlanListParams),
    responses((status = 200, body = ModePlanPage), (status = 400, body = ErrorBody)))]
pub async fn list_mode_plans(
    State(state): State<AppState>,
    Params(params): Params<ModePlanListParams>,
) -> Result<Json<ModePlanPage>> {
    let limit = super::common::page_limit(params.limit, 50, 200)?;
    // The cursor is the last plan id of the previous page (a UUID); empty is none, as on
    // every other list (a stateful fuzzer found `cursor=` refused here alone).
    let cursor = super::common::uuid_cursor(params.cursor.as_deref())?;
    let rows = crate::db::long_jobs::list_mode_plans(&state.db.reader, cursor, limit + 1).await?;
    let more = rows.len() as i64 > limit;
    let items: Vec<ModePlanItem> = rows
        .into_iter()
        .take(limit as usize)
        .map(|row| {
            let request: Value = serde_json::from_str(&row.request).unwrap_or(Value::Null);
            ModePlanItem {
                id: row.id,
                status: row.status,
                created_at: row.created_at,
                precision: request["precision"].as_f64(),
                maneuverability: request["maneuverability"].as_f64(),
                architecture: crate::model::Robot::from_json(&request["robot"])
                    .ok()
                    .map(|r| r.architecture.as_str().to_string()),
                segments: request["trajectory"]["segments"].as_array().map(Vec::len),
            }
        })
        .collect();
    let next_cursor = if more {
        items.last().map(|i| i.id.clone())
    } else {
        None
    };
    Ok(Json(ModePlanPage { items, next_cursor }))
}

/// A stored mode plan.
#[utoipa::path(get, path = "/api/mode-plans/{id}", tag = "decisions", params(("id" = String, Path, description = "Mode plan id")),
    responses((status = 200, description = "The plan once done; before, `{id, status, progress, attempts, created_at, started_at, finished_at, error}`", body = Object), (status = 404, body = ErrorBody)))]
pub async fn get_mode_plan(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>> {
    long_job_view(&state, MODE_PLAN, "mode plan", &id).await
}

/// Cancel a queued or running mode plan.
#[utoipa::path(post, path = "/api/mode-plans/{id}/cancel", tag = "decisions", params(("id" = String, Path, description = "Mode plan id")),
    responses((status = 202, description = "`{id, status: \"cancelled\"}`", body = Object),
              (status = 404, body = ErrorBody),
              (status = 409, description = "It had ended", body = ErrorBody)))]
pub async fn cancel_mode_plan(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response> {
    cancel_long_job(&state, MODE_PLAN, "mode plan", &id).await
}

/// Paper A's torque sizing (eq. 1-10 with P = τ·ω): forces, torques and power of one
/// operating point, to pick motors.
#[utoipa::path(post, path = "/api/sizing", tag = "decisions",
    request_body(content = Object, description = "`{mass_kg, wheel_mass_kg, wheel_radius_m, wheel_count, accel_m_s2, speed_m_s, mu}`"),
    responses((status = 200, description = "gravity_n, friction_n, inertia_n, ..., mechanical_power_w", body = Object), (status = 422, body = ErrorBody)))]
pub async fn post_sizing(ApiJson(body): ApiJson<SizingInput>) -> Result<Json<Value>> {
    let r = size(&body)?;
    Ok(Json(
        serde_json::to_value(r).map_err(|e| ApiError::Internal(e.into()))?,
    ))
}

/// `POST /api/plans/energy` (issue 27, MODEL.md 11).
#[derive(Debug, serde::Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct EnergyPlanBody {
    /// A bundled scenario: its robot and its trajectory's path, unless given.
    pub scenario: Option<String>,
    /// A robot document, or a catalogue robot's or bundled scenario's name.
    #[schema(value_type = Option<Object>)]
    pub robot: Option<Value>,
    #[schema(value_type = Option<Object>)]
    pub robot_overrides: Option<Value>,
    /// The path: a trajectory document whose segments' geometry is kept (its speed
    /// profiles are what the optimiser replaces). `trajectory` is accepted too.
    #[schema(value_type = Option<Object>)]
    pub path: Option<Value>,
    #[schema(value_type = Option<Object>)]
    pub trajectory: Option<Value>,
    /// `{v_max_m_s, a_max_m_s2, omega_max_rad_s, alpha_max_rad_s2, peak_current_a?, regeneration}`.
    #[schema(value_type = Option<Object>)]
    pub limits: Option<crate::optimal::EnergyLimits>,
    /// The time budget, s (default: none, the energy-optimal T*).
    pub time_s: Option<f64>,
    /// `{"points": n}`: the energy-time front from the fastest feasible time to T*.
    #[schema(value_type = Option<Object>)]
    pub front: Option<FrontSpec>,
    pub friction: Option<crate::model::friction::FrictionModel>,
    pub sample_hz: Option<f64>,
    /// Check the optimum with the dynamic model (default true).
    pub dynamic_check: Option<bool>,
    /// `best` (default): a holonomic robot's heading per segment by least energy (held,
    /// or facing the direction of motion); `path`: the path's modes as given.
    #[schema(value_type = Option<String>)]
    pub heading: Option<crate::optimal::HeadingChoice>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrontSpec {
    pub points: usize,
}

/// Queue an energy-optimal plan: each robot's least bus energy on a path within a time,
/// the profile that reaches it, the energy-time front (MODEL.md 11).
#[utoipa::path(post, path = "/api/plans/energy", tag = "decisions", request_body = EnergyPlanBody, params(JobParams),
    responses((status = 201, description = "With `wait=true` (default): the plan `{id, status, energy_j, time_s, papers_estimate_j, t_star_s, fastest_s, trajectory, baseline: {energy_j, time_s}, saving_pct, front: [{time_s, energy_j}], dynamic_check, warnings}`", body = Object),
              (status = 202, description = "With `wait=false`: queued; follow `GET /api/plans/energy/{id}`", body = Created),
              (status = 404, description = "Unknown scenario (`details.path` = `scenario`)", body = ErrorBody),
              (status = 422, description = "A bad document, or a time below the fastest feasible (the message names the binding limit)", body = ErrorBody),
              (status = 429, body = ErrorBody)))]
pub async fn post_energy_plan(
    State(state): State<AppState>,
    Params(params): Params<JobParams>,
    ApiJson(body): ApiJson<EnergyPlanBody>,
) -> Result<Response> {
    let scenario = match &body.scenario {
        Some(name) => Some(super::common::find_scenario(name, "scenario")?),
        None => None,
    };
    let robot = crate::run_request::requested_robot(
        body.robot.as_ref(),
        body.robot_overrides.as_ref(),
        scenario.as_ref().map(|s| &s.robot),
    )?
    .ok_or_else(|| {
        ApiError::invalid(
            "robot",
            "give a `robot` (a document or a catalogue name) or a `scenario`",
        )
    })?;
    let path = match (&body.path, &body.trajectory, &scenario) {
        (Some(p), _, _) | (None, Some(p), _) => p.clone(),
        (None, None, Some(s)) => s.trajectory.clone(),
        (None, None, None) => {
            return Err(ApiError::invalid(
                "path",
                "give a `path` (a trajectory document) or a `scenario`",
            ));
        }
    };
    if let Some(t) = body.time_s
        && !(t.is_finite() && t > 0.0 && t <= 1e6)
    {
        return Err(ApiError::invalid(
            "time_s",
            format!("must be a finite time in (0, 1e6] s, got {t}"),
        ));
    }
    if let Some(f) = &body.front
        && !(2..=200).contains(&f.points)
    {
        return Err(ApiError::invalid(
            "front.points",
            format!("give 2 to 200 points, got {}", f.points),
        ));
    }
    let request = crate::optimal::PlanRequest {
        robot,
        path,
        limits: body.limits,
        time_s: body.time_s,
        front_points: body.front.as_ref().map(|f| f.points),
        friction: body.friction.or(scenario.as_ref().and_then(|s| s.friction)),
        sample_hz: body.sample_hz,
        dynamic_check: body.dynamic_check,
        heading: body.heading,
    };
    // The documents are checked now: a bad robot or path is a 422 here, not a failed job.
    crate::simulation::prepare(&crate::simulation::SimRequest {
        robot: request.robot.clone(),
        trajectory: request.path.clone(),
        model: None,
        friction: request.friction,
        supply_v: None,
        sample_hz: Some(request.sample_hz.unwrap_or(1000.0)),
        mode: None,
        dynamic: None,
    })?;
    let stored_request =
        serde_json::to_string(&request).map_err(|e| ApiError::Internal(e.into()))?;
    queue_long_job(
        &state,
        crate::db::long_jobs::ENERGY_PLAN,
        &stored_request,
        "/api/plans/energy",
        params.wait.unwrap_or(true),
    )
    .await
}

/// A stored energy plan: status and progress until it is done, then the plan.
#[utoipa::path(get, path = "/api/plans/energy/{id}", tag = "decisions", params(("id" = String, Path, description = "Energy plan id")),
    responses((status = 200, description = "The plan once done; before, `{id, status, progress, attempts, created_at, started_at, finished_at, error}`", body = Object), (status = 404, body = ErrorBody)))]
pub async fn get_energy_plan(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>> {
    long_job_view(
        &state,
        crate::db::long_jobs::ENERGY_PLAN,
        "energy plan",
        &id,
    )
    .await
}
