//! Paper B's trajectory cost (MODEL.md section 8):
//! `C = w_I Σ Q_i + w_R Σ n_i + w_T T` with Q_i = ∫|I_i| dt (A·s), n_i = ∫|φ̇_i| dt / 2π
//! and T the duration; or the paper's own form that sums current samples instead.

use serde::{Deserialize, Serialize};

use crate::model::series::Series;

/// Weights of the three terms. Default: 1 each.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct CostWeights {
    #[serde(default = "one")]
    pub current: f64,
    #[serde(default = "one")]
    pub rotations: f64,
    #[serde(default = "one")]
    pub time: f64,
}

fn one() -> f64 {
    1.0
}

impl Default for CostWeights {
    fn default() -> Self {
        CostWeights {
            current: 1.0,
            rotations: 1.0,
            time: 1.0,
        }
    }
}

/// How the current term is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CostForm {
    /// Σ_i ∫|I_i| dt, A·s.
    #[default]
    Integral,
    /// Σ_i Σ_k |I_i(t_k)|, A (paper B's 19 411 vs 16 948: depends on the sample rate).
    SampleSum,
}

/// The three terms before weighting, so a user sees what dominates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CostTerms {
    /// Σ Q_i (A·s), or the sum of |I| samples (A) for `sample_sum`.
    pub current: f64,
    /// Σ n_i, wheel revolutions.
    pub rotations: f64,
    /// T, s.
    pub time_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cost {
    pub value: f64,
    pub weights: CostWeights,
    pub form: CostForm,
    pub terms: CostTerms,
}

/// Trapezoidal ∫ f(|x|) dt over the series' time stamps.
pub fn integrate_abs(t: &[f64], x: &[f64]) -> f64 {
    t.windows(2)
        .zip(x.windows(2))
        .map(|(t, x)| 0.5 * (x[0].abs() + x[1].abs()) * (t[1] - t[0]))
        .sum()
}

pub fn cost(series: &Series, weights: CostWeights, form: CostForm) -> Cost {
    let current = match form {
        CostForm::Integral => series
            .current_a
            .iter()
            .map(|i| integrate_abs(&series.t_s, i))
            .sum(),
        CostForm::SampleSum => series
            .current_a
            .iter()
            .flat_map(|i| i.iter())
            .map(|i| i.abs())
            .sum(),
    };
    let rotations = series
        .wheel_rad_s
        .iter()
        .map(|w| integrate_abs(&series.t_s, w) / (2.0 * std::f64::consts::PI))
        .sum();
    let terms = CostTerms {
        current,
        rotations,
        time_s: duration(series),
    };
    weighted(terms, weights, form)
}

/// C = w_I · current + w_R · rotations + w_T · T.
pub fn weighted(terms: CostTerms, weights: CostWeights, form: CostForm) -> Cost {
    Cost {
        value: weights.current * terms.current
            + weights.rotations * terms.rotations
            + weights.time * terms.time_s,
        weights,
        form,
        terms,
    }
}

pub fn duration(series: &Series) -> f64 {
    match (series.t_s.first(), series.t_s.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    }
}
