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
use crate::model::robot::Robot;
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
    pub model: Option<ModelKind>,
    pub friction: Option<FrictionModel>,
    /// Supply voltage, V (default: the robot's).
    pub supply_v: Option<f64>,
    /// Sampling rate, Hz (default 1000).
    pub sample_hz: Option<f64>,
    /// Replaces the trajectory's driving mode.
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
    simulation::validate(request)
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

/// `POST /api/comparisons`: one trajectory, several robots and modes, each a run.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateComparison {
    /// The trajectory document (or give `scenario`).
    #[schema(value_type = Option<Object>)]
    pub trajectory: Option<Value>,
    /// A bundled scenario whose trajectory (and model, friction, sample rate) to use.
    pub scenario: Option<String>,
    /// Robot documents or bundled scenario names (whose robot, model and friction are used).
    #[schema(value_type = Vec<Object>)]
    pub robots: Vec<Value>,
    /// Driving modes to try; default: the trajectory's (`differential` for a
    /// non-holonomic robot).
    pub modes: Option<Vec<DrivingMode>>,
    pub supply_v: Option<f64>,
    pub sample_hz: Option<f64>,
    pub model: Option<ModelKind>,
    pub friction: Option<FrictionModel>,
    #[schema(value_type = Option<String>)]
    pub label: Option<Label>,
}

/// One run of a comparison: which robot, its architecture and mode, and its request.
pub struct Planned {
    pub robot: String,
    pub architecture: String,
    pub mode: DrivingMode,
    pub request: SimRequest,
}

/// Plans the runs of a comparison (`POST /api/comparisons`): one per robot and mode; 404 for an unknown scenario, 422 for a bad document or
/// a robot that can drive none of the modes.
pub fn plan_comparison(body: &CreateComparison, memory_limit_mb: f64) -> Result<Vec<Planned>> {
    if body.robots.is_empty() {
        return Err(ApiError::invalid("robots", "give at least one robot"));
    }
    if body.robots.len() > 64 {
        return Err(ApiError::invalid("robots", "at most 64 robots"));
    }
    let base = body
        .scenario
        .as_deref()
        .map(|n| find_scenario(n, "scenario"))
        .transpose()?;
    let trajectory = body
        .trajectory
        .clone()
        .or_else(|| base.as_ref().map(|s| s.trajectory.clone()))
        .ok_or_else(|| {
            ApiError::invalid(
                "trajectory",
                "give a `trajectory` document or a `scenario` name",
            )
        })?;
    let trajectory_mode: DrivingMode = trajectory
        .get("mode")
        .cloned()
        .map(serde_json::from_value)
        .transpose()
        .map_err(|e| ApiError::invalid("trajectory.mode", e.to_string()))?
        .unwrap_or_default();
    if let Some(modes) = &body.modes
        && modes.is_empty()
    {
        return Err(ApiError::invalid(
            "modes",
            "give at least one mode, or leave `modes` out",
        ));
    }
    let mut planned = Vec::new();
    for (i, robot_ref) in body.robots.iter().enumerate() {
        let path = format!("robots[{i}]");
        let (name, doc, robot_scenario) = match robot_ref {
            Value::String(name) => {
                let s = find_scenario(name, &path)?;
                (name.clone(), s.robot.clone(), Some(s))
            }
            Value::Object(obj) => {
                let name = obj
                    .get("name")
                    .and_then(Value::as_str)
                    .map(str::to_string)
                    .unwrap_or_else(|| path.clone());
                (name, robot_ref.clone(), None)
            }
            _ => {
                return Err(ApiError::invalid(
                    &path,
                    "must be a robot document or a scenario name",
                ));
            }
        };
        let robot = Robot::from_json(&doc).map_err(|e| ApiError::from(e.prefixed(&path)))?;
        let modes: Vec<DrivingMode> = match (&body.modes, robot.is_holonomic()) {
            (None, true) => vec![trajectory_mode],
            (None, false) => vec![DrivingMode::Differential],
            (Some(modes), true) => modes.clone(),
            (Some(modes), false) => modes
                .iter()
                .copied()
                .filter(|m| *m == DrivingMode::Differential)
                .collect(),
        };
        if modes.is_empty() {
            return Err(ApiError::invalid(
                &path,
                format!(
                    "this {} robot is not holonomic and drives only in `differential` mode, which `modes` leaves out",
                    robot.architecture.as_str()
                ),
            ));
        }
        let option = |f: fn(&crate::scenarios::Scenario) -> Option<f64>| {
            base.as_ref()
                .and_then(f)
                .or_else(|| robot_scenario.as_ref().and_then(f))
        };
        for mode in modes {
            let request = SimRequest {
                robot: doc.clone(),
                trajectory: trajectory.clone(),
                model: body
                    .model
                    .or(base.as_ref().and_then(|s| s.model))
                    .or(robot_scenario.as_ref().and_then(|s| s.model)),
                friction: body
                    .friction
                    .or(base.as_ref().and_then(|s| s.friction))
                    .or(robot_scenario.as_ref().and_then(|s| s.friction)),
                supply_v: body.supply_v.or(option(|s| s.supply_v)),
                sample_hz: body.sample_hz.or(option(|s| s.sample_hz)),
                mode: Some(mode),
                dynamic: base
                    .as_ref()
                    .and_then(|s| s.dynamic)
                    .or(robot_scenario.as_ref().and_then(|s| s.dynamic)),
            };
            let prepared = validate(&request).map_err(|e| ApiError::from(reroot(e, &path)))?;
            check_memory(&prepared, memory_limit_mb).map_err(|e| e.prefixed(&path))?;
            planned.push(Planned {
                robot: name.clone(),
                architecture: robot.architecture.as_str().to_string(),
                mode,
                request,
            });
        }
    }
    Ok(planned)
}

/// A `robot.…` path of a per-run error becomes `robots[i].…`.
fn reroot(e: ModelError, robot_path: &str) -> ModelError {
    let fix = |p: String| match p.strip_prefix("robot") {
        Some(rest) if rest.is_empty() || rest.starts_with('.') || rest.starts_with('[') => {
            format!("{robot_path}{rest}")
        }
        _ => p,
    };
    match e {
        ModelError::Parse { path, message } => ModelError::Parse {
            path: fix(path),
            message,
        },
        ModelError::NotDrivable { path, message } => ModelError::NotDrivable {
            path: fix(path),
            message,
        },
        ModelError::Invalid(errors) => ModelError::Invalid(
            errors
                .into_iter()
                .map(|mut f| {
                    f.path = fix(f.path);
                    f
                })
                .collect(),
        ),
    }
}
