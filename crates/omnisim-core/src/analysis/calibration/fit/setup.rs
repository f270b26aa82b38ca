//! What the fit works on (MODEL.md 10): the free variables (which cases share each
//! value, and its start), each case's prepared request and compared samples, and the
//! checks the service runs before it queues a calibration.

use std::sync::Mutex;
use std::sync::atomic::AtomicUsize;

use serde_json::Value;

use super::super::params::{apply_path, is_lag_path, offset_motor, read_path};
use super::super::{BelongsTo, CaseData, Monitor, ParameterSpec, Problem, Tie};
use super::{Context, Free, Means, PreparedCase, Role, Wave, WaveChannel, simulated};
use crate::analysis::metrics::InterpolationPlan;
use crate::analysis::validation;
use crate::model::error::ModelError;
use crate::model::robot::Robot;
use crate::simulation::{self, ModelKind, SimRequest, SimResult};

/// What each case's floor, motor, wheel type and robot are (MODEL.md 10): names the
/// documents give, else what they are made of.
struct CaseKeys {
    floor: Vec<(String, bool)>,
    wheel_type: Vec<String>,
    robot: Vec<(String, bool)>,
}

impl CaseKeys {
    fn of(problem: &Problem) -> Result<CaseKeys, ModelError> {
        let mut keys = CaseKeys {
            floor: Vec::new(),
            wheel_type: Vec::new(),
            robot: Vec::new(),
        };
        for (k, case) in problem.cases.iter().enumerate() {
            let named = |field: &str| case.robot.get(field).and_then(Value::as_str);
            keys.floor.push(match named("floor") {
                Some(n) => (n.to_string(), true),
                None => ("floor".into(), false),
            });
            let wheel = match named("wheel_type") {
                Some(n) => n.to_string(),
                None => {
                    let robot = Robot::from_json(&case.robot)
                        .map_err(|e| e.prefixed(&format!("cases[{k}].robot")))?;
                    robot.architecture.as_str().to_string()
                }
            };
            keys.wheel_type.push(wheel);
            keys.robot.push(match named("name") {
                Some(n) => (n.to_string(), true),
                None => (case.robot.to_string(), false),
            });
        }
        Ok(keys)
    }

    /// The motor of case `k`: its name, else its document without the fitted fields.
    fn motor(problem: &Problem, k: usize) -> (String, bool) {
        let motor = problem.cases[k].robot.get("motor");
        if let Some(n) = motor.and_then(|m| m.get("name")).and_then(Value::as_str) {
            return (n.to_string(), true);
        }
        let mut m = motor.cloned().unwrap_or(Value::Null);
        if let Some(o) = m.as_object_mut() {
            for p in &problem.parameters {
                if let Some(leaf) = p.path.strip_prefix("motor.") {
                    o.remove(leaf);
                }
            }
            for t in &problem.ties {
                if let Some(leaf) = t.target.strip_prefix("motor.") {
                    o.remove(leaf);
                }
            }
        }
        (m.to_string(), false)
    }
}

/// Cases sharing one value, what they share (`belongs_to`) and its name (`of`).
type Group = (Vec<usize>, &'static str, String);

/// The groups of cases that share one value of `spec`, with what they share
/// (`belongs_to`) and its name (`of`): an explicit `group`, `shared` true (all) or false
/// (each case), else the cases that share the thing the parameter belongs to.
fn groups_of(
    problem: &Problem,
    spec: &ParameterSpec,
    keys: &CaseKeys,
) -> Result<Vec<Group>, ModelError> {
    let n = problem.cases.len();
    let names = |cases: &[usize]| {
        cases
            .iter()
            .map(|&c| problem.cases[c].name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(group) = &spec.group {
        let mut cases = group.clone();
        cases.sort_unstable();
        cases.dedup();
        let of = names(&cases);
        return Ok(vec![(cases, "group", of)]);
    }
    match spec.shared {
        Some(true) => return Ok(vec![((0..n).collect(), "shared", "every case".into())]),
        Some(false) => {
            return Ok((0..n)
                .map(|c| (vec![c], "case", problem.cases[c].name.clone()))
                .collect());
        }
        None => {}
    }
    let belongs_to = spec
        .belongs_to
        .unwrap_or_else(|| BelongsTo::of_path(&spec.path));
    let key_of = |c: usize| -> (String, bool) {
        match belongs_to {
            BelongsTo::Floor => keys.floor[c].clone(),
            BelongsTo::WheelType => (keys.wheel_type[c].clone(), true),
            BelongsTo::Robot => keys.robot[c].clone(),
            BelongsTo::Motor => CaseKeys::motor(problem, c),
            BelongsTo::Case => (format!("case {c}"), true),
        }
    };
    let mut out: Vec<(String, bool, Vec<usize>)> = Vec::new();
    for c in 0..n {
        let (key, named) = key_of(c);
        match out.iter_mut().find(|(k, _, _)| *k == key) {
            Some((_, _, cases)) => cases.push(c),
            None => out.push((key, named, vec![c])),
        }
    }
    let several = out.len() > 1;
    Ok(out
        .into_iter()
        .map(|(key, named, cases)| {
            let of = match belongs_to {
                BelongsTo::Case => problem.cases[cases[0]].name.clone(),
                _ if named => key,
                _ if several => format!("{} of {}", belongs_to.as_str(), names(&cases)),
                _ => belongs_to.as_str().replace('_', " "),
            };
            (cases, belongs_to.as_str(), of)
        })
        .collect())
}

/// Checks a problem without running the model: its shape, every parameter path (a robot
/// valid at both bounds), every case's robot, trajectory and measured means. What the
/// service does before it queues a calibration.
pub fn precheck(problem: &Problem) -> Result<(), ModelError> {
    precheck_sized(problem).map(|_| ())
}

/// [`precheck`], returning the memory the fit needs, bytes (an estimate made before it is
/// queued, issue 30 item 1): per case its log's columns and, per evaluation thread, a
/// run's series and the sampled motion (samples × columns × 8 bytes each).
pub fn precheck_sized(problem: &Problem) -> Result<u64, ModelError> {
    problem.check()?;
    let (_, cases) = setup(problem)?;
    let threads = match problem.options.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    } as u64;
    let mut bytes = 0u64;
    for case in &cases {
        let p = &case.template;
        let samples = p.trajectory.sample_count(p.sample_hz) as u64;
        let columns = 5 + 3 * p.robot.wheel_count() as u64;
        let motion = 10 * samples;
        let log = case.log.as_ref().map_or(0, |l| {
            (l.samples() as u64).saturating_mul(2 + case.motors as u64)
        });
        let per_thread = samples.saturating_mul(columns).saturating_add(motion);
        bytes = bytes.saturating_add(
            per_thread
                .saturating_mul(threads)
                .saturating_add(log)
                .saturating_mul(8),
        );
    }
    Ok(bytes)
}

/// Free variables (start values from the documents) and the prepared cases, unrun.
pub(super) fn setup(problem: &Problem) -> Result<(Vec<Free>, Vec<PreparedCase>), ModelError> {
    let validation = problem.options.validation;
    let groups = CaseKeys::of(problem)?;
    // Free variables.
    let mut free = Vec::new();
    for (i, spec) in problem.parameters.iter().enumerate() {
        let at = format!("parameters[{i}].path");
        let role = if is_lag_path(&spec.path) {
            Role::Lag
        } else if spec.path.starts_with("offset.") {
            let m = offset_motor(&spec.path).ok_or_else(|| {
                ModelError::invalid(
                    &at,
                    format!("`{}`: an offset is `offset.M1`..`offset.Mn`", spec.path),
                )
            })?;
            if validation.remove_offset {
                return Err(ModelError::invalid(
                    &at,
                    "fit sensor offsets or remove them (options.validation.remove_offset), not both",
                ));
            }
            Role::Offset(m)
        } else {
            Role::Robot(spec.path.clone())
        };
        for (cases, belongs_to, of) in groups_of(problem, spec, &groups)? {
            // A value that only held-out cases would carry cannot be fitted: they keep
            // their own (a held-out log's lag is the one its validation finds).
            if cases.iter().all(|&c| problem.cases[c].holdout) {
                continue;
            }
            free.push(Free {
                spec: i,
                cases,
                belongs_to,
                of,
                role: role.clone(),
                lo: spec.min,
                hi: spec.max,
                start: f64::NAN,
                prior: spec.prior.as_ref().map(|p| (p.mean, p.sd)),
            });
        }
    }
    // Each case's robot as given, then every robot parameter at its start (the path
    // itself) and at both bounds.
    for (k, case) in problem.cases.iter().enumerate() {
        let mut doc = case.robot.clone();
        apply_ties(&mut doc, &problem.ties);
        Robot::from_json(&doc).map_err(|e| e.prefixed(&format!("cases[{k}].robot")))?;
    }
    for (i, spec) in problem.parameters.iter().enumerate() {
        if let Some(Role::Robot(path)) = free.iter().find(|f| f.spec == i).map(|f| &f.role) {
            let mid = spec.start.unwrap_or(0.5 * (spec.min + spec.max));
            for (k, case) in problem.cases.iter().enumerate() {
                for (v, field) in [(mid, "path"), (spec.min, "min"), (spec.max, "max")] {
                    let at = format!("parameters[{i}].{field}");
                    let mut doc = case.robot.clone();
                    apply_path(&mut doc, path, v).map_err(|m| ModelError::invalid(&at, m))?;
                    apply_ties(&mut doc, &problem.ties);
                    Robot::from_json(&doc).map_err(|e| {
                        ModelError::invalid(
                            &at,
                            format!("at {v}, the robot of cases[{k}] is invalid: {e}"),
                        )
                    })?;
                }
            }
        }
    }

    // Cases, with start values from the documents.
    let mut cases = Vec::new();
    for (k, case) in problem.cases.iter().enumerate() {
        let sample_hz = case.sample_hz.or_else(|| match &case.data {
            CaseData::Log(log) => {
                let dt = median_step(&log.time_s);
                (dt > 0.0).then(|| (1.0 / dt).round().clamp(1.0, 10_000.0))
            }
            CaseData::Means(_) => None,
        });
        let request = SimRequest {
            robot: case.robot.clone(),
            trajectory: case.trajectory.clone(),
            model: Some(case.model),
            friction: Some(case.friction),
            supply_v: case.supply_v,
            sample_hz,
            mode: None,
            dynamic: case.dynamic,
        };
        let template =
            simulation::prepare(&request).map_err(|e| e.prefixed(&format!("cases[{k}]")))?;
        // Published means are per motor (a two-motor skid-steer robot has two).
        let motors = template.robot.motor_count();
        let motion = (template.model == ModelKind::QuasiStatic)
            .then(|| template.trajectory.sample_columns(template.sample_hz));
        let (means, log) = match &case.data {
            CaseData::Means(m) => {
                if m.mean_abs_current_a.len() != motors {
                    return Err(ModelError::invalid(
                        format!("cases[{k}].measured.mean_abs_current_a"),
                        format!(
                            "{} means for a robot of {motors} motors",
                            m.mean_abs_current_a.len()
                        ),
                    ));
                }
                (
                    Some(Means {
                        measured: m.mean_abs_current_a.clone(),
                        uncertainty: m.uncertainty_a,
                    }),
                    None,
                )
            }
            CaseData::Log(log) => (None, Some((**log).clone())),
        };
        cases.push(PreparedCase {
            name: case.name.clone(),
            experiment_id: case.experiment_id.clone(),
            doc: case.robot.clone(),
            template,
            motion,
            motors,
            wave: None,
            means,
            log,
            holdout: case.holdout,
        });
    }
    for f in &mut free {
        let spec = &problem.parameters[f.spec];
        let from_doc = match &f.role {
            Role::Robot(path) => {
                let mut doc = cases[f.cases[0]].doc.clone();
                apply_ties(&mut doc, &problem.ties);
                read_path(&doc, path)
            }
            Role::Offset(_) => Some(0.0),
            Role::Lag => None,
        };
        let mid = 0.5 * (f.lo + f.hi);
        f.start = spec
            .start
            .or(from_doc.filter(|v| *v > f.lo && *v < f.hi))
            .unwrap_or(mid);
    }
    Ok((free, cases))
}

/// Builds the context: free variables, start values, each case's prepared request and
/// compared samples. Also returns each case's run at the start values.
pub(super) fn prepare<'a>(
    problem: &Problem,
    monitor: &'a Monitor<'a>,
    warnings: &mut Vec<String>,
) -> Result<(Context<'a>, Vec<SimResult>), ModelError> {
    let n_cases = problem.cases.len();
    let validation = problem.options.validation;
    let (free, cases) = setup(problem)?;
    let fitted = (0..n_cases).filter(|&c| !cases[c].holdout).collect();
    let mut ctx = Context {
        cases,
        fitted,
        free,
        ties: problem.ties.clone(),
        prior_scale: 1.0,
        weights: problem.objective.weights(),
        log_uncertainty: problem.options.log_mean_uncertainty_a,
        threads: match problem.options.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        },
        monitor,
        evaluations: AtomicUsize::new(0),
        error: Mutex::new(None),
    };

    // Runs at the start values; each log is aligned as the validation does.
    let p_start: Vec<f64> = ctx.free.iter().map(|f| f.start).collect();
    let mut starts = Vec::new();
    for k in 0..n_cases {
        // Cancelled: stop between the start runs too (the caller answers `None`).
        if monitor.is_cancelled() {
            return Err(ModelError::invalid("", "the calibration was cancelled"));
        }
        let result = ctx
            .run_case(k, &p_start)
            .map_err(|e| e.prefixed(&format!("cases[{k}]")))?;
        for w in &result.warnings {
            let w = format!("cases[{k}]: {w}");
            if !warnings.contains(&w) {
                warnings.push(w);
            }
        }
        let lag_free = ctx
            .free
            .iter()
            .position(|f| matches!(f.role, Role::Lag) && f.applies_to(k));
        if let Some(log) = &ctx.cases[k].log {
            let aligned = validation::aligned_series(&simulated(&result), log, &validation)
                .map_err(|e| e.prefixed(&format!("cases[{k}]")))?;
            let sim_t = &result.series.t_s;
            let (t0, t1) = (sim_t[0], *sim_t.last().expect("a run has samples"));
            let (lag_lo, lag_hi) = match lag_free {
                Some(j) => (ctx.free[j].lo, ctx.free[j].hi),
                None => (aligned.lag_s, aligned.lag_s),
            };
            let decimate = problem.options.decimate;
            let keep: Vec<usize> = (0..aligned.t_s.len())
                .filter(|&i| aligned.t_s[i] - lag_hi >= t0 && aligned.t_s[i] - lag_lo <= t1)
                .step_by(decimate)
                .collect();
            if keep.len() < 2 {
                return Err(ModelError::invalid(
                    format!("cases[{k}]"),
                    "the log and the run overlap in fewer than two samples for every lag within the bounds",
                ));
            }
            let pick = |x: &[f64]| keep.iter().map(|&i| x[i]).collect::<Vec<f64>>();
            let t_s = pick(&aligned.t_s);
            let mut channels = Vec::new();
            for (pos, ch) in aligned.motors.iter().enumerate() {
                let number = ch
                    .motor
                    .strip_prefix('M')
                    .and_then(|n| n.parse::<usize>().ok())
                    .unwrap_or(pos + 1);
                channels.push(WaveChannel {
                    index: number - 1,
                    motor: number,
                    measured: pick(&ch.measured_a),
                    magnitude: ch.magnitude,
                });
            }
            let total = channels.is_empty().then(|| pick(&aligned.total_measured_a));
            for f in ctx.free.iter() {
                if let Role::Offset(m) = f.role
                    && f.applies_to(k)
                    && !channels.iter().any(|ch| ch.motor == m)
                {
                    return Err(ModelError::invalid(
                        format!("parameters[{}].path", f.spec),
                        format!("the log of cases[{k}] has no channel M{m}"),
                    ));
                }
            }
            let plan = lag_free.is_none().then(|| {
                InterpolationPlan::from_points(sim_t, t_s.iter().map(|t| t - aligned.lag_s))
            });
            if let Some(j) = lag_free
                && problem.parameters[ctx.free[j].spec].start.is_none()
            {
                let f = &mut ctx.free[j];
                f.start = aligned.lag_s.clamp(f.lo, f.hi);
                if !(f.start > f.lo && f.start < f.hi) {
                    f.start = 0.5 * (f.lo + f.hi);
                }
            }
            ctx.cases[k].wave = Some(Wave {
                t_s,
                channels,
                total,
                total_magnitude: aligned.total_magnitude,
                fixed_lag_s: aligned.lag_s,
                plan,
            });
        } else if lag_free.is_some() || ctx.weights.0 > 0.0 && ctx.cases[k].means.is_none() {
            return Err(ModelError::invalid(
                format!("cases[{k}]"),
                "the waveform objective and `lag_s` need a measured log",
            ));
        }
        starts.push(result);
    }
    // Offsets need a log with that channel in every case they apply to.
    for f in &ctx.free {
        if matches!(f.role, Role::Offset(_)) {
            for k in 0..n_cases {
                if f.applies_to(k) && ctx.cases[k].wave.is_none() {
                    return Err(ModelError::invalid(
                        format!("parameters[{}].path", f.spec),
                        format!("cases[{k}] has no measured log to offset"),
                    ));
                }
            }
        }
    }
    // A start moved by the alignment (the lag) changes the start runs only through the
    // interpolation, not the model: the runs above stay valid.
    Ok((ctx, starts))
}

fn median_step(t: &[f64]) -> f64 {
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return 0.0;
    }
    let mid = steps.len() / 2;
    *steps.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Writes every tie's source value into its target (`motor.ke_v_s_per_rad =
/// motor.kt_nm_per_a`), when the source has a value.
pub(super) fn apply_ties(doc: &mut Value, ties: &[Tie]) {
    for t in ties {
        if let Some(v) = read_path(doc, &t.source) {
            let _ = apply_path(doc, &t.target, v);
        }
    }
}
