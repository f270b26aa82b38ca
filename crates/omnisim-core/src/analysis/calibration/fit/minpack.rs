//! The optimiser before issue 31 (MODEL.md 10), kept callable so that the calibration
//! bench measures it beside [`super::solver`] on the same problems in one run
//! ([`Solver::SineMinpack`](super::super::Solver)): Levenberg-Marquardt (the
//! `levenberg-marquardt` crate, a port of MINPACK's lmder, at its default tolerances of
//! 30 machine epsilons) on z with `p = lo + (hi − lo)(1 + sin z)/2`, forward differences
//! of step 1e-6 in z.

use std::cell::Cell;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Owned};

use super::super::Progress;
use super::super::params::{to_bounded, to_unbounded};
use super::solver::Outcome;
use super::{Context, Evaluation};
use crate::simulation::SimResult;
use std::sync::atomic::Ordering;

/// Minimises Σr² from `p0`, whose runs and residuals are `start`; see [`super::solver::minimise`].
pub(super) fn minimise(
    ctx: &Context<'_>,
    p0: &[f64],
    start: Evaluation,
    max_iterations: usize,
) -> Option<Outcome> {
    let z0: Vec<f64> = ctx
        .free
        .iter()
        .zip(p0)
        .map(|(f, p)| to_unbounded(*p, f.lo, f.hi))
        .collect();
    let lm = Lm {
        ctx,
        z: DVector::from_vec(z0),
        r: Some(DVector::from_vec(start.r)),
        runs: start.runs,
        iterations: Cell::new(0),
        max_iterations,
    };
    // A trust region of about one radian of z: a step then moves a parameter by at
    // most about half its range, never past a bound and back.
    let (lm, report) = LevenbergMarquardt::new()
        .with_stepbound(1.0)
        .with_patience(max_iterations.max(1))
        .minimize(lm);
    if ctx.monitor.is_cancelled() {
        return None;
    }
    let p = bounded(ctx, lm.z.as_slice());
    let at = ctx.try_evaluate(&p)?;
    Some(Outcome {
        p,
        at,
        iterations: lm.iterations.get().min(max_iterations),
        termination: format!("{:?}", report.termination),
    })
}

fn bounded(ctx: &Context<'_>, z: &[f64]) -> Vec<f64> {
    ctx.free
        .iter()
        .zip(z)
        .map(|(f, z)| to_bounded(*z, f.lo, f.hi))
        .collect()
}

/// The optimiser's view: unbounded z, residuals cached at the last z set.
struct Lm<'a, 'b> {
    ctx: &'a Context<'b>,
    z: DVector<f64>,
    r: Option<DVector<f64>>,
    /// The model runs behind `r`, reused by the Jacobian's lag and offset columns.
    runs: Vec<SimResult>,
    iterations: Cell<usize>,
    max_iterations: usize,
}

/// Forward-difference step in z (z of order 1 spans the bounds).
const Z_STEP: f64 = 1e-6;

impl LeastSquaresProblem<f64, Dyn, Dyn> for Lm<'_, '_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, z: &DVector<f64>) {
        self.z.copy_from(z);
        let p = bounded(self.ctx, z.as_slice());
        let (r, runs) = match self.ctx.try_evaluate(&p) {
            Some(e) => (Some(DVector::from_vec(e.r)), e.runs),
            None => (None, Vec::new()),
        };
        self.r = r;
        self.runs = runs;
    }

    fn params(&self) -> DVector<f64> {
        self.z.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.r.clone()
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r0 = self.r.as_ref()?;
        let it = self.iterations.get() + 1;
        self.iterations.set(it);
        (self.ctx.monitor.on_progress)(Progress {
            iteration: it,
            cost: r0.norm_squared(),
            evaluations: self.ctx.evaluations.load(Ordering::Relaxed),
        });
        if it > self.max_iterations {
            return None;
        }
        let n = self.z.len();
        let steps: Vec<f64> = (0..n).map(|j| Z_STEP * self.z[j].abs().max(1.0)).collect();
        let points: Vec<Vec<f64>> = (0..n)
            .map(|j| {
                let mut z = self.z.clone();
                z[j] += steps[j];
                bounded(self.ctx, z.as_slice())
            })
            .collect();
        let moved: Vec<usize> = (0..n).collect();
        let columns = self.ctx.columns(&self.runs, &moved, &points);
        let mut jac = DMatrix::zeros(r0.len(), n);
        for (j, col) in columns.into_iter().enumerate() {
            let col = col?;
            for (i, v) in col.iter().enumerate() {
                jac[(i, j)] = (v - r0[i]) / steps[j];
            }
        }
        Some(jac)
    }
}
