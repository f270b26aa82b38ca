//! Validation of a simulated run against a measured log (MODEL.md section 7, paper C
//! Tables 3-6): optional offset removal and moving average on the measurement, a lag found
//! by cross-correlation, the simulation interpolated onto the measured time stamps within
//! the overlap, then per motor RMSE, MAE, Pearson, bias and the current/power balance.
//!
//! Real logs (MODEL.md 7): log channels are matched to the run's motors by name, then
//! number, or by an explicit map (one channel may stand for several motors: their currents
//! add); a sensor that reports |I| is compared with |simulated|; an offset is taken only
//! from an idle stretch found in the data, never from samples where the robot moves.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::ops::Range;

use serde::{Deserialize, Serialize};

use super::csvlog::ParsedLog;
use super::metrics::{
    Agreement, Balance, InterpolationPlan, balance, find_lag, interpolate_uniform, moving_average,
};
use crate::model::error::{Checker, ModelError};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ValidationOptions {
    /// Lag search range ±max_lag_s; 0 disables the search.
    #[serde(default = "default_max_lag")]
    pub max_lag_s: f64,
    /// Subtract from each measured channel its mean over an idle stretch (sensor offset).
    #[serde(default)]
    pub remove_offset: bool,
    /// [start, end] of an idle stretch of the log, s (checked: the simulated robot must
    /// be at rest there). Default: detected, the leading stretch where the simulated
    /// robot is at rest and the measurement is flat within its noise.
    #[serde(default)]
    pub idle_window_s: Option<[f64; 2]>,
    /// Centred moving average over this many seconds of the measurement; 0 = none.
    #[serde(default)]
    pub filter_window_s: f64,
    /// Voltage for the U·mean|I| power estimate, V.
    #[serde(default = "default_supply")]
    pub supply_v: f64,
    /// `auto` (default): decided once per log: when every measured channel stays at or
    /// above its noise while a simulated channel goes clearly negative, the sensors
    /// report |I| and every channel is compared with |simulated|;
    /// `signed`: as they are; `magnitude`: |measured| with |simulated|.
    #[serde(default)]
    pub current_sign: CurrentSign,
}

/// Below this share of the longer of log and run, the overlap gets a warning.
pub const MIN_OVERLAP_FRACTION: f64 = 0.8;

/// How measured and simulated currents are compared (MODEL.md 7, unsigned sensors).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurrentSign {
    #[default]
    Auto,
    Signed,
    Magnitude,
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
            current_sign: CurrentSign::Auto,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotorValidation {
    pub motor: String,
    /// The log channel compared (`M1`, or the side it was named by: `left`).
    #[serde(default)]
    pub channel: String,
    /// The run's motors it is compared with (several: their currents add).
    #[serde(default)]
    pub motors: Vec<String>,
    /// `signed` or `magnitude` (|simulated| against a sensor that reports |I|).
    #[serde(default)]
    pub current_sign: String,
    pub rmse_a: f64,
    pub mae_a: f64,
    pub pearson: Option<f64>,
    pub bias_a: f64,
    /// Mean |I| and U·mean|I| both ways, and their errors (paper C Tables 5-6).
    #[serde(flatten)]
    pub balance: Balance,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TotalValidation {
    /// Mean |I| and U·mean|I| both ways, and their errors (paper C Tables 5-6).
    #[serde(flatten)]
    pub balance: Balance,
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
    /// `signed`, `magnitude`, or `mixed` (per motor in `motors[].current_sign`).
    #[serde(default)]
    pub current_sign: String,
    /// The offset removed, when `remove_offset` found an idle stretch.
    #[serde(default)]
    pub offset: Option<OffsetReport>,
    pub warnings: Vec<String>,
}

/// Where an offset was taken from and how much was removed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OffsetReport {
    /// [start, end] of the idle stretch in the log's time, s.
    pub window_s: [f64; 2],
    pub length_s: f64,
    pub samples: usize,
    /// `detected` or `given` (`options.idle_window_s`).
    pub source: String,
    /// Channel → the offset subtracted, A.
    pub removed_a: BTreeMap<String, f64>,
}

/// How a log's channels pair with the run's motors.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Matching {
    /// The run's motor names in series order (`M1`..`Mn` when the run names none).
    pub motor_names: Vec<String>,
    /// Log channel (`M1`, a side label, or the header) → the run's motor(s), by name or
    /// `M<k>`; several motors add.
    pub motor_map: Option<BTreeMap<String, Vec<String>>>,
}

/// The simulated side: time stamps and per-motor signed currents.
pub struct Simulated<'a> {
    pub t_s: &'a [f64],
    pub current_a: &'a [Vec<f64>],
    /// Per motor, the driver's duty d in [−1, 1] (a dynamic run's `d1..dn`); None for a
    /// quasi-static run, which has no duty.
    pub duty: Option<&'a [Vec<f64>]>,
}

impl<'a> Simulated<'a> {
    /// A run's series as the validation reads it: time, motor currents and, for a
    /// dynamic run, the duties.
    pub fn of_series(series: &'a crate::model::series::Series) -> Simulated<'a> {
        Simulated {
            t_s: &series.t_s,
            current_a: &series.current_a,
            duty: series.reference.as_ref().map(|r| r.duty.as_slice()),
        }
    }

    /// The simulated side of a log's one total current (MODEL.md 5): a sensor in the
    /// supply line reads the bus current Σ d_i·I_i, which a dynamic run has; a
    /// quasi-static run has no duty, so Σ|I_i| (an upper bound of it) stands in. The
    /// flag says whether it is the bus current.
    pub fn total_current(&self) -> (Vec<f64>, bool) {
        let n = self.t_s.len();
        match self.duty {
            Some(duty) if !duty.is_empty() && duty.len() == self.current_a.len() => (
                (0..n)
                    .map(|k| {
                        duty.iter()
                            .zip(self.current_a)
                            .map(|(d, i)| d[k] * i[k])
                            .sum()
                    })
                    .collect(),
                true,
            ),
            _ => ((0..n).map(|k| sim_abs_sum(self, k)).collect(), false),
        }
    }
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

/// The noise of a channel: σ from the median absolute step (robust to the signal's own
/// steps), `median|Δx| / (0.6745·√2)`.
fn noise_of(x: &[f64]) -> f64 {
    let mut d: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    let m = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    m / (0.6745 * std::f64::consts::SQRT_2)
}

/// A measured channel: its name, the simulated motors it is compared with, its values
/// (borrowed from the log unless an offset, a filter or the sign changed them), and the
/// simulated current it is compared with at the run's time stamps.
struct Channel<'a> {
    name: String,
    /// The log's channel (`M1`, or its side label).
    source: String,
    motors: Vec<String>,
    values: Cow<'a, [f64]>,
    sim: Cow<'a, [f64]>,
    magnitude: bool,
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
    /// A total-only log's simulated side (`Simulated::total_current`, its sign as
    /// compared) and whether it is compared as magnitudes.
    simulated_total: Option<Vec<f64>>,
    total_magnitude: bool,
    lag_s: f64,
    lag_correlation: Option<f64>,
    /// The measured samples compared: those whose lagged time lies within the run.
    keep: Range<usize>,
    /// The simulated side at the lagged time stamps of `keep`.
    plan: InterpolationPlan,
    offset: Option<OffsetReport>,
    warnings: Vec<String>,
}

/// Σ|I| of the simulated motors at sample `k`.
fn sim_abs_sum(sim: &Simulated<'_>, k: usize) -> f64 {
    sim.current_a.iter().map(|c| c[k].abs()).sum()
}

/// The run's motor index of a name: its own name, or `M<k>` / `<k>`.
fn motor_index(names: &[String], wanted: &str) -> Option<usize> {
    let w = wanted.trim();
    names
        .iter()
        .position(|n| n.eq_ignore_ascii_case(w))
        .or_else(|| {
            let digits = w
                .strip_prefix('M')
                .or_else(|| w.strip_prefix('m'))
                .unwrap_or(w);
            digits
                .parse::<usize>()
                .ok()
                .filter(|k| (1..=names.len()).contains(k))
                .map(|k| k - 1)
        })
}

/// Pairs the log's motor channels with the run's motors: an explicit map, or by name
/// (a channel named by side and a motor of that name), then by number. A count mismatch
/// without a map, an unknown name or a motor used twice is an error naming them.
fn match_channels(
    log: &ParsedLog,
    matching: &Matching,
    warnings: &mut Vec<String>,
) -> Result<Vec<(usize, String, Vec<usize>)>, ModelError> {
    let names = &matching.motor_names;
    let channel_name = |n: usize| {
        log.motor_labels
            .get(&n)
            .cloned()
            .unwrap_or_else(|| format!("M{n}"))
    };
    let mut pairs: Vec<(usize, String, Vec<usize>)> = Vec::new();
    if let Some(map) = &matching.motor_map {
        let mut used: BTreeMap<usize, String> = BTreeMap::new();
        for (key, targets) in map {
            let Some(&(n, _)) = log.motors.iter().find(|(n, _)| {
                let label = channel_name(*n);
                key.eq_ignore_ascii_case(&label)
                    || key.eq_ignore_ascii_case(&format!("M{n}"))
                    || log
                        .columns
                        .get(&format!("M{n}"))
                        .is_some_and(|h| h.trim().eq_ignore_ascii_case(key.trim()))
            }) else {
                let have: Vec<String> = log.motors.iter().map(|(n, _)| channel_name(*n)).collect();
                return Err(ModelError::invalid(
                    format!("options.motor_map.{key}"),
                    format!(
                        "the log has no channel `{key}`; its channels are {}",
                        have.join(", ")
                    ),
                ));
            };
            if targets.is_empty() {
                return Err(ModelError::invalid(
                    format!("options.motor_map.{key}"),
                    "name at least one motor of the run",
                ));
            }
            let mut idx = Vec::new();
            for t in targets {
                let Some(k) = motor_index(names, t) else {
                    return Err(ModelError::invalid(
                        format!("options.motor_map.{key}"),
                        format!(
                            "the run has no motor `{t}`; its motors are {}",
                            names.join(", ")
                        ),
                    ));
                };
                if let Some(other) = used.insert(k, key.clone()) {
                    return Err(ModelError::invalid(
                        format!("options.motor_map.{key}"),
                        format!("motor {} is already mapped from `{other}`", names[k]),
                    ));
                }
                idx.push(k);
            }
            pairs.push((n, channel_name(n), idx));
        }
        pairs.sort_by_key(|p| p.0);
        let unmapped_channels: Vec<String> = log
            .motors
            .iter()
            .filter(|(n, _)| !pairs.iter().any(|p| p.0 == *n))
            .map(|(n, _)| channel_name(*n))
            .collect();
        let unmapped_motors: Vec<String> = (0..names.len())
            .filter(|k| !used.contains_key(k))
            .map(|k| names[k].clone())
            .collect();
        if !unmapped_channels.is_empty() {
            warnings.push(format!(
                "log channel(s) {} not in options.motor_map: not compared",
                unmapped_channels.join(", ")
            ));
        }
        if !unmapped_motors.is_empty() {
            warnings.push(format!(
                "motor(s) {} of the run not in options.motor_map: not compared",
                unmapped_motors.join(", ")
            ));
        }
        return Ok(pairs);
    }
    if log.motors.is_empty() {
        return Ok(pairs);
    }
    let mut taken = vec![false; names.len()];
    let mut unmatched = Vec::new();
    // By name first: a channel named `left` goes with the motor named `left`.
    let mut rest = Vec::new();
    for (n, _) in &log.motors {
        let label = channel_name(*n);
        match names
            .iter()
            .position(|m| m.eq_ignore_ascii_case(&label))
            .filter(|&k| !taken[k])
        {
            Some(k) if log.motor_labels.contains_key(n) => {
                taken[k] = true;
                pairs.push((*n, label, vec![k]));
            }
            _ => rest.push(*n),
        }
    }
    // Then by number, when the counts agree.
    if log.motors.len() == names.len() {
        for n in rest {
            match (n >= 1 && n <= names.len() && !taken[n - 1]).then_some(n - 1) {
                Some(k) => {
                    taken[k] = true;
                    pairs.push((n, channel_name(n), vec![k]));
                }
                None => unmatched.push(channel_name(n)),
            }
        }
    } else {
        unmatched.extend(rest.into_iter().map(channel_name));
    }
    let free: Vec<String> = (0..names.len())
        .filter(|&k| !taken[k])
        .map(|k| names[k].clone())
        .collect();
    if !unmatched.is_empty() || !free.is_empty() {
        return Err(ModelError::invalid(
            "options.motor_map",
            format!(
                "the log has {} current channel(s) and the run {} motor(s): unmatched log channel(s) [{}], unmatched motor(s) [{}]; pair them with options.motor_map, e.g. {{\"{}\": [\"{}\"]}} (a channel may stand for several motors)",
                log.motors.len(),
                names.len(),
                unmatched.join(", "),
                free.join(", "),
                unmatched.first().cloned().unwrap_or_else(|| "M1".into()),
                free.first().cloned().unwrap_or_else(|| "M1".into()),
            ),
        ));
    }
    pairs.sort_by_key(|p| p.0);
    Ok(pairs)
}

/// Whether a measured channel reports |I| only, against a simulated one that reverses:
/// fewer than 0.5 % of its samples below −3σ of its noise, while more than 2 % of the
/// simulated samples are below −10 % of the simulated peak (MODEL.md 7).
/// Whether a measured channel never goes below its noise (fewer than 0.5 % of its
/// samples beyond 3σ of its noise, or 1 % of its peak, under zero).
fn never_negative(measured: &[f64]) -> bool {
    if measured.is_empty() {
        return false;
    }
    let peak_m = measured.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let floor = -(3.0 * noise_of(measured)).max(0.01 * peak_m);
    let below = measured.iter().filter(|&&v| v < floor).count();
    (below as f64) < 0.005 * measured.len() as f64
}

/// Whether a simulated channel is clearly negative for more than 2 % of its samples.
fn clearly_negative(simulated: &[f64]) -> bool {
    let peak_s = simulated.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let negative = simulated.iter().filter(|&&v| v < -0.1 * peak_s).count();
    peak_s > 0.0 && (negative as f64) > 0.02 * simulated.len() as f64
}

/// `auto`'s decision, once per log (MODEL.md 7, issue 24): one log's current sensors are
/// one kind, so the log is unsigned when every compared measured channel stays at or
/// above its noise while some simulated channel goes clearly negative. Deciding per
/// channel made a motor that only turns one way (the Robotino's M3) `signed` beside
/// three `magnitude` channels of the same sensor board.
pub fn log_is_unsigned<'a>(
    measured: impl IntoIterator<Item = &'a [f64]>,
    simulated: impl IntoIterator<Item = &'a [f64]>,
) -> bool {
    let mut any = false;
    for m in measured {
        if !never_negative(m) {
            return false;
        }
        any = true;
    }
    any && simulated.into_iter().any(clearly_negative)
}

/// The first simulated time anything moves: a compared simulated channel above 2 % of
/// its peak (∞ when nothing moves).
fn moves_from(channels: &[Channel<'_>], sim_t: &[f64]) -> f64 {
    let mut moves_at = f64::INFINITY;
    for c in channels {
        let peak = c.sim.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if peak == 0.0 {
            continue;
        }
        if let Some(k) = c.sim.iter().position(|v| v.abs() > 0.02 * peak) {
            moves_at = moves_at.min(sim_t[k]);
        }
    }
    moves_at
}

/// The leading measured samples where the simulated robot is at rest (before
/// `moves_at`, at t − lag) and every measured channel stays flat within its noise: the
/// only samples an offset may come from (MODEL.md 7).
fn idle_stretch(
    t_meas: &[f64],
    channels: &[Channel<'_>],
    moves_at: f64,
    lag_s: f64,
) -> Range<usize> {
    let mut end = t_meas.partition_point(|&t| t - lag_s < moves_at);
    // Flat: within 5σ of its noise (at least 2 % of its range) of the first samples.
    for c in channels {
        let head = &c.values[..end.min(c.values.len())];
        if head.is_empty() {
            return 0..0;
        }
        let (lo, hi) = c
            .values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let tol = (5.0 * noise_of(&c.values)).max(0.02 * (hi - lo)).max(1e-6);
        let n0 = head.len().min(5);
        let start = head[..n0].iter().sum::<f64>() / n0 as f64;
        if let Some(k) = head.iter().position(|v| (v - start).abs() > tol) {
            end = end.min(k);
        }
    }
    0..end
}

fn align<'a>(
    sim: &'a Simulated<'_>,
    log: &'a ParsedLog,
    options: &ValidationOptions,
    matching: &Matching,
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
    let mut matching = matching.clone();
    if matching.motor_names.len() != n_sim {
        matching.motor_names = (1..=n_sim).map(|k| format!("M{k}")).collect();
    }

    // Measured channels paired with the run's motors, or the total.
    let mut channels = Vec::new();
    for (n, label, motors) in match_channels(log, &matching, &mut warnings)? {
        let values = &log
            .motors
            .iter()
            .find(|(m, _)| *m == n)
            .expect("a matched channel")
            .1;
        let sim_values: Cow<'a, [f64]> = if motors.len() == 1 {
            Cow::Borrowed(sim.current_a[motors[0]].as_slice())
        } else {
            Cow::Owned(
                (0..sim.t_s.len())
                    .map(|k| motors.iter().map(|&m| sim.current_a[m][k]).sum())
                    .collect(),
            )
        };
        let motor_names: Vec<String> = motors
            .iter()
            .map(|&k| matching.motor_names[k].clone())
            .collect();
        let name = if motor_names.len() == 1 {
            motor_names[0].clone()
        } else {
            motor_names.join("+")
        };
        channels.push(Channel {
            name,
            source: label,
            motors: motor_names,
            values: Cow::Borrowed(values.as_slice()),
            sim: sim_values,
            magnitude: false,
        });
    }
    let total_only = channels.is_empty();
    let mut measured_total = log.total_a.as_deref().map(Cow::Borrowed);
    if total_only && measured_total.is_none() {
        return Err(ModelError::invalid(
            "experiment_id",
            "the log has no current column that matches the run's motors",
        ));
    }
    let (mut simulated_total, mut total_magnitude) = (None, true);
    if let (true, Some(measured)) = (total_only, measured_total.as_deref()) {
        let (mut total, bus) = sim.total_current();
        if bus {
            warnings.push(
                "the log has only a total current: it is compared with the simulated bus current Σ d_i·I_i (a supply-line sensor, MODEL.md 5)".into(),
            );
            total_magnitude = match options.current_sign {
                CurrentSign::Signed => false,
                CurrentSign::Magnitude => true,
                CurrentSign::Auto => log_is_unsigned([measured], [total.as_slice()]),
            };
            if total_magnitude {
                total.iter_mut().for_each(|v| *v = v.abs());
                if options.current_sign == CurrentSign::Magnitude {
                    measured_total =
                        measured_total.map(|m| Cow::Owned(m.iter().map(|v| v.abs()).collect()));
                } else {
                    warnings.push(
                        "total: the measured current never goes below its noise while the simulated bus current reverses (regeneration): it is compared with |simulated| (set options.current_sign to `signed` to compare as they are)".into(),
                    );
                }
            }
        } else {
            warnings.push(
                "the log has only a total current: it is compared with the sum of the simulated |I| (a quasi-static run has no duty cycle, so this is an upper bound of a bus current, MODEL.md 5)".into(),
            );
        }
        simulated_total = Some(total);
    }

    // The sign: every statistic, the balance and the lag search use the same values.
    let unsigned_log = match options.current_sign {
        CurrentSign::Signed => false,
        CurrentSign::Magnitude => true,
        CurrentSign::Auto => log_is_unsigned(
            channels.iter().map(|c| c.values.as_ref()),
            channels.iter().map(|c| c.sim.as_ref()),
        ),
    };
    if unsigned_log && options.current_sign == CurrentSign::Auto && !channels.is_empty() {
        let names: Vec<&str> = channels.iter().map(|c| c.name.as_str()).collect();
        warnings.push(format!(
            "currents look unsigned: every channel ({}) stays ≥ 0 while the simulated current reverses, so the sensors report |I| and every channel is compared with |simulated| (set options.current_sign to `signed` to compare as they are)",
            names.join(", ")
        ));
    }
    for c in &mut channels {
        c.magnitude = unsigned_log;
        if c.magnitude {
            c.sim = Cow::Owned(c.sim.iter().map(|v| v.abs()).collect());
            if options.current_sign == CurrentSign::Magnitude {
                c.values = Cow::Owned(c.values.iter().map(|v| v.abs()).collect());
            }
        }
    }

    let dt = median_step(&t_meas);
    // Lag: correlate Σ|I| on a uniform grid at the measured step, interpolating both
    // sides straight from their channels.
    let search_lag = |channels: &[Channel<'_>], measured_total: Option<&[f64]>| {
        if !(options.max_lag_s > 0.0 && dt > 0.0) {
            return (0.0, None);
        }
        let start = t_meas[0].max(sim.t_s[0]);
        let end = t_meas[t_meas.len() - 1].min(sim_end);
        let steps = ((end - start) / dt).floor() as usize;
        if steps < 4 {
            return (0.0, None);
        }
        let (s, m) = match measured_total {
            Some(total) if total_only => (
                interpolate_uniform(
                    sim.t_s,
                    |k| simulated_total.as_ref().map_or(0.0, |s| s[k].abs()),
                    start,
                    dt,
                    steps + 1,
                ),
                interpolate_uniform(&t_meas, |k| total[k].abs(), start, dt, steps + 1),
            ),
            _ => (
                interpolate_uniform(
                    sim.t_s,
                    |k| channels.iter().map(|c| c.sim[k].abs()).sum(),
                    start,
                    dt,
                    steps + 1,
                ),
                interpolate_uniform(
                    &t_meas,
                    |k| channels.iter().map(|c| c.values[k].abs()).sum(),
                    start,
                    dt,
                    steps + 1,
                ),
            ),
        };
        find_lag(&s, &m, dt, options.max_lag_s)
    };

    // Offset removal (from an idle stretch only, MODEL.md 7) and filtering act on the
    // measurement only.
    let mut offset = None;
    if options.remove_offset {
        // Where the simulated robot is at rest, in the log's time: after a first lag
        // search (Pearson's r, so the offset does not move it).
        let first_lag = search_lag(&channels, measured_total.as_deref()).0;
        let rest_from = moves_from(&channels, sim.t_s);
        let (idle, source) = match options.idle_window_s {
            Some([a, b]) => {
                let idle = t_meas.partition_point(|&t| t < a)..t_meas.partition_point(|&t| t <= b);
                if idle.is_empty() {
                    return Err(ModelError::invalid(
                        "options.idle_window_s",
                        format!("no measured sample lies in [{a}, {b}] s"),
                    ));
                }
                if t_meas[idle.end - 1] - first_lag >= rest_from {
                    warnings.push(format!(
                        "options.idle_window_s [{a}, {b}] s holds samples where the simulated robot moves (from t = {:.3} s of the log): the offset may hold some of the motion's current",
                        rest_from + first_lag
                    ));
                }
                (idle, "given")
            }
            None => (
                idle_stretch(&t_meas, &channels, rest_from, first_lag),
                "detected",
            ),
        };
        if idle.len() < 3 {
            warnings.push(
                "remove_offset: the log has no idle stretch at its start (the simulated robot moves, or the current is not flat, from the first samples): no offset removed".into(),
            );
        } else {
            let remove = |x: &mut Cow<'_, [f64]>| {
                let offset = x[idle.clone()].iter().sum::<f64>() / idle.len() as f64;
                x.to_mut().iter_mut().for_each(|v| *v -= offset);
                offset
            };
            let mut removed_a = BTreeMap::new();
            for c in &mut channels {
                let o = remove(&mut c.values);
                warnings.push(format!("offset of {o:.4} A removed from {}", c.name));
                removed_a.insert(c.name.clone(), o);
            }
            if let Some(x) = &mut measured_total {
                let o = remove(x);
                removed_a.insert("total".into(), o);
            }
            let window_s = [t_meas[idle.start], t_meas[idle.end - 1]];
            warnings.push(format!(
                "offset taken from the idle stretch {:.3} s to {:.3} s of the log ({} samples, {:.3} s, {source})",
                window_s[0],
                window_s[1],
                idle.len(),
                window_s[1] - window_s[0]
            ));
            offset = Some(OffsetReport {
                window_s,
                length_s: window_s[1] - window_s[0],
                samples: idle.len(),
                source: source.into(),
                removed_a,
            });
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
    let (lag_s, lag_correlation) = search_lag(&channels, measured_total.as_deref());
    // A lag at the edge of the search is no alignment: the best one may lie beyond it.
    if options.max_lag_s > 0.0 && lag_s.abs() >= 0.98 * options.max_lag_s {
        warnings.push(format!(
            "the lag found, {lag_s:.3} s, is at the edge of the search (options.max_lag_s = {} s): the best alignment may lie beyond it; widen the search, or check the log's clock and that it records this run",
            options.max_lag_s
        ));
    }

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
        simulated_total,
        total_magnitude,
        lag_s,
        lag_correlation,
        keep,
        plan,
        offset,
        warnings,
    })
}

/// The run's motors as `M1`..`Mn`, no map: what a log of numbered channels needs.
fn default_matching(sim: &Simulated<'_>) -> Matching {
    Matching {
        motor_names: (1..=sim.current_a.len()).map(|k| format!("M{k}")).collect(),
        motor_map: None,
    }
}

pub fn validate(
    sim: &Simulated<'_>,
    log: &ParsedLog,
    options: &ValidationOptions,
) -> Result<ValidationResult, ModelError> {
    validate_matched(sim, log, options, &default_matching(sim))
}

/// [`validate`] with the run's motor names and an optional channel → motors map.
pub fn validate_matched(
    sim: &Simulated<'_>,
    log: &ParsedLog,
    options: &ValidationOptions,
    matching: &Matching,
) -> Result<ValidationResult, ModelError> {
    let Alignment {
        t_meas,
        channels,
        measured_total,
        total_only,
        simulated_total,
        total_magnitude,
        lag_s,
        lag_correlation,
        keep,
        plan,
        offset,
        mut warnings,
    } = align(sim, log, options, matching)?;
    let overlap_s = t_meas[keep.end - 1] - t_meas[keep.start];
    // A log much longer than the run (or the reverse) is compared on the overlap only:
    // said, so that "RMSE 0.1 A" is not read as the whole log's (issue 29).
    let log_span = t_meas[t_meas.len() - 1] - t_meas[0];
    let run_span = sim.t_s[sim.t_s.len() - 1] - sim.t_s[0];
    let longer = log_span.max(run_span);
    if longer > 0.0 && overlap_s < MIN_OVERLAP_FRACTION * longer {
        warnings.push(format!(
            "the comparison covers {overlap_s:.1} s: the log spans {log_span:.1} s and the run {run_span:.1} s ({:.0} % of the longer); simulate the log's own motion (trajectory from the log) to compare all of it",
            100.0 * overlap_s / longer
        ));
    }
    let supply = options.supply_v;

    let mut motors = Vec::new();
    let (mut meas_sum, mut sim_sum) = (0.0, 0.0);
    // Every channel's statistics in two passes over the plan (no interpolated copies).
    let compared = plan.compare(
        &channels.iter().map(|c| &c.sim[..]).collect::<Vec<_>>(),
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
            channel: channel.source.clone(),
            motors: channel.motors.clone(),
            current_sign: sign_name(channel.magnitude).into(),
            rmse_a: a.rmse_a,
            mae_a: a.mae_a,
            pearson: a.pearson,
            bias_a: a.bias_a,
            balance: b,
        });
    }
    let current_sign = if total_only || channels.iter().all(|c| c.magnitude) {
        if total_only {
            sign_name(total_magnitude)
        } else {
            sign_name(true)
        }
    } else if channels.iter().all(|c| !c.magnitude) {
        "signed"
    } else {
        "mixed"
    };
    let total = match &measured_total {
        Some(total) if total_only => {
            let m = &total[keep.clone()];
            let sums = simulated_total.as_deref().unwrap_or_default();
            let c = plan.compare(&[sums], &[m])[0];
            if c.agreement.pearson.is_none() {
                warnings.push("Pearson r of the total is undefined: a series is constant".into());
            }
            let b = balance(c.measured_mean_abs_a, c.simulated_mean_abs_a, supply);
            TotalValidation {
                balance: b,
                agreement: Some(c.agreement),
            }
        }
        _ => {
            let b = balance(meas_sum, sim_sum, supply);
            TotalValidation {
                balance: b,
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
        current_sign: current_sign.into(),
        offset,
        warnings,
    })
}

fn sign_name(magnitude: bool) -> &'static str {
    if magnitude { "magnitude" } else { "signed" }
}

/// One compared channel of [`AlignedSeries`].
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedChannel {
    /// `M1`..`Mn`.
    pub motor: String,
    /// After offset removal and the moving average, A.
    pub measured_a: Vec<f64>,
    /// Interpolated at the measured time stamps minus the lag, A (|simulated| when
    /// `magnitude`).
    pub simulated_a: Vec<f64>,
    /// Compared as magnitudes: the log's sensors report |I| (`current_sign`).
    pub magnitude: bool,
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
    /// A total-only log's total is compared as a magnitude (an unsigned supply sensor).
    pub total_magnitude: bool,
}

/// The measured and simulated currents of a validation after lag, offset removal and
/// filtering, on the measured time stamps within the overlap (MODEL.md 7).
pub fn aligned_series(
    sim: &Simulated<'_>,
    log: &ParsedLog,
    options: &ValidationOptions,
) -> Result<AlignedSeries, ModelError> {
    aligned_series_matched(sim, log, options, &default_matching(sim))
}

/// [`aligned_series`] with the run's motor names and a channel → motors map.
pub fn aligned_series_matched(
    sim: &Simulated<'_>,
    log: &ParsedLog,
    options: &ValidationOptions,
    matching: &Matching,
) -> Result<AlignedSeries, ModelError> {
    let a = align(sim, log, options, matching)?;
    let keep = a.keep.clone();
    let mut motors = Vec::with_capacity(a.channels.len());
    for channel in &a.channels {
        motors.push(AlignedChannel {
            motor: channel.name.clone(),
            measured_a: channel.values[keep.clone()].to_vec(),
            simulated_a: a.plan.apply(&channel.sim),
            magnitude: channel.magnitude,
        });
    }
    let abs_sum = |columns: &[&Vec<f64>]| -> Vec<f64> {
        (0..keep.len())
            .map(|k| columns.iter().map(|c| c[k].abs()).sum())
            .collect()
    };
    let (total_measured_a, total_simulated_a) = match &a.measured_total {
        Some(total) if a.total_only => {
            let sums = a.simulated_total.as_deref().unwrap_or_default();
            (total[keep.clone()].to_vec(), a.plan.apply(sums))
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
        total_magnitude: a.total_only && a.total_magnitude,
    })
}

fn pearson_const(x: &[f64]) -> bool {
    x.windows(2).all(|w| w[0] == w[1])
}
