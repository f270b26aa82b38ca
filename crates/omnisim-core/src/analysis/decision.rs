//! Paper B's driving-mode decision (MODEL.md section 8): the fuzzy system's two outputs,
//! a recommendation, and how strongly each rule fired.

use serde::{Deserialize, Serialize};

use super::fuzzy::{Firing, FuzzySystem};
use crate::model::error::ModelError;

/// The recommendation is `undecided` when the two outputs differ by less than this.
pub const DEFAULT_MARGIN: f64 = 0.05;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Recommendation {
    Omni,
    Differential,
    Undecided,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Decision {
    /// Crisp differential_drive output in [0, 1]; null when no rule fired for it.
    pub differential_drive: Option<f64>,
    /// Crisp omni_drive output in [0, 1]; null when no rule fired for it.
    pub omni_drive: Option<f64>,
    pub recommendation: Recommendation,
    /// The margin the recommendation used.
    pub margin: f64,
    pub rules: Vec<Firing>,
    /// Why the recommendation is what it is, when that is not obvious.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// Runs `system` on named crisp inputs; inputs outside a variable's universe are an error
/// naming the input (not a clamp).
pub fn decide(
    system: &FuzzySystem,
    inputs: &[(String, f64)],
    margin: f64,
) -> Result<Decision, ModelError> {
    if !(margin.is_finite() && margin >= 0.0) {
        return Err(ModelError::invalid(
            "margin",
            format!("must be a finite number ≥ 0, got {margin}"),
        ));
    }
    let values = system.check_inputs(inputs)?;
    let inference = system.infer(&values);
    let output = |name: &str| {
        inference
            .outputs
            .iter()
            .find(|(n, _)| n == name)
            .and_then(|(_, v)| *v)
    };
    let differential_drive = output("differential_drive");
    let omni_drive = output("omni_drive");
    let mut notes = Vec::new();
    let recommendation = match (differential_drive, omni_drive) {
        (Some(d), Some(o)) if (o - d).abs() < margin => {
            notes.push(format!(
                "the outputs differ by {:.3}, less than the margin {margin}",
                (o - d).abs()
            ));
            Recommendation::Undecided
        }
        (Some(d), Some(o)) => {
            if o > d {
                Recommendation::Omni
            } else {
                Recommendation::Differential
            }
        }
        (d, o) => {
            for (name, value) in [("differential_drive", d), ("omni_drive", o)] {
                if value.is_none() {
                    notes.push(format!("no rule fired for {name}: its value is undefined"));
                }
            }
            Recommendation::Undecided
        }
    };
    Ok(Decision {
        differential_drive,
        omni_drive,
        recommendation,
        margin,
        rules: inference.rules,
        notes,
    })
}
