//! The calibration request of API.md (`POST /api/calibrations`, `omnisim calibrate FILE`)
//! and its resolution into a [`Problem`]: robots and trajectories by document or by
//! bundled scenario name, logs through a loader the caller gives (the store for the
//! service, files for the CLI).

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::{
    Case, CaseData, FitOptions, MeasuredMeans, Objective, ObjectiveKind, ParameterSpec, Problem,
    Tie,
};
use crate::analysis::csvlog::ParsedLog;
use crate::model::dynamic::DynamicOptions;
use crate::model::error::ModelError;
use crate::model::friction::FrictionModel;
use crate::scenarios;
use crate::simulation::ModelKind;

/// One case as a request gives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseRequest {
    /// A stored measured log (the service).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment_id: Option<String>,
    /// A CSV file (the CLI only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_file: Option<String>,
    /// Published per-motor mean currents instead of a log.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured: Option<MeasuredMeans>,
    /// A robot document, or the name of a bundled scenario (its robot, and its trajectory,
    /// model, friction and sample rate unless given).
    pub robot: Value,
    /// Fields of the robot document to replace (a JSON merge patch).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot_overrides: Option<Value>,
    /// A trajectory document or a scenario name; default: the robot's scenario's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelKind>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionModel>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supply_v: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_hz: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic: Option<DynamicOptions>,
    /// A name for the case in the answer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Simulated with the fitted values but not fitted: a prediction (MODEL.md 10).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub holdout: bool,
}

/// `POST /api/calibrations`'s body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationRequest {
    pub cases: Vec<CaseRequest>,
    pub parameters: Vec<ParameterSpec>,
    /// `"A = B"`: robot path A follows B (`motor.ke_v_s_per_rad = motor.kt_nm_per_a`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ties: Vec<String>,
    #[serde(default = "default_objective")]
    pub objective: Objective,
    /// Model of every case that does not set its own (default: its scenario's, else
    /// quasi-static).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelKind>,
    /// Friction law of every case that does not set its own (default: its scenario's,
    /// else seed). One law for every case is what a joint fit of one floor needs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionModel>,
    #[serde(default)]
    pub options: FitOptions,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<crate::model::limits::Label>,
}

fn default_objective() -> Objective {
    Objective::Kind(ObjectiveKind::Waveform)
}

fn scenario(name: &str, path: &str) -> Result<scenarios::Scenario, ModelError> {
    scenarios::find(name).ok_or_else(|| {
        ModelError::invalid(
            path,
            format!("no bundled scenario `{name}` (see GET /api/scenarios)"),
        )
    })
}

impl CalibrationRequest {
    /// The experiments the cases name, with their JSON paths.
    pub fn experiment_ids(&self) -> Vec<(String, String)> {
        self.cases
            .iter()
            .enumerate()
            .filter_map(|(i, c)| {
                c.experiment_id
                    .clone()
                    .map(|id| (format!("cases[{i}].experiment_id"), id))
            })
            .collect()
    }

    /// Resolves scenarios and logs. `load(kind, name, path)` gives the log of an
    /// `experiment_id` (kind "experiment") or a `log_file` (kind "file").
    pub fn into_problem(
        &self,
        mut load: impl FnMut(&str, &str, &str) -> Result<ParsedLog, ModelError>,
    ) -> Result<Problem, ModelError> {
        let mut cases = Vec::new();
        for (i, c) in self.cases.iter().enumerate() {
            let at = |f: &str| format!("cases[{i}].{f}");
            // A bundled scenario brings its robot and its run options; a catalogue robot
            // (issue 26) its robot only.
            let (robot, from_scenario) = match &c.robot {
                Value::String(name) => match scenarios::find(name) {
                    Some(s) => (s.robot.clone(), Some(s)),
                    None => (
                        crate::catalogue::resolve_robot(&c.robot, None, &at("robot"))?,
                        None,
                    ),
                },
                Value::Object(_) => (c.robot.clone(), None),
                _ => {
                    return Err(ModelError::invalid(
                        at("robot"),
                        "a robot document, or the name of a catalogue robot or bundled scenario",
                    ));
                }
            };
            let robot =
                crate::catalogue::resolve_robot(&robot, c.robot_overrides.as_ref(), &at("robot"))?;
            let trajectory = match &c.trajectory {
                Some(Value::String(name)) => scenario(name, &at("trajectory"))?.trajectory,
                Some(t @ Value::Object(o)) => {
                    if o.contains_key("from_experiment") {
                        // The service resolves it before; a file on the command line has
                        // no store to take the log from.
                        return Err(ModelError::invalid(
                            at("trajectory.from_experiment"),
                            "a trajectory from a stored log is resolved by the service only: give the trajectory document",
                        ));
                    }
                    t.clone()
                }
                Some(_) => {
                    return Err(ModelError::invalid(
                        at("trajectory"),
                        "a trajectory document or a bundled scenario's name",
                    ));
                }
                None => match &from_scenario {
                    Some(s) => s.trajectory.clone(),
                    None => {
                        return Err(ModelError::invalid(
                            at("trajectory"),
                            "required when the robot is a document",
                        ));
                    }
                },
            };
            let sources = [
                c.experiment_id.is_some(),
                c.log_file.is_some(),
                c.measured.is_some(),
            ];
            if sources.iter().filter(|s| **s).count() != 1 {
                return Err(ModelError::invalid(
                    format!("cases[{i}]"),
                    "give exactly one of `experiment_id`, `log_file` and `measured`",
                ));
            }
            let data = if let Some(m) = &c.measured {
                CaseData::Means(m.clone())
            } else if let Some(id) = &c.experiment_id {
                CaseData::Log(Box::new(load("experiment", id, &at("experiment_id"))?))
            } else {
                let file = c.log_file.as_deref().unwrap_or_default();
                CaseData::Log(Box::new(load("file", file, &at("log_file"))?))
            };
            let scen = from_scenario.as_ref();
            cases.push(Case {
                name: c
                    .label
                    .clone()
                    .or_else(|| c.experiment_id.clone())
                    .or_else(|| c.log_file.clone())
                    .or_else(|| c.robot.as_str().map(str::to_string))
                    .unwrap_or_else(|| format!("case {i}")),
                experiment_id: c.experiment_id.clone(),
                robot,
                trajectory,
                model: c
                    .model
                    .or(self.model)
                    .or(scen.and_then(|s| s.model))
                    .unwrap_or_default(),
                friction: c
                    .friction
                    .or(self.friction)
                    .or(scen.and_then(|s| s.friction))
                    .unwrap_or_default(),
                supply_v: c.supply_v.or(scen.and_then(|s| s.supply_v)),
                sample_hz: c.sample_hz.or(scen.and_then(|s| s.sample_hz)),
                dynamic: c.dynamic.or(scen.and_then(|s| s.dynamic)),
                data,
                holdout: c.holdout,
            });
        }
        let mut ties = Vec::new();
        for (i, text) in self.ties.iter().enumerate() {
            ties.push(Tie::parse(text).ok_or_else(|| {
                ModelError::invalid(
                    format!("ties[{i}]"),
                    format!("`{text}`: write a tie as `target.path = source.path`"),
                )
            })?);
        }
        Ok(Problem {
            cases,
            parameters: self.parameters.clone(),
            ties,
            objective: self.objective,
            options: self.options,
        })
    }
}
