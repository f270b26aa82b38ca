//! The documents of an energy plan (MODEL.md 11): what a request asks (`PlanRequest`,
//! its limits and heading choice) and what the answer says (`EnergyPlan`: the plan, the
//! baseline, the front, the dynamic check, the heading per segment and both profiles).

use serde::{Deserialize, Serialize};

use crate::model::friction::FrictionModel;
use crate::model::trajectory::DrivingMode;

/// The limits of MODEL.md 11.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergyLimits {
    pub v_max_m_s: f64,
    pub a_max_m_s2: f64,
    pub omega_max_rad_s: f64,
    pub alpha_max_rad_s2: f64,
    /// Each motor's |I| bound, A. Default: the motor's `current_limit_a` (none if absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_current_a: Option<f64>,
    /// Whether braking energy returns to the supply. With `limits` absent: the motor's
    /// `regeneration`.
    #[serde(default)]
    pub regeneration: bool,
}

/// An energy-optimal plan request.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    pub robot: serde_json::Value,
    /// A trajectory document: its segments' geometry and driving mode; its speed profiles
    /// are ignored (its limits are the default `limits`).
    pub path: serde_json::Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<EnergyLimits>,
    /// The time budget, s. Default: none (the plan takes T*).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// Points of the energy-time front, from the fastest feasible time to T*. Default 10.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front_points: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<FrictionModel>,
    /// Sampling of the commanded trajectory and of the evaluations, Hz. Default 1000.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_hz: Option<f64>,
    /// Whether to run the dynamic check. Default true.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic_check: Option<bool>,
    /// The heading along the path of a holonomic robot: `best` (default) chooses per
    /// segment between the path's heading held (mode `omni`) and the tangent heading
    /// (mode `differential`: turn in place to face the line, follow an arc's tangent) by
    /// least energy; `path` keeps the path's modes. A robot that is not holonomic has one
    /// way to drive: the path's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<HeadingChoice>,
}

/// How the heading (and with it the driving mode) of each segment is set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum HeadingChoice {
    /// Per segment, the heading of least energy (MODEL.md 11, second bullet).
    #[default]
    Best,
    /// The path's own modes and headings.
    Path,
}

/// The heading decision of a plan: the modes chosen per segment and every assignment tried.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadingReport {
    /// Per document segment, the driving mode of the plan (`omni`: heading held,
    /// `differential`: tangent heading).
    pub modes: Vec<DrivingMode>,
    /// Per document segment, the path's own mode.
    pub path_modes: Vec<DrivingMode>,
    /// Every assignment evaluated at the plan's budget, least energy first (an infeasible
    /// one, slower than the budget at its fastest, is left out).
    pub candidates: Vec<HeadingCandidate>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeadingCandidate {
    pub modes: Vec<DrivingMode>,
    pub energy_j: f64,
    pub time_s: f64,
}

/// The section-6 trapezoid at the plan's time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Baseline {
    pub energy_j: f64,
    pub time_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrontPoint {
    pub time_s: f64,
    pub energy_j: f64,
}

/// The plan run through the dynamic model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DynamicCheck {
    /// `supply.bus_energy_j` of the dynamic run, J.
    pub energy_j: f64,
    /// (dynamic − quasi-static) / quasi-static · 100.
    pub deviation_pct: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergyPlan {
    /// Bus energy of the plan (MODEL.md 5), quasi-static, J.
    pub energy_j: f64,
    pub time_s: f64,
    /// The papers' `U Σ ∫|I| dt` of the same plan, J (reported, never optimised).
    pub papers_estimate_j: f64,
    /// The energy-optimal total time (no budget), s.
    pub t_star_s: f64,
    /// The fastest feasible total time within the limits, s.
    pub fastest_s: f64,
    /// The plan as a commanded trajectory (MODEL.md 6), as `POST /api/runs` accepts it.
    pub trajectory: serde_json::Value,
    pub baseline: Baseline,
    /// (E_base − E_opt) / E_base · 100.
    pub saving_pct: f64,
    pub front: Vec<FrontPoint>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic_check: Option<DynamicCheck>,
    /// How the heading was chosen (holonomic robots; absent with `heading: path`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<HeadingReport>,
    /// The plan and the baseline as the quasi-static model runs them, thinned for a page:
    /// speed, pose and each motor's current and bus power.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profiles: Option<PlanProfiles>,
    pub warnings: Vec<String>,
}

/// Most samples of each profile in [`EnergyPlan::profiles`].
pub const PROFILE_POINTS: usize = 600;

/// The plan and the section-6 baseline side by side (for the dashboard, issue 27 item 5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanProfiles {
    /// The motors in column order (`current_a[k]`, `power_w[k]`).
    pub motors: Vec<String>,
    pub plan: ProfileSeries,
    pub baseline: ProfileSeries,
}

/// One profile's quasi-static run, every `stride`-th sample and the last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct ProfileSeries {
    pub t_s: Vec<f64>,
    /// |(vx, vy)| of the commanded twist, m/s.
    pub speed_m_s: Vec<f64>,
    pub omega_rad_s: Vec<f64>,
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    pub theta_rad: Vec<f64>,
    /// Per motor, the current, A.
    pub current_a: Vec<Vec<f64>>,
    /// Per motor, the bus power `Ke φ̇ I + R I²` (MODEL.md 5; clipped at 0 without
    /// regeneration, as the energy is), W.
    pub power_w: Vec<Vec<f64>>,
}

/// Most points a front may ask for.
pub const MAX_FRONT_POINTS: usize = 200;
/// Default points of the front.
pub const DEFAULT_FRONT_POINTS: usize = 10;
