//! One rest-to-rest piece of the path (a primitive of `model::trajectory`: a line, an arc,
//! a rotation in place) as an optimisation problem in the squared speed at its stations
//! (MODEL.md 11).
//!
//! **Stations.** The piece's arc length (or angle) is cut into N intervals, placed uniformly
//! in the *time* of the section-6 trapezoid under the same limits and with its two kinks as
//! stations: dense where the robot is slow (start and end), and the trapezoid itself, the
//! time-optimal profile under v and a limits, is exactly representable.
//!
//! **Variable.** `b_j = ṡ²` at station j, `b_0 = b_N = 0`. Each interval runs at the
//! constant acceleration `a_j = (b_{j+1} − b_j) / 2Δs_j` for `Δt_j = 2Δs_j / (√b_j + √b_{j+1})`:
//! exact kinematics, linear constraints |a| ≤ a_max and b ≤ v_max², convex time.
//!
//! **The currents.** On an interval the quasi-static model (MODEL.md 4) gives each motor's
//! wheel-side torque as `τ = α a + β ṡ² + γ ṡ + δ` (inertia; centripetal and load-transfer
//! terms; viscous losses; Coulomb friction, constant at a given direction of motion). The
//! coefficients are not re-derived here: they are read off the quasi-static model itself,
//! run on five probe states per interval (four to fit, one to check the fit), so every
//! friction law, passive wheel, motor group and load transfer it knows is the one optimised.
//! The current is then `I = τ_shaft / Kt + I0 sgn φ̇ + b φ̇ / Kt` (step 5, with the gear's
//! efficiency law) and the bus power of a PWM driver `U d I = (Ke φ̇ + R I) I` per motor,
//! clipped at 0 per motor unless the driver regenerates. The energy of an interval is that
//! power integrated over Δt by 3-point Gauss-Legendre (exact for the polynomial power of the
//! unclipped case, ṡ being linear in t).
//!
//! **Solver.** For a price λ on time each piece minimises `E + λ T` on its own; the caller
//! bisects λ so that the pieces' times add up to the budget. Why Newton on a log barrier,
//! not dynamic programming over (station, speed): every term couples two neighbouring
//! stations only, so the Hessian is tridiagonal and a Newton step costs O(N); the problem
//! is convex in b in the reference case (time and a²Δt are convex; with regeneration the
//! back-EMF work telescopes) and smooth elsewhere once the clip and the gear's sign are
//! smoothed. A DP over a speed grid quantises the acceleration to Δb / 2Δs, which biases
//! ∫a² dt by far more than the 0.5 % MODEL.md 11 asks unless the grid is fine, at N·M²
//! cost per λ. Non-convex stretches (regeneration off, gear losses) are handled by a
//! Levenberg shift of the Hessian and a backtracking line search from a feasible start.
//! Limits are log barriers on |a| ≤ a_max, b ≤ v_max², and, for each motor whose bounds can
//! bind anywhere on the piece, |I| ≤ I_peak and |Ke φ̇ + R I| ≤ U at both ends of every
//! interval.

use super::dual::{D2, Real};
use crate::model::error::ModelError;
use crate::model::friction::{FrictionModel, quasi_static_sign};
use crate::model::quasistatic::{self, QuasiStaticOptions};
use crate::model::robot::Robot;
use crate::model::trajectory::{
    CommandDoc, Geometry, MotionColumns, Primitive, Trajectory, TrajectoryDoc,
};

/// Intervals per piece.
pub const INTERVALS: usize = 64;

/// 3-point Gauss-Legendre on [0, 1]: (node, weight).
const GAUSS: [(f64, f64); 3] = [
    (0.5 - 0.387_298_334_620_741_7, 5.0 / 18.0),
    (0.5, 8.0 / 18.0),
    (0.5 + 0.387_298_334_620_741_7, 5.0 / 18.0),
];

/// Which limit holds the time-optimal profile back on an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Bind {
    Speed,
    Accel,
    /// Peak current of motor k.
    Current(usize),
    /// Supply voltage, motor k.
    Voltage(usize),
}

/// The motor and driver constants the power and the limits need (at the wheel).
#[derive(Debug, Clone, Copy)]
pub struct Drive {
    pub kt: f64,
    pub ke: f64,
    pub r: f64,
    pub i0: f64,
    pub b: f64,
    pub eta: f64,
    pub i_peak: f64,
    pub u: f64,
    pub regen: bool,
}

/// Torque coefficients of one motor on one interval, and its rate per unit ṡ.
#[derive(Debug, Clone, Copy, Default)]
struct Coef {
    alpha: f64,
    beta: f64,
    gamma: f64,
    delta: f64,
    /// φ̇_k / ṡ.
    g: f64,
    /// sgn φ̇_k while ṡ > 0.
    sigma: f64,
}

/// One piece, ready to optimise.
#[derive(Debug, Clone)]
pub struct Piece {
    pub geometry: Geometry,
    /// The document segment it belongs to.
    pub segment: usize,
    pub length: f64,
    pub v_lim: f64,
    pub a_lim: f64,
    /// A rotation in place (s is an angle).
    pub rotation: bool,
    /// Stations s_0 = 0 … s_N = length.
    pub s: Vec<f64>,
    ds: Vec<f64>,
    coef: Vec<Coef>,
    motors: usize,
    /// Whether motor k's current or voltage limit can bind on interval j.
    watch: Vec<bool>,
    drive: Drive,
    eps_p: f64,
    eps_tau: f64,
    /// Largest relative misfit of the torque model at the check probes.
    pub misfit: f64,
    /// Energy scale for tolerances and barrier weights, J.
    pub scale: f64,
}

/// The speed and acceleration limits of a primitive's geometry, as the section-6 planner
/// applies them (an arc whose heading follows the tangent also obeys ω and α).
pub fn kinematic_limits(
    g: &Geometry,
    v_max: f64,
    a_max: f64,
    w_max: f64,
    al_max: f64,
) -> (f64, f64, bool) {
    match *g {
        Geometry::Rotate { .. } => (w_max, al_max, true),
        Geometry::Arc {
            radius,
            follow_tangent: true,
            ..
        } => (v_max.min(w_max * radius), a_max.min(al_max * radius), false),
        _ => (v_max, a_max, false),
    }
}

/// Options of the quasi-static evaluation the coefficients are read from.
pub struct Physics<'a> {
    pub robot: &'a Robot,
    pub friction: FrictionModel,
    pub supply_v: f64,
    pub drive: Drive,
}

impl Piece {
    pub fn new(
        prim: &Primitive,
        v_lim: f64,
        a_lim: f64,
        rotation: bool,
        physics: &Physics,
    ) -> Result<Piece, ModelError> {
        let length = prim.profile.distance;
        let s = stations(prim, length);
        let n = s.len() - 1;
        let ds: Vec<f64> = s.windows(2).map(|w| w[1] - w[0]).collect();
        let motors = physics.robot.motor_count();
        // Probe states at each interval's midpoint.
        let (v1, a1) = (v_lim / 3.0, a_lim);
        let probes = [
            (v1, 0.0),
            (2.0 * v1, 0.0),
            (3.0 * v1, 0.0),
            (v1, a1),
            (2.0 * v1, -a1),
        ];
        let count = n * probes.len();
        let mut motion = MotionColumns {
            t_s: (0..count).map(|k| k as f64).collect(),
            x_m: vec![0.0; count],
            y_m: vec![0.0; count],
            theta_rad: vec![0.0; count],
            twist: [vec![0.0; count], vec![0.0; count], vec![0.0; count]],
            twist_rate: [vec![0.0; count], vec![0.0; count], vec![0.0; count]],
            accel_body: [vec![0.0; count], vec![0.0; count]],
        };
        let mut commands = Vec::with_capacity(count);
        for j in 0..n {
            let mid = 0.5 * (s[j] + s[j + 1]);
            for (p, &(v, a)) in probes.iter().enumerate() {
                let k = j * probes.len() + p;
                let (pose, twist, rate, accel) = prim.geometry.state(mid, v, a);
                motion.x_m[k] = pose[0];
                motion.y_m[k] = pose[1];
                motion.theta_rad[k] = pose[2];
                for c in 0..3 {
                    motion.twist[c][k] = twist[c];
                    motion.twist_rate[c][k] = rate[c];
                }
                motion.accel_body[0][k] = accel[0];
                motion.accel_body[1][k] = accel[1];
                commands.push(CommandDoc {
                    t_s: k as f64,
                    vx_m_s: twist[0],
                    vy_m_s: twist[1],
                    omega_rad_s: twist[2],
                });
            }
        }
        // The quasi-static model runs on a trajectory sampled at 1 Hz: one probe per second.
        let probe_trajectory = Trajectory::from_doc(&TrajectoryDoc {
            commanded: Some(commands),
            ..TrajectoryDoc::default()
        })?;
        let options = QuasiStaticOptions {
            friction: physics.friction,
            sample_hz: 1.0,
            supply_v: physics.supply_v,
        };
        let run = quasistatic::run_on(physics.robot, &probe_trajectory, motion, &options)?;
        let series = &run.series;
        let mut coef = Vec::with_capacity(n * motors);
        let mut misfit: f64 = 0.0;
        for j in 0..n {
            for k in 0..motors {
                let at = |p: usize| series.torque_nm[k][j * probes.len() + p];
                let (t0, t1, t2, t3, t4) = (at(0), at(1), at(2), at(3), at(4));
                let d1 = (t1 - t0) / v1;
                let d2 = (t2 - t1) / v1;
                let beta = (d2 - d1) / (2.0 * v1);
                let gamma = d1 - beta * 3.0 * v1;
                let delta = t0 - beta * v1 * v1 - gamma * v1;
                let alpha = (t3 - t0) / a1;
                let check = beta * 4.0 * v1 * v1 + gamma * 2.0 * v1 + delta - alpha * a1;
                let size = [t0, t1, t2, t3, t4]
                    .iter()
                    .fold(1e-9, |m, t| f64::max(m, t.abs()));
                misfit = misfit.max((check - t4).abs() / size);
                let rate = series.motor_wheel_rad_s(k)[j * probes.len()];
                coef.push(Coef {
                    alpha,
                    beta,
                    gamma,
                    delta,
                    g: rate / v1,
                    sigma: quasi_static_sign(rate),
                });
            }
        }
        let drive = physics.drive;
        // Scales: the largest current and torque anywhere on the piece within the limits.
        let mut i_scale: f64 = 1e-9;
        let mut tau_scale: f64 = 1e-12;
        let mut watch = Vec::with_capacity(n * motors);
        let shaft_max = if drive.eta < 1.0 {
            1.0 / drive.eta
        } else {
            1.0
        };
        for c in &coef {
            let tau = c.alpha.abs() * a_lim
                + c.beta.abs() * v_lim * v_lim
                + c.gamma.abs() * v_lim
                + c.delta.abs();
            let i = tau * shaft_max / drive.kt
                + drive.i0 * c.sigma.abs()
                + (drive.b * c.g).abs() * v_lim / drive.kt;
            let volts = (drive.ke * c.g).abs() * v_lim + drive.r * i;
            i_scale = i_scale.max(i);
            tau_scale = tau_scale.max(tau);
            watch.push(i > 0.98 * drive.i_peak || volts > 0.98 * drive.u);
        }
        let scale = (drive.u * i_scale * motors as f64 * length / v_lim).max(1e-9);
        Ok(Piece {
            geometry: prim.geometry,
            segment: prim.segment,
            length,
            v_lim,
            a_lim,
            rotation,
            s,
            ds,
            coef,
            motors,
            watch,
            drive,
            eps_p: 1e-3 * drive.u * i_scale,
            eps_tau: 1e-3 * tau_scale,
            misfit,
            scale,
        })
    }

    pub fn intervals(&self) -> usize {
        self.ds.len()
    }

    #[inline]
    fn current<T: Real>(&self, c: &Coef, v: T, a: T) -> T {
        let d = &self.drive;
        let tau = a * c.alpha + v * v * c.beta + v * c.gamma + c.delta;
        let shaft = if d.eta == 1.0 || c.sigma == 0.0 {
            tau
        } else {
            // τ / (1 − (1 − η) sgn(τ) sgn(φ̇)): the gear law of `MotorParams::shaft_torque_nm`.
            tau / (T::cst(1.0) - tau.soft_sign(self.eps_tau) * ((1.0 - d.eta) * c.sigma))
        };
        shaft / d.kt + v * (d.b * c.g / d.kt) + d.i0 * c.sigma
    }

    /// Bus power of all motors at speed v and acceleration a on interval j.
    #[inline]
    fn power<T: Real>(&self, j: usize, v: T, a: T) -> T {
        let d = &self.drive;
        let mut p = T::cst(0.0);
        for c in &self.coef[j * self.motors..(j + 1) * self.motors] {
            let i = self.current(c, v, a);
            let pk = v * i * (d.ke * c.g) + i * i * d.r;
            p = p + if d.regen {
                pk
            } else {
                pk.soft_max0(self.eps_p)
            };
        }
        p
    }

    /// E + λ Δt − μ Σ ln(slack) of interval j, or None outside the limits.
    #[inline]
    fn interval<T: Real>(&self, j: usize, b0: T, b1: T, lambda: f64, mu: f64) -> Option<T> {
        if !(b0.val() >= 0.0 && b1.val() >= 0.0) {
            return None;
        }
        let root = |b: T| {
            if b.val() == 0.0 {
                T::cst(0.0)
            } else {
                b.sqrt()
            }
        };
        let (v0, v1) = (root(b0), root(b1));
        let sum = v0 + v1;
        if sum.val() <= 0.0 {
            return None;
        }
        let ds = self.ds[j];
        let dt = T::cst(2.0 * ds) / sum;
        let a = (b1 - b0) / (2.0 * ds);
        let dv = v1 - v0;
        let mut p = T::cst(0.0);
        for (xi, w) in GAUSS {
            p = p + self.power(j, v0 + dv * xi, a) * w;
        }
        let mut cost = p * dt + dt * lambda;
        if mu > 0.0 {
            let ra = a / self.a_lim;
            let (s1, s2) = (T::cst(1.0) - ra, ra + 1.0);
            if s1.val() <= 0.0 || s2.val() <= 0.0 {
                return None;
            }
            cost = cost - (s1.ln() + s2.ln()) * mu;
            let d = &self.drive;
            for (k, c) in self.coef[j * self.motors..(j + 1) * self.motors]
                .iter()
                .enumerate()
            {
                if !self.watch[j * self.motors + k] {
                    continue;
                }
                for v in [v0, v1] {
                    let i = self.current(c, v, a);
                    let volts = v * (d.ke * c.g) + i * d.r;
                    let ri = i / d.i_peak;
                    let rv = volts / d.u;
                    let slacks = [T::cst(1.0) - ri, ri + 1.0, T::cst(1.0) - rv, rv + 1.0];
                    for sl in slacks {
                        if sl.val() <= 0.0 {
                            return None;
                        }
                        cost = cost - sl.ln() * mu;
                    }
                }
            }
        } else if a.val().abs() > self.a_lim * (1.0 + 1e-9) {
            return None;
        }
        Some(cost)
    }

    /// The objective at the squared speeds `b` (b[0] = b[N] = 0), or None if infeasible.
    pub fn objective(&self, b: &[f64], lambda: f64, mu: f64) -> Option<f64> {
        let vl2 = self.v_lim * self.v_lim;
        let mut f = 0.0;
        for j in 0..self.intervals() {
            f += self.interval(j, b[j], b[j + 1], lambda, mu)?;
        }
        for &bj in &b[1..b.len() - 1] {
            if !(bj > 0.0 && bj < vl2 * (1.0 + if mu > 0.0 { 0.0 } else { 1e-9 })) {
                return None;
            }
            if mu > 0.0 {
                f -= mu * (1.0 - bj / vl2).ln();
            }
        }
        Some(f)
    }

    /// Energy (J) and time (s) of a profile.
    pub fn energy_time(&self, b: &[f64]) -> (f64, f64) {
        let mut e = 0.0;
        let mut t = 0.0;
        for j in 0..self.intervals() {
            let (v0, v1) = (b[j].max(0.0).sqrt(), b[j + 1].max(0.0).sqrt());
            let dt = 2.0 * self.ds[j] / (v0 + v1);
            let a = (b[j + 1] - b[j]) / (2.0 * self.ds[j]);
            let mut p = 0.0;
            for (xi, w) in GAUSS {
                p += w * self.power(j, v0 + (v1 - v0) * xi, a);
            }
            e += p * dt;
            t += dt;
        }
        (e, t)
    }

    pub fn time(&self, b: &[f64]) -> f64 {
        (0..self.intervals())
            .map(|j| 2.0 * self.ds[j] / (b[j].max(0.0).sqrt() + b[j + 1].max(0.0).sqrt()))
            .sum()
    }

    /// Which limit (if any) the interval (b0, b1) violates.
    fn violation(&self, j: usize, b0: f64, b1: f64) -> Option<Bind> {
        let a = (b1 - b0) / (2.0 * self.ds[j]);
        if a.abs() > self.a_lim * (1.0 + 1e-12) {
            return Some(Bind::Accel);
        }
        if b0.max(b1) > self.v_lim * self.v_lim * (1.0 + 1e-12) {
            return Some(Bind::Speed);
        }
        let d = &self.drive;
        for (k, c) in self.coef[j * self.motors..(j + 1) * self.motors]
            .iter()
            .enumerate()
        {
            for v in [b0.max(0.0).sqrt(), b1.max(0.0).sqrt()] {
                let i: f64 = self.current(c, v, a);
                if i.abs() > d.i_peak * (1.0 + 1e-12) {
                    return Some(Bind::Current(k));
                }
                if (d.ke * c.g * v + d.r * i).abs() > d.u * (1.0 + 1e-12) {
                    return Some(Bind::Voltage(k));
                }
            }
        }
        None
    }

    /// The largest `x` in [lo, hi] with `ok(x)`, given `ok(lo)` (bisection).
    fn largest(lo: f64, hi: f64, ok: impl Fn(f64) -> bool) -> f64 {
        if ok(hi) {
            return hi;
        }
        let (mut lo, mut hi) = (lo, hi);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if ok(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// The time-optimal profile within every limit (forward and backward passes), with the
    /// limit that holds each interval back. Err if even creeping violates a limit (friction
    /// alone above the peak current): the interval and the limit.
    pub fn fastest(&self) -> Result<(Vec<f64>, Vec<Bind>), (usize, Bind)> {
        let n = self.intervals();
        let vl2 = self.v_lim * self.v_lim;
        let pass = |forward: bool| -> Result<(Vec<f64>, Vec<Bind>), (usize, Bind)> {
            let mut b = vec![0.0; n + 1];
            let mut bind = vec![Bind::Accel; n];
            for step in 0..n {
                let (j, from) = if forward {
                    (step, step)
                } else {
                    (n - 1 - step, n - step)
                };
                let known = b[from];
                let pair = |x: f64| if forward { (known, x) } else { (x, known) };
                let ok = |x: f64| {
                    let (b0, b1) = pair(x);
                    self.violation(j, b0, b1).is_none()
                };
                let hi = vl2.min(known + 2.0 * self.a_lim * self.ds[j]);
                // From the known speed, the other end at the same speed (cruise) or slower.
                let mut lo = known;
                let mut k = 0;
                while !ok(lo) {
                    k += 1;
                    lo = known * (1.0 - 0.5f64.powi(k));
                    if k > 60 || lo <= 1e-300 {
                        let (b0, b1) = pair(hi.min(known.max(1e-12)));
                        return Err((j, self.violation(j, b0, b1).unwrap_or(Bind::Accel)));
                    }
                }
                let x = Self::largest(lo, hi, ok);
                let target = if forward { j + 1 } else { j };
                b[target] = x;
                bind[j] = if x >= hi {
                    if hi >= vl2 { Bind::Speed } else { Bind::Accel }
                } else {
                    let (b0, b1) = pair(hi);
                    self.violation(j, b0, b1).unwrap_or(Bind::Accel)
                };
                if x <= 0.0 && step + 1 < n {
                    let (b0, b1) = pair(hi);
                    return Err((j, self.violation(j, b0, b1).unwrap_or(Bind::Accel)));
                }
            }
            Ok((b, bind))
        };
        let (fwd, bind_f) = pass(true)?;
        let (bwd, bind_b) = pass(false)?;
        let mut b: Vec<f64> = fwd.iter().zip(&bwd).map(|(f, g)| f.min(*g)).collect();
        b[0] = 0.0;
        b[n] = 0.0;
        let bind = (0..n)
            .map(|j| {
                if fwd[j + 1] <= bwd[j + 1] {
                    bind_f[j]
                } else {
                    bind_b[j]
                }
            })
            .collect();
        Ok((b, bind))
    }

    /// A strictly feasible start: the fastest profile slowed down.
    pub fn start(&self, fastest: &[f64]) -> Vec<f64> {
        for theta in [0.5, 0.25, 0.1, 0.03, 0.01] {
            let b: Vec<f64> = fastest.iter().map(|x| theta * x).collect();
            if self.objective(&b, 0.0, 1e-12).is_some() {
                return b;
            }
        }
        fastest.iter().map(|x| 1e-3 * x).collect()
    }

    /// Minimises E + λT from `b` (a strictly feasible profile), with the barrier weight going
    /// from `mu_start` to `mu_end` (relative to the energy scale), at most `max_iter` Newton
    /// steps per weight. Returns the steps taken and whether the last weight converged.
    pub fn solve(
        &self,
        b: &mut [f64],
        lambda: f64,
        mu_start: f64,
        mu_end: f64,
        max_iter: usize,
    ) -> (usize, bool) {
        let n = self.intervals();
        let m = n - 1; // unknowns b_1..b_{N-1}
        let vl2 = self.v_lim * self.v_lim;
        let mut g = vec![0.0; n + 1];
        let mut diag = vec![0.0; n + 1];
        let mut off = vec![0.0; n + 1];
        let mut l = vec![0.0; n + 1];
        let mut dd = vec![0.0; n + 1];
        let mut p = vec![0.0; n + 1];
        let mut trial = b.to_vec();
        let mut iterations = 0;
        let mut mu = mu_start * self.scale;
        let mu_end = mu_end * self.scale;
        let tol = 1e-13 * self.scale;
        loop {
            let Some(mut f0) = self.objective(b, lambda, mu) else {
                return (iterations, false);
            };
            let mut converged = false;
            for _ in 0..max_iter {
                iterations += 1;
                g.iter_mut().for_each(|x| *x = 0.0);
                diag.iter_mut().for_each(|x| *x = 0.0);
                off.iter_mut().for_each(|x| *x = 0.0);
                for j in 0..n {
                    let b0 = if j == 0 {
                        D2::cst(0.0)
                    } else {
                        D2::var(b[j], 0)
                    };
                    let b1 = if j + 1 == n {
                        D2::cst(0.0)
                    } else {
                        D2::var(b[j + 1], 1)
                    };
                    let Some(c) = self.interval(j, b0, b1, lambda, mu) else {
                        return (iterations, false);
                    };
                    g[j] += c.g[0];
                    g[j + 1] += c.g[1];
                    diag[j] += c.h[0];
                    diag[j + 1] += c.h[2];
                    off[j] += c.h[1];
                }
                for j in 1..n {
                    let s = vl2 - b[j];
                    g[j] += mu / s;
                    diag[j] += mu / (s * s);
                }
                // (H + δ diag|H|) p = −g, LDLᵀ of the tridiagonal system on 1..N-1.
                let mut shift = 0.0;
                let dmax = diag[1..n].iter().fold(0.0f64, |a, x| a.max(x.abs()));
                loop {
                    let mut ok = true;
                    for i in 1..=m {
                        let di = diag[i] + shift * diag[i].abs().max(1e-12 * dmax);
                        let di = if i > 1 {
                            di - l[i - 1] * off[i - 1]
                        } else {
                            di
                        };
                        if di.is_nan() || di <= 1e-14 * dmax {
                            ok = false;
                            break;
                        }
                        dd[i] = di;
                        if i < m {
                            l[i] = off[i] / di;
                        }
                    }
                    if ok {
                        break;
                    }
                    shift = if shift == 0.0 { 1e-8 } else { shift * 10.0 };
                    if shift > 1e8 {
                        return (iterations, false);
                    }
                }
                // Forward, diagonal, backward.
                for i in 1..=m {
                    p[i] = -g[i] - if i > 1 { l[i - 1] * p[i - 1] } else { 0.0 };
                }
                for i in 1..=m {
                    p[i] /= dd[i];
                }
                for i in (1..m).rev() {
                    p[i] -= l[i] * p[i + 1];
                }
                let slope: f64 = (1..=m).map(|i| g[i] * p[i]).sum();
                if -slope < tol {
                    // Converged: the last step is exact to rounding, take it whole (the
                    // line search could not see its gain), so the time follows λ smoothly.
                    for i in 1..=m {
                        trial[i] = b[i] + p[i];
                    }
                    if self.objective(&trial, lambda, mu).is_some() {
                        b[1..=m].copy_from_slice(&trial[1..=m]);
                    }
                    converged = true;
                    break;
                }
                // Stay positive and below v_max² (fraction to the boundary), then backtrack.
                let mut t: f64 = 1.0;
                for i in 1..=m {
                    if p[i] < 0.0 {
                        t = t.min(0.95 * b[i] / -p[i]);
                    } else if p[i] > 0.0 {
                        t = t.min(0.95 * (vl2 - b[i]) / p[i]);
                    }
                }
                let mut accepted = false;
                while t > 1e-14 {
                    for i in 1..=m {
                        trial[i] = b[i] + t * p[i];
                    }
                    if let Some(f) = self.objective(&trial, lambda, mu)
                        && f <= f0 + 1e-4 * t * slope
                    {
                        b[1..=m].copy_from_slice(&trial[1..=m]);
                        f0 = f;
                        accepted = true;
                        break;
                    }
                    t *= 0.5;
                }
                if !accepted {
                    break;
                }
            }
            if mu <= mu_end * 1.000_001 {
                return (iterations, converged);
            }
            mu = (mu * 0.1).max(mu_end);
        }
    }
}

/// Stations uniform in the time of the primitive's own trapezoid, with its kinks.
fn stations(prim: &Primitive, length: f64) -> Vec<f64> {
    let pr = &prim.profile;
    let total = pr.duration_s();
    let (ta, tc) = (pr.accel_time_s, pr.cruise_time_s);
    let n = INTERVALS as f64;
    let n_acc = ((n * ta / total).round() as usize).max(4);
    let n_cru = if tc > 0.0 {
        ((n * tc / total).round() as usize).max(2)
    } else {
        0
    };
    let s_a = 0.5 * pr.accel * ta * ta;
    let mut s = Vec::with_capacity(2 * n_acc + n_cru + 1);
    for i in 0..n_acc {
        let t = ta * i as f64 / n_acc as f64;
        s.push(0.5 * pr.accel * t * t);
    }
    let s_d = if tc > 0.0 { length - s_a } else { s_a };
    for i in 0..n_cru {
        s.push(s_a + (s_d - s_a) * i as f64 / n_cru as f64);
    }
    for i in 0..n_acc {
        let rest = ta * (n_acc - i) as f64 / n_acc as f64;
        s.push(length - 0.5 * pr.accel * rest * rest);
    }
    s.push(length);
    s
}
