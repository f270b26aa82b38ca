//! The fit itself (MODEL.md 10): residuals of every case, Levenberg-Marquardt (the
//! `levenberg-marquardt` crate, a port of MINPACK's lmder) on the transformed
//! parameters, finite-difference Jacobians evaluated in parallel, then the uncertainty at
//! the optimum from a central-difference Jacobian in the parameters themselves.

use std::cell::Cell;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};
use serde_json::Value;

use super::params::{
    apply_path, at_bound, is_lag_path, offset_motor, read_path, to_bounded, to_unbounded,
};
use super::stats::{self, Uncertainty};
use super::{
    Calibration, CaseData, CaseMetrics, CaseResult, CostRange, FittedParameter, MeansBalance,
    Monitor, MotorBalance, Problem, Progress,
};
use crate::analysis::csvlog::ParsedLog;
use crate::analysis::metrics::{InterpolationPlan, balance};
use crate::analysis::validation::{self, Simulated, ValidationOptions};
use crate::model::error::ModelError;
use crate::model::robot::Robot;
use crate::model::trajectory::MotionColumns;
use crate::simulation::{self, ModelKind, Prepared, SimRequest, SimResult};

/// What a fitted parameter acts on.
#[derive(Debug, Clone)]
enum Role {
    Robot(String),
    Lag,
    Offset(usize),
}

/// One free variable of the optimiser: a request parameter, for one case or all.
#[derive(Debug, Clone)]
struct Free {
    spec: usize,
    case: Option<usize>,
    role: Role,
    lo: f64,
    hi: f64,
    start: f64,
}

impl Free {
    fn applies_to(&self, case: usize) -> bool {
        self.case.is_none_or(|c| c == case)
    }
}

/// A log case's compared samples: measured side after the validation's offset removal and
/// filter, on the measured time stamps that every lag within the bounds keeps inside the
/// run.
struct Wave {
    t_s: Vec<f64>,
    /// (simulated motor index, motor number, measured values); empty for a total-only log.
    channels: Vec<(usize, usize, Vec<f64>)>,
    /// The measured total of a total-only log.
    total: Option<Vec<f64>>,
    /// The lag when it is not fitted (found by the validation at the start values).
    fixed_lag_s: f64,
    /// Interpolation onto `t_s − fixed_lag_s`, when the lag is not fitted.
    plan: Option<InterpolationPlan>,
}

struct Means {
    measured: Vec<f64>,
    uncertainty: f64,
}

struct PreparedCase {
    name: String,
    experiment_id: Option<String>,
    doc: Value,
    template: Prepared,
    /// The quasi-static model's motion, sampled once: a copy costs less than sampling.
    motion: Option<MotionColumns>,
    motors: usize,
    wave: Option<Wave>,
    /// Published means (a log case's means are computed from `wave`).
    means: Option<Means>,
    log: Option<ParsedLog>,
}

/// Everything an evaluation needs; shared by the Jacobian's threads.
struct Context<'a> {
    cases: Vec<PreparedCase>,
    free: Vec<Free>,
    weights: (f64, f64),
    log_uncertainty: f64,
    threads: usize,
    monitor: &'a Monitor<'a>,
    evaluations: AtomicUsize,
    /// The first model error met during the fit, reported if the fit fails.
    error: Mutex<Option<ModelError>>,
}

fn median_step(t: &[f64]) -> f64 {
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return 0.0;
    }
    let mid = steps.len() / 2;
    *steps.select_nth_unstable_by(mid, f64::total_cmp).1
}

fn simulated(result: &SimResult) -> Simulated<'_> {
    Simulated::of_series(&result.series)
}

fn motor_name(k: usize) -> String {
    format!("M{}", k + 1)
}

impl Context<'_> {
    /// The robot document of case `c` at parameters `p`.
    fn doc(&self, c: usize, p: &[f64]) -> Value {
        let mut doc = self.cases[c].doc.clone();
        for (f, v) in self.free.iter().zip(p) {
            if let Role::Robot(path) = &f.role
                && f.applies_to(c)
            {
                // Checked when the problem was prepared.
                let _ = apply_path(&mut doc, path, *v);
            }
        }
        doc
    }

    fn run_case(&self, c: usize, p: &[f64]) -> Result<SimResult, ModelError> {
        let case = &self.cases[c];
        let robot = Robot::from_json(&self.doc(c, p)).map_err(|e| e.prefixed("robot"))?;
        let mut prepared = case.template.clone();
        prepared.robot = robot;
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        match &case.motion {
            Some(motion) => simulation::run_sampled(prepared, motion.clone()),
            None => simulation::run(prepared),
        }
    }

    fn lag(&self, c: usize, p: &[f64]) -> Option<f64> {
        self.free
            .iter()
            .zip(p)
            .find(|(f, _)| matches!(f.role, Role::Lag) && f.applies_to(c))
            .map(|(_, v)| *v)
    }

    fn offsets(&self, c: usize, p: &[f64]) -> Vec<(usize, f64)> {
        self.free
            .iter()
            .zip(p)
            .filter_map(|(f, v)| match f.role {
                Role::Offset(m) if f.applies_to(c) => Some((m, *v)),
                _ => None,
            })
            .collect()
    }

    /// The model runs of every case at `p` (bounded values).
    fn runs(&self, p: &[f64]) -> Result<Vec<SimResult>, ModelError> {
        (0..self.cases.len()).map(|c| self.run_case(c, p)).collect()
    }

    /// The residuals of every case at `p`, in a fixed order, from the runs at `p`, or at
    /// any point that differs from `p` only in parameters that act on the comparison
    /// (lag, offsets) and not on the model.
    fn residuals_from(&self, p: &[f64], runs: &[SimResult]) -> Vec<f64> {
        let mut out = Vec::new();
        for (c, result) in runs.iter().enumerate() {
            self.case_residuals(c, p, result, &mut out);
        }
        out
    }

    /// Whether free variable `j` leaves the model's runs unchanged.
    fn acts_on_comparison_only(&self, j: usize) -> bool {
        matches!(self.free[j].role, Role::Lag | Role::Offset(_))
    }

    fn case_residuals(&self, c: usize, p: &[f64], result: &SimResult, out: &mut Vec<f64>) {
        let case = &self.cases[c];
        let (ww, wm) = self.weights;
        let (sw, sm) = (ww.sqrt(), wm.sqrt());
        if let Some(wave) = &case.wave {
            let own_plan;
            let plan = match (&wave.plan, self.lag(c, p)) {
                (Some(plan), None) => plan,
                (_, lag) => {
                    let lag = lag.unwrap_or(wave.fixed_lag_s);
                    own_plan = InterpolationPlan::from_points(
                        &result.series.t_s,
                        wave.t_s.iter().map(|t| t - lag),
                    );
                    &own_plan
                }
            };
            let offsets = self.offsets(c, p);
            let offset_of = |motor: usize| {
                offsets
                    .iter()
                    .find(|(m, _)| *m == motor)
                    .map_or(0.0, |(_, v)| *v)
            };
            let mut sim = Vec::with_capacity(wave.t_s.len());
            let n = wave.t_s.len() as f64;
            if let Some(total) = &wave.total {
                let sums: Vec<f64> = (0..result.series.t_s.len())
                    .map(|k| result.series.current_a.iter().map(|i| i[k].abs()).sum())
                    .collect();
                plan.apply_into(&sums, &mut sim);
                if ww > 0.0 {
                    out.extend(sim.iter().zip(total).map(|(s, m)| sw * (s - m)));
                }
                if wm > 0.0 {
                    let ms = total.iter().map(|x| x.abs()).sum::<f64>() / n;
                    let ss = sim.iter().map(|x| x.abs()).sum::<f64>() / n;
                    out.push(sm * (ss - ms) / self.log_uncertainty);
                }
            } else {
                for (index, motor, measured) in &wave.channels {
                    plan.apply_into(&result.series.current_a[*index], &mut sim);
                    let off = offset_of(*motor);
                    if ww > 0.0 {
                        out.extend(sim.iter().zip(measured).map(|(s, m)| sw * (s + off - m)));
                    }
                    if wm > 0.0 {
                        let ms = measured.iter().map(|x| (x - off).abs()).sum::<f64>() / n;
                        let ss = sim.iter().map(|x| x.abs()).sum::<f64>() / n;
                        out.push(sm * (ss - ms) / self.log_uncertainty);
                    }
                }
            }
        }
        if let Some(means) = &case.means {
            for (m, motor) in means.measured.iter().zip(&result.summary.motors) {
                out.push(sm * (motor.mean_abs_current_a - m) / means.uncertainty);
            }
        }
    }

    /// The runs and residuals at `p`, recording the first error and honouring cancel.
    fn try_evaluate(&self, p: &[f64]) -> Option<Evaluation> {
        if self.monitor.is_cancelled() {
            return None;
        }
        match self.runs(p) {
            Ok(runs) => {
                let r = self.checked(p, self.residuals_from(p, &runs))?;
                Some(Evaluation { r, runs })
            }
            Err(e) => {
                self.record(e);
                None
            }
        }
    }

    /// The residuals at `p`; see [`try_evaluate`](Self::try_evaluate).
    fn try_residuals(&self, p: &[f64]) -> Option<Vec<f64>> {
        self.try_evaluate(p).map(|e| e.r)
    }

    /// `r` if every residual is finite; otherwise the error is recorded.
    fn checked(&self, p: &[f64], r: Vec<f64>) -> Option<Vec<f64>> {
        if r.iter().all(|x| x.is_finite()) {
            Some(r)
        } else {
            self.record(ModelError::invalid(
                "parameters",
                format!("the model gave a non-finite current at {p:?}"),
            ));
            None
        }
    }

    fn record(&self, e: ModelError) {
        let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            *slot = Some(e);
        }
    }

    fn bounded(&self, z: &[f64]) -> Vec<f64> {
        self.free
            .iter()
            .zip(z)
            .map(|(f, z)| to_bounded(*z, f.lo, f.hi))
            .collect()
    }

    /// Residuals at the points of a finite-difference Jacobian: `points[i]` moves free
    /// variable `moved[i]` from the point whose runs are `base`. A move of the lag or an
    /// offset reuses `base` (the model does not depend on them: the same numbers, without
    /// a model evaluation); the others run the model, on up to `threads` threads.
    fn columns(
        &self,
        base: &[SimResult],
        moved: &[usize],
        points: &[Vec<f64>],
    ) -> Vec<Option<Vec<f64>>> {
        let mut out: Vec<Option<Vec<f64>>> = vec![None; points.len()];
        let mut model_points = Vec::new();
        for (i, (j, p)) in moved.iter().zip(points).enumerate() {
            if self.acts_on_comparison_only(*j) {
                out[i] = self.checked(p, self.residuals_from(p, base));
            } else {
                model_points.push(i);
            }
        }
        let threads = self.threads.clamp(1, model_points.len().max(1));
        if threads == 1 {
            for &i in &model_points {
                out[i] = self.try_residuals(&points[i]);
            }
            return out;
        }
        std::thread::scope(|s| {
            let model_points = &model_points;
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    s.spawn(move || {
                        model_points
                            .iter()
                            .skip(t)
                            .step_by(threads)
                            .map(|&i| (i, self.try_residuals(&points[i])))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            for h in handles {
                for (i, r) in h.join().unwrap_or_default() {
                    out[i] = r;
                }
            }
        });
        out
    }
}

/// The residuals at a point and the model runs they came from.
struct Evaluation {
    r: Vec<f64>,
    runs: Vec<SimResult>,
}

/// The optimiser's view: unbounded z, residuals cached at the last z set.
struct Lm<'a, 'b> {
    ctx: &'a Context<'b>,
    z: DVector<f64>,
    r: Option<DVector<f64>>,
    /// The model runs behind `r`, reused by the Jacobian's lag and offset columns.
    runs: Vec<SimResult>,
    iterations: Cell<usize>,
    max_iterations: usize,
}

/// Forward-difference step in z (z of order 1 spans the bounds).
const Z_STEP: f64 = 1e-6;

impl LeastSquaresProblem<f64, Dyn, Dyn> for Lm<'_, '_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, z: &DVector<f64>) {
        self.z.copy_from(z);
        let p = self.ctx.bounded(z.as_slice());
        let (r, runs) = match self.ctx.try_evaluate(&p) {
            Some(e) => (Some(DVector::from_vec(e.r)), e.runs),
            None => (None, Vec::new()),
        };
        self.r = r;
        self.runs = runs;
    }

    fn params(&self) -> DVector<f64> {
        self.z.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.r.clone()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r0 = self.r.as_ref()?;
        let it = self.iterations.get() + 1;
        self.iterations.set(it);
        (self.ctx.monitor.on_progress)(Progress {
            iteration: it,
            cost: r0.norm_squared(),
            evaluations: self.ctx.evaluations.load(Ordering::Relaxed),
        });
        if it > self.max_iterations {
            return None;
        }
        let n = self.z.len();
        let steps: Vec<f64> = (0..n).map(|j| Z_STEP * self.z[j].abs().max(1.0)).collect();
        let points: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                let mut z = self.z.clone();
                z[j] += steps[j];
                self.ctx.bounded(z.as_slice())
            })
            .collect();
        let moved: Vec<usize> = (0..n).collect();
        let columns = self.ctx.columns(&self.runs, &moved, &points);
        let mut jac = DMatrix::zeros(r0.len(), n);
        for (j, col) in columns.into_iter().enumerate() {
            let col = col?;
            for (i, v) in col.iter().enumerate() {
                jac[(i, j)] = (v - r0[i]) / steps[j];
            }
        }
        Some(jac)
    }
}

/// Runs a calibration. `Ok(None)` when cancelled through `monitor`.
pub fn calibrate(
    problem: &Problem,
    monitor: &Monitor<'_>,
) -> Result<Option<Calibration>, ModelError> {
    problem.check()?;
    let mut warnings = Vec::new();
    let (mut ctx, start_results) = prepare(problem, monitor, &mut warnings)?;
    let p0: Vec<f64> = ctx.free.iter().map(|f| f.start).collect();
    // The start runs are the model at p0 (a start moved by the alignment is a lag).
    let Some(r_start) = ctx.checked(&p0, ctx.residuals_from(&p0, &start_results)) else {
        return finish_error(&ctx, monitor);
    };
    let cost_start: f64 = r_start.iter().map(|x| x * x).sum();

    // Levenberg-Marquardt in z.
    let z0 = DVector::from_iterator(
        p0.len(),
        ctx.free
            .iter()
            .zip(&p0)
            .map(|(f, p)| to_unbounded(*p, f.lo, f.hi)),
    );
    let lm = Lm {
        ctx: &ctx,
        z: z0.clone(),
        r: Some(DVector::from_vec(r_start.clone())),
        runs: start_results.clone(),
        iterations: Cell::new(0),
        max_iterations: problem.options.max_iterations,
    };
    // A trust region of about one radian of z: a step then moves a parameter by at most
    // about half its range, never past a bound and back.
    let (lm, report) = LevenbergMarquardt::new()
        .with_stepbound(1.0)
        .with_patience(problem.options.max_iterations.max(1))
        .minimize(lm);
    if monitor.is_cancelled() {
        return Ok(None);
    }
    let iterations = lm.iterations.get().min(problem.options.max_iterations);
    let p_opt = ctx.bounded(lm.z.as_slice());
    let Some(opt) = ctx.try_evaluate(&p_opt) else {
        return finish_error(&ctx, monitor);
    };
    let cost_end: f64 = opt.r.iter().map(|x| x * x).sum();
    // MINPACK keeps the best point, but a fit that failed on its first step returns z0.
    let (p_opt, r_opt, runs_opt, cost_end) = if cost_end <= cost_start {
        (p_opt, opt.r, opt.runs, cost_end)
    } else {
        (
            p0.clone(),
            r_start.clone(),
            start_results.clone(),
            cost_start,
        )
    };
    let termination = format!("{:?}", report.termination);
    if iterations >= problem.options.max_iterations {
        warnings.push(format!(
            "the fit stopped after {iterations} iterations (options.max_iterations) before converging"
        ));
    }

    // The uncertainty at the optimum (MODEL.md 10).
    let jac = jacobian_p(&ctx, &p_opt, &r_opt, &runs_opt);
    let Some(jac) = jac else {
        return finish_error(&ctx, monitor);
    };
    let labels: Vec<String> = ctx.free.iter().map(|f| label(problem, f)).collect();
    let Uncertainty {
        std_error,
        correlation,
        condition_number,
        combinations,
        sigma,
        warnings: stat_warnings,
    } = stats::uncertainty(&jac, &r_opt, &p_opt, &labels);
    warnings.extend(stat_warnings);

    let mut parameters = Vec::new();
    for (j, f) in ctx.free.iter().enumerate() {
        let value = p_opt[j];
        let bound = at_bound(value, f.lo, f.hi);
        if bound {
            warnings.push(format!(
                "{} reached its bound ({} within [{}, {}]): the data push it beyond, so its \
                 interval is not meaningful",
                labels[j], value, f.lo, f.hi
            ));
        }
        let se = std_error[j];
        parameters.push(FittedParameter {
            path: problem.parameters[f.spec].path.clone(),
            case: f.case,
            value,
            start: f.start,
            std_error: se,
            ci95: se.map(|s| [value - 1.96 * s, value + 1.96 * s]),
            at_bound: bound,
            min: f.lo,
            max: f.hi,
        });
    }

    // Per case: before and after, and the fitted robot.
    let mut cases = Vec::new();
    for (c, (before, after)) in start_results.iter().zip(&runs_opt).enumerate() {
        let case = &ctx.cases[c];
        let before_m = metrics(&ctx, c, &p0, before, problem)?;
        let after_m = metrics(&ctx, c, &p_opt, after, problem)?;
        cases.push(CaseResult {
            name: case.name.clone(),
            experiment_id: case.experiment_id.clone(),
            before: before_m,
            after: after_m,
            robot: ctx.doc(c, &p_opt),
            warnings: after.warnings.clone(),
        });
    }
    ctx.error = Mutex::new(None);
    Ok(Some(Calibration {
        parameters,
        correlation,
        condition_number,
        combinations,
        warnings,
        cases,
        iterations,
        evaluations: ctx.evaluations.load(Ordering::Relaxed),
        cost: CostRange {
            start: cost_start,
            end: cost_end,
        },
        residuals: r_opt.len(),
        sigma,
        termination,
    }))
}

fn finish_error(
    ctx: &Context<'_>,
    monitor: &Monitor<'_>,
) -> Result<Option<Calibration>, ModelError> {
    if monitor.is_cancelled() {
        return Ok(None);
    }
    let e = ctx
        .error
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .take()
        .unwrap_or_else(|| ModelError::invalid("parameters", "the model could not be evaluated"));
    Err(e)
}

/// `friction.mu_rolling`, or `offset.M1 (case 2)` for a per-case parameter.
fn label(problem: &Problem, f: &Free) -> String {
    let path = &problem.parameters[f.spec].path;
    match f.case {
        Some(c) => format!("{path} (case {c})"),
        None => path.clone(),
    }
}

/// Central differences in the bounded parameters (one-sided at a bound), in parallel.
fn jacobian_p(ctx: &Context<'_>, p: &[f64], r: &[f64], runs: &[SimResult]) -> Option<DMatrix<f64>> {
    let n = p.len();
    let mut points = Vec::with_capacity(2 * n);
    let mut moved = Vec::with_capacity(2 * n);
    let mut steps = Vec::with_capacity(n);
    for (j, f) in ctx.free.iter().enumerate() {
        let h = 1e-5 * (f.hi - f.lo).max(p[j].abs() * 1e-2);
        let up = (p[j] + h).min(f.hi);
        let down = (p[j] - h).max(f.lo);
        let mut a = p.to_vec();
        a[j] = up;
        let mut b = p.to_vec();
        b[j] = down;
        points.push(a);
        points.push(b);
        moved.extend([j, j]);
        steps.push(up - down);
    }
    let values = ctx.columns(runs, &moved, &points);
    let mut jac = DMatrix::zeros(r.len(), n);
    for j in 0..n {
        let up = values[2 * j].as_ref()?;
        let down = values[2 * j + 1].as_ref()?;
        for i in 0..r.len() {
            jac[(i, j)] = (up[i] - down[i]) / steps[j];
        }
    }
    Some(jac)
}

/// Checks a problem without running the model: its shape, every parameter path (a robot
/// valid at both bounds), every case's robot, trajectory and measured means. What the
/// service does before it queues a calibration.
pub fn precheck(problem: &Problem) -> Result<(), ModelError> {
    problem.check()?;
    setup(problem).map(|_| ())
}

/// Free variables (start values from the documents) and the prepared cases, unrun.
fn setup(problem: &Problem) -> Result<(Vec<Free>, Vec<PreparedCase>), ModelError> {
    let n_cases = problem.cases.len();
    let validation = problem.options.validation;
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
        let applies: Vec<Option<usize>> = if spec.shared {
            vec![None]
        } else {
            (0..n_cases).map(Some).collect()
        };
        for case in applies {
            free.push(Free {
                spec: i,
                case,
                role: role.clone(),
                lo: spec.min,
                hi: spec.max,
                start: f64::NAN,
            });
        }
    }
    // Each case's robot as given, then every robot parameter at its start (the path
    // itself) and at both bounds.
    for (k, case) in problem.cases.iter().enumerate() {
        Robot::from_json(&case.robot).map_err(|e| e.prefixed(&format!("cases[{k}].robot")))?;
    }
    for (i, spec) in problem.parameters.iter().enumerate() {
        if let Role::Robot(path) = &free.iter().find(|f| f.spec == i).expect("listed").role {
            let mid = spec.start.unwrap_or(0.5 * (spec.min + spec.max));
            for (k, case) in problem.cases.iter().enumerate() {
                for (v, field) in [(mid, "path"), (spec.min, "min"), (spec.max, "max")] {
                    let at = format!("parameters[{i}].{field}");
                    let mut doc = case.robot.clone();
                    apply_path(&mut doc, path, v).map_err(|m| ModelError::invalid(&at, m))?;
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
        });
    }
    for f in &mut free {
        let spec = &problem.parameters[f.spec];
        let from_doc = match (&f.role, f.case) {
            (Role::Robot(path), c) => read_path(&cases[c.unwrap_or(0)].doc, path),
            (Role::Offset(_), _) => Some(0.0),
            (Role::Lag, _) => None,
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
fn prepare<'a>(
    problem: &Problem,
    monitor: &'a Monitor<'a>,
    warnings: &mut Vec<String>,
) -> Result<(Context<'a>, Vec<SimResult>), ModelError> {
    let n_cases = problem.cases.len();
    let validation = problem.options.validation;
    let (free, cases) = setup(problem)?;
    let mut ctx = Context {
        cases,
        free,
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
                channels.push((number - 1, number, pick(&ch.measured_a)));
            }
            let total = channels.is_empty().then(|| pick(&aligned.total_measured_a));
            for f in ctx.free.iter() {
                if let Role::Offset(m) = f.role
                    && f.applies_to(k)
                    && !channels.iter().any(|(_, n, _)| *n == m)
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

/// Before/after metrics of case `c` from its run at `p`.
fn metrics(
    ctx: &Context<'_>,
    c: usize,
    p: &[f64],
    result: &SimResult,
    problem: &Problem,
) -> Result<CaseMetrics, ModelError> {
    let case = &ctx.cases[c];
    let supply = problem.options.validation.supply_v;
    if let (Some(log), Some(wave)) = (&case.log, &case.wave) {
        let lag = ctx.lag(c, p).unwrap_or(wave.fixed_lag_s);
        // The validation with the lag fixed at the fitted (or found) value: the run's
        // time shifted by it, no search.
        let shifted: Vec<f64> = result.series.t_s.iter().map(|t| t + lag).collect();
        let mut log = log.clone();
        for (m, off) in ctx.offsets(c, p) {
            if let Some((_, values)) = log.motors.iter_mut().find(|(n, _)| *n == m) {
                values.iter_mut().for_each(|v| *v -= off);
            }
        }
        let options = ValidationOptions {
            max_lag_s: 0.0,
            ..problem.options.validation
        };
        let mut v = validation::validate(
            &Simulated {
                t_s: &shifted,
                current_a: &result.series.current_a,
                duty: result.series.reference.as_ref().map(|r| r.duty.as_slice()),
            },
            &log,
            &options,
        )
        .map_err(|e| e.prefixed(&format!("cases[{c}]")))?;
        v.lag_s = lag;
        return Ok(CaseMetrics::Validation(Box::new(v)));
    }
    let means = case.means.as_ref().expect("a case has a log or means");
    let mut motors = Vec::new();
    let (mut ms, mut ss) = (0.0, 0.0);
    for (k, (m, s)) in means
        .measured
        .iter()
        .zip(&result.summary.motors)
        .enumerate()
    {
        let b = balance(*m, s.mean_abs_current_a, supply);
        ms += m;
        ss += s.mean_abs_current_a;
        motors.push(MotorBalance {
            motor: motor_name(k),
            balance: b,
        });
    }
    let b = balance(ms, ss, supply);
    debug_assert_eq!(case.motors, motors.len());
    Ok(CaseMetrics::Means(MeansBalance {
        motors,
        total: MotorBalance {
            motor: "total".into(),
            balance: b,
        },
    }))
}
