//! The scenario files of `scenarios/`, embedded in the binary so `simulate NAME` and the
//! service work from any directory. A scenario is a robot, a trajectory, the run options,
//! and the assumptions behind every value the source paper does not give.

use rust_embed::Embed;
use serde::{Deserialize, Serialize};

use crate::model::error::{ModelError, from_json_str};
use crate::model::friction::FrictionModel;
use crate::simulation::{ModelKind, SimRequest};

#[derive(Embed)]
#[folder = "../../scenarios/"]
struct Files;

/// A scenario file.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Default for a user's own file: the file name without `.json` (see `main.rs`).
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub title: String,
    /// Which paper, table or figure it reproduces (a user's own file may leave it out;
    /// the bundled files all give it, which a test checks).
    #[serde(default)]
    pub source: String,
    pub robot: serde_json::Value,
    pub trajectory: serde_json::Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelKind>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionModel>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supply_v: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_hz: Option<f64>,
    /// Settings of the dynamic model, used when the run asks for `model: dynamic`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic: Option<crate::model::dynamic::DynamicOptions>,
    /// JSON path → why the value there was chosen (for values the paper does not give).
    #[serde(default)]
    pub assumptions: serde_json::Map<String, serde_json::Value>,
    /// How the scenario's results compare with the paper's figures.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
}

impl Scenario {
    pub fn request(&self) -> SimRequest {
        SimRequest {
            robot: self.robot.clone(),
            trajectory: self.trajectory.clone(),
            model: self.model,
            friction: self.friction,
            supply_v: self.supply_v,
            sample_hz: self.sample_hz,
            mode: None,
            dynamic: self.dynamic,
        }
    }

    pub fn parse(text: &str) -> Result<Scenario, ModelError> {
        from_json_str(text)
    }
}

/// Every bundled scenario, sorted by name. A bundled file that does not parse is a bug
/// that the test suite catches; here it is skipped.
pub fn all() -> Vec<Scenario> {
    let mut out: Vec<Scenario> = Files::iter()
        .filter(|path| path.ends_with(".json"))
        .filter_map(|path| Files::get(&path))
        .filter_map(|file| {
            std::str::from_utf8(&file.data)
                .ok()
                .and_then(|t| Scenario::parse(t).ok())
        })
        .collect();
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}

/// The names of the bundled scenario files (without `.json`), parsed or not.
pub fn file_names() -> Vec<String> {
    let mut names: Vec<String> = Files::iter()
        .filter(|p| p.ends_with(".json"))
        .map(|p| p.trim_end_matches(".json").to_string())
        .collect();
    names.sort();
    names
}

/// The raw text of a bundled scenario file.
pub fn raw(name: &str) -> Option<String> {
    Files::get(&format!("{name}.json")).and_then(|f| String::from_utf8(f.data.into_owned()).ok())
}

/// A bundled scenario by name.
pub fn find(name: &str) -> Option<Scenario> {
    raw(name).and_then(|t| Scenario::parse(&t).ok())
}
