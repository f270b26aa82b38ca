//! Validation of a simulated run against a measured log (MODEL.md section 7, paper C
//! Tables 3-6): optional offset removal and moving average on the measurement, a lag found
//! by cross-correlation, the simulation interpolated onto the measured time stamps within
//! the overlap, then per motor RMSE, MAE, Pearson, bias and the current/power balance.

use std::borrow::Cow;
use std::ops::Range;

use serde::{Deserialize, Serialize};

use super::csvlog::ParsedLog;
use super::metrics::{
    Agreement, InterpolationPlan, balance, find_lag, interpolate_uniform, moving_average,
    percent_drop,
};
use crate::model::error::{Checker, ModelError};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationOptions {
    /// Lag search range ±max_lag_s; 0 disables the search.
    #[serde(default = "default_max_lag")]
    pub max_lag_s: f64,
    /// Subtract from each measured channel its mean over `idle_window_s` (sensor offset).
    #[serde(default)]
    pub remove_offset: bool,
    /// [start, end] of an idle stretch of the log, s. Default: the log's first 0.1 s.
    #[serde(default)]
    pub idle_window_s: Option<[f64; 2]>,
    /// Centred moving average over this many seconds of the measurement; 0 = none.
    #[serde(default)]
    pub filter_window_s: f64,
    /// Voltage for the U·mean|I| power estimate, V.
    #[serde(default = "default_supply")]
    pub supply_v: f64,
}

fn default_max_lag() -> f64 {
    0.5
}
fn default_supply() -> f64 {
    12.0
}

impl Default for ValidationOptions {
    fn default() -> Self {
        ValidationOptions {
            max_lag_s: 0.5,
            remove_offset: false,
            idle_window_s: None,
            filter_window_s: 0.0,
            supply_v: 12.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotorValidation {
    pub motor: String,
    pub rmse_a: f64,
    pub mae_a: f64,
    pub pearson: Option<f64>,
    pub bias_a: f64,
    pub measured_mean_abs_a: f64,
    pub simulated_mean_abs_a: f64,
    pub current_error_pct: Option<f64>,
    pub measured_power_w: f64,
    pub simulated_power_w: f64,
    pub power_error_pct: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TotalValidation {
    pub measured_mean_abs_a: f64,
    pub simulated_mean_abs_a: f64,
    pub current_error_pct: Option<f64>,
    pub measured_power_w: f64,
    pub simulated_power_w: f64,
    pub power_error_pct: Option<f64>,
    /// Waveform agreement of the total current (Σ|I| simulated vs the measured total).
    #[serde(flatten)]
    pub agreement: Option<Agreement>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidationResult {
    /// Delay of the measurement behind the simulation, s.
    pub lag_s: f64,
    /// Length of the compared stretch, s.
    pub overlap_s: f64,
    /// Measured samples compared.
    pub samples: usize,
    /// Correlation at the chosen lag (of the summed |I|).
    pub lag_correlation: Option<f64>,
    pub motors: Vec<MotorValidation>,
    pub total: TotalValidation,
    pub options: ValidationOptions,
    pub warnings: Vec<String>,
}

/// The simulated side: time stamps and per-motor signed currents.
pub struct Simulated<'a> {
    pub t_s: &'a [f64],
    pub current_a: &'a [Vec<f64>],
}

fn check_options(o: &ValidationOptions) -> Result<(), ModelError> {
    let mut c = Checker::default();
    c.non_negative("options.max_lag_s", o.max_lag_s);
    c.non_negative("options.filter_window_s", o.filter_window_s);
    c.positive("options.supply_v", o.supply_v);
    if let Some([a, b]) = o.idle_window_s
        && !(a.is_finite() && b.is_finite() && a < b)
    {
        c.fail(
            "options.idle_window_s",
            format!("must be [start, end] with start < end, got [{a}, {b}]"),
        );
    }
    c.finish()
}

fn median_step(t: &[f64]) -> f64 {
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return 0.0;
    }
    let mid = steps.len() / 2;
    *steps.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// A measured channel: its name, the simulated motor it is compared with, its values
/// (borrowed from the log unless an offset or a filter changed them).
struct Channel<'a> {
    name: String,
    index: usize,
    values: Cow<'a, [f64]>,
}

/// A log aligned with a run, before any statistic: what [`validate`] and
/// [`aligned_series`] are both computed from.
struct Alignment<'a> {
    /// Measured time stamps (re-based when the log's clock cannot overlap the run).
    t_meas: Cow<'a, [f64]>,
    channels: Vec<Channel<'a>>,
    /// The measured total current, when the log has one.
    measured_total: Option<Cow<'a, [f64]>>,
    /// No motor channel matches: the total is compared.
    total_only: bool,
    lag_s: f64,
    lag_correlation: Option<f64>,
    /// The measured samples compared: those whose lagged time lies within the run.
    keep: Range<usize>,
    /// The simulated side at the lagged time stamps of `keep`.
    plan: InterpolationPlan,
    warnings: Vec<String>,
}

/// Σ|I| of the simulated motors at sample `k`.
fn sim_abs_sum(sim: &Simulated<'_>, k: usize) -> f64 {
    sim.current_a.iter().map(|c| c[k].abs()).sum()
}

fn align<'a>(
    sim: &Simulated<'_>,
    log: &'a ParsedLog,
    options: &ValidationOptions,
) -> Result<Alignment<'a>, ModelError> {
    check_options(options)?;
    if log.time_s.is_empty() || sim.t_s.is_empty() {
        return Err(ModelError::invalid(
            "experiment_id",
            "the log and the run do not overlap in time",
        ));
    }
    // Increasing time (as `parse_log` guarantees) makes every selection below a range.
    if !log.time_s.windows(2).all(|w| w[0] <= w[1]) {
        return Err(ModelError::invalid(
            "experiment_id",
            "the log's time stamps must increase",
        ));
    }
    let mut warnings = Vec::new();
    let n_sim = sim.current_a.len();
    let sim_end = *sim.t_s.last().unwrap_or(&0.0);
    // Measured time, re-based when it cannot overlap (a clock time or an absolute stamp).
    let mut t_meas = Cow::Borrowed(log.time_s.as_slice());
    if t_meas[0] > sim_end || t_meas[t_meas.len() - 1] < sim.t_s[0] {
        let t0 = t_meas[0];
        t_meas.to_mut().iter_mut().for_each(|t| *t -= t0);
        warnings.push(format!(
            "the log's time starts at {t0} s, outside the run: re-based to start at 0 s"
        ));
    }

    // Measured channels: per motor (present in both) or the total.
    let mut channels = Vec::new();
    for (motor, values) in &log.motors {
        if *motor <= n_sim {
            channels.push(Channel {
                name: format!("M{motor}"),
                index: motor - 1,
                values: Cow::Borrowed(values.as_slice()),
            });
        } else {
            warnings.push(format!(
                "the log's M{motor} has no motor in the simulated robot ({n_sim} motors): ignored"
            ));
        }
    }
    let total_only = channels.is_empty();
    let mut measured_total = log.total_a.as_deref().map(Cow::Borrowed);
    if total_only && measured_total.is_none() {
        return Err(ModelError::invalid(
            "experiment_id",
            "the log has no current column that matches the run's motors",
        ));
    }
    if total_only {
        warnings.push(
            "the log has only a total current: it is compared with the sum of the simulated |I| (a quasi-static run has no duty cycle, so this is an upper bound of a bus current, MODEL.md 5)".into(),
        );
    }

    // Offset removal and filtering act on the measurement only.
    let dt = median_step(&t_meas);
    if options.remove_offset {
        let [a, b] = options
            .idle_window_s
            .unwrap_or([t_meas[0], t_meas[0] + 0.1]);
        let idle = t_meas.partition_point(|&t| t < a)..t_meas.partition_point(|&t| t <= b);
        if idle.is_empty() {
            return Err(ModelError::invalid(
                "options.idle_window_s",
                format!("no measured sample lies in [{a}, {b}] s"),
            ));
        }
        let remove = |x: &mut Cow<'_, [f64]>| {
            let offset = x[idle.clone()].iter().sum::<f64>() / idle.len() as f64;
            x.to_mut().iter_mut().for_each(|v| *v -= offset);
            offset
        };
        for c in &mut channels {
            let o = remove(&mut c.values);
            warnings.push(format!("offset of {o:.4} A removed from {}", c.name));
        }
        if let Some(x) = &mut measured_total {
            remove(x);
        }
    }
    if options.filter_window_s > 0.0 && dt > 0.0 {
        let window = ((options.filter_window_s / dt).round() as usize) | 1;
        for c in &mut channels {
            c.values = Cow::Owned(moving_average(&c.values, window));
        }
        if let Some(x) = &mut measured_total {
            *x = Cow::Owned(moving_average(x, window));
        }
    }

    // Lag: correlate Σ|I| on a uniform grid at the measured step, interpolating both
    // sides straight from their channels.
    let (lag_s, lag_correlation) = if options.max_lag_s > 0.0 && dt > 0.0 {
        let start = t_meas[0].max(sim.t_s[0]);
        let end = t_meas[t_meas.len() - 1].min(sim_end);
        let steps = ((end - start) / dt).floor() as usize;
        if steps < 4 {
            (0.0, None)
        } else {
            let s = interpolate_uniform(sim.t_s, |k| sim_abs_sum(sim, k), start, dt, steps + 1);
            let m = match &measured_total {
                Some(total) if total_only => {
                    interpolate_uniform(&t_meas, |k| total[k].abs(), start, dt, steps + 1)
                }
                _ => interpolate_uniform(
                    &t_meas,
                    |k| channels.iter().map(|c| c.values[k].abs()).sum(),
                    start,
                    dt,
                    steps + 1,
                ),
            };
            find_lag(&s, &m, dt, options.max_lag_s)
        }
    } else {
        (0.0, None)
    };

    // Pairs within the overlap of the measurement and the lagged simulation: a range,
    // since t − lag increases with t.
    let keep = t_meas.partition_point(|&t| t - lag_s < sim.t_s[0])
        ..t_meas.partition_point(|&t| t - lag_s <= sim_end);
    if keep.len() < 2 {
        return Err(ModelError::invalid(
            "experiment_id",
            "the log and the run do not overlap in time",
        ));
    }
    // One search for the neighbours, shared by every channel.
    let plan =
        InterpolationPlan::from_points(sim.t_s, t_meas[keep.clone()].iter().map(|t| t - lag_s));
    Ok(Alignment {
        t_meas,
        channels,
        measured_total,
        total_only,
        lag_s,
        lag_correlation,
        keep,
        plan,
        warnings,
    })
}

pub fn validate(
    sim: &Simulated<'_>,
    log: &ParsedLog,
    options: &ValidationOptions,
) -> Result<ValidationResult, ModelError> {
    let Alignment {
        t_meas,
        channels,
        measured_total,
        total_only,
        lag_s,
        lag_correlation,
        keep,
        plan,
        mut warnings,
    } = align(sim, log, options)?;
    let overlap_s = t_meas[keep.end - 1] - t_meas[keep.start];
    let supply = options.supply_v;

    let mut motors = Vec::new();
    let (mut meas_sum, mut sim_sum) = (0.0, 0.0);
    // Every channel's statistics in two passes over the plan (no interpolated copies).
    let compared = plan.compare(
        &channels
            .iter()
            .map(|c| sim.current_a[c.index].as_slice())
            .collect::<Vec<_>>(),
        &channels
            .iter()
            .map(|c| &c.values[keep.clone()])
            .collect::<Vec<_>>(),
    );
    for (channel, c) in channels.iter().zip(compared) {
        let m = &channel.values[keep.clone()];
        let a = c.agreement;
        if a.pearson.is_none() {
            warnings.push(format!(
                "Pearson r of {} is undefined: the {} series is constant",
                channel.name,
                if pearson_const(m) {
                    "measured"
                } else {
                    "simulated"
                }
            ));
        }
        let b = balance(c.measured_mean_abs_a, c.simulated_mean_abs_a, supply);
        meas_sum += b.measured_mean_abs_a;
        sim_sum += b.simulated_mean_abs_a;
        motors.push(MotorValidation {
            motor: channel.name.clone(),
            rmse_a: a.rmse_a,
            mae_a: a.mae_a,
            pearson: a.pearson,
            bias_a: a.bias_a,
            measured_mean_abs_a: b.measured_mean_abs_a,
            simulated_mean_abs_a: b.simulated_mean_abs_a,
            current_error_pct: b.current_error_pct,
            measured_power_w: b.measured_power_w,
            simulated_power_w: b.simulated_power_w,
            power_error_pct: b.power_error_pct,
        });
    }
    let total = match &measured_total {
        Some(total) if total_only => {
            let m = &total[keep.clone()];
            let sums: Vec<f64> = (0..sim.t_s.len()).map(|k| sim_abs_sum(sim, k)).collect();
            let c = plan.compare(&[&sums], &[m])[0];
            if c.agreement.pearson.is_none() {
                warnings.push("Pearson r of the total is undefined: a series is constant".into());
            }
            let b = balance(c.measured_mean_abs_a, c.simulated_mean_abs_a, supply);
            TotalValidation {
                measured_mean_abs_a: b.measured_mean_abs_a,
                simulated_mean_abs_a: b.simulated_mean_abs_a,
                current_error_pct: b.current_error_pct,
                measured_power_w: b.measured_power_w,
                simulated_power_w: b.simulated_power_w,
                power_error_pct: b.power_error_pct,
                agreement: Some(c.agreement),
            }
        }
        _ => {
            let b = balance(meas_sum, sim_sum, supply);
            TotalValidation {
                measured_mean_abs_a: meas_sum,
                simulated_mean_abs_a: sim_sum,
                current_error_pct: percent_drop(meas_sum, sim_sum),
                measured_power_w: b.measured_power_w,
                simulated_power_w: b.simulated_power_w,
                power_error_pct: b.power_error_pct,
                agreement: None,
            }
        }
    };
    Ok(ValidationResult {
        lag_s,
        overlap_s,
        samples: keep.len(),
        lag_correlation,
        motors,
        total,
        options: *options,
        warnings,
    })
}

/// One compared channel of [`AlignedSeries`].
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedChannel {
    /// `M1`..`Mn`.
    pub motor: String,
    /// After offset removal and the moving average, A.
    pub measured_a: Vec<f64>,
    /// Interpolated at the measured time stamps minus the lag, A.
    pub simulated_a: Vec<f64>,
}

/// The two sides of a validation on their common grid, exactly as [`validate`] compares
/// them: the statistics of a channel follow from its two columns.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedSeries {
    /// Delay of the measurement behind the simulation, s.
    pub lag_s: f64,
    /// The measured time stamps compared (re-based if the log's were), s; the simulation
    /// is read at `t_s − lag_s`.
    pub t_s: Vec<f64>,
    /// Per motor; empty when the log has only a total current.
    pub motors: Vec<AlignedChannel>,
    /// The measured total current of a total-only log; otherwise Σ|I| of the measured
    /// motors, A.
    pub total_measured_a: Vec<f64>,
    /// Σ|I| of the simulated motors, A (interpolated from the run's Σ|I| for a total-only
    /// log, as the validation compares it; the sum of the interpolated |I| otherwise).
    pub total_simulated_a: Vec<f64>,
}

/// The measured and simulated currents of a validation after lag, offset removal and
/// filtering, on the measured time stamps within the overlap (MODEL.md 7).
pub fn aligned_series(
    sim: &Simulated<'_>,
    log: &ParsedLog,
    options: &ValidationOptions,
) -> Result<AlignedSeries, ModelError> {
    let a = align(sim, log, options)?;
    let keep = a.keep.clone();
    let mut motors = Vec::with_capacity(a.channels.len());
    for channel in &a.channels {
        motors.push(AlignedChannel {
            motor: channel.name.clone(),
            measured_a: channel.values[keep.clone()].to_vec(),
            simulated_a: a.plan.apply(&sim.current_a[channel.index]),
        });
    }
    let abs_sum = |columns: &[&Vec<f64>]| -> Vec<f64> {
        (0..keep.len())
            .map(|k| columns.iter().map(|c| c[k].abs()).sum())
            .collect()
    };
    let (total_measured_a, total_simulated_a) = match &a.measured_total {
        Some(total) if a.total_only => {
            let sums: Vec<f64> = (0..sim.t_s.len()).map(|k| sim_abs_sum(sim, k)).collect();
            (total[keep.clone()].to_vec(), a.plan.apply(&sums))
        }
        _ => (
            abs_sum(&motors.iter().map(|m| &m.measured_a).collect::<Vec<_>>()),
            abs_sum(&motors.iter().map(|m| &m.simulated_a).collect::<Vec<_>>()),
        ),
    };
    Ok(AlignedSeries {
        lag_s: a.lag_s,
        t_s: a.t_meas[keep].to_vec(),
        motors,
        total_measured_a,
        total_simulated_a,
    })
}

fn pearson_const(x: &[f64]) -> bool {
    x.windows(2).all(|w| w[0] == w[1])
}
