//! One simulation request end to end: parse and validate the robot and the trajectory,
//! run the chosen model, summarise. The CLI and the service both call `simulate`.

use serde::{Deserialize, Serialize};

use crate::analysis::cost::CostWeights;
use crate::analysis::summary::{Summary, SummaryAccumulator, summarize, tracking};
use crate::model::dynamic::{self, DynamicOptions, DynamicRunOptions, SweepPoint};
use crate::model::error::{ModelError, from_json_value};
use crate::model::friction::FrictionModel;
use crate::model::limits::check_request_number;
pub use crate::model::limits::{MAX_SAMPLE_HZ, MAX_SAMPLE_MOTORS, MIN_SAMPLE_HZ};
use crate::model::quasistatic::{self, QuasiStaticOptions};
use crate::model::robot::Robot;
use crate::model::series::Series;
use crate::model::trajectory::{DrivingMode, MotionColumns, Trajectory};
use crate::model::watch::Watch;

/// Which model computes the currents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// The papers' method (MODEL.md 4). Also spelled `quasi-static`, as on the CLI.
    #[default]
    #[serde(alias = "quasi-static")]
    QuasiStatic,
    /// Motors, control and supply integrated in time (MODEL.md 5).
    Dynamic,
}

/// A request: documents plus the overrides of API.md's `POST /api/runs`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SimRequest {
    pub robot: serde_json::Value,
    pub trajectory: serde_json::Value,
    #[serde(default)]
    pub model: Option<ModelKind>,
    #[serde(default)]
    pub friction: Option<FrictionModel>,
    #[serde(default)]
    pub supply_v: Option<f64>,
    #[serde(default)]
    pub sample_hz: Option<f64>,
    /// Replaces the trajectory's driving mode.
    #[serde(default)]
    pub mode: Option<DrivingMode>,
    /// Settings of the dynamic model (MODEL.md 5); defaults when absent. Ignored by the
    /// quasi-static model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic: Option<DynamicOptions>,
}

/// Default sampling rate, Hz (the papers' logs and the benchmark: 1 kHz).
pub const DEFAULT_SAMPLE_HZ: f64 = 1000.0;
/// Most samples one run may produce (memory guard: 10 minutes at 10 kHz).
pub const MAX_SAMPLES: usize = 6_000_000;

#[derive(Debug, Clone)]
pub struct SimResult {
    pub robot: Robot,
    pub series: Series,
    pub summary: Summary,
    pub model: ModelKind,
    pub friction: FrictionModel,
    pub supply_v: f64,
    pub sample_hz: f64,
    pub warnings: Vec<String>,
}

/// Parsed and validated inputs, ready to run.
#[derive(Debug, Clone)]
pub struct Prepared {
    pub robot: Robot,
    pub trajectory: Trajectory,
    pub model: ModelKind,
    pub friction: FrictionModel,
    pub supply_v: f64,
    pub sample_hz: f64,
    pub dynamic: DynamicOptions,
}

/// A request checked completely, as a run is before it is queued: [`prepare`] (every
/// field against `model/limits.rs`) and the trajectory drivable by the robot (MODEL.md 2,
/// `check_drivable`, which [`prepare`] already runs: its error at `trajectory.…`).
pub fn validate(request: &SimRequest) -> Result<Prepared, ModelError> {
    prepare(request)
}

/// The request's robot document parsed (a catalogue motor expanded), [`prepare`]'s first
/// step; error paths at `robot.…`.
pub fn parse_robot(request: &SimRequest) -> Result<Robot, ModelError> {
    // A catalogue motor named by the document (`"motor": {"catalogue": NAME}`), issue 26.
    let robot_doc = crate::catalogue::expand(&request.robot, "robot")?;
    Robot::from_json(&robot_doc).map_err(|e| e.prefixed("robot"))
}

/// The request's trajectory document parsed with its `mode` override, [`prepare`]'s
/// second step; error paths at `trajectory.…`.
pub fn parse_trajectory(request: &SimRequest) -> Result<Trajectory, ModelError> {
    let parsed = match (request.mode, request.trajectory.as_object()) {
        (Some(mode), Some(obj)) => {
            let mut obj = obj.clone();
            obj.insert(
                "mode".into(),
                serde_json::to_value(mode).expect("mode serialises"),
            );
            Trajectory::from_json(&serde_json::Value::Object(obj))
        }
        _ => Trajectory::from_json(&request.trajectory),
    };
    parsed.map_err(|e| e.prefixed("trajectory"))
}

/// Validates a request; error paths are relative to the request (`robot.mass_kg`).
pub fn prepare(request: &SimRequest) -> Result<Prepared, ModelError> {
    prepare_parsed(request, parse_robot(request)?, parse_trajectory(request)?)
}

/// [`prepare`] with the request's documents already parsed ([`parse_robot`] and
/// [`parse_trajectory`] of this request, or of one whose documents are the same): a sweep
/// that varies only some of a request parses the others once. The checks and errors that
/// follow the parsing are [`prepare`]'s.
pub fn prepare_parsed(
    request: &SimRequest,
    robot: Robot,
    trajectory: Trajectory,
) -> Result<Prepared, ModelError> {
    let supply_v = request.supply_v.unwrap_or(robot.supply_v);
    let sample_hz = request.sample_hz.unwrap_or(DEFAULT_SAMPLE_HZ);
    // The top-level numbers against the one table every route uses (issue 30 item 3):
    // a supply of 1.7e308 V gave null energies, a rate of 1e-300 Hz two samples.
    let mut check = crate::model::error::Checker::default();
    check_request_number("supply_v", "supply_v", supply_v, &mut check);
    check_request_number("sample_hz", "sample_hz", sample_hz, &mut check);
    check.finish()?;
    let dynamic = request.dynamic.unwrap_or_default();
    dynamic
        .validate(trajectory.duration_s())
        .map_err(|e| e.prefixed("dynamic"))?;
    let samples = trajectory.sample_count(sample_hz);
    // Memory is samples × motors (one column per motor and quantity): the cap is on the
    // product, so a 64-wheel robot gets fewer samples than a four-wheel one.
    let sample_motors = samples.saturating_mul(robot.wheel_count());
    if samples <= MAX_SAMPLES && sample_motors > MAX_SAMPLE_MOTORS {
        return Err(ModelError::invalid(
            "sample_hz",
            format!(
                "{:.1} s at {sample_hz} Hz is {samples} samples of {} motors, more than the \
                 {MAX_SAMPLE_MOTORS} sample-motor cells a run may hold; lower sample_hz",
                trajectory.duration_s(),
                robot.wheel_count()
            ),
        ));
    }
    if samples > MAX_SAMPLES {
        return Err(ModelError::invalid(
            "sample_hz",
            format!(
                "{:.1} s at {sample_hz} Hz is {samples} samples, more than the {MAX_SAMPLES} a run \
                 may hold; lower sample_hz",
                trajectory.duration_s()
            ),
        ));
    }
    // A skid-steer robot on a sideways path is refused here, before any queueing.
    crate::model::quasistatic::check_drivable(&robot, &trajectory)
        .map_err(|e| e.prefixed("trajectory"))?;
    let prepared = Prepared {
        robot,
        trajectory,
        model: request.model.unwrap_or_default(),
        friction: request.friction.unwrap_or_default(),
        supply_v,
        sample_hz,
        dynamic,
    };
    if prepared.model == ModelKind::Dynamic {
        check_dynamic(&prepared)?;
    }
    Ok(prepared)
}

/// What the dynamic model would refuse before integrating (MODEL.md 5: a robot whose
/// fastest mode needs more than `dynamic::MAX_STEPS` steps at its default step), checked
/// without integrating, so a run beyond it is a 422 at POST instead of a 202 and a failed
/// run (issue 30 item 3). A voltage sweep calls it at each of its voltages.
pub fn check_dynamic(p: &Prepared) -> Result<(), ModelError> {
    dynamic::check_steps(&p.robot, &p.trajectory, &dynamic_options(p))
}

/// Runs a prepared request.
pub fn run(p: Prepared) -> Result<SimResult, ModelError> {
    let result = run_watched(p, &Watch::default())?;
    Ok(result.expect("a run nobody can cancel is not cancelled"))
}

/// [`run`], reporting progress to `watch` and stopping (`Ok(None)`) once cancelled there.
/// The dynamic model reports as it integrates; the quasi-static one, whose passes go
/// column by column (~3 ms for 10 000 samples, seconds at the 6 M-sample cap), reports
/// only its end.
pub fn run_watched(p: Prepared, watch: &Watch) -> Result<Option<SimResult>, ModelError> {
    run_inner(p, None, watch)
}

/// [`run`], with the quasi-static model's motion already sampled: `motion` is
/// `p.trajectory.sample_columns(p.sample_hz)` (ignored by the dynamic model). What a
/// calibration uses: it runs one trajectory under many robots and samples it once.
pub fn run_sampled(p: Prepared, motion: MotionColumns) -> Result<SimResult, ModelError> {
    let result = run_inner(p, Some(motion), &Watch::default())?;
    Ok(result.expect("a run nobody can cancel is not cancelled"))
}

fn run_inner(
    p: Prepared,
    motion: Option<MotionColumns>,
    watch: &Watch,
) -> Result<Option<SimResult>, ModelError> {
    let (series, summary, friction, warnings) = match p.model {
        ModelKind::QuasiStatic => {
            let options = QuasiStaticOptions {
                friction: p.friction,
                sample_hz: p.sample_hz,
                supply_v: p.supply_v,
            };
            let motion = motion.unwrap_or_else(|| p.trajectory.sample_columns(p.sample_hz));
            let out = quasistatic::run_on(&p.robot, &p.trajectory, motion, &options)?;
            watch.report(1.0);
            let summary = summarize(&out.series, p.supply_v, CostWeights::default());
            (out.series, summary, out.friction_used, out.warnings)
        }
        ModelKind::Dynamic => {
            let options = dynamic_options(&p);
            let Some(out) = dynamic::run_watched(&p.robot, &p.trajectory, &options, watch)? else {
                return Ok(None);
            };
            let mut summary = summarize(&out.series, p.supply_v, CostWeights::default());
            summary.tracking = tracking(&out.series);
            summary.supply = Some(out.supply);
            (out.series, summary, out.friction_used, out.warnings)
        }
    };
    Ok(Some(SimResult {
        robot: p.robot,
        series,
        summary,
        model: p.model,
        friction,
        supply_v: p.supply_v,
        sample_hz: p.sample_hz,
        warnings,
    }))
}

/// A run that keeps its summary only: what [`SimResult`] says but the series.
#[derive(Debug, Clone)]
pub struct SummaryResult {
    pub robot: Robot,
    pub summary: Summary,
    pub model: ModelKind,
    pub friction: FrictionModel,
    pub supply_v: f64,
    pub sample_hz: f64,
    pub warnings: Vec<String>,
    /// Samples the run computed.
    pub samples: usize,
}

impl From<SimResult> for SummaryResult {
    fn from(r: SimResult) -> SummaryResult {
        SummaryResult {
            samples: r.series.len(),
            robot: r.robot,
            summary: r.summary,
            model: r.model,
            friction: r.friction,
            supply_v: r.supply_v,
            sample_hz: r.sample_hz,
            warnings: r.warnings,
        }
    }
}

/// [`run_watched`] for a run whose series nobody keeps (a sweep's runs, `omnisim simulate`
/// without `--csv`): the quasi-static model computes in chunks of
/// [`quasistatic::DEFAULT_CHUNK_SAMPLES`] and the summary is accumulated as they come, so
/// memory does not grow with the sample count. The summary is [`run`]'s, bit for bit.
/// The dynamic model still keeps its whole series while it runs.
pub fn run_summary_watched(
    p: Prepared,
    watch: &Watch,
) -> Result<Option<SummaryResult>, ModelError> {
    run_summary_with(p, watch, &mut quasistatic::Scratch::default())
}

/// [`run_summary_watched`] in `scratch`'s buffers: a thread that runs many runs (a
/// sweep's) keeps one and allocates nothing per run for the model's passes.
pub fn run_summary_with(
    p: Prepared,
    watch: &Watch,
    scratch: &mut quasistatic::Scratch,
) -> Result<Option<SummaryResult>, ModelError> {
    match p.model {
        ModelKind::QuasiStatic => {
            let options = QuasiStaticOptions {
                friction: p.friction,
                sample_hz: p.sample_hz,
                supply_v: p.supply_v,
            };
            let mut summary = SummaryAccumulator::new(&p.robot.motors);
            // A sweep's runs on one sampled motion share its path length.
            if let Some(distance_m) = scratch.cached_path_length_m(&p.trajectory, p.sample_hz) {
                summary = summary.with_distance_m(distance_m);
            }
            let (friction, warnings) = quasistatic::run_chunked(
                &p.robot,
                &p.trajectory,
                &options,
                quasistatic::DEFAULT_CHUNK_SAMPLES,
                scratch,
                |chunk| summary.push(chunk),
            )?;
            watch.report(1.0);
            Ok(Some(SummaryResult {
                summary: summary.finish(p.supply_v, CostWeights::default()),
                samples: summary.samples(),
                robot: p.robot,
                model: p.model,
                friction,
                supply_v: p.supply_v,
                sample_hz: p.sample_hz,
                warnings,
            }))
        }
        ModelKind::Dynamic => Ok(run_watched(p, watch)?.map(SummaryResult::from)),
    }
}

/// [`run_summary_watched`] of a request: parses, validates and runs, keeping the summary.
pub fn simulate_summary(request: &SimRequest) -> Result<SummaryResult, ModelError> {
    let result = run_summary_watched(prepare(request)?, &Watch::default())?;
    Ok(result.expect("a run nobody can cancel is not cancelled"))
}

fn dynamic_options(p: &Prepared) -> DynamicRunOptions {
    DynamicRunOptions {
        friction: p.friction,
        sample_hz: p.sample_hz,
        supply_v: p.supply_v,
        dynamic: p.dynamic,
    }
}

/// Paper A's current vs supply voltage: runs the request's robot and trajectory with the
/// dynamic model at each voltage (its `dynamic` settings, e.g. `control: open_loop`).
/// Error paths are relative to the request; the voltages are `voltages_v[i]`.
pub fn voltage_sweep(
    request: &SimRequest,
    voltages_v: &[f64],
) -> Result<Vec<SweepPoint>, ModelError> {
    let p = prepare(request)?;
    dynamic::voltage_sweep(&p.robot, &p.trajectory, &dynamic_options(&p), voltages_v)
}

/// [`voltage_sweep`], stopping (`Ok(None)`) once `watch` is cancelled (a time budget
/// spent, a client gone) at the dynamic model's next output sample.
pub fn voltage_sweep_watched(
    request: &SimRequest,
    voltages_v: &[f64],
    watch: &Watch,
) -> Result<Option<Vec<SweepPoint>>, ModelError> {
    let p = prepare(request)?;
    dynamic::voltage_sweep_watched(
        &p.robot,
        &p.trajectory,
        &dynamic_options(&p),
        voltages_v,
        watch,
    )
}

/// Parses, validates and runs.
pub fn simulate(request: &SimRequest) -> Result<SimResult, ModelError> {
    run(prepare(request)?)
}

/// Reads a request from JSON text (a scenario file or an API body).
pub fn request_from_value(value: &serde_json::Value) -> Result<SimRequest, ModelError> {
    from_json_value(value)
}
