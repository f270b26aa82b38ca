//! The optimiser (MODEL.md 10): Levenberg-Marquardt on the bounded parameters themselves,
//! each scaled to its range (u = (p − lo)/(hi − lo) ∈ [0, 1]), with every step projected
//! onto the bounds and the parameters that sit at a bound with the gradient pushing them
//! out of it held there (an active set).
//!
//! Why not a transform of the bounds: under `p = lo + (hi − lo)(1 + sin z)/2` the slope
//! dp/dz vanishes at a bound, so a parameter the data push to its bound approaches it in
//! ever smaller steps, each costing a Jacobian. Projected, it reaches the bound in one
//! step and stops moving. The stopping tolerances are those of scipy's `least_squares`
//! (`ftol = xtol = gtol = 1e-8`), not the machine precision that MINPACK's defaults in
//! the `levenberg-marquardt` crate asked for: the last iterations of those fits moved
//! the fitted values far below their standard errors.
//!
//! Each iteration costs one forward-difference Jacobian (a model run per parameter that
//! acts on the model: the lag and the offsets reuse the runs of the point, see
//! [`Context::columns`]) and one model run per trial step; a rejected step reuses the
//! Jacobian with more damping. Before each Jacobian the lag and offsets take Gauss-Newton
//! steps of their own on the runs of the point, without a model run
//! ([`refine_comparison`]): a waveform fit whose lag starts 20 ms off then needs 4
//! iterations instead of 24 (the calibration bench).

use nalgebra::{DMatrix, DVector};

use super::super::Progress;
use super::{Context, Evaluation};

/// Relative reduction of Σr² below which a successful step ends the fit.
const FTOL: f64 = 1e-8;
/// Step, as a fraction of the scaled parameters' norm, below which the fit ends.
const XTOL: f64 = 1e-8;
/// Largest cosine between the residuals and a free column of the Jacobian at an optimum.
const GTOL: f64 = 1e-8;
/// Forward-difference step, as a fraction of a parameter's range.
const FD_STEP: f64 = 1e-6;
/// The first damping, relative to the scaled diagonal of JᵀJ (Nielsen's τ).
const TAU: f64 = 1e-3;

/// Where the optimiser stopped and why.
pub(super) struct Outcome {
    pub(super) p: Vec<f64>,
    pub(super) at: Evaluation,
    /// Jacobians computed.
    pub(super) iterations: usize,
    pub(super) termination: String,
}

/// Minimises Σr² from `p0`, whose runs and residuals are `start`, in at most
/// `max_iterations` Jacobians. `None` when an evaluation failed (the error is recorded
/// in the context) or the fit was cancelled.
pub(super) fn minimise(
    ctx: &Context<'_>,
    p0: &[f64],
    start: Evaluation,
    max_iterations: usize,
) -> Option<Outcome> {
    let n = p0.len();
    let lo: Vec<f64> = ctx.free.iter().map(|f| f.lo).collect();
    let width: Vec<f64> = ctx.free.iter().map(|f| f.hi - f.lo).collect();
    let to_p = |u: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|j| (lo[j] + width[j] * u[j]).clamp(lo[j], lo[j] + width[j]))
            .collect()
    };
    let mut u: Vec<f64> = (0..n)
        .map(|j| ((p0[j] - lo[j]) / width[j]).clamp(0.0, 1.0))
        .collect();
    let mut p = p0.to_vec();
    let mut at = start;
    let half_sq = |r: &[f64]| 0.5 * r.iter().map(|x| x * x).sum::<f64>();
    let mut cost = half_sq(&at.r);
    // MINPACK's scaling: the largest column norm seen so far, per parameter.
    let mut diag = vec![0.0f64; n];
    let mut lambda: Option<f64> = None;
    let mut nu = 2.0;
    let mut iterations = 0;
    let termination = 'fit: loop {
        if iterations >= max_iterations {
            break "MaxIterations".to_string();
        }
        iterations += 1;
        (ctx.monitor.on_progress)(Progress {
            iteration: iterations,
            cost: 2.0 * cost,
            evaluations: ctx.evaluations.load(std::sync::atomic::Ordering::Relaxed),
        });
        if ctx.monitor.is_cancelled() {
            return None;
        }
        refine_comparison(ctx, &mut p, &mut u, &mut at, &mut cost, &lo, &width)?;
        let jac = jacobian(ctx, &p, &u, &lo, &width, &at)?;
        let r = DVector::from_column_slice(&at.r);
        let g = jac.tr_mul(&r);
        let a = jac.tr_mul(&jac);
        let r_norm = r.norm();
        if r_norm == 0.0 {
            break "ResidualsZero".to_string();
        }
        // Held: at a bound, with the descent direction (−g) pointing out of the box.
        let free: Vec<usize> = (0..n)
            .filter(|&j| !(u[j] <= 0.0 && g[j] > 0.0 || u[j] >= 1.0 && g[j] < 0.0))
            .collect();
        for j in 0..n {
            diag[j] = diag[j].max(a[(j, j)]);
        }
        let gnorm = free
            .iter()
            .map(|&j| {
                let c = a[(j, j)].sqrt();
                if c > 0.0 {
                    g[j].abs() / (c * r_norm)
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max);
        if free.is_empty() || gnorm <= GTOL {
            break "Converged { gtol }".to_string();
        }
        let scale: Vec<f64> = free
            .iter()
            .map(|&j| diag[j].max(1e-12 * diag.iter().cloned().fold(0.0, f64::max)))
            .collect();
        // λ multiplies the scaled diagonal: a first step close to Gauss-Newton's.
        let mut damping = *lambda.get_or_insert(TAU);
        let u_norm = u.iter().map(|x| x * x).sum::<f64>().sqrt();
        loop {
            let k = free.len();
            let mut m = DMatrix::zeros(k, k);
            let mut b = DVector::zeros(k);
            for (x, &i) in free.iter().enumerate() {
                b[x] = -g[i];
                for (y, &j) in free.iter().enumerate() {
                    m[(x, y)] = a[(i, j)];
                }
                m[(x, x)] += damping * scale[x];
            }
            let Some(step) = m.cholesky().map(|c| c.solve(&b)) else {
                damping = (damping * nu).max(1e-12);
                nu *= 2.0;
                if damping > 1e16 {
                    break 'fit "NoImprovementPossible(singular)".to_string();
                }
                continue;
            };
            let mut u_new = u.clone();
            for (x, &j) in free.iter().enumerate() {
                u_new[j] = (u[j] + step[x]).clamp(0.0, 1.0);
            }
            let s = DVector::from_iterator(n, (0..n).map(|j| u_new[j] - u[j]));
            let s_norm = s.norm();
            let predicted = -(g.dot(&s) + 0.5 * s.dot(&(&a * &s)));
            if s_norm <= XTOL * (XTOL + u_norm) {
                break 'fit "Converged { xtol }".to_string();
            }
            let (accepted, reduction) = if predicted > 0.0 {
                let p_new = to_p(&u_new);
                let e = ctx.try_evaluate(&p_new)?;
                let cost_new = half_sq(&e.r);
                let reduction = cost - cost_new;
                let rho = reduction / predicted;
                if rho > 1e-4 {
                    u = u_new;
                    p = p_new;
                    at = e;
                    cost = cost_new;
                    damping *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                    nu = 2.0;
                    (true, reduction)
                } else {
                    (false, reduction)
                }
            } else {
                (false, 0.0)
            };
            if accepted {
                lambda = Some(damping);
                if reduction <= FTOL * (cost + reduction) {
                    break 'fit "Converged { ftol }".to_string();
                }
                if s_norm <= XTOL * (XTOL + u_norm) {
                    break 'fit "Converged { xtol }".to_string();
                }
                break;
            }
            damping *= nu;
            nu *= 2.0;
            if damping > 1e16 {
                break 'fit "NoImprovementPossible".to_string();
            }
        }
    };
    Some(Outcome {
        p,
        at,
        iterations,
        termination,
    })
}

/// Most Gauss-Newton steps of the comparison's parameters per iteration.
const COMPARISON_STEPS: usize = 64;

/// With the model runs of `at` kept, moves the parameters that act on the comparison only
/// (the lag, the sensor offsets) by Gauss-Newton steps of their own, each step halved
/// until it lowers Σr²: residuals without a model run. A fitted lag otherwise walks about
/// one sample per iteration (the interpolated run is piecewise linear in it, and the
/// quasi-static currents step where the acceleration does), each iteration a Jacobian of
/// model runs.
fn refine_comparison(
    ctx: &Context<'_>,
    p: &mut [f64],
    u: &mut [f64],
    at: &mut Evaluation,
    cost: &mut f64,
    lo: &[f64],
    width: &[f64],
) -> Option<()> {
    let own: Vec<usize> = (0..p.len())
        .filter(|&j| ctx.acts_on_comparison_only(j))
        .collect();
    if own.is_empty() || own.len() == p.len() {
        return Some(());
    }
    let half_sq = |r: &[f64]| 0.5 * r.iter().map(|x| x * x).sum::<f64>();
    for _ in 0..COMPARISON_STEPS {
        let k = own.len();
        let m = at.r.len();
        let mut jac = DMatrix::zeros(m, k);
        for (x, &j) in own.iter().enumerate() {
            let step = if u[j] + FD_STEP > 1.0 {
                -FD_STEP
            } else {
                FD_STEP
            };
            let mut q = p.to_vec();
            q[j] = (lo[j] + width[j] * (u[j] + step)).clamp(lo[j], lo[j] + width[j]);
            let h = (q[j] - p[j]) / width[j];
            let col = ctx.checked(&q, ctx.residuals_from(&q, &at.runs))?;
            for i in 0..m {
                jac[(i, x)] = (col[i] - at.r[i]) / h;
            }
        }
        let r = DVector::from_column_slice(&at.r);
        let g = jac.tr_mul(&r);
        let mut a = jac.tr_mul(&jac);
        for x in 0..k {
            a[(x, x)] *= 1.0 + 1e-10;
        }
        let Some(step) = a.cholesky().map(|c| c.solve(&(-&g))) else {
            return Some(());
        };
        let mut improved = false;
        let mut scale = 1.0;
        for _ in 0..6 {
            let mut q = p.to_vec();
            let mut v = u.to_vec();
            for (x, &j) in own.iter().enumerate() {
                v[j] = (u[j] + scale * step[x]).clamp(0.0, 1.0);
                q[j] = (lo[j] + width[j] * v[j]).clamp(lo[j], lo[j] + width[j]);
            }
            let r_new = ctx.checked(&q, ctx.residuals_from(&q, &at.runs))?;
            let cost_new = half_sq(&r_new);
            if cost_new < *cost {
                let reduction = *cost - cost_new;
                p.copy_from_slice(&q);
                u.copy_from_slice(&v);
                at.r = r_new;
                *cost = cost_new;
                improved = reduction > FTOL * (cost_new + reduction);
                break;
            }
            scale *= 0.5;
        }
        if !improved {
            break;
        }
    }
    Some(())
}

/// Forward differences in the scaled parameters at `p` (scaled: `u`), backwards where
/// the step would leave the box, from the runs of `at`.
fn jacobian(
    ctx: &Context<'_>,
    p: &[f64],
    u: &[f64],
    lo: &[f64],
    width: &[f64],
    at: &Evaluation,
) -> Option<DMatrix<f64>> {
    let n = u.len();
    let points: Vec<Vec<f64>> = (0..n)
        .map(|j| {
            let step = if u[j] + FD_STEP > 1.0 {
                -FD_STEP
            } else {
                FD_STEP
            };
            let mut q = p.to_vec();
            q[j] = (lo[j] + width[j] * (u[j] + step)).clamp(lo[j], lo[j] + width[j]);
            q
        })
        .collect();
    let moved: Vec<usize> = (0..n).collect();
    let columns = ctx.columns(&at.runs, &moved, &points);
    let m = at.r.len();
    let mut jac = DMatrix::zeros(m, n);
    for (j, col) in columns.into_iter().enumerate() {
        let col = col?;
        // The step taken, in u.
        let h = (points[j][j] - p[j]) / width[j];
        for i in 0..m {
            jac[(i, j)] = (col[i] - at.r[i]) / h;
        }
    }
    Some(jac)
}
