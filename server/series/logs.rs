//! A stored measured log as the routes read it back beyond its channels: what the parser
//! read (`ParseInfo`, stored with the experiment), the motor side labels and role map it
//! lends a validation, and a run's or a calibration's trajectory taken from its kept
//! columns (`trajectory.from_experiment`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa::ToSchema;

use super::SeriesStore;
use super::stored::KEPT_PREFIX;
use crate::analysis::csvlog::{ColumnInfo, ParsedLog};
use crate::db::experiments;
use crate::error::{ApiError, Result};

/// What the parser read, as stored with the experiment.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParseInfo {
    pub columns: BTreeMap<String, String>,
    pub channels: Vec<String>,
    pub units: Units,
    pub delimiter: String,
    pub decimal_comma: bool,
    pub warnings: Vec<String>,
    #[serde(default)]
    pub header_rows: Vec<Vec<String>>,
    #[serde(default)]
    pub column_info: Vec<ColumnInfo>,
    #[serde(default)]
    pub motor_labels: BTreeMap<usize, String>,
    /// Headers of the kept non-current columns (stored as `col:<header>` channels).
    #[serde(default)]
    pub kept_columns: Vec<String>,
}

/// The units the file was read in (converted to s and A).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema)]
pub struct Units {
    /// `s`, `ms`, `us`, `ns`, or `clock` for hh:mm:ss time stamps.
    pub time: String,
    /// `A`, `mA`, `µA`, or a scale in amperes per count (`0.01 A`).
    pub current: String,
}

/// A stored experiment's log with what its series does not hold: the side labels of its
/// motors (`{1: "left"}`) and the role → header map, from its parse info.
pub fn with_stored_roles(mut log: ParsedLog, row_parse: &str) -> ParsedLog {
    if let Ok(p) = serde_json::from_str::<ParseInfo>(row_parse) {
        log.motor_labels = p.motor_labels;
        log.columns = p.columns;
    }
    log
}

/// `trajectory: {"from_experiment": ID, "source", "columns", "gear_ratio"}` of a run
/// request (API.md Runs): the log's own motion.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FromExperiment {
    from_experiment: String,
    #[serde(default)]
    source: Option<String>,
    columns: BTreeMap<String, String>,
    #[serde(default)]
    gear_ratio: Option<f64>,
    /// The unit of per-motor speed columns when the log does not say (issue 26): a
    /// tangential speed (`m/s`, `mm/s`: converted with the wheel radius) or an angular
    /// rate (`rad/s`, `rpm`, `deg/s`). A unit the log states wins.
    #[serde(default)]
    speed_unit: Option<String>,
    /// Whether angular per-motor speeds are the wheel's (`wheel`) or the motor shaft's
    /// (`motor`, default: divided by the gear ratio). Tangential speeds are the wheel's.
    #[serde(default)]
    at: Option<String>,
}

/// A run trajectory from a stored log's kept columns (MODEL.md 6-7): the commanded twist
/// (`source: commanded_twist`, columns `vx`, `vy`, `omega`), or per-motor set-points or
/// speeds (`motor_setpoints` / `motor_speeds`, columns `M1`..`Mn`, one per wheel of
/// `robot`) through `q̇ = J φ̇ / G`. Units from the log's units row or headers. The
/// commanded series starts at t = 0 at the log's first complete sample.
pub async fn trajectory_from_experiment(
    store: SeriesStore<'_>,
    doc: &Value,
    robot: Option<&Value>,
) -> Result<Value> {
    let spec: FromExperiment = serde_path_to_error::deserialize(doc.clone()).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." {
            "trajectory".to_string()
        } else {
            format!("trajectory.{path}")
        };
        ApiError::invalid(&path, e.inner().to_string())
    })?;
    let row = experiments::get(&store.db.reader, &spec.from_experiment)
        .await?
        .ok_or_else(|| ApiError::NotFound {
            code: "not_found",
            message: format!("no experiment with id `{}`", spec.from_experiment),
            details: json!({ "path": "trajectory.from_experiment", "id": spec.from_experiment }),
        })?;
    let info: ParseInfo = serde_json::from_str(&row.parse)
        .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("experiment parse")))?;
    let raw = experiments::load_raw(&store.db.reader, row.seq).await?;
    let stored = crate::db::codec::decode(raw)?;
    let robot = robot.cloned();
    let source = spec
        .source
        .as_deref()
        .unwrap_or("commanded_twist")
        .to_string();
    // The kept column a mapping names (long or short name) with its unit.
    let column = |role: &str, header: &str| -> Result<(Vec<f64>, Option<String>)> {
        let path = format!("trajectory.columns.{role}");
        let c = info
            .column_info
            .iter()
            .find(|c| {
                c.header.eq_ignore_ascii_case(header.trim())
                    || c.aliases
                        .iter()
                        .any(|a| a.eq_ignore_ascii_case(header.trim()))
            })
            .ok_or_else(|| ApiError::invalid(&path, format!("the log has no column `{header}`")))?;
        let name = format!("{KEPT_PREFIX}{}", c.header);
        let k = stored
            .names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| {
                ApiError::invalid(
                    &path,
                    format!(
                        "`{header}` is not a kept numeric column of the log (kept: {})",
                        info.kept_columns.join(", ")
                    ),
                )
            })?;
        Ok((stored.columns[k].clone(), c.unit.clone()))
    };
    let t_index = stored
        .names
        .iter()
        .position(|n| n == "t_s")
        .ok_or_else(|| ApiError::Internal(anyhow::anyhow!("a stored log without t_s")))?;
    let t = &stored.columns[t_index];
    use crate::analysis::logmotion;
    let samples = match source.as_str() {
        "commanded_twist" => {
            for key in spec.columns.keys() {
                if !["vx", "vy", "omega"].contains(&key.as_str()) {
                    return Err(ApiError::invalid(
                        &format!("trajectory.columns.{key}"),
                        "a commanded twist maps `vx`, `vy` and `omega`",
                    ));
                }
            }
            let mut got: BTreeMap<&str, (Vec<f64>, f64)> = BTreeMap::new();
            for (role, header) in &spec.columns {
                let (values, unit) = column(role, header)?;
                let scale = if role == "omega" {
                    logmotion::angular_scale(unit.as_deref())
                } else {
                    logmotion::linear_scale(unit.as_deref())
                }
                .map_err(|m| ApiError::invalid(&format!("trajectory.columns.{role}"), m))?;
                got.insert(role.as_str(), (values, scale));
            }
            let pick = |k: &str| got.get(k).map(|(v, s)| (v.as_slice(), *s));
            logmotion::commanded_twist(t, pick("vx"), pick("vy"), pick("omega"))
                .map_err(|m| ApiError::invalid("trajectory.columns", m))?
        }
        "motor_setpoints" | "motor_speeds" => {
            let robot = robot.ok_or_else(|| {
                ApiError::invalid("robot", "per-motor speeds need the robot document")
            })?;
            let robot = crate::catalogue::expand(&robot, "robot")?;
            let model = crate::model::robot::Robot::from_json(&robot)?;
            // One column per motor group (MODEL.md 1): a skid-steer robot with one motor
            // per side maps `M1`, `M2` (issue 26: a two-motor log of a four-wheel robot).
            let n = model.motor_count();
            let gear = spec
                .gear_ratio
                .or_else(|| robot["motor"]["gear_ratio"].as_f64())
                .unwrap_or(1.0);
            let at_wheel = match spec.at.as_deref() {
                None | Some("motor") => false,
                Some("wheel") => true,
                Some(other) => {
                    return Err(ApiError::invalid(
                        "trajectory.at",
                        format!("`{other}` is not `wheel` or `motor`"),
                    ));
                }
            };
            // Each motor's speed as the wheel rate of its wheels, rad/s.
            let mut group_rates = Vec::with_capacity(n);
            for (k, group) in model.motors.iter().enumerate() {
                let role = format!("M{}", k + 1);
                let path = format!("trajectory.columns.{role}");
                let header = spec.columns.get(&role).ok_or_else(|| {
                    ApiError::invalid(&path, format!("the robot has {n} motors: map M1..M{n}"))
                })?;
                let (values, unit) = column(&role, header)?;
                let unit = unit.or_else(|| spec.speed_unit.clone());
                let per_wheel = match logmotion::linear_scale(unit.as_deref()) {
                    // A tangential speed (m/s): over the wheel's radius, at the wheel.
                    Ok(s) if unit.is_some() => {
                        let r = model.wheels[group.wheels[0]].radius_m;
                        s / r
                    }
                    _ => {
                        let s = logmotion::angular_scale(unit.as_deref()).map_err(|e| {
                            ApiError::invalid(&path, format!("{e}, or a speed (m/s)"))
                        })?;
                        if at_wheel { s } else { s / gear }
                    }
                };
                group_rates.push(values.iter().map(|v| v * per_wheel).collect::<Vec<f64>>());
            }
            let wheel_of: Vec<usize> = (0..model.wheels.len())
                .map(|w| {
                    model
                        .motors
                        .iter()
                        .position(|g| g.wheels.contains(&w))
                        .unwrap_or(0)
                })
                .collect();
            let refs: Vec<&[f64]> = group_rates.iter().map(Vec::as_slice).collect();
            logmotion::twist_from_motor_speeds(t, &refs, 1.0, 1.0, |rates| {
                let wheel_rates: Vec<f64> = wheel_of.iter().map(|g| rates[*g]).collect();
                model.kinematics.body_twist(&wheel_rates)
            })
            .map_err(|m| ApiError::invalid("trajectory.gear_ratio", m))?
        }
        other => {
            return Err(ApiError::invalid(
                "trajectory.source",
                format!("`{other}` is not commanded_twist, motor_setpoints or motor_speeds"),
            ));
        }
    };
    Ok(json!({
        "commanded": samples
            .iter()
            .map(|[t, vx, vy, w]| json!({"t_s": t, "vx_m_s": vx, "vy_m_s": vy, "omega_rad_s": w}))
            .collect::<Vec<_>>()
    }))
}
