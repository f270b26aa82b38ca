//! The fit itself (MODEL.md 10): residuals of every case, Levenberg-Marquardt on the
//! bounded parameters with projected steps (`solver`; the sine transform and MINPACK of
//! before in `minpack`, for the bench), finite-difference Jacobians evaluated in
//! parallel, then the uncertainty at the optimum from a central-difference Jacobian in
//! the parameters themselves. What the fit works on is built in `setup`; each case's
//! before and after in `report`.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::DMatrix;
use serde_json::Value;

use super::params::{apply_path, at_bound};
use super::physical_floor;
use super::stats::{self, Uncertainty};
use super::{Calibration, CaseResult, CostRange, FittedParameter, Monitor, Problem, Solver, Tie};
use crate::analysis::csvlog::ParsedLog;
use crate::analysis::metrics::InterpolationPlan;
use crate::analysis::validation::Simulated;
use crate::model::error::ModelError;
use crate::model::friction::FrictionModel;
use crate::model::robot::Robot;
use crate::model::trajectory::MotionColumns;
use crate::simulation::{self, Prepared, SimResult};

mod minpack;
mod report;
mod setup;
mod solver;

use report::{metrics, score};
use setup::{apply_ties, prepare};
pub use setup::{precheck, precheck_sized};

/// What a fitted parameter acts on.
#[derive(Debug, Clone)]
enum Role {
    Robot(String),
    Lag,
    Offset(usize),
}

/// One free variable of the optimiser: a request parameter, for the cases that share the
/// thing it belongs to (MODEL.md 10).
#[derive(Debug, Clone)]
struct Free {
    spec: usize,
    /// The cases it applies to (held-out ones included: they are predicted with it).
    cases: Vec<usize>,
    /// `floor`, `motor`, `wheel_type`, `robot`, `case`, `shared` or `group`.
    belongs_to: &'static str,
    /// The floor's, motor's, wheel type's or robot's name; the case's.
    of: String,
    role: Role,
    lo: f64,
    hi: f64,
    start: f64,
    /// (mean, sd) of a Gaussian prior.
    prior: Option<(f64, f64)>,
}

impl Free {
    fn applies_to(&self, case: usize) -> bool {
        self.cases.contains(&case)
    }
}

/// A log case's compared samples: measured side after the validation's offset removal and
/// filter, on the measured time stamps that every lag within the bounds keeps inside the
/// run.
struct Wave {
    t_s: Vec<f64>,
    /// Per compared channel; empty for a total-only log.
    channels: Vec<WaveChannel>,
    /// The measured total of a total-only log.
    total: Option<Vec<f64>>,
    /// The total is compared as a magnitude (an unsigned supply sensor).
    total_magnitude: bool,
    /// The lag when it is not fitted (found by the validation at the start values).
    fixed_lag_s: f64,
    /// Interpolation onto `t_s − fixed_lag_s`, when the lag is not fitted.
    plan: Option<InterpolationPlan>,
}

/// One compared channel of a log case.
struct WaveChannel {
    /// The simulated motor's index and the log's motor number.
    index: usize,
    motor: usize,
    measured: Vec<f64>,
    /// The log's sensors report |I|: the residual is |s| − m (the validation's sign
    /// choice, decided once per log; MODEL.md 7).
    magnitude: bool,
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
    holdout: bool,
}

/// Everything an evaluation needs; shared by the Jacobian's threads.
struct Context<'a> {
    cases: Vec<PreparedCase>,
    /// The cases whose residuals are fitted (not held out), in order.
    fitted: Vec<usize>,
    free: Vec<Free>,
    ties: Vec<Tie>,
    /// The data's residual scale that a prior's `(p − mean)/sd` is multiplied by, so that
    /// Σ r² + scale² Σ z² is the negative log posterior up to a factor (1 for `means`
    /// residuals, already divided by their stated uncertainty; the waveform residuals' σ̂).
    prior_scale: f64,
    weights: (f64, f64),
    log_uncertainty: f64,
    threads: usize,
    monitor: &'a Monitor<'a>,
    evaluations: AtomicUsize,
    /// The first model error met during the fit, reported if the fit fails.
    error: Mutex<Option<ModelError>>,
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
        apply_ties(&mut doc, &self.ties);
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

    /// The model runs of every fitted case at `p` (bounded values), in `fitted` order.
    /// Stops between cases once cancelled (issue 30 item 1: a cancelled fit of 32 cases
    /// held its memory for the rest of an evaluation, over a second).
    fn runs(&self, p: &[f64]) -> Result<Vec<SimResult>, ModelError> {
        self.fitted
            .iter()
            .map(|&c| {
                if self.monitor.is_cancelled() {
                    return Err(ModelError::invalid("", "the calibration was cancelled"));
                }
                self.run_case(c, p)
            })
            .collect()
    }

    /// The residuals of every case at `p`, in a fixed order, from the runs at `p`, or at
    /// any point that differs from `p` only in parameters that act on the comparison
    /// (lag, offsets) and not on the model.
    fn residuals_from(&self, p: &[f64], runs: &[SimResult]) -> Vec<f64> {
        let mut out = Vec::new();
        for (&c, result) in self.fitted.iter().zip(runs) {
            self.case_residuals(c, p, result, &mut out);
        }
        // The priors last (MODEL.md 10: maximum a posteriori), `prior_count` of them.
        for (f, v) in self.free.iter().zip(p) {
            if let Some((mean, sd)) = f.prior {
                out.push(self.prior_scale * (v - mean) / sd);
            }
        }
        out
    }

    /// How many residuals are priors' (the last ones).
    fn prior_count(&self) -> usize {
        self.free.iter().filter(|f| f.prior.is_some()).count()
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
                // The validation's simulated total: the bus current Σ d_i·I_i of a dynamic
                // run, Σ|I| of a quasi-static one (MODEL.md 5, 7).
                let (sums, _) = simulated(result).total_current();
                plan.apply_into(&sums, &mut sim);
                if wave.total_magnitude {
                    sim.iter_mut().for_each(|v| *v = v.abs());
                }
                if ww > 0.0 {
                    out.extend(sim.iter().zip(total).map(|(s, m)| sw * (s - m)));
                }
                if wm > 0.0 {
                    let ms = total.iter().map(|x| x.abs()).sum::<f64>() / n;
                    let ss = sim.iter().map(|x| x.abs()).sum::<f64>() / n;
                    out.push(sm * (ss - ms) / self.log_uncertainty);
                }
            } else {
                for ch in &wave.channels {
                    let measured = &ch.measured;
                    plan.apply_into(&result.series.current_a[ch.index], &mut sim);
                    if ch.magnitude {
                        sim.iter_mut().for_each(|v| *v = v.abs());
                    }
                    let off = offset_of(ch.motor);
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
                // A cancelled fit ends `cancelled`, not failed with the stop's error.
                if !self.monitor.is_cancelled() {
                    self.record(e);
                }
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

/// Runs a calibration. `Ok(None)` when cancelled through `monitor`.
pub fn calibrate(
    problem: &Problem,
    monitor: &Monitor<'_>,
) -> Result<Option<Calibration>, ModelError> {
    problem.check()?;
    let mut warnings = Vec::new();
    let prepared = prepare(problem, monitor, &mut warnings);
    if monitor.is_cancelled() {
        return Ok(None);
    }
    let (mut ctx, start_results) = prepared?;
    let p0: Vec<f64> = ctx.free.iter().map(|f| f.start).collect();
    let fitted_start: Vec<SimResult> = ctx
        .fitted
        .iter()
        .map(|&c| start_results[c].clone())
        .collect();
    let n_prior = ctx.prior_count();
    let data_cost = |r: &[f64]| r[..r.len() - n_prior].iter().map(|x| x * x).sum::<f64>();
    let prior_cost = |ctx: &Context<'_>, r: &[f64]| {
        let s = ctx.prior_scale;
        r[r.len() - n_prior..]
            .iter()
            .map(|x| (x / s) * (x / s))
            .sum::<f64>()
    };
    // The priors' scale (MODEL.md 10, maximum a posteriori): residuals of published
    // means are already in units of their uncertainty; a waveform's are in A, so a prior
    // is weighed against the data's own σ̂, estimated at the start and again at the end
    // of a first fit (a second fit runs when it moved by more than 20 %).
    let waveform = ctx.weights.0 > 0.0 && ctx.fitted.iter().any(|&c| ctx.cases[c].wave.is_some());
    ctx.prior_scale = 1.0;
    if waveform && n_prior > 0 {
        let r = ctx.residuals_from(&p0, &fitted_start);
        let n = (r.len() - n_prior).max(1);
        ctx.prior_scale = (data_cost(&r) / n as f64).sqrt().max(1e-9);
    }
    // The start runs are the model at p0 (a start moved by the alignment is a lag).
    let Some(r_start) = ctx.checked(&p0, ctx.residuals_from(&p0, &fitted_start)) else {
        return finish_error(&ctx, monitor);
    };
    let cost_start = data_cost(&r_start);

    let mut p_from = p0.clone();
    let mut iterations = 0;
    let mut termination = String::new();
    let passes = if waveform && n_prior > 0 { 2 } else { 1 };
    let mut best: Option<(Vec<f64>, Evaluation)> = None;
    // Each pass starts from runs already made: the start's, then the first pass's optimum
    // (its residuals again, for the new prior scale; the model does not depend on it).
    let mut from = Evaluation {
        r: r_start.clone(),
        runs: fitted_start.clone(),
    };
    let max_iterations = problem.options.max_iterations;
    for pass in 0..passes {
        let start = std::mem::replace(
            &mut from,
            Evaluation {
                r: Vec::new(),
                runs: Vec::new(),
            },
        );
        let outcome = match problem.options.solver {
            Solver::Projected => solver::minimise(&ctx, &p_from, start, max_iterations),
            Solver::SineMinpack => minpack::minimise(&ctx, &p_from, start, max_iterations),
        };
        if monitor.is_cancelled() {
            return Ok(None);
        }
        let Some(outcome) = outcome else {
            return finish_error(&ctx, monitor);
        };
        iterations += outcome.iterations;
        termination = outcome.termination;
        let (p_opt, opt) = (outcome.p, outcome.at);
        // The optimiser keeps the best point, but a fit that failed on its first step
        // returns its start: keep whichever is better under this pass's objective.
        let total = |r: &[f64]| r.iter().map(|x| x * x).sum::<f64>();
        best = Some(if pass == 0 && total(&opt.r) > total(&r_start) {
            (
                p0.clone(),
                Evaluation {
                    r: r_start.clone(),
                    runs: fitted_start.clone(),
                },
            )
        } else {
            (p_opt, opt)
        });
        if pass + 1 < passes {
            let (p, e) = best.as_ref().expect("set above");
            let n = (e.r.len() - n_prior).saturating_sub(p.len()).max(1);
            let sigma = (data_cost(&e.r) / n as f64).sqrt().max(1e-9);
            if (sigma / ctx.prior_scale - 1.0).abs() <= 0.2 {
                break;
            }
            ctx.prior_scale = sigma;
            p_from = p.clone();
            from = Evaluation {
                r: ctx.residuals_from(p, &e.runs),
                runs: e.runs.clone(),
            };
        }
    }
    let (p_opt, opt) = best.expect("one pass ran");
    let (r_opt, runs_opt) = (opt.r, opt.runs);
    let cost_end = data_cost(&r_opt);
    if iterations >= problem.options.max_iterations {
        warnings.push(format!(
            "the fit stopped after {iterations} iterations (options.max_iterations) before converging"
        ));
    }

    // The uncertainty at the optimum (MODEL.md 10): the data's Jacobian and the priors'
    // rows at the data's own σ̂, so that σ̂² (JᵀJ)⁻¹ is the posterior covariance.
    let Some(jac) = jacobian_p(&ctx, &p_opt, &r_opt, &runs_opt) else {
        return finish_error(&ctx, monitor);
    };
    let n_data = r_opt.len() - n_prior;
    let labels: Vec<String> = ctx.free.iter().map(|f| label(problem, &ctx, f)).collect();
    let priors: Vec<Option<f64>> = ctx.free.iter().map(|f| f.prior.map(|(_, sd)| sd)).collect();
    let means_only = ctx.weights.0 == 0.0 || !waveform;
    let Uncertainty {
        std_error,
        correlation,
        condition_number,
        combinations,
        sigma,
        rank,
        warnings: stat_warnings,
    } = stats::uncertainty(
        &jac.rows(0, n_data).into_owned(),
        &r_opt[..n_data],
        &p_opt,
        &labels,
        &priors,
        means_only,
    );
    warnings.extend(stat_warnings);

    let mut verdict_reasons = Vec::new();
    let mut parameters = Vec::new();
    for (j, f) in ctx.free.iter().enumerate() {
        let value = p_opt[j];
        let bound = at_bound(value, f.lo, f.hi);
        if bound {
            let side = if value - f.lo < f.hi - value {
                "lower"
            } else {
                "upper"
            };
            let reason = format!(
                "{} ended at its {side} bound ({value:.4} within [{}, {}]): the data push it \
                 beyond the range where it is physical, so this is not a calibrated value",
                labels[j], f.lo, f.hi
            );
            warnings.push(reason.clone());
            verdict_reasons.push(reason);
        }
        let se = std_error[j];
        // No interval crosses into impossible values (MODEL.md 10).
        let floor = physical_floor(&problem.parameters[f.spec].path).unwrap_or(f64::NEG_INFINITY);
        let spec = &problem.parameters[f.spec];
        parameters.push(FittedParameter {
            path: spec.path.clone(),
            case: (f.belongs_to == "case").then(|| f.cases[0]),
            belongs_to: f.belongs_to.into(),
            of: f.of.clone(),
            cases: f.cases.clone(),
            value,
            start: f.start,
            std_error: se,
            ci95: se.map(|s| [(value - 1.96 * s).max(floor), value + 1.96 * s]),
            at_bound: bound,
            min: f.lo,
            max: f.hi,
            prior: spec.prior.clone(),
        });
    }

    // Per case: before and after, and the fitted robot; held-out cases run here only.
    let mut cases = Vec::new();
    let mut scores = Vec::new();
    for (c, before) in start_results.iter().enumerate() {
        let case = &ctx.cases[c];
        let after = match ctx.fitted.iter().position(|&k| k == c) {
            Some(i) => runs_opt[i].clone(),
            None => match ctx.run_case(c, &p_opt) {
                Ok(r) => r,
                Err(e) => return Err(e.prefixed(&format!("cases[{c}]"))),
            },
        };
        let before_m = metrics(&ctx, c, &p0, before, problem)?;
        let after_m = metrics(&ctx, c, &p_opt, &after, problem)?;
        let (b, a) = (score(&before_m), score(&after_m));
        if !case.holdout {
            scores.push((b, a));
            if a.0 > b.0 * (1.0 + 1e-6) || a.1 > b.1 + 0.05 {
                warnings.push(format!(
                    "{}: the fit made this case worse (RMSE {:.4} → {:.4} A, mean-current \
                     error {:.1} % → {:.1} %)",
                    case.name, b.0, a.0, b.1, a.1
                ));
            }
        }
        cases.push(CaseResult {
            name: case.name.clone(),
            experiment_id: case.experiment_id.clone(),
            before: before_m,
            after: after_m,
            robot: ctx.doc(c, &p_opt),
            warnings: after.warnings.clone(),
            holdout: case.holdout,
        });
    }
    // The fitted cases together: worse after than before is a failed fit, whatever the
    // optimiser's own objective says (MODEL.md 10).
    let rms = |v: &mut dyn Iterator<Item = f64>| {
        let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
        (s / n.max(1) as f64).sqrt()
    };
    let before_rmse = rms(&mut scores.iter().map(|s| s.0.0));
    let after_rmse = rms(&mut scores.iter().map(|s| s.1.0));
    let before_err = scores.iter().map(|s| s.0.1).sum::<f64>() / scores.len().max(1) as f64;
    let after_err = scores.iter().map(|s| s.1.1).sum::<f64>() / scores.len().max(1) as f64;
    if after_rmse > before_rmse * (1.0 + 1e-6) || after_err > before_err + 0.05 {
        let reason = format!(
            "the fitted cases agree worse with their data after the fit than before it (RMSE \
             {before_rmse:.4} → {after_rmse:.4} A, mean-current error {before_err:.1} % → \
             {after_err:.1} %): the model cannot follow these logs with these parameters (check \
             the sign of the currents, the trajectory and the robot before trusting any value)"
        );
        warnings.push(reason.clone());
        verdict_reasons.push(reason);
    }
    // One physics (MODEL.md 7): a joint fit whose cases ran under different friction laws
    // (a seed request whose omni robot fell back to contact) compares two models.
    let laws: Vec<FrictionModel> = runs_opt.iter().map(|r| r.friction).collect();
    if laws.windows(2).any(|w| w[0] != w[1]) {
        let reason = "the fitted cases ran under different friction laws (the seed law has no \
                      omni row and falls back to contact): a joint fit must use one law, give \
                      `friction: \"contact\"`"
            .to_string();
        warnings.push(reason.clone());
        verdict_reasons.push(reason);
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
        residuals: n_data,
        sigma,
        termination,
        verdict: if verdict_reasons.is_empty() {
            "ok".into()
        } else {
            "failed".into()
        },
        verdict_reasons,
        prior_cost: if n_prior > 0 {
            prior_cost(&ctx, &r_opt)
        } else {
            0.0
        },
        rank,
    }))
}

/// The fit's objective as a plain function of the free variables, for running another
/// optimiser on exactly the problem [`calibrate`] solves (the calibration bench runs
/// scipy's `least_squares` on it, issue 31 item 5): their names, start values and bounds,
/// the residuals at any point (the data's, then the priors' at the first pass's scale)
/// and how many model runs were made, counted as [`Calibration::evaluations`] counts
/// them (the start's included).
pub struct ResidualFunction<'a> {
    ctx: Context<'a>,
    start_runs: usize,
}

impl<'a> ResidualFunction<'a> {
    /// The problem's residual function; `None` when cancelled while preparing.
    pub fn new(
        problem: &Problem,
        monitor: &'a Monitor<'a>,
    ) -> Result<Option<ResidualFunction<'a>>, ModelError> {
        problem.check()?;
        let mut warnings = Vec::new();
        let prepared = prepare(problem, monitor, &mut warnings);
        if monitor.is_cancelled() {
            return Ok(None);
        }
        let (mut ctx, start_results) = prepared?;
        // The prior scale of `calibrate`'s first pass.
        let n_prior = ctx.prior_count();
        let waveform =
            ctx.weights.0 > 0.0 && ctx.fitted.iter().any(|&c| ctx.cases[c].wave.is_some());
        if waveform && n_prior > 0 {
            let p0: Vec<f64> = ctx.free.iter().map(|f| f.start).collect();
            let fitted: Vec<SimResult> = ctx
                .fitted
                .iter()
                .map(|&c| start_results[c].clone())
                .collect();
            let r = ctx.residuals_from(&p0, &fitted);
            let n = (r.len() - n_prior).max(1);
            let data: f64 = r[..r.len() - n_prior].iter().map(|x| x * x).sum();
            ctx.prior_scale = (data / n as f64).sqrt().max(1e-9);
        }
        let start_runs = ctx.evaluations.load(Ordering::Relaxed);
        Ok(Some(ResidualFunction { ctx, start_runs }))
    }

    /// The free variables as the fit's report names them.
    pub fn names(&self) -> Vec<String> {
        self.ctx
            .free
            .iter()
            .map(|f| format!("{} ({})", f.belongs_to, f.of))
            .collect()
    }

    pub fn start(&self) -> Vec<f64> {
        self.ctx.free.iter().map(|f| f.start).collect()
    }

    /// (lower, upper) bounds.
    pub fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (
            self.ctx.free.iter().map(|f| f.lo).collect(),
            self.ctx.free.iter().map(|f| f.hi).collect(),
        )
    }

    /// The residuals at `p` (one model run per fitted case), or `None` when the model
    /// failed there or gave a non-finite current.
    pub fn residuals(&self, p: &[f64]) -> Option<Vec<f64>> {
        self.ctx.try_residuals(p)
    }

    /// How many of the residuals are the data's (the priors' follow).
    pub fn data_count(&self, residuals: &[f64]) -> usize {
        residuals.len() - self.ctx.prior_count()
    }

    /// Model runs so far, the start's included.
    pub fn model_runs(&self) -> usize {
        self.ctx.evaluations.load(Ordering::Relaxed)
    }

    /// Model runs made before any [`ResidualFunction::residuals`] call (the start's).
    pub fn start_runs(&self) -> usize {
        self.start_runs
    }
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

/// `friction.mu_rolling`; `friction.mu_roller (omni)` when the parameter has one value per
/// wheel type (or floor, motor, robot); `offset.M1 (case 2)` for a per-case parameter.
fn label(problem: &Problem, ctx: &Context<'_>, f: &Free) -> String {
    let path = &problem.parameters[f.spec].path;
    let several = ctx.free.iter().filter(|g| g.spec == f.spec).count() > 1;
    match (f.belongs_to, several) {
        ("case", true) => format!("{path} (case {})", f.cases[0]),
        (_, true) => format!("{path} ({})", f.of),
        _ => path.clone(),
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
