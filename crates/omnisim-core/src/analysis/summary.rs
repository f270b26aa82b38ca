//! The run SUMMARY of API.md from a simulated series (MODEL.md sections 4 and 8):
//! per motor mean |I|, RMS, peak, charge, revolutions, U·mean|I| and energy; totals; cost.
//! "Per motor" is per motor group (MODEL.md 1), named by the group.
//! Means are time averages, (1/T)∫|I| dt with the trapezoidal rule, so that they do not
//! depend on where the samples fall.

use serde::{Deserialize, Serialize};

use super::cost::{CostForm, CostTerms, CostWeights, duration, integrate_abs, weighted};
use crate::model::dynamic::SupplyReport;
use crate::model::series::Series;
use crate::model::trajectory::path_length_m;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct MotorSummary {
    /// `M1`, `M2`, … by position.
    pub motor: String,
    /// The motor's name: its group's (`left`), or `M1`, … without groups.
    pub name: String,
    pub mean_abs_current_a: f64,
    pub rms_current_a: f64,
    pub peak_current_a: f64,
    pub charge_as: f64,
    /// Turns of the motor's wheels (the wheel side), ∫|φ̇_k| dt / 2π.
    pub revolutions: f64,
    /// supply_v · mean|I|, W (the papers' 12 V input-power estimate).
    pub mean_power_w: f64,
    pub energy_j: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TotalSummary {
    pub mean_abs_current_a: f64,
    /// U · Σ mean|I_k|, W (MODEL.md 4's estimate, both models).
    pub mean_power_w: f64,
    /// U · max_t Σ|I_k(t)|, W.
    pub peak_power_w: f64,
    /// ∫ U Σ|I_k| dt, J (MODEL.md 4, both models; a dynamic run's bus energy, signed, is
    /// `supply.bus_energy_j`).
    pub energy_j: f64,
    pub charge_as: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = Cost))]
pub struct CostSummary {
    pub value: f64,
    pub weights: CostWeights,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Tracking {
    pub rms_error_m: f64,
    pub max_error_m: f64,
    pub final_error_m: f64,
    pub max_heading_error_rad: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Summary {
    pub duration_s: f64,
    pub distance_m: f64,
    pub motors: Vec<MotorSummary>,
    pub total: TotalSummary,
    pub cost: CostSummary,
    pub tracking: Option<Tracking>,
    /// Dynamic runs only: the real bus energy and input power beside the papers' estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supply: Option<SupplyReport>,
}

/// ∫ x² dt, trapezoidal.
fn integrate_sq(t: &[f64], x: &[f64]) -> f64 {
    t.windows(2)
        .zip(x.windows(2))
        .map(|(t, x)| 0.5 * (x[0] * x[0] + x[1] * x[1]) * (t[1] - t[0]))
        .sum()
}

pub fn summarize(series: &Series, supply_v: f64, weights: CostWeights) -> Summary {
    let t = &series.t_s;
    let duration_s = duration(series);
    let per_time = |x: f64| {
        if duration_s > 0.0 {
            x / duration_s
        } else {
            0.0
        }
    };
    let motors: Vec<MotorSummary> = series
        .current_a
        .iter()
        .enumerate()
        .map(|(i, current)| {
            let rate = series.motor_wheel_rad_s(i);
            let charge_as = integrate_abs(t, current);
            let mean_abs = per_time(charge_as);
            MotorSummary {
                motor: format!("M{}", i + 1),
                name: series.motor_name(i),
                mean_abs_current_a: mean_abs,
                rms_current_a: per_time(integrate_sq(t, current)).sqrt(),
                peak_current_a: current.iter().fold(0.0, |m, c| f64::max(m, c.abs())),
                charge_as,
                revolutions: integrate_abs(t, rate) / (2.0 * std::f64::consts::PI),
                mean_power_w: supply_v * mean_abs,
                energy_j: supply_v * charge_as,
            }
        })
        .collect();
    let total_mean: f64 = motors.iter().map(|m| m.mean_abs_current_a).sum();
    let distance_m = path_length_m(&series.x_m, &series.y_m);
    let charge_as: f64 = motors.iter().map(|m| m.charge_as).sum();
    let peak_abs_sum = (0..series.len())
        .map(|k| series.current_a.iter().map(|c| c[k].abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let total = TotalSummary {
        mean_abs_current_a: total_mean,
        mean_power_w: supply_v * total_mean,
        peak_power_w: supply_v * peak_abs_sum,
        // MODEL.md 4: E = ∫ U Σ|I| dt, the same for both models (a dynamic run's p_w is
        // the signed bus power; integrating its magnitude mixed the two definitions).
        energy_j: supply_v * charge_as,
        charge_as,
    };
    // The integral form of the cost from the motors' charge and the wheels' revolutions
    // (as `cost::cost` computes it from a stored series).
    let terms = CostTerms {
        current: total.charge_as,
        rotations: series
            .wheel_rad_s
            .iter()
            .map(|w| integrate_abs(t, w) / (2.0 * std::f64::consts::PI))
            .sum(),
        time_s: duration_s,
    };
    let c = weighted(terms, weights, CostForm::Integral);
    Summary {
        duration_s,
        distance_m,
        motors,
        total,
        cost: CostSummary {
            value: c.value,
            weights,
        },
        tracking: None,
        supply: None,
    }
}

/// The path error of a run with a reference (dynamic runs): the distance between the
/// actual and the reference position, RMS over time (trapezoidal), largest and final,
/// and the largest heading error wrapped to (−π, π]. None without a reference.
pub fn tracking(series: &Series) -> Option<Tracking> {
    let r = series.reference.as_ref()?;
    let error: Vec<f64> = (0..series.len())
        .map(|k| (series.x_m[k] - r.x_ref_m[k]).hypot(series.y_m[k] - r.y_ref_m[k]))
        .collect();
    let duration_s = duration(series);
    let rms_error_m = if duration_s > 0.0 {
        (integrate_sq(&series.t_s, &error) / duration_s).sqrt()
    } else {
        error.first().copied().unwrap_or(0.0)
    };
    let max_heading_error_rad = series
        .theta_rad
        .iter()
        .zip(&r.theta_ref_rad)
        .map(|(a, b)| crate::model::trajectory::wrap_angle(a - b).abs())
        .fold(0.0, f64::max);
    Some(Tracking {
        rms_error_m,
        max_error_m: error.iter().copied().fold(0.0, f64::max),
        final_error_m: error.last().copied().unwrap_or(0.0),
        max_heading_error_rad,
    })
}

/// [`summarize`] fed chunk by chunk (a summary-only run holds one chunk of its series,
/// not the whole): each chunk continues the last (the trapezoids across a chunk boundary
/// use the previous chunk's last sample). Every integral adds its terms in sample order,
/// as `summarize` does, so the summary is the same to the last bit.
#[derive(Debug, Clone)]
pub struct SummaryAccumulator {
    motors: Vec<crate::model::robot::MotorGroup>,
    samples: usize,
    first_t_s: f64,
    /// The previous sample: t, x, y, each motor's current, each wheel's rate.
    last_t_s: f64,
    last_xy_m: [f64; 2],
    last_current_a: Vec<f64>,
    last_wheel_rad_s: Vec<f64>,
    distance_m: f64,
    /// The path's length when the caller knows it ([`SummaryAccumulator::with_distance_m`]):
    /// then the chunks' positions are not summed again.
    known_distance_m: Option<f64>,
    /// Per motor ∫|I| dt, ∫I² dt and max |I|.
    charge_as: Vec<f64>,
    square_a2s: Vec<f64>,
    peak_a: Vec<f64>,
    /// Per wheel ∫|φ̇| dt, rad.
    wheel_angle_rad: Vec<f64>,
    /// max over samples of Σ_k |I_k|, A.
    peak_abs_sum_a: f64,
    /// The last chunk's Σ_k |I_k| per sample (a buffer kept between chunks).
    abs_sum_a: Vec<f64>,
}

/// The value `Iterator::sum` starts from (−0.0 in today's std): an accumulator that
/// starts there gives the same bits as `.sum()` over the same terms, even for none.
fn empty_sum() -> f64 {
    std::iter::empty::<f64>().sum()
}

/// max(`init`, max |x|) over `xs`, four running maxima side by side. Every value is |x|
/// (≥ +0.0, or NaN, which `f64::max` passes over) and `init` is such a maximum, so the
/// order of comparisons cannot change the result: the same bits as a fold in order.
fn max_abs(init: f64, xs: &[f64]) -> f64 {
    let mut lanes = [init; 4];
    let mut quads = xs.chunks_exact(4);
    for quad in &mut quads {
        for (lane, x) in lanes.iter_mut().zip(quad) {
            *lane = f64::max(*lane, x.abs());
        }
    }
    let peak = f64::max(f64::max(lanes[0], lanes[1]), f64::max(lanes[2], lanes[3]));
    quads
        .remainder()
        .iter()
        .fold(peak, |m, x| f64::max(m, x.abs()))
}

/// Trapezoid sums of up to four columns in one pass over samples `start..`: `abs[j]`
/// gets ½(|x₀| + |x₁|)·Δt and `squares[j]` (when given) ½(x₀² + x₁²)·Δt for every pair of
/// successive samples, the pair across the chunk boundary joining `last_t_s`/`last[j]`
/// to the first sample. `last[j]` becomes the column's last value.
fn integrate_columns(
    t: &[f64],
    start: usize,
    last_t_s: f64,
    columns: &[Vec<f64>],
    last: &mut [f64],
    abs: &mut [f64],
    squares: Option<&mut [f64]>,
) {
    match columns.len() {
        1 => integrate_n::<1>(t, start, last_t_s, columns, last, abs, squares),
        2 => integrate_n::<2>(t, start, last_t_s, columns, last, abs, squares),
        3 => integrate_n::<3>(t, start, last_t_s, columns, last, abs, squares),
        4 => integrate_n::<4>(t, start, last_t_s, columns, last, abs, squares),
        n => unreachable!("integrate_columns takes 1 to 4 columns, not {n}"),
    }
}

/// [`integrate_columns`] for `N` columns: fixed-size arrays keep the `2N` running sums
/// in registers.
fn integrate_n<const N: usize>(
    t: &[f64],
    start: usize,
    last_t_s: f64,
    columns: &[Vec<f64>],
    last: &mut [f64],
    abs: &mut [f64],
    squares: Option<&mut [f64]>,
) {
    let len = t.len();
    let x: [&[f64]; N] = std::array::from_fn(|j| &columns[j][..len]);
    let mut x0: [f64; N] = std::array::from_fn(|j| last[j]);
    let mut a: [f64; N] = std::array::from_fn(|j| abs[j]);
    let mut t0 = last_t_s;
    match squares {
        Some(squares) => {
            let mut q: [f64; N] = std::array::from_fn(|j| squares[j]);
            for k in start..len {
                let dt = t[k] - t0;
                for j in 0..N {
                    let (v0, v1) = (x0[j], x[j][k]);
                    a[j] += 0.5 * (v0.abs() + v1.abs()) * dt;
                    q[j] += 0.5 * (v0 * v0 + v1 * v1) * dt;
                    x0[j] = v1;
                }
                t0 = t[k];
            }
            squares[..N].copy_from_slice(&q);
        }
        None => {
            for k in start..len {
                let dt = t[k] - t0;
                for j in 0..N {
                    let (v0, v1) = (x0[j], x[j][k]);
                    a[j] += 0.5 * (v0.abs() + v1.abs()) * dt;
                    x0[j] = v1;
                }
                t0 = t[k];
            }
        }
    }
    abs[..N].copy_from_slice(&a);
    for j in 0..N {
        last[j] = x[j][len - 1];
    }
}

impl SummaryAccumulator {
    /// For a series whose motors are these groups, in column order (their names and
    /// first wheels; empty means one motor per wheel named M1.., as in
    /// [`Series::motors`]). The column counts are the first chunk's.
    pub fn new(motors: &[crate::model::robot::MotorGroup]) -> Self {
        SummaryAccumulator::sized(motors.to_vec(), 0, 0)
    }

    fn sized(
        motors: Vec<crate::model::robot::MotorGroup>,
        motor_count: usize,
        wheels: usize,
    ) -> Self {
        SummaryAccumulator {
            motors,
            samples: 0,
            first_t_s: 0.0,
            last_t_s: 0.0,
            last_xy_m: [0.0; 2],
            last_current_a: vec![0.0; motor_count],
            last_wheel_rad_s: vec![0.0; wheels],
            distance_m: empty_sum(),
            known_distance_m: None,
            charge_as: vec![empty_sum(); motor_count],
            square_a2s: vec![empty_sum(); motor_count],
            peak_a: vec![0.0; motor_count],
            wheel_angle_rad: vec![empty_sum(); wheels],
            peak_abs_sum_a: 0.0,
            abs_sum_a: Vec::new(),
        }
    }

    /// The same accumulator, told the path's length of the series to come (a sweep's
    /// runs share their sampled motion: `quasistatic::Scratch::cached_path_length_m`). It
    /// must be [`path_length_m`] of the whole series' positions.
    pub fn with_distance_m(mut self, distance_m: f64) -> Self {
        self.known_distance_m = Some(distance_m);
        self
    }

    /// Samples seen so far.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Adds the next chunk of the series (same columns, the samples after the last).
    pub fn push(&mut self, chunk: &Series) {
        let len = chunk.len();
        if len == 0 {
            return;
        }
        let t = &chunk.t_s;
        if self.samples == 0 {
            // The columns are known with the first chunk.
            let (motors, wheels) = (chunk.current_a.len(), chunk.wheel_rad_s.len());
            let known = self.known_distance_m;
            *self = SummaryAccumulator::sized(std::mem::take(&mut self.motors), motors, wheels);
            self.known_distance_m = known;
            self.first_t_s = t[0];
            self.last_t_s = t[0];
            self.last_xy_m = [chunk.x_m[0], chunk.y_m[0]];
            for (last, c) in self.last_current_a.iter_mut().zip(&chunk.current_a) {
                *last = c[0];
            }
            for (last, w) in self.last_wheel_rad_s.iter_mut().zip(&chunk.wheel_rad_s) {
                *last = w[0];
            }
        }
        // Each trapezoid joins the previous sample to this one: across the boundary from
        // the last chunk's last sample, then within the chunk (the first chunk's first
        // sample joins itself: a zero-width term, so it starts at the second).
        let start = usize::from(self.samples == 0);
        if self.known_distance_m.is_none() {
            let (mut x0, mut y0) = (self.last_xy_m[0], self.last_xy_m[1]);
            for k in start..len {
                let (x1, y1) = (chunk.x_m[k], chunk.y_m[k]);
                self.distance_m += (x1 - x0).hypot(y1 - y0);
                (x0, y0) = (x1, y1);
            }
        }
        // Every motor's ∫|I| dt and ∫I² dt and every wheel's ∫|φ̇| dt, four columns per
        // pass: each integral is still one chain of additions in sample order (so the
        // same bits as `summarize`), but four chains side by side overlap their latency
        // instead of waiting for one addition after another.
        let last_t_s = self.last_t_s;
        for (group, columns) in chunk.current_a.chunks(4).enumerate() {
            let at = group * 4..group * 4 + columns.len();
            let peaks = &mut self.peak_a[at.clone()];
            for (peak, current) in peaks.iter_mut().zip(columns) {
                *peak = max_abs(*peak, current);
            }
            integrate_columns(
                &t[..len],
                start,
                last_t_s,
                columns,
                &mut self.last_current_a[at.clone()],
                &mut self.charge_as[at.clone()],
                Some(&mut self.square_a2s[at]),
            );
        }
        for (group, columns) in chunk.wheel_rad_s.chunks(4).enumerate() {
            let at = group * 4..group * 4 + columns.len();
            integrate_columns(
                &t[..len],
                start,
                last_t_s,
                columns,
                &mut self.last_wheel_rad_s[at.clone()],
                &mut self.wheel_angle_rad[at],
                None,
            );
        }
        // Σ_k |I_k| per sample, summed motor after motor from the start of `.sum()` (the
        // order `summarize` adds them in), then its largest in sample order.
        let abs_sum = &mut self.abs_sum_a;
        abs_sum.clear();
        abs_sum.resize(len, empty_sum());
        for current in &chunk.current_a {
            for (sum, c) in abs_sum.iter_mut().zip(&current[..len]) {
                *sum += c.abs();
            }
        }
        self.peak_abs_sum_a = abs_sum
            .iter()
            .fold(self.peak_abs_sum_a, |m, s| f64::max(m, *s));
        self.last_t_s = t[len - 1];
        self.last_xy_m = [chunk.x_m[len - 1], chunk.y_m[len - 1]];
        self.samples += len;
    }

    /// The summary of every chunk pushed: [`summarize`] of their concatenation.
    pub fn finish(&self, supply_v: f64, weights: CostWeights) -> Summary {
        let duration_s = if self.samples > 0 {
            self.last_t_s - self.first_t_s
        } else {
            0.0
        };
        let per_time = |x: f64| {
            if duration_s > 0.0 {
                x / duration_s
            } else {
                0.0
            }
        };
        // What `Series::motor_name` and `Series::motor_wheel_rad_s` say of motor i.
        let motors: Vec<MotorSummary> = (0..self.charge_as.len())
            .map(|i| {
                let group = self.motors.get(i);
                let wheel = group.and_then(|m| m.wheels.first().copied()).unwrap_or(i);
                let charge_as = self.charge_as[i];
                let mean_abs = per_time(charge_as);
                MotorSummary {
                    motor: format!("M{}", i + 1),
                    name: group.map_or_else(|| format!("M{}", i + 1), |m| m.name.clone()),
                    mean_abs_current_a: mean_abs,
                    rms_current_a: per_time(self.square_a2s[i]).sqrt(),
                    peak_current_a: self.peak_a[i],
                    charge_as,
                    revolutions: self
                        .wheel_angle_rad
                        .get(wheel)
                        .copied()
                        .unwrap_or_else(empty_sum)
                        / (2.0 * std::f64::consts::PI),
                    mean_power_w: supply_v * mean_abs,
                    energy_j: supply_v * charge_as,
                }
            })
            .collect();
        let total_mean: f64 = motors.iter().map(|m| m.mean_abs_current_a).sum();
        let charge_as: f64 = motors.iter().map(|m| m.charge_as).sum();
        let total = TotalSummary {
            mean_abs_current_a: total_mean,
            mean_power_w: supply_v * total_mean,
            peak_power_w: supply_v * self.peak_abs_sum_a,
            energy_j: supply_v * charge_as,
            charge_as,
        };
        let terms = CostTerms {
            current: total.charge_as,
            rotations: self
                .wheel_angle_rad
                .iter()
                .map(|a| a / (2.0 * std::f64::consts::PI))
                .sum(),
            time_s: duration_s,
        };
        let c = weighted(terms, weights, CostForm::Integral);
        Summary {
            duration_s,
            distance_m: self.known_distance_m.unwrap_or(self.distance_m),
            motors,
            total,
            cost: CostSummary {
                value: c.value,
                weights,
            },
            tracking: None,
            supply: None,
        }
    }
}
