//! Validation of a simulated run against a measured log (MODEL.md section 7, paper C
//! Tables 3-6): optional offset removal and moving average on the measurement, a lag found
//! by cross-correlation, the simulation interpolated onto the measured time stamps within
//! the overlap, then per motor RMSE, MAE, Pearson, bias and the current/power balance.

use serde::{Deserialize, Serialize};

use super::csvlog::ParsedLog;
use super::metrics::{
    Agreement, InterpolationPlan, agreement, balance, find_lag, interpolate, mean_abs,
    moving_average, percent_drop,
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

pub fn validate(
    sim: &Simulated<'_>,
    log: &ParsedLog,
    options: &ValidationOptions,
) -> Result<ValidationResult, ModelError> {
    check_options(options)?;
    let mut warnings = Vec::new();
    let n_sim = sim.current_a.len();
    let sim_end = *sim.t_s.last().unwrap_or(&0.0);
    // Measured time, re-based when it cannot overlap (a clock time or an absolute stamp).
    let mut t_meas = log.time_s.clone();
    if t_meas[0] > sim_end || t_meas[t_meas.len() - 1] < sim.t_s[0] {
        let t0 = t_meas[0];
        t_meas.iter_mut().for_each(|t| *t -= t0);
        warnings.push(format!(
            "the log's time starts at {t0} s, outside the run: re-based to start at 0 s"
        ));
    }

    // Measured channels: per motor (present in both) or the total.
    let mut channels: Vec<(String, usize, Vec<f64>)> = Vec::new();
    for (motor, values) in &log.motors {
        if *motor <= n_sim {
            channels.push((format!("M{motor}"), motor - 1, values.clone()));
        } else {
            warnings.push(format!(
                "the log's M{motor} has no motor in the simulated robot ({n_sim} motors): ignored"
            ));
        }
    }
    let total_only = channels.is_empty();
    let mut measured_total = log.total_a.clone();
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
        let idx: Vec<usize> = (0..t_meas.len())
            .filter(|&k| t_meas[k] >= a && t_meas[k] <= b)
            .collect();
        if idx.is_empty() {
            return Err(ModelError::invalid(
                "options.idle_window_s",
                format!("no measured sample lies in [{a}, {b}] s"),
            ));
        }
        let remove = |x: &mut Vec<f64>| {
            let offset = idx.iter().map(|&k| x[k]).sum::<f64>() / idx.len() as f64;
            x.iter_mut().for_each(|v| *v -= offset);
            offset
        };
        for (name, _, x) in &mut channels {
            let o = remove(x);
            warnings.push(format!("offset of {o:.4} A removed from {name}"));
        }
        if let Some(x) = &mut measured_total {
            remove(x);
        }
    }
    if options.filter_window_s > 0.0 && dt > 0.0 {
        let window = ((options.filter_window_s / dt).round() as usize) | 1;
        for (_, _, x) in &mut channels {
            *x = moving_average(x, window);
        }
        if let Some(x) = &mut measured_total {
            *x = moving_average(x, window);
        }
    }

    // Lag: correlate Σ|I| on a uniform grid at the measured step.
    let sim_abs_sum: Vec<f64> = (0..sim.t_s.len())
        .map(|k| sim.current_a.iter().map(|c| c[k].abs()).sum())
        .collect();
    let meas_abs_sum: Vec<f64> = if total_only {
        measured_total
            .clone()
            .unwrap_or_default()
            .iter()
            .map(|v| v.abs())
            .collect()
    } else {
        (0..t_meas.len())
            .map(|k| channels.iter().map(|c| c.2[k].abs()).sum())
            .collect()
    };
    let (lag_s, lag_correlation) = if options.max_lag_s > 0.0 && dt > 0.0 {
        let start = t_meas[0].max(sim.t_s[0]);
        let end = t_meas[t_meas.len() - 1].min(sim_end);
        let steps = ((end - start) / dt).floor() as usize;
        if steps < 4 {
            (0.0, None)
        } else {
            let grid: Vec<f64> = (0..=steps).map(|k| start + k as f64 * dt).collect();
            let s: Vec<f64> = interpolate(sim.t_s, &sim_abs_sum, &grid)
                .into_iter()
                .map(|v| v.unwrap_or(0.0))
                .collect();
            let m: Vec<f64> = interpolate(&t_meas, &meas_abs_sum, &grid)
                .into_iter()
                .map(|v| v.unwrap_or(0.0))
                .collect();
            find_lag(&s, &m, dt, options.max_lag_s)
        }
    } else {
        (0.0, None)
    };

    // Pairs within the overlap of the measurement and the lagged simulation.
    let shifted: Vec<f64> = t_meas.iter().map(|t| t - lag_s).collect();
    let keep: Vec<usize> = (0..t_meas.len())
        .filter(|&k| shifted[k] >= sim.t_s[0] && shifted[k] <= sim_end)
        .collect();
    if keep.len() < 2 {
        return Err(ModelError::invalid(
            "experiment_id",
            "the log and the run do not overlap in time",
        ));
    }
    let at: Vec<f64> = keep.iter().map(|&k| shifted[k]).collect();
    let overlap_s = t_meas[keep[keep.len() - 1]] - t_meas[keep[0]];
    let supply = options.supply_v;
    // One search for the neighbours, shared by every channel.
    let plan = InterpolationPlan::new(sim.t_s, &at);
    let interp = |y: &[f64]| -> Vec<f64> { plan.apply(y) };

    let mut motors = Vec::new();
    let (mut meas_sum, mut sim_sum) = (0.0, 0.0);
    for (name, index, values) in &channels {
        let m: Vec<f64> = keep.iter().map(|&k| values[k]).collect();
        let s = interp(&sim.current_a[*index]);
        let a = agreement(&s, &m);
        if a.pearson.is_none() {
            warnings.push(format!(
                "Pearson r of {name} is undefined: the {} series is constant",
                if pearson_const(&m) {
                    "measured"
                } else {
                    "simulated"
                }
            ));
        }
        let b = balance(mean_abs(&m), mean_abs(&s), supply);
        meas_sum += b.measured_mean_abs_a;
        sim_sum += b.simulated_mean_abs_a;
        motors.push(MotorValidation {
            motor: name.clone(),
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
    let total = if total_only {
        let m: Vec<f64> = keep
            .iter()
            .map(|&k| measured_total.as_ref().expect("total")[k])
            .collect();
        let s = interp(&sim_abs_sum);
        let a = agreement(&s, &m);
        if a.pearson.is_none() {
            warnings.push("Pearson r of the total is undefined: a series is constant".into());
        }
        let b = balance(mean_abs(&m), mean_abs(&s), supply);
        TotalValidation {
            measured_mean_abs_a: b.measured_mean_abs_a,
            simulated_mean_abs_a: b.simulated_mean_abs_a,
            current_error_pct: b.current_error_pct,
            measured_power_w: b.measured_power_w,
            simulated_power_w: b.simulated_power_w,
            power_error_pct: b.power_error_pct,
            agreement: Some(a),
        }
    } else {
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

fn pearson_const(x: &[f64]) -> bool {
    x.windows(2).all(|w| w[0] == w[1])
}
