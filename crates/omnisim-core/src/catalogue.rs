//! The catalogue of real robots and motors (issue 26), embedded from `catalogue/`: each
//! value with its source (a data sheet, a manual, a ROS description, a paper) or marked
//! as derived or a guess, and for the guesses a prior that calibration can use (MODEL.md
//! 10). `catalogue/SOURCES.md` says what was sourced and what could not be reached.
//!
//! A request names a catalogue robot as it names a bundled scenario's (`"robot":
//! "turtlebot3-burger"`), with `robot_overrides` for any field; a robot document names a
//! catalogue motor with `"motor": {"catalogue": "robotis-xl430-w250"}` (its own fields
//! override the catalogue's). Pure: no web or database types.

use rust_embed::Embed;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::model::error::{ModelError, from_json_str};

#[derive(Embed)]
#[folder = "../../catalogue/"]
struct Files;

/// Where one value of a catalogue entry comes from.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Source {
    /// The dotted path of the value in the robot (or motor) document.
    pub path: String,
    pub value: f64,
    /// `data sheet`, `manual`, `paper`, `ROS description`, `derived` or `guess`.
    pub kind: String,
    /// The document's title and URL.
    pub source: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// A catalogue robot: `GET /api/robots` lists them.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CatalogueRobot {
    pub name: String,
    pub title: String,
    /// `omni`, `mecanum` or `differential`.
    pub architecture: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
    /// A robot document, ready to simulate.
    pub robot: Value,
    pub sources: Vec<Source>,
    /// Path → `{mean, sd, source}`: the uncertainty of a guessed or derived value, usable
    /// as a calibration prior.
    #[serde(default)]
    pub priors: serde_json::Map<String, Value>,
}

/// A catalogue motor and gearbox.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CatalogueMotor {
    pub name: String,
    pub title: String,
    /// The motor document's fields (MotorParams).
    pub motor: Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_current_a: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nominal_voltage_v: Option<f64>,
    pub sources: Vec<Source>,
    #[serde(default)]
    pub priors: serde_json::Map<String, Value>,
}

fn load<T: serde::de::DeserializeOwned>(prefix: &str) -> Vec<T> {
    let mut paths: Vec<String> = Files::iter()
        .filter(|p| p.starts_with(prefix) && p.ends_with(".json"))
        .map(|p| p.to_string())
        .collect();
    paths.sort();
    paths
        .iter()
        .filter_map(|p| Files::get(p))
        .filter_map(|f| {
            std::str::from_utf8(&f.data)
                .ok()
                .and_then(|t| from_json_str(t).ok())
        })
        .collect()
}

/// Every catalogue robot, sorted by name (a file that does not parse is a bug the tests
/// catch; here it is skipped).
pub fn robots() -> Vec<CatalogueRobot> {
    load("robots/")
}

pub fn motors() -> Vec<CatalogueMotor> {
    load("motors/")
}

/// One entry by name: the file `DIR/NAME.json` (an entry's file is named by its `name`,
/// which a test checks), so a lookup parses one file, not the catalogue.
fn find<T: serde::de::DeserializeOwned>(dir: &str, name: &str) -> Option<T> {
    if name.contains(['/', '\\']) {
        return None;
    }
    let file = Files::get(&format!("{dir}/{name}.json"))?;
    from_json_str(std::str::from_utf8(&file.data).ok()?).ok()
}

pub fn find_robot(name: &str) -> Option<CatalogueRobot> {
    find("robots", name)
}

pub fn find_motor(name: &str) -> Option<CatalogueMotor> {
    find("motors", name)
}

/// A robot document with `motor.catalogue` replaced by that motor's fields (the
/// document's own motor fields win, and `motor.name` becomes the catalogue name unless
/// given). Errors name `{path}.motor.catalogue`.
pub fn expand(robot: &Value, path: &str) -> Result<Value, ModelError> {
    let Some(name) = robot.get("motor").and_then(|m| m.get("catalogue")) else {
        return Ok(robot.clone());
    };
    let at = join(path, "motor.catalogue");
    let Some(name) = name.as_str() else {
        return Err(ModelError::invalid(at, "the name of a catalogue motor"));
    };
    let motor = find_motor(name).ok_or_else(|| {
        ModelError::invalid(
            &at,
            format!("no catalogue motor `{name}` (see GET /api/motors)"),
        )
    })?;
    let mut out = robot.clone();
    let mut fields = motor.motor.as_object().cloned().unwrap_or_default();
    if let Some(own) = robot.get("motor").and_then(Value::as_object) {
        for (k, v) in own {
            if k != "catalogue" {
                fields.insert(k.clone(), v.clone());
            }
        }
    }
    fields
        .entry("name".to_string())
        .or_insert_with(|| Value::String(motor.name.clone()));
    out["motor"] = Value::Object(fields);
    Ok(out)
}

/// The robot a request gives: a document, or the name of a catalogue robot or of a
/// bundled scenario (its robot), then `overrides` merged in (RFC 7386: objects merge,
/// anything else replaces, null removes), then its catalogue motor expanded.
pub fn resolve_robot(
    robot: &Value,
    overrides: Option<&Value>,
    path: &str,
) -> Result<Value, ModelError> {
    let mut doc = match robot {
        Value::String(name) => match find_robot(name) {
            Some(r) => r.robot,
            None => match crate::scenarios::find(name) {
                Some(s) => s.robot,
                None => {
                    return Err(ModelError::invalid(
                        path,
                        format!(
                            "no catalogue robot or bundled scenario `{name}` (see GET /api/robots and GET /api/scenarios)"
                        ),
                    ));
                }
            },
        },
        Value::Object(_) => robot.clone(),
        _ => {
            return Err(ModelError::invalid(
                path,
                "a robot document, or the name of a catalogue robot or bundled scenario",
            ));
        }
    };
    if let Some(patch) = overrides {
        if !patch.is_object() {
            return Err(ModelError::invalid(
                format!("{path}_overrides"),
                "an object of the robot document's fields to replace",
            ));
        }
        merge(&mut doc, patch);
    }
    expand(&doc, path)
}

/// JSON merge patch (RFC 7386).
fn merge(doc: &mut Value, patch: &Value) {
    match (doc, patch) {
        (Value::Object(d), Value::Object(p)) => {
            for (k, v) in p {
                if v.is_null() {
                    d.remove(k);
                } else {
                    merge(d.entry(k.clone()).or_insert(Value::Null), v);
                }
            }
        }
        (d, p) => *d = p.clone(),
    }
}

fn join(path: &str, field: &str) -> String {
    if path.is_empty() {
        field.to_string()
    } else {
        format!("{path}.{field}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn a_merge_patch_replaces_merges_and_removes() {
        let mut doc = json!({"a": 1, "b": {"c": 2, "d": 3}, "e": [1]});
        merge(
            &mut doc,
            &json!({"a": 5, "b": {"c": null, "x": 1}, "e": [2, 3]}),
        );
        assert_eq!(doc, json!({"a": 5, "b": {"d": 3, "x": 1}, "e": [2, 3]}));
    }
}
