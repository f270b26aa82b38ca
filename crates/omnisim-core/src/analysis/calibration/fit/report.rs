//! Each case before and after the fit (MODEL.md 10): the validation of a log case with
//! the lag at its fitted (or found) value, the balance of a case of published means, and
//! the score that says whether the fit made a case worse.

use super::super::{CaseMetrics, MeansBalance, MotorBalance, Problem};
use super::{Context, motor_name};
use crate::analysis::metrics::balance;
use crate::analysis::validation::{self, Simulated, ValidationOptions};
use crate::model::error::ModelError;
use crate::simulation::SimResult;

/// Before/after metrics of case `c` from its run at `p`.
pub(super) fn metrics(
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

/// (RMSE over the compared channels, A; |mean-current error|, %) of a case's metrics.
pub(super) fn score(m: &CaseMetrics) -> (f64, f64) {
    match m {
        CaseMetrics::Validation(v) => {
            let rmse = if v.motors.is_empty() {
                v.total.agreement.as_ref().map_or(0.0, |a| a.rmse_a)
            } else {
                let s: f64 = v.motors.iter().map(|m| m.rmse_a * m.rmse_a).sum();
                (s / v.motors.len() as f64).sqrt()
            };
            (rmse, v.total.balance.current_error_pct.unwrap_or(0.0).abs())
        }
        CaseMetrics::Means(b) => {
            let s: f64 = b
                .motors
                .iter()
                .map(|m| {
                    let d = m.balance.simulated_mean_abs_a - m.balance.measured_mean_abs_a;
                    d * d
                })
                .sum();
            (
                (s / b.motors.len().max(1) as f64).sqrt(),
                b.total.balance.current_error_pct.unwrap_or(0.0).abs(),
            )
        }
    }
}
