//! Paper B's analysis over HTTP (issue 6, API.md "Decisions"): the cost of a finished
//! run, the fuzzy driving-mode decision and its default system, the per-segment mode
//! planner, and paper A's torque sizing.

use axum::Json;
use axum::extract::{Path, State};
use axum::http::StatusCode;
use serde::Deserialize;
use serde_json::{Value, json};
use utoipa::ToSchema;

use crate::analysis::cost::{CostForm, CostWeights, cost};
use crate::analysis::decision::{DEFAULT_MARGIN, decide};
use crate::analysis::fuzzy::FuzzySystem;
use crate::error::{ApiError, ErrorBody, Result};
use crate::jobs::pool::Budgeted;
use crate::model::sizing::{SizingInput, size};
use crate::planning::{ModePlanRequest, plan_watched};
use crate::routes::ApiJson;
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
    responses((status = 200, description = "`{value, terms: {current, rotations, time_s}, weights, form}`", body = Object),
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
    let s = load_done_series(&state, &body.run_id, "run_id").await?;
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
    /// Replaces paper B's fuzzy system (same shape as `GET /api/decisions/system`).
    #[serde(default)]
    #[schema(value_type = Object)]
    pub system: Option<Value>,
    /// The recommendation is `undecided` when the outputs differ by less (default 0.05).
    #[serde(default)]
    pub margin: Option<f64>,
}

/// The fuzzy driving-mode decision (MODEL.md 8): both outputs, the recommendation and
/// each rule's firing strength. Inputs outside their universe are a 422, not a clamp.
#[utoipa::path(post, path = "/api/decisions", tag = "decisions", request_body = DecisionRequest,
    responses((status = 200, description = "`{differential_drive, omni_drive, recommendation, margin, rules: [{id, strength}]}`", body = Object),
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
    responses((status = 200, description = "The default Mamdani system", body = Object)))]
pub async fn get_system() -> Json<FuzzySystem> {
    Json(FuzzySystem::paper_b())
}

#[derive(Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ModePlanBody {
    /// A bundled scenario for robot and trajectory (or give both).
    pub scenario: Option<String>,
    #[schema(value_type = Object)]
    pub robot: Option<Value>,
    #[schema(value_type = Object)]
    pub trajectory: Option<Value>,
    pub precision: f64,
    pub maneuverability: f64,
    #[schema(value_type = String)]
    pub friction: Option<crate::model::FrictionModel>,
    pub supply_v: Option<f64>,
    pub sample_hz: Option<f64>,
    #[schema(value_type = Object)]
    pub weights: Option<CostWeights>,
    #[schema(value_type = Object)]
    pub system: Option<Value>,
    pub margin: Option<f64>,
}

/// Plans the driving mode segment by segment (issue 6) on the simulation threads and
/// stores the plan: per-segment table, the mixed-mode trajectory, and the pure plans.
#[utoipa::path(post, path = "/api/mode-plans", tag = "decisions", request_body = ModePlanBody,
    responses((status = 201, description = "`{id, segments, plans: {differential, omni, mixed}, mixed_trajectory, ...}`", body = Object),
              (status = 404, description = "Unknown scenario", body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn post_mode_plan(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<ModePlanBody>,
) -> Result<(StatusCode, Json<Value>)> {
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
    // On the long-work thread, within the time budget, stopped if the client goes away.
    let budget = state.config.job_time_limit();
    let result = match state
        .queue
        .heavy
        .run_budgeted(budget, move |watch| plan_watched(&request, |_| {}, watch))
        .await
        .map_err(|e| ApiError::Internal(e.into()))?
    {
        Budgeted::Done(Ok(Some(plan))) => plan,
        Budgeted::Done(Err(e)) => return Err(e.into()),
        Budgeted::Done(Ok(None)) | Budgeted::OverBudget => {
            return Err(ApiError::over_budget("mode plan", budget));
        }
    };
    let id = uuid::Uuid::now_v7().to_string();
    let mut v = serde_json::to_value(&result).map_err(|e| ApiError::Internal(e.into()))?;
    v["id"] = json!(id);
    let created_at = time::OffsetDateTime::now_utc()
        .format(&time::format_description::well_known::Rfc3339)
        .map_err(|e| ApiError::Internal(e.into()))?;
    sqlx::query("INSERT INTO mode_plans (id, created_at, request, plan) VALUES ($1, $2, $3, $4)")
        .bind(&id)
        .bind(&created_at)
        .bind(&stored_request)
        .bind(v.to_string())
        .execute(&state.db.writer)
        .await?;
    Ok((StatusCode::CREATED, Json(v)))
}

/// A stored mode plan.
#[utoipa::path(get, path = "/api/mode-plans/{id}", tag = "decisions", params(("id" = String, Path, description = "Mode plan id")),
    responses((status = 200, body = Object), (status = 404, body = ErrorBody)))]
pub async fn get_mode_plan(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>> {
    let row: Option<(String,)> = sqlx::query_as("SELECT plan FROM mode_plans WHERE id = $1")
        .bind(&id)
        .fetch_optional(&state.db.reader)
        .await?;
    let (plan,) = row.ok_or_else(|| ApiError::not_found("mode plan", &id))?;
    Ok(Json(
        serde_json::from_str(&plan).map_err(|e| ApiError::Internal(e.into()))?,
    ))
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
