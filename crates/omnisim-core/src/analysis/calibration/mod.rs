//! Calibration (MODEL.md section 10): fit robot parameters (μ's, I0, R, Kt, b, the
//! validation lag, sensor offsets) to measured logs or published per-motor mean currents,
//! by Levenberg-Marquardt with steps projected onto the bounds, with the uncertainty of
//! every fitted value from the residual Jacobian at the optimum.
//!
//! Pure: the cases arrive parsed (robot documents, trajectories, [`ParsedLog`]s); nothing
//! here knows about the web server or the database. The service and the CLI build a
//! [`Problem`] and call [`calibrate`].

mod fit;
mod params;
mod request;
mod stats;

use crate::analysis::metrics::Balance;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use super::csvlog::ParsedLog;
use super::validation::{ValidationOptions, ValidationResult};
use crate::model::dynamic::DynamicOptions;
use crate::model::error::{Checker, ModelError};
use crate::model::friction::FrictionModel;
use crate::simulation::ModelKind;

pub use fit::{ResidualFunction, calibrate, precheck, precheck_sized};
use params::physical_floor;
pub use params::{apply_path, is_lag_path, offset_motor, read_path};
pub use request::{CalibrationRequest, CaseRequest};

/// What a fitted parameter belongs to (MODEL.md 10, "What is shared, and what belongs to
/// a part"): it is shared exactly between the cases that share that thing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BelongsTo {
    /// μr, μs: the floor a case's robot names (`"floor"` in the robot document), or one
    /// floor for every case that names none.
    Floor,
    /// I0, R, Kt, Ke, b, L, G: the robot's motor and gearbox (`motor.name`, else the
    /// motor document's values apart from the fitted ones).
    Motor,
    /// μroller and the wheel's viscous loss: the kind of wheel (`"wheel_type"` in the
    /// robot document, else its architecture: omni, mecanum, differential).
    WheelType,
    /// Mass, centre of mass, inertia, supply: the robot itself (its name, else its
    /// document).
    Robot,
    /// The lag and the sensor offsets: the log of each case.
    Case,
}

impl BelongsTo {
    pub fn as_str(self) -> &'static str {
        match self {
            BelongsTo::Floor => "floor",
            BelongsTo::Motor => "motor",
            BelongsTo::WheelType => "wheel_type",
            BelongsTo::Robot => "robot",
            BelongsTo::Case => "case",
        }
    }

    /// What a parameter path belongs to when the request does not say.
    pub fn of_path(path: &str) -> BelongsTo {
        if is_lag_path(path) || path.starts_with("offset.") {
            BelongsTo::Case
        } else if path.starts_with("motor.") {
            BelongsTo::Motor
        } else if matches!(path, "friction.mu_roller" | "friction.viscous_nm_s_per_rad") {
            BelongsTo::WheelType
        } else if path.starts_with("friction.") {
            BelongsTo::Floor
        } else {
            BelongsTo::Robot
        }
    }
}

/// A Gaussian prior on a parameter (a data sheet's value and its uncertainty): the term
/// `((p − mean) / sd)²` in the objective (maximum a posteriori, MODEL.md 10).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Prior {
    pub mean: f64,
    pub sd: f64,
    /// Where the value comes from (a data sheet, a catalogue entry), shown with it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
}

/// One parameter to fit, as the request names it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSpec {
    /// A numeric field of the robot document (`friction.mu_rolling`,
    /// `motor.no_load_current_a`, ...), `lag_s` (the delay of the log behind the model,
    /// MODEL.md 7) or `offset.M1`..`offset.Mn` (a sensor offset of a logged channel, A).
    pub path: String,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Start value; default: the robot document's value (the middle of the bounds when
    /// that is outside them or absent; for `lag_s` the lag the validation finds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    /// Shorthand: `true` one value for every case, `false` one per case. Default: what
    /// the parameter belongs to.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shared: Option<bool>,
    /// What the parameter belongs to; default from its path ([`BelongsTo::of_path`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub belongs_to: Option<BelongsTo>,
    /// An explicit group of case indices sharing one value (the other cases keep their
    /// documents' values).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<Vec<usize>>,
    /// A Gaussian prior.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<Prior>,
}

impl ParameterSpec {
    /// A parameter with its bounds and start, everything else by default.
    pub fn new(path: &str, min: f64, max: f64, start: Option<f64>) -> ParameterSpec {
        ParameterSpec {
            path: path.into(),
            min,
            max,
            start,
            shared: None,
            belongs_to: None,
            group: None,
            prior: None,
        }
    }
}

/// Per-motor mean |I| as papers publish them (paper C Tables 5-6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasuredMeans {
    /// One per motor, A.
    pub mean_abs_current_a: Vec<f64>,
    /// The stated measurement uncertainty of each mean, A (residuals are divided by it).
    pub uncertainty_a: f64,
}

/// What a case is fitted to.
#[derive(Debug, Clone)]
pub enum CaseData {
    /// A measured log (per-motor currents, or a total).
    Log(Box<ParsedLog>),
    /// Published per-motor mean currents.
    Means(MeasuredMeans),
}

/// One robot on one trajectory with what was measured.
#[derive(Debug, Clone)]
pub struct Case {
    /// A label (the experiment id, the scenario name).
    pub name: String,
    /// The stored log it comes from, if any.
    pub experiment_id: Option<String>,
    /// The robot document (parameters are applied to it by path).
    pub robot: serde_json::Value,
    pub trajectory: serde_json::Value,
    pub model: ModelKind,
    pub friction: FrictionModel,
    /// Voltage of the simulation and of the power columns, V.
    pub supply_v: Option<f64>,
    /// Simulation rate, Hz; default: the log's rate (capped to 10 kHz), else 1 kHz.
    pub sample_hz: Option<f64>,
    pub dynamic: Option<DynamicOptions>,
    pub data: CaseData,
    /// Simulated with the fitted values but not fitted: its before/after is a prediction.
    pub holdout: bool,
}

/// Which residuals are fitted (MODEL.md 10), with their weights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Objective {
    /// `"waveform"` or `"means"`.
    Kind(ObjectiveKind),
    /// Both, weighted: `{"waveform": w, "means": w}`.
    Weighted {
        #[serde(default)]
        waveform: f64,
        #[serde(default)]
        means: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectiveKind {
    Waveform,
    Means,
}

impl Objective {
    /// (waveform weight, means weight).
    pub fn weights(&self) -> (f64, f64) {
        match *self {
            Objective::Kind(ObjectiveKind::Waveform) => (1.0, 0.0),
            Objective::Kind(ObjectiveKind::Means) => (0.0, 1.0),
            Objective::Weighted { waveform, means } => (waveform, means),
        }
    }
}

/// Settings of the fit; every field has a default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitOptions {
    /// How a log is aligned and prepared (MODEL.md 7): lag search, offset removal, filter.
    #[serde(default)]
    pub validation: ValidationOptions,
    /// Fit every k-th aligned sample only (MODEL.md 10: samples one correlation time
    /// apart give a more honest σ). Default 1.
    #[serde(default = "one")]
    pub decimate: usize,
    /// Uncertainty of a mean |I| computed from a log, for the `means` objective, A.
    #[serde(default = "default_log_uncertainty")]
    pub log_mean_uncertainty_a: f64,
    /// Most Levenberg-Marquardt iterations (Jacobians). Default 100.
    #[serde(default = "default_iterations")]
    pub max_iterations: usize,
    /// Threads for the finite-difference Jacobian; 0 = the machine's cores.
    #[serde(default)]
    pub threads: usize,
    /// The optimiser. Not part of a request: the calibration bench sets it to measure
    /// the optimiser of before beside today's on the same problems.
    #[serde(skip)]
    pub solver: Solver,
}

/// Which optimiser a fit runs (issue 31 item 5).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Solver {
    /// Levenberg-Marquardt on the range-scaled bounded parameters, steps projected onto
    /// the bounds, scipy's tolerances (1e-8).
    #[default]
    Projected,
    /// The optimiser before issue 31: MINPACK (the `levenberg-marquardt` crate) on
    /// `p = lo + (hi − lo)(1 + sin z)/2`, at the crate's tolerances of 30 machine epsilons.
    SineMinpack,
}

fn one() -> usize {
    1
}
fn default_log_uncertainty() -> f64 {
    0.01
}
fn default_iterations() -> usize {
    100
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            validation: ValidationOptions::default(),
            decimate: 1,
            log_mean_uncertainty_a: default_log_uncertainty(),
            max_iterations: default_iterations(),
            threads: 0,
            solver: Solver::default(),
        }
    }
}

/// A calibration: cases, parameters, objective.
#[derive(Debug, Clone)]
pub struct Problem {
    pub cases: Vec<Case>,
    pub parameters: Vec<ParameterSpec>,
    /// `"A = B"`: the robot path A takes the value of B wherever B is written
    /// (`motor.ke_v_s_per_rad = motor.kt_nm_per_a`: in SI they are one constant).
    pub ties: Vec<Tie>,
    pub objective: Objective,
    pub options: FitOptions,
}

/// Reported after every iteration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Progress {
    pub iteration: usize,
    /// Σ r² at the current parameters.
    pub cost: f64,
    pub evaluations: usize,
}

/// How a caller follows and stops a fit: plain callbacks and an atomic flag.
pub struct Monitor<'a> {
    pub on_progress: &'a (dyn Fn(Progress) + Sync),
    pub cancel: &'a AtomicBool,
}

impl Monitor<'_> {
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// A fitted value and its uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FittedParameter {
    pub path: String,
    /// The case index of a parameter that belongs to one case only; absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub case: Option<usize>,
    /// `floor`, `motor`, `wheel_type`, `robot`, `case` or `group`.
    #[serde(default)]
    pub belongs_to: String,
    /// Which one: the floor's, motor's, wheel type's or robot's name (`omni`), the case's.
    #[serde(default)]
    pub of: String,
    /// The cases that share this value.
    #[serde(default)]
    pub cases: Vec<usize>,
    pub value: f64,
    pub start: f64,
    /// Standard error; null when the data do not determine the parameter.
    pub std_error: Option<f64>,
    /// value ± 1.96 σ, within the parameter's physical range; null with `std_error`.
    pub ci95: Option<[f64; 2]>,
    pub at_bound: bool,
    pub min: f64,
    pub max: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<Prior>,
}

/// A combination of parameters that the data do determine:
/// `Σ coefficients[i]·parameters[i] = value ± std_error` (`expression` writes it out).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Combination {
    pub expression: String,
    pub parameters: Vec<String>,
    pub coefficients: Vec<f64>,
    pub value: f64,
    pub std_error: f64,
    /// The pair's correlation, for a combination of two correlated parameters.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correlation: Option<f64>,
}

/// `"A = B"` of the request's `ties`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tie {
    pub target: String,
    pub source: String,
}

impl Tie {
    pub fn parse(text: &str) -> Option<Tie> {
        let (a, b) = text.split_once('=')?;
        let (a, b) = (a.trim(), b.trim());
        (!a.is_empty() && !b.is_empty() && a != b).then(|| Tie {
            target: a.into(),
            source: b.into(),
        })
    }
}

/// Mean |I| per motor of a case fitted to published means, as the validation's balance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeansBalance {
    pub motors: Vec<MotorBalance>,
    pub total: MotorBalance,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotorBalance {
    pub motor: String,
    /// Mean |I| and U·mean|I| both ways, and their errors (paper C Tables 5-6).
    #[serde(flatten)]
    pub balance: Balance,
}

/// Before/after metrics of a case: the validation of its log, or the balance of its means.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CaseMetrics {
    Validation(Box<ValidationResult>),
    Means(MeansBalance),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    pub name: String,
    pub experiment_id: Option<String>,
    pub before: CaseMetrics,
    pub after: CaseMetrics,
    /// The robot document with the fitted values, ready to run.
    pub robot: serde_json::Value,
    /// Warnings of the model runs (a friction law that had to fall back, ...).
    pub warnings: Vec<String>,
    /// Held out: not fitted, `before`/`after` are a prediction with the fitted values.
    #[serde(default)]
    pub holdout: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CostRange {
    pub start: f64,
    pub end: f64,
}

/// The answer of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub parameters: Vec<FittedParameter>,
    /// Correlation matrix of the fitted parameters, in their order; null entries where a
    /// parameter is not determined.
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Condition number of the scaled JᵀJ (scale-free: unit diagonal).
    pub condition_number: Option<f64>,
    pub combinations: Vec<Combination>,
    pub warnings: Vec<String>,
    pub cases: Vec<CaseResult>,
    pub iterations: usize,
    pub evaluations: usize,
    pub cost: CostRange,
    /// Residuals fitted.
    pub residuals: usize,
    /// σ̂ = sqrt(Σ r² / (N − n_p)).
    pub sigma: f64,
    /// Why the optimiser stopped.
    pub termination: String,
    /// `ok` or `failed` (a value at its bound, fitted cases worse after the fit than
    /// before, cases under different friction laws); why in `verdict_reasons`.
    #[serde(default)]
    pub verdict: String,
    #[serde(default)]
    pub verdict_reasons: Vec<String>,
    /// Σ ((p − mean)/sd)² of the priors at the end (reported apart from the data's cost).
    #[serde(default)]
    pub prior_cost: f64,
    /// The rank of the scaled residual Jacobian (its SVD, relative threshold
    /// [`RANK_TOLERANCE`]): how many directions of the parameters the data determine.
    #[serde(default)]
    pub rank: usize,
}

/// Thresholds of the identifiability warnings (MODEL.md 10).
pub const CONDITION_LIMIT: f64 = 1e8;
pub const CORRELATION_LIMIT: f64 = 0.95;
/// A singular value of the column-scaled residual Jacobian below this fraction of the
/// largest is a direction the data do not determine (JᵀJ's condition number above
/// `1 / RANK_TOLERANCE²` = [`CONDITION_LIMIT`]).
pub const RANK_TOLERANCE: f64 = 1e-4;

impl Problem {
    /// Checks the request's shape; paths are those of API.md's request.
    pub fn check(&self) -> Result<(), ModelError> {
        let mut c = Checker::default();
        if self.cases.is_empty() {
            c.fail("cases", "give at least one case");
        }
        if self.parameters.is_empty() {
            c.fail("parameters", "give at least one parameter to fit");
        }
        // The range of a run's supply (model/limits.rs, issue 30 item 3).
        crate::model::limits::check_request_number(
            "supply_v",
            "options.validation.supply_v",
            self.options.validation.supply_v,
            &mut c,
        );
        let (ww, wm) = self.objective.weights();
        if !(ww.is_finite() && wm.is_finite() && ww >= 0.0 && wm >= 0.0 && ww + wm > 0.0) {
            c.fail(
                "objective",
                "weights must be finite, non-negative and not both zero",
            );
        }
        if self.options.decimate == 0 {
            c.fail("options.decimate", "must be at least 1");
        }
        c.positive(
            "options.log_mean_uncertainty_a",
            self.options.log_mean_uncertainty_a,
        );
        if self.options.max_iterations == 0 {
            c.fail("options.max_iterations", "must be at least 1");
        }
        for (i, p) in self.parameters.iter().enumerate() {
            let at = |f: &str| format!("parameters[{i}].{f}");
            if !(p.min.is_finite() && p.max.is_finite() && p.min < p.max) {
                c.fail(
                    at("min"),
                    format!(
                        "bounds must be finite with min < max, got [{}, {}]",
                        p.min, p.max
                    ),
                );
            }
            if let Some(s) = p.start
                && !(s.is_finite() && s >= p.min && s <= p.max)
            {
                c.fail(
                    at("start"),
                    format!("must lie within [{}, {}], got {s}", p.min, p.max),
                );
            }
            if self.parameters[..i].iter().any(|q| q.path == p.path) {
                c.fail(at("path"), format!("`{}` is listed twice", p.path));
            }
            if let Some(floor) = physical_floor(&p.path)
                && p.min < floor
            {
                c.fail(
                    at("min"),
                    format!(
                        "`{}` cannot be below {floor} (MODEL.md 10: bounds come from physics), got {}",
                        p.path, p.min
                    ),
                );
            }
            if let Some(prior) = &p.prior {
                if !prior.mean.is_finite() {
                    c.fail(at("prior.mean"), "must be a finite number");
                }
                c.positive(at("prior.sd"), prior.sd);
            }
            if let Some(group) = &p.group {
                if group.is_empty() {
                    c.fail(at("group"), "name at least one case index");
                }
                for (j, &k) in group.iter().enumerate() {
                    if k >= self.cases.len() {
                        c.fail(
                            format!("parameters[{i}].group[{j}]"),
                            format!("no case {k}: there are {} cases", self.cases.len()),
                        );
                    }
                }
                if p.belongs_to.is_some() || p.shared.is_some() {
                    c.fail(
                        at("group"),
                        "give `group`, `belongs_to` or `shared`, not several",
                    );
                }
            } else if p.belongs_to.is_some() && p.shared.is_some() {
                c.fail(at("belongs_to"), "give `belongs_to` or `shared`, not both");
            }
        }
        if self.cases.iter().all(|c| c.holdout) && !self.cases.is_empty() {
            c.fail("cases", "every case is held out: leave at least one to fit");
        }
        for (i, t) in self.ties.iter().enumerate() {
            if t.target == t.source {
                c.fail(format!("ties[{i}]"), "a path cannot be tied to itself");
            }
            if self.parameters.iter().any(|p| p.path == t.target) {
                c.fail(
                    format!("ties[{i}]"),
                    format!(
                        "`{}` is fitted: it cannot also follow `{}`",
                        t.target, t.source
                    ),
                );
            }
        }
        for (k, case) in self.cases.iter().enumerate() {
            if let CaseData::Means(m) = &case.data {
                let at = format!("cases[{k}].measured");
                if m.mean_abs_current_a.is_empty() {
                    c.fail(
                        format!("{at}.mean_abs_current_a"),
                        "give one mean per motor",
                    );
                }
                for (j, v) in m.mean_abs_current_a.iter().enumerate() {
                    if !(v.is_finite() && *v >= 0.0) {
                        c.fail(
                            format!("{at}.mean_abs_current_a[{j}]"),
                            format!("must be a finite mean |I| ≥ 0, got {v}"),
                        );
                    }
                }
                c.positive(format!("{at}.uncertainty_a"), m.uncertainty_a);
                if ww > 0.0 && wm == 0.0 {
                    c.fail(
                        format!("cases[{k}]"),
                        "a case with published means has no waveform: use the `means` objective",
                    );
                }
            }
        }
        c.finish()
    }
}
