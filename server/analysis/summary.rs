//! The run SUMMARY of API.md from a simulated series (MODEL.md sections 4 and 8):
//! per motor mean |I|, RMS, peak, charge, revolutions, U·mean|I| and energy; totals; cost.
//! "Per motor" is per motor group (MODEL.md 1), named by the group.
//! Means are time averages, (1/T)∫|I| dt with the trapezoidal rule, so that they do not
//! depend on where the samples fall.

use serde::{Deserialize, Serialize};

use super::cost::{CostForm, CostTerms, CostWeights, duration, integrate_abs, weighted};
use crate::model::dynamic::SupplyReport;
use crate::model::series::Series;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
pub struct CostSummary {
    pub value: f64,
    pub weights: CostWeights,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tracking {
    pub rms_error_m: f64,
    pub max_error_m: f64,
    pub final_error_m: f64,
    pub max_heading_error_rad: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    let distance_m = series
        .x_m
        .windows(2)
        .zip(series.y_m.windows(2))
        .map(|(x, y)| (x[1] - x[0]).hypot(y[1] - y[0]))
        .sum();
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
