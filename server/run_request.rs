//! A run request, as runs, comparisons and sweeps queue it: the body of `POST /api/runs`
//! (a bundled scenario and/or inline documents, plus overrides), resolved against the
//! scenario, checked by the core before anything is stored, and stored with the run.
//! Below the routes: every route that queues runs calls this, none calls another route.

use std::collections::HashMap;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa::ToSchema;

use crate::error::{ApiError, Result};
use crate::model::error::ModelError;
use crate::model::friction::FrictionModel;
use crate::model::limits::Label;
use crate::model::trajectory::DrivingMode;
use crate::scenarios::{self, Scenario};
use crate::simulation::{self, ModelKind, SimRequest};

/// The bundled scenarios, parsed once.
fn bundled() -> &'static HashMap<String, Scenario> {
    static SCENARIOS: OnceLock<HashMap<String, Scenario>> = OnceLock::new();
    SCENARIOS.get_or_init(|| {
        scenarios::all()
            .into_iter()
            .map(|s| (s.name.clone(), s))
            .collect()
    })
}

/// A bundled scenario by name: 404 `unknown_scenario` at `path`, with the known names.
pub fn find_scenario(name: &str, path: &str) -> Result<Scenario> {
    bundled()
        .get(name)
        .cloned()
        .ok_or_else(|| ApiError::NotFound {
            code: "unknown_scenario",
            message: format!("no bundled scenario named `{name}`"),
            details: json!({ "path": path, "name": name, "known": scenarios::file_names() }),
        })
}

/// `POST /api/runs`: a bundled scenario, or an inline robot and trajectory, plus overrides.
/// With both, the inline documents replace the scenario's.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateRun {
    /// A bundled scenario's name (`GET /api/scenarios`).
    pub scenario: Option<String>,
    /// A robot document (README: Documents), or the name of a catalogue robot
    /// (`GET /api/robots`) or bundled scenario.
    #[schema(value_type = Option<Object>)]
    pub robot: Option<Value>,
    /// Fields of the robot document to replace (a JSON merge patch), for a named robot.
    #[schema(value_type = Option<Object>)]
    pub robot_overrides: Option<Value>,
    /// A trajectory document.
    #[schema(value_type = Option<Object>)]
    pub trajectory: Option<Value>,
    #[schema(value_type = Option<crate::schemas::ModelKindSchema>)]
    pub model: Option<ModelKind>,
    #[schema(value_type = Option<crate::schemas::FrictionSchema>)]
    pub friction: Option<FrictionModel>,
    /// Supply voltage, V (default: the robot's).
    pub supply_v: Option<f64>,
    /// Sampling rate, Hz (default 1000).
    pub sample_hz: Option<f64>,
    /// Replaces the trajectory's driving mode.
    #[schema(value_type = Option<crate::schemas::DrivingModeSchema>)]
    pub mode: Option<DrivingMode>,
    /// A free label to filter runs by (at most 200 characters).
    #[schema(value_type = Option<String>)]
    pub label: Option<Label>,
    /// Settings of the dynamic model (control, reference, supply, step; MODEL.md 5);
    /// replaces the scenario's. Ignored by the quasi-static model.
    #[schema(value_type = Option<Object>)]
    pub dynamic: Option<crate::model::dynamic::DynamicOptions>,
}

/// The request as stored with the run: the resolved simulation request, the scenario it
/// came from and the label.
#[derive(Debug, Serialize)]
pub struct StoredRequest<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scenario: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label: Option<&'a str>,
    #[serde(flatten)]
    pub sim: &'a SimRequest,
}

/// The robot a request names (issue 26): its `robot` (a document, or the name of a
/// catalogue robot or bundled scenario), else its scenario's, with `robot_overrides`
/// merged in and a catalogue motor expanded. `None` when neither is given; overrides
/// without a robot are a 422.
pub fn requested_robot(
    robot: Option<&Value>,
    overrides: Option<&Value>,
    scenario_robot: Option<&Value>,
) -> Result<Option<Value>> {
    match (robot.or(scenario_robot), overrides) {
        (Some(robot), overrides) => Ok(Some(crate::catalogue::resolve_robot(
            robot, overrides, "robot",
        )?)),
        (None, Some(_)) => Err(ApiError::invalid(
            "robot_overrides",
            "give the robot they apply to (`robot` or `scenario`)",
        )),
        (None, None) => Ok(None),
    }
}

/// Resolves a body to a simulation request: the scenario's documents and options, then the
/// body's. 404 for an unknown scenario, 422 for missing documents.
pub fn resolve(body: &CreateRun) -> Result<SimRequest> {
    let mut request = match &body.scenario {
        Some(name) => find_scenario(name, "scenario")?.request(),
        None => SimRequest {
            robot: Value::Null,
            trajectory: Value::Null,
            model: None,
            friction: None,
            supply_v: None,
            sample_hz: None,
            mode: None,
            dynamic: None,
        },
    };
    let scenario_robot = (!request.robot.is_null()).then_some(&request.robot);
    if let Some(robot) = requested_robot(
        body.robot.as_ref(),
        body.robot_overrides.as_ref(),
        scenario_robot,
    )? {
        request.robot = robot;
    }
    if let Some(trajectory) = &body.trajectory {
        request.trajectory = trajectory.clone();
    }
    if request.robot.is_null() {
        return Err(ApiError::invalid(
            "robot",
            "give a `scenario` name or a `robot` document",
        ));
    }
    if request.trajectory.is_null() {
        return Err(ApiError::invalid(
            "trajectory",
            "give a `scenario` name or a `trajectory` document",
        ));
    }
    request.model = body.model.or(request.model);
    request.friction = body.friction.or(request.friction);
    request.supply_v = body.supply_v.or(request.supply_v);
    request.sample_hz = body.sample_hz.or(request.sample_hz);
    request.mode = body.mode.or(request.mode);
    if body.dynamic.is_some() {
        request.dynamic = body.dynamic;
    }
    Ok(request)
}

/// Everything the core can check before running: the documents, the overrides, and that
/// the robot can drive the trajectory (a skid-steer robot cannot move sideways).
pub fn validate(request: &SimRequest) -> std::result::Result<simulation::Prepared, ModelError> {
    let prepared = simulation::prepare(request)?;
    crate::model::quasistatic::check_drivable(&prepared.robot, &prepared.trajectory).map_err(
        |e| {
            if e.path().starts_with("trajectory") {
                e
            } else {
                e.prefixed("trajectory")
            }
        },
    )?;
    Ok(prepared)
}

/// The memory a run's series needs, bytes (an estimate made before it is queued): each
/// sample holds `t, x, y, θ`, per motor ω, τ and I, the total power, and for the dynamic
/// model the reference pose and the bus voltage; twice, for the computed series and its
/// encoded copy.
pub fn estimated_bytes(prepared: &simulation::Prepared) -> u64 {
    let samples = prepared.trajectory.sample_count(prepared.sample_hz) as u64;
    let motors = prepared.robot.wheel_count() as u64;
    let dynamic = if prepared.model == ModelKind::Dynamic {
        4
    } else {
        0
    };
    let columns = 5 + 3 * motors + dynamic;
    samples.saturating_mul(columns).saturating_mul(8 * 2)
}

/// 422 `over_memory_budget` at `sample_hz` when a run needs more than the server's
/// per-job memory budget (`--job-memory-limit-mb`).
pub fn check_memory(prepared: &simulation::Prepared, limit_mb: f64) -> Result<()> {
    let need = estimated_bytes(prepared);
    let limit = (limit_mb.max(0.0) * 1024.0 * 1024.0) as u64;
    if need <= limit {
        return Ok(());
    }
    let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
    Err(ApiError::Invalid {
        code: "over_memory_budget",
        message: format!(
            "sample_hz: this run needs about {:.0} MiB for its series, more than the \
             server's {limit_mb} MiB per job (--job-memory-limit-mb); lower sample_hz or \
             shorten the path",
            mib(need)
        ),
        details: json!({
            "path": "sample_hz",
            "estimated_bytes": need,
            "limit_bytes": limit,
        }),
    })
}
