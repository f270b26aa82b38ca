//! The validation as it was before the performance work of issue 4 (commit dc009d4),
//! verbatim but for the option checks (the reference is only called with valid options):
//! the optimised `validate` must give the same result to the last bit, on the bench's kind
//! of log and on every option path.
//!
//! Issue 12 added what the reference does not compute (the channel → motor pairing, the
//! current sign, the offset's idle stretch): [`assert_same`] checks those on their own and
//! compares the rest. A detected idle stretch is handed to the reference as the window it
//! was given.

use omnisim::analysis::csvlog::ParsedLog;
use omnisim::analysis::validation::{
    Matching, Simulated, ValidationOptions, ValidationResult, validate, validate_matched,
};

#[allow(dead_code, clippy::all)]
mod reference {
    use omnisim::analysis::csvlog::ParsedLog;
    use omnisim::analysis::metrics::{Agreement, Balance};
    use omnisim::analysis::validation::{
        MotorValidation, Simulated, TotalValidation, ValidationOptions, ValidationResult,
    };
    use omnisim::model::error::ModelError;

    /// Linear interpolation of (t, y) at `at` (t strictly increasing); None outside [t0, tn].
    pub fn interpolate(t: &[f64], y: &[f64], at: &[f64]) -> Vec<Option<f64>> {
        let mut out = Vec::with_capacity(at.len());
        let mut k = 0;
        for &x in at {
            if t.is_empty() || x < t[0] || x > t[t.len() - 1] {
                out.push(None);
                continue;
            }
            // `at` is usually increasing: walk forward, restart if it is not.
            if k >= t.len() || t[k] > x {
                k = 0;
            }
            while k + 1 < t.len() && t[k + 1] < x {
                k += 1;
            }
            if k + 1 >= t.len() {
                out.push(Some(y[t.len() - 1]));
                continue;
            }
            let (t0, t1) = (t[k], t[k + 1]);
            let w = if t1 > t0 {
                ((x - t0) / (t1 - t0)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            out.push(Some(y[k] + w * (y[k + 1] - y[k])));
        }
        out
    }

    /// Where each of the points `at` falls in the increasing time stamps `t`: the left
    /// neighbour and the weight of the right one. Computed once, applied to many channels.
    pub struct InterpolationPlan {
        left: Vec<usize>,
        weight: Vec<f64>,
    }

    impl InterpolationPlan {
        /// Points outside [t0, tn] are clamped to the ends.
        pub fn new(t: &[f64], at: &[f64]) -> InterpolationPlan {
            let last = t.len().saturating_sub(1);
            let mut left = Vec::with_capacity(at.len());
            let mut weight = Vec::with_capacity(at.len());
            let mut k = 0;
            for &x in at {
                if k > last || (k > 0 && t[k] > x) {
                    k = 0;
                }
                while k + 1 < last && t[k + 1] < x {
                    k += 1;
                }
                let (t0, t1) = (t[k], t[(k + 1).min(last)]);
                let w = if t1 > t0 {
                    ((x - t0) / (t1 - t0)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                left.push(k);
                weight.push(w);
            }
            InterpolationPlan { left, weight }
        }

        pub fn apply(&self, y: &[f64]) -> Vec<f64> {
            let last = y.len().saturating_sub(1);
            self.left
                .iter()
                .zip(&self.weight)
                .map(|(&k, &w)| y[k] + w * (y[(k + 1).min(last)] - y[k]))
                .collect()
        }
    }

    /// Centred moving average over `window` samples (odd; 1 = none), shrinking at the ends.
    pub fn moving_average(x: &[f64], window: usize) -> Vec<f64> {
        if window <= 1 || x.is_empty() {
            return x.to_vec();
        }
        let half = window / 2;
        let mut prefix = Vec::with_capacity(x.len() + 1);
        prefix.push(0.0);
        for v in x {
            prefix.push(prefix[prefix.len() - 1] + v);
        }
        (0..x.len())
            .map(|k| {
                let lo = k.saturating_sub(half);
                let hi = (k + half + 1).min(x.len());
                (prefix[hi] - prefix[lo]) / (hi - lo) as f64
            })
            .collect()
    }

    /// RMSE = sqrt(mean((s−m)²)), MAE = mean|s−m|, Pearson r, bias = mean(s−m).
    pub fn agreement(sim: &[f64], meas: &[f64]) -> Agreement {
        let n = sim.len().min(meas.len());
        if n == 0 {
            return Agreement {
                rmse_a: f64::NAN,
                mae_a: f64::NAN,
                pearson: None,
                bias_a: f64::NAN,
            };
        }
        let nf = n as f64;
        let (mut se, mut ae, mut bias) = (0.0, 0.0, 0.0);
        for k in 0..n {
            let d = sim[k] - meas[k];
            se += d * d;
            ae += d.abs();
            bias += d;
        }
        Agreement {
            rmse_a: (se / nf).sqrt(),
            mae_a: ae / nf,
            pearson: pearson(&sim[..n], &meas[..n]),
            bias_a: bias / nf,
        }
    }

    /// Pearson's r, or None when either series has no variance.
    pub fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
        let n = a.len().min(b.len());
        if n < 2 {
            return None;
        }
        let nf = n as f64;
        let ma = a[..n].iter().sum::<f64>() / nf;
        let mb = b[..n].iter().sum::<f64>() / nf;
        let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
        for k in 0..n {
            let (da, db) = (a[k] - ma, b[k] - mb);
            sab += da * db;
            saa += da * da;
            sbb += db * db;
        }
        // Relative to the signal's own scale, a variance this small is round-off.
        let scale_a = a[..n]
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .max(f64::MIN_POSITIVE);
        let scale_b = b[..n]
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .max(f64::MIN_POSITIVE);
        if saa <= 1e-24 * scale_a || sbb <= 1e-24 * scale_b {
            return None;
        }
        Some((sab / (saa.sqrt() * sbb.sqrt())).clamp(-1.0, 1.0))
    }

    /// mean |x|.
    pub fn mean_abs(x: &[f64]) -> f64 {
        if x.is_empty() {
            0.0
        } else {
            x.iter().map(|v| v.abs()).sum::<f64>() / x.len() as f64
        }
    }

    /// (a − b) / a · 100, the papers' error and reduction; None when a = 0.
    pub fn percent_drop(a: f64, b: f64) -> Option<f64> {
        (a != 0.0).then(|| (a - b) / a * 100.0)
    }

    pub fn balance(measured_mean_abs_a: f64, simulated_mean_abs_a: f64, supply_v: f64) -> Balance {
        let (pm, ps) = (
            supply_v * measured_mean_abs_a,
            supply_v * simulated_mean_abs_a,
        );
        Balance {
            measured_mean_abs_a,
            simulated_mean_abs_a,
            current_error_pct: percent_drop(measured_mean_abs_a, simulated_mean_abs_a),
            measured_power_w: pm,
            simulated_power_w: ps,
            power_error_pct: percent_drop(pm, ps),
        }
    }

    /// Finds the lag τ (s) in [−max_lag, +max_lag] that maximises the correlation between
    /// `sim(t − τ)` and the measurement, both sampled on the uniform step `dt` (s).
    /// Coarse to fine: the whole range is searched on block means (blocks of about
    /// √max_shift samples), then the block halves and only ±2 blocks around the best shift
    /// are searched again, down to single samples. A 1 M-sample log with ±0.5 s at 1 kHz
    /// then costs some 2·10⁷ operations instead of 10⁹.
    pub fn find_lag(sim: &[f64], meas: &[f64], dt: f64, max_lag_s: f64) -> (f64, Option<f64>) {
        let n = sim.len().min(meas.len());
        let max_shift = ((max_lag_s / dt).round() as i64).clamp(0, n as i64 / 2);
        if max_shift == 0 || n < 4 {
            return (0.0, pearson(&sim[..n], &meas[..n]));
        }
        // Correlation of a[k − shift] with b[k] over their overlap.
        let score = |a: &[f64], b: &[f64], shift: i64| -> f64 {
            let (sa, sb) = if shift >= 0 {
                (&a[..a.len() - shift as usize], &b[shift as usize..])
            } else {
                (&a[(-shift) as usize..], &b[..b.len() - (-shift) as usize])
            };
            pearson(sa, sb).unwrap_or(f64::NEG_INFINITY)
        };
        let block_means = |x: &[f64], block: usize| -> Vec<f64> {
            x[..n]
                .chunks(block)
                .map(|c| c.iter().sum::<f64>() / c.len() as f64)
                .collect()
        };
        // The best shift in [lo, hi] (in samples of the given block size); ties go to the
        // smaller |shift|.
        let best_in = |a: &[f64], b: &[f64], lo: i64, hi: i64| -> (i64, f64) {
            (lo..=hi)
                .map(|s| (s, score(a, b, s)))
                .fold((0i64, f64::NEG_INFINITY), |m, c| {
                    if c.1 > m.1 || (c.1 == m.1 && c.0.abs() < m.0.abs()) {
                        c
                    } else {
                        m
                    }
                })
        };
        let mut block = (max_shift as f64).sqrt().floor().max(1.0) as usize;
        let (a, b) = (block_means(sim, block), block_means(meas, block));
        let coarse_max = max_shift / block as i64;
        let (mut best, mut r) = best_in(&a, &b, -coarse_max, coarse_max);
        let mut best_samples = best * block as i64;
        while block > 1 {
            block = (block / 2).max(1);
            let (a, b);
            let (sa, sb): (&[f64], &[f64]) = if block == 1 {
                (&sim[..n], &meas[..n])
            } else {
                a = block_means(sim, block);
                b = block_means(meas, block);
                (&a, &b)
            };
            let centre = (best_samples as f64 / block as f64).round() as i64;
            let limit = max_shift / block as i64;
            let span = 3;
            (best, r) = best_in(
                sa,
                sb,
                (centre - span).max(-limit),
                (centre + span).min(limit),
            );
            best_samples = best * block as i64;
        }
        (best_samples as f64 * dt, r.is_finite().then_some(r))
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
                channel: String::new(),
                motors: Vec::new(),
                current_sign: String::new(),
                rmse_a: a.rmse_a,
                mae_a: a.mae_a,
                pearson: a.pearson,
                bias_a: a.bias_a,
                balance: b,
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
                balance: b,
                agreement: Some(a),
            }
        } else {
            let b = balance(meas_sum, sim_sum, supply);
            TotalValidation {
                balance: b,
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
            current_sign: String::new(),
            offset: None,
            warnings,
        })
    }

    fn pearson_const(x: &[f64]) -> bool {
        x.windows(2).all(|w| w[0] == w[1])
    }
}

/// Motor current `m` at time `t`, A: slow sines with a ripple, like a robot driving.
fn current_a(t: f64, m: usize) -> f64 {
    let phase = m as f64 * 0.7;
    0.6 * (0.9 * t + phase).sin() + 0.25 * (3.1 * t + 2.0 * phase).sin() + 0.05 * m as f64
}

/// A run of `n` samples at `dt` and a log of it `lag_s` late, scaled, offset, with a small
/// deterministic noise, on its own (non-uniform when `jitter`) clock starting at `t0_s`.
struct Case {
    t: Vec<f64>,
    sim: Vec<Vec<f64>>,
    log: ParsedLog,
}

fn case(n: usize, dt: f64, lag_s: f64, t0_s: f64, jitter: bool, total_only: bool) -> Case {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let sim: Vec<Vec<f64>> = (1..=4)
        .map(|m| t.iter().map(|&t| current_a(t, m)).collect())
        .collect();
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut noise = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let time_s: Vec<f64> = (0..n)
        .map(|k| k as f64 * dt + if jitter { 0.3 * dt * noise() } else { 0.0 })
        .collect();
    let measured = |m: usize, noise: &mut dyn FnMut() -> f64| -> Vec<f64> {
        time_s
            .iter()
            .map(|&t| 1.1 * current_a(t - lag_s, m) + 0.02 + 0.01 * noise())
            .collect()
    };
    let mut log = ParsedLog::default();
    if total_only {
        let channels: Vec<Vec<f64>> = (1..=4).map(|m| measured(m, &mut noise)).collect();
        log.total_a = Some(
            (0..n)
                .map(|k| channels.iter().map(|c| c[k].abs()).sum())
                .collect(),
        );
    } else {
        log.motors = (1..=4).map(|m| (m, measured(m, &mut noise))).collect();
    }
    log.time_s = time_s.iter().map(|t| t + t0_s).collect();
    Case { t, sim, log }
}

/// The result without what the reference does not compute; the new parts checked here.
fn comparable(mut new: ValidationResult) -> ValidationResult {
    for m in &mut new.motors {
        assert_eq!(m.current_sign, "signed", "these logs are signed");
        assert_eq!(m.motors, std::slice::from_ref(&m.motor));
        m.channel.clear();
        m.motors.clear();
        m.current_sign.clear();
    }
    new.current_sign.clear();
    new.offset = None;
    new.warnings.retain(|w| {
        !w.starts_with("offset taken from")
            && !w.contains("not in options.motor_map")
            && !w.starts_with("remove_offset: the log has no idle stretch")
            && !w.contains("holds samples where the simulated robot moves")
            // Issue 24's hint on a lag at the search bound: not in the reference.
            && !w.contains("is at the edge of the search")
    });
    new
}

fn assert_same(case: &Case, options: &ValidationOptions) {
    assert_same_matched(case, options, None);
}

fn assert_same_matched(case: &Case, options: &ValidationOptions, matching: Option<&Matching>) {
    let sim = Simulated {
        t_s: &case.t,
        current_a: &case.sim,
        duty: None,
    };
    let new = match matching {
        Some(m) => validate_matched(&sim, &case.log, options, m),
        None => validate(&sim, &case.log, options),
    }
    .expect("a validation");
    // The reference takes the offset from the stretch the validation found.
    let mut given = *options;
    if options.remove_offset {
        match &new.offset {
            Some(offset) => {
                assert!(offset.samples >= 3 && offset.length_s > 0.0, "{offset:?}");
                given.idle_window_s = Some(offset.window_s);
            }
            None => {
                // No idle stretch: nothing removed, and said so.
                assert!(options.idle_window_s.is_none());
                assert!(
                    new.warnings.iter().any(|w| w.contains("no idle stretch")),
                    "{:?}",
                    new.warnings
                );
                given.remove_offset = false;
            }
        }
    }
    let mut old = reference::validate(&sim, &case.log, &given).expect("a reference validation");
    old.options = *options;
    old.warnings.retain(|w| !w.contains("ignored"));
    let new = comparable(new);
    // Debug prints every f64 exactly, and tells -0.0 from 0.0.
    assert_eq!(format!("{new:?}"), format!("{old:?}"), "{options:?}");
}

#[test]
fn the_optimised_validation_gives_the_reference_result_to_the_last_bit() {
    let uniform = case(20_000, 1e-3, 0.2, 0.0, false, false);
    let jittered = case(20_000, 1e-3, -0.13, 0.0, true, false);
    let late_clock = case(5_000, 2e-3, 0.05, 1.7e9, false, false);
    let total = case(20_000, 1e-3, 0.31, 0.0, true, true);
    let options = [
        ValidationOptions::default(),
        ValidationOptions {
            max_lag_s: 0.0,
            ..ValidationOptions::default()
        },
        ValidationOptions {
            remove_offset: true,
            ..ValidationOptions::default()
        },
        ValidationOptions {
            remove_offset: true,
            idle_window_s: Some([2.0, 2.5]),
            filter_window_s: 0.011,
            supply_v: 24.0,
            ..ValidationOptions::default()
        },
        ValidationOptions {
            filter_window_s: 0.05,
            max_lag_s: 0.4,
            ..ValidationOptions::default()
        },
    ];
    for case in [&uniform, &jittered, &late_clock, &total] {
        for o in &options {
            assert_same(case, o);
        }
    }
}

#[test]
fn a_log_with_one_motor_more_than_the_run_gives_the_reference_result() {
    let mut c = case(8_000, 1e-3, 0.1, 0.0, false, false);
    c.sim.truncate(3);
    // Issue 12: an unmatched channel is an error without a map, and the map pairs the rest.
    let sim = Simulated {
        t_s: &c.t,
        current_a: &c.sim,
        duty: None,
    };
    let e = validate(&sim, &c.log, &ValidationOptions::default()).unwrap_err();
    assert!(e.to_string().contains("M4"), "{e}");
    let map = Matching {
        motor_names: vec!["M1".into(), "M2".into(), "M3".into()],
        motor_map: Some(
            (1..=3)
                .map(|k| (format!("M{k}"), vec![format!("M{k}")]))
                .collect(),
        ),
    };
    assert_same_matched(&c, &ValidationOptions::default(), Some(&map));
}

#[test]
fn a_constant_channel_warns_as_the_reference_does() {
    let mut c = case(8_000, 1e-3, 0.1, 0.0, false, false);
    c.log.motors[1].1.iter_mut().for_each(|v| *v = 0.5);
    c.sim[2].iter_mut().for_each(|v| *v = -0.25);
    // A constant 0.5 A against a reversing simulation looks like a |I| sensor to `auto`
    // (issue 12): the reference compares as signed.
    let signed = ValidationOptions {
        current_sign: omnisim::analysis::validation::CurrentSign::Signed,
        ..ValidationOptions::default()
    };
    assert_same(&c, &signed);
}

#[test]
fn the_lag_search_gives_the_reference_lag_and_correlation_on_any_length() {
    use omnisim::analysis::metrics::find_lag;
    let mut seed = 7u64;
    let mut noise = move || {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for n in [5, 10, 63, 64, 65, 129, 1000, 4097, 30_011] {
        // A random walk (slow, like a current) and a delayed, noisy copy.
        let mut walk = Vec::with_capacity(n + 40);
        let mut v = 0.0;
        for _ in 0..n + 40 {
            v += noise();
            walk.push(v);
        }
        let sim = &walk[40..];
        let meas: Vec<f64> = (0..n).map(|k| walk[k + 17] + 0.1 * noise()).collect();
        for max_lag_s in [0.003, 0.05, 0.5, 2.0] {
            let new = find_lag(sim, &meas, 1e-3, max_lag_s);
            let old = reference::find_lag(sim, &meas, 1e-3, max_lag_s);
            assert_eq!(
                format!("{new:?}"),
                format!("{old:?}"),
                "n {n}, ±{max_lag_s} s"
            );
        }
    }
}
