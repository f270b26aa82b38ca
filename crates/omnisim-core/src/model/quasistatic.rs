//! The papers' quasi-static model (MODEL.md section 4): at every sample of the imposed
//! motion, the wheel torques that balance inertia and friction, and the motor currents.

use serde::{Deserialize, Serialize};

use super::error::ModelError;
use super::friction::{
    ContactModel, FrictionModel, NormalForces, PassiveFriction, SeedFriction, WheelLoads,
    effective_model, quasi_static_sign,
};
use super::robot::Robot;
use super::series::Series;
use super::trajectory::{MotionColumns, MotionView, Trajectory, path_length_m};

/// Options of one quasi-static run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuasiStaticOptions {
    pub friction: FrictionModel,
    /// Sampling rate, Hz.
    pub sample_hz: f64,
    /// Supply voltage for the power estimate U·|I|, V.
    pub supply_v: f64,
}

/// A finished run: the series, what the run really used, and what the user should know.
#[derive(Debug, Clone)]
pub struct QuasiStaticRun {
    pub series: Series,
    pub friction_used: FrictionModel,
    pub warnings: Vec<String>,
}

/// Body twists outside the wheels' reach by more than this (m/s or rad/s per unit twist)
/// make the trajectory undrivable.
const REACH_TOLERANCE: f64 = 1e-6;

/// Checks that the robot can drive every piece of the trajectory (MODEL.md 2: a skid-steer
/// robot cannot move sideways).
pub fn check_drivable(robot: &Robot, trajectory: &Trajectory) -> Result<(), ModelError> {
    if robot.is_holonomic() {
        return Ok(());
    }
    for (segment, twist) in trajectory.twist_directions() {
        let scale = twist.iter().map(|v| v.abs()).fold(0.0, f64::max);
        if scale == 0.0 {
            continue;
        }
        let off = robot.unreachable_part(twist) / scale;
        if off > REACH_TOLERANCE {
            return Err(ModelError::NotDrivable {
                path: trajectory.segment_path(segment),
                message: format!(
                    "a {} robot cannot drive this: it needs a body motion ({:.3} m/s, {:.3} m/s, \
                     {:.3} rad/s) with a part its wheels (or motors, whose wheels turn \
                     together) cannot produce; use mode `differential`",
                    robot.architecture.as_str(),
                    twist[0],
                    twist[1],
                    twist[2]
                ),
            });
        }
    }
    Ok(())
}

/// Runs the quasi-static model (MODEL.md 4 steps 1-6).
pub fn run(
    robot: &Robot,
    trajectory: &Trajectory,
    options: &QuasiStaticOptions,
) -> Result<QuasiStaticRun, ModelError> {
    let samples = trajectory.sample_count(options.sample_hz);
    let mut series = Series::with_capacity(robot.wheel_count(), robot.motor_count(), samples);
    series.motors = robot.motors.clone();
    if robot.motor.gear_ratio != 1.0 {
        series.motor_speed_rad_s = (0..robot.motor_count())
            .map(|_| Vec::with_capacity(samples))
            .collect();
    }
    // The series is appended chunk by chunk: the run holds its output columns and one
    // chunk of scratch, not the whole sampled motion beside them.
    let mut scratch = Scratch::default();
    let (friction_used, warnings) = run_chunked(
        robot,
        trajectory,
        options,
        DEFAULT_CHUNK_SAMPLES,
        &mut scratch,
        |chunk| append(&mut series, chunk),
    )?;
    Ok(QuasiStaticRun {
        series,
        friction_used,
        warnings,
    })
}

/// Samples per chunk of [`run_chunked`]: 256 samples of ~40 f64 columns (a four-wheel
/// robot) is ~80 kB of scratch, reused chunk after chunk (and run after run when the
/// caller keeps it). Kept under glibc's 128 kB trim threshold, so that even a run with
/// scratch of its own does not give its buffers back to the system and fault them in
/// again at the next run.
pub const DEFAULT_CHUNK_SAMPLES: usize = 256;

/// Reusable buffers of [`run_chunked`]: keep one per thread to run many runs without
/// allocating (a sweep's runs then cost the model's passes, not the allocator's).
#[derive(Debug, Default)]
pub struct Scratch {
    motion: MotionColumns,
    engine: EngineScratch,
    chunk: Series,
    /// [`Scratch::caching_motion`]: the last run's trajectory sampled whole.
    motion_cache: Option<MotionCache>,
}

/// The whole sampled motion of the last run of a [`Scratch`] that caches it, and what it
/// was sampled from.
#[derive(Debug, Default)]
struct MotionCache {
    /// `None` until a run fills it.
    trajectory: Option<Trajectory>,
    sample_hz_bits: u64,
    motion: MotionColumns,
    /// [`path_length_m`] of `motion`'s positions.
    path_length_m: f64,
}

/// Longest run whose sampled motion a caching [`Scratch`] keeps: 2^17 samples of 13 f64
/// columns, 13.6 MB per thread (about 131 s at 1 kHz). Longer runs stream as with any
/// scratch, so memory stays bounded whatever the sample count.
pub const MOTION_CACHE_MAX_SAMPLES: usize = 1 << 17;

impl MotionCache {
    /// Whether it holds `trajectory` sampled at `sample_hz`, both to the last bit.
    fn holds(&self, trajectory: &Trajectory, sample_hz: f64) -> bool {
        self.sample_hz_bits == sample_hz.to_bits()
            && self
                .trajectory
                .as_ref()
                .is_some_and(|t| t.same_bits(trajectory))
    }
}

impl Scratch {
    /// The path length of `trajectory` sampled at `sample_hz` (the summary's
    /// `distance_m`) when this scratch holds that motion already: the next run on it
    /// need not sum its positions again.
    pub fn cached_path_length_m(&self, trajectory: &Trajectory, sample_hz: f64) -> Option<f64> {
        let cache = self.motion_cache.as_ref()?;
        cache
            .holds(trajectory, sample_hz)
            .then_some(cache.path_length_m)
    }

    /// Scratch for many runs of which consecutive ones often share their trajectory and
    /// rate (a sweep over the robot): the motion is sampled once and kept while they do
    /// (trajectory sampling was about a fifth of such a run's time), compared to the
    /// last bit with [`Trajectory::same_bits`]. Runs longer than
    /// [`MOTION_CACHE_MAX_SAMPLES`] are not kept. The values are the streamed run's.
    pub fn caching_motion() -> Scratch {
        Scratch {
            motion_cache: Some(MotionCache::default()),
            ..Scratch::default()
        }
    }
}

/// [`run`] in chunks of at most `chunk_samples` samples: the motion is sampled into
/// `scratch`, the model computes the chunk, and `visit` sees it as a [`Series`] of the
/// chunk's samples (its `motors` empty: they are the robot's). Memory is independent of
/// the sample count; the values are those of [`run`], sample for sample.
pub fn run_chunked(
    robot: &Robot,
    trajectory: &Trajectory,
    options: &QuasiStaticOptions,
    chunk_samples: usize,
    scratch: &mut Scratch,
    mut visit: impl FnMut(&Series),
) -> Result<(FrictionModel, Vec<String>), ModelError> {
    let chunk_samples = chunk_samples.max(1);
    let mut engine = Engine::new(robot, trajectory, options)?;
    let Scratch {
        motion,
        engine: engine_scratch,
        chunk,
        motion_cache,
    } = scratch;
    let samples = trajectory.sample_count(options.sample_hz);
    if let Some(cache) = motion_cache
        && samples <= MOTION_CACHE_MAX_SAMPLES
    {
        if !cache.holds(trajectory, options.sample_hz) {
            // Forgotten first: a sampling that does not finish leaves no stale key.
            cache.trajectory = None;
            cache.motion.clear();
            trajectory.sample(options.sample_hz, |s| cache.motion.push(s));
            cache.trajectory = Some(trajectory.clone());
            cache.sample_hz_bits = options.sample_hz.to_bits();
            cache.path_length_m = path_length_m(&cache.motion.x_m, &cache.motion.y_m);
        }
        let whole = &cache.motion;
        for start in (0..whole.len()).step_by(chunk_samples) {
            let end = (start + chunk_samples).min(whole.len());
            engine.chunk(whole.view(start..end), engine_scratch, chunk);
            visit(chunk);
        }
        return Ok(engine.finish());
    }
    motion.clear();
    trajectory.sample(options.sample_hz, |s| {
        motion.push(s);
        if motion.len() == chunk_samples {
            engine.chunk(motion.view(0..chunk_samples), engine_scratch, chunk);
            visit(chunk);
            motion.clear();
        }
    });
    if !motion.is_empty() {
        engine.chunk(motion.view(0..motion.len()), engine_scratch, chunk);
        visit(chunk);
        motion.clear();
    }
    Ok(engine.finish())
}

/// Appends a chunk's columns to `series` (same layout).
fn append(series: &mut Series, chunk: &Series) {
    fn extend(to: &mut [Vec<f64>], from: &[Vec<f64>]) {
        for (a, b) in to.iter_mut().zip(from) {
            a.extend_from_slice(b);
        }
    }
    series.t_s.extend_from_slice(&chunk.t_s);
    series.x_m.extend_from_slice(&chunk.x_m);
    series.y_m.extend_from_slice(&chunk.y_m);
    series.theta_rad.extend_from_slice(&chunk.theta_rad);
    extend(&mut series.wheel_rad_s, &chunk.wheel_rad_s);
    extend(&mut series.torque_nm, &chunk.torque_nm);
    extend(&mut series.current_a, &chunk.current_a);
    extend(&mut series.motor_speed_rad_s, &chunk.motor_speed_rad_s);
    series.power_w.extend_from_slice(&chunk.power_w);
}

/// [`run`] on `motion`, the trajectory already sampled at `options.sample_hz`
/// (`trajectory.sample_columns`): a calibration runs one trajectory under many robots and
/// samples it once.
pub fn run_on(
    robot: &Robot,
    trajectory: &Trajectory,
    motion: MotionColumns,
    options: &QuasiStaticOptions,
) -> Result<QuasiStaticRun, ModelError> {
    debug_assert_eq!(motion.len(), trajectory.sample_count(options.sample_hz));
    let mut engine = Engine::new(robot, trajectory, options)?;
    // One chunk of the whole motion, computed straight into the run's series.
    let mut series = Series::default();
    engine.chunk(
        motion.view(0..motion.len()),
        &mut EngineScratch::default(),
        &mut series,
    );
    series.motors = robot.motors.clone();
    let (friction_used, warnings) = engine.finish();
    Ok(QuasiStaticRun {
        series,
        friction_used,
        warnings,
    })
}

/// Per-chunk buffers of the model's passes.
#[derive(Debug, Default)]
struct EngineScratch {
    /// The body force F_in + F_f (x, y, moment).
    force: [Vec<f64>; 3],
    /// Contact model: the direct wheel torques, per wheel.
    wheel_torque: Vec<Vec<f64>>,
    /// Contact model: the contact forces summed over the wheels (x, y, moment).
    contact_force: [Vec<f64>; 3],
    /// Contact model with load transfer: each contact point's normal force.
    normal_n: Vec<Vec<f64>>,
    /// Per wheel, τ_i before the motors sum them.
    wheel_tau: Vec<Vec<f64>>,
    /// Passive wheels' forces, per sample (seed model).
    passive_forces: Vec<[f64; 3]>,
}

/// What a run keeps between chunks: the robot's constants and the counts for warnings.
struct Engine<'a> {
    robot: &'a Robot,
    friction_used: FrictionModel,
    warnings: Vec<String>,
    supply_v: f64,
    seed: Option<SeedFriction>,
    passive: PassiveFriction,
    /// Seed model with passive wheels: their static shares of the load.
    shares: Vec<f64>,
    contact: Option<ContactModel>,
    normals: NormalForces,
    normal_n: Vec<f64>,
    /// The passive wheels' normal forces at one sample.
    passive_n: Vec<f64>,
    over_limit: usize,
}

impl<'a> Engine<'a> {
    fn new(
        robot: &'a Robot,
        trajectory: &Trajectory,
        options: &QuasiStaticOptions,
    ) -> Result<Engine<'a>, ModelError> {
        check_drivable(robot, trajectory)?;
        let mut warnings = Vec::new();
        let (friction_used, note) = effective_model(robot, options.friction);
        warnings.extend(note);
        let n = robot.wheel_count();
        let passive = PassiveFriction::new(robot);
        let normals = NormalForces::new(robot);
        let (seed, contact, shares) = match friction_used {
            FrictionModel::Seed => {
                let shares = if passive.is_empty() {
                    Vec::new()
                } else {
                    (n..normals.point_count())
                        .map(|i| normals.static_share(i).max(0.0))
                        .collect()
                };
                (Some(SeedFriction::new(robot)), None, shares)
            }
            FrictionModel::Contact => (None, Some(ContactModel::new(robot)), Vec::new()),
        };
        let normal_n = normals.at([0.0, 0.0]);
        Ok(Engine {
            robot,
            friction_used,
            warnings,
            supply_v: options.supply_v,
            seed,
            passive,
            shares,
            contact,
            normals,
            normal_n,
            passive_n: Vec::new(),
            over_limit: 0,
        })
    }

    /// The run's friction model and warnings, once every chunk is computed.
    fn finish(mut self) -> (FrictionModel, Vec<String>) {
        let limit = self.robot.motor.current_limit_a.unwrap_or(f64::INFINITY);
        if self.over_limit > 0 {
            self.warnings.push(format!(
                "the current exceeds the driver's limit of {limit} A in {} motor samples; \
                 the quasi-static model does not clamp it",
                self.over_limit
            ));
        }
        (self.friction_used, self.warnings)
    }

    /// Steps 2-6 on one chunk of sampled motion; `out` is refilled with the chunk's
    /// series (its buffers reused).
    fn chunk(&mut self, motion: MotionView<'_>, scratch: &mut EngineScratch, out: &mut Series) {
        let robot = self.robot;
        let n = robot.wheel_count();
        let kin = &robot.kinematics;
        let m = &robot.motor;
        let (mass, iz, u) = (robot.mass_kg, robot.yaw_inertia_kgm2, self.supply_v);

        // Step 1: the imposed motion, as columns so the passes below vectorise.
        let len = motion.len();
        let [vx, vy, omega] = motion.twist;
        let [ax, ay] = motion.accel_body;
        let (vx, vy, omega) = (&vx[..len], &vy[..len], &omega[..len]);

        // Steps 2-3: the body force F_in + F_f, and (contact model) the direct wheel
        // torques.
        let force = &mut scratch.force;
        refill(&mut force[0], ax.iter().map(|a| mass * a));
        refill(&mut force[1], ay.iter().map(|a| mass * a));
        refill(&mut force[2], motion.twist_rate[2].iter().map(|a| iz * a));
        let contact_torques = self.contact.is_some();
        if let Some(seed) = &self.seed {
            let [fx, fy, mz] = seed.magnitudes();
            for (f, v) in force[0].iter_mut().zip(vx) {
                *f += fx * quasi_static_sign(*v);
            }
            for (f, v) in force[1].iter_mut().zip(vy) {
                *f += fy * quasi_static_sign(*v);
            }
            for (f, v) in force[2].iter_mut().zip(omega) {
                *f += mz * quasi_static_sign(*v);
            }
            // Passive wheels have no row in the seed table: their own resistance
            // (MODEL.md 3, passive wheels), at their static shares.
            if !self.passive.is_empty() {
                let forces = &mut scratch.passive_forces;
                forces.clear();
                forces.extend((0..len).map(|k| {
                    self.passive
                        .force(motion.twist_at(k), &self.shares, quasi_static_sign)
                }));
                for (c, column) in force.iter_mut().enumerate() {
                    for (x, f) in column.iter_mut().zip(forces.iter()) {
                        *x += f[c];
                    }
                }
            }
        }
        // The wheel rates φ̇ = H q̇ (MODEL.md 2), which the contact law needs.
        out.wheel_rad_s.resize_with(n, Vec::new);
        for (rates, h) in out.wheel_rad_s.iter_mut().zip(&kin.h_rows) {
            refill(
                rates,
                (0..len).map(|k| h[0] * vx[k] + h[1] * vy[k] + h[2] * omega[k]),
            );
        }
        if let Some(contact) = &self.contact {
            // Wheel by wheel over the chunk (`add_quasi_static_columns`): each sample's
            // contact force sums the wheels in order from 0.0, as `terms` does.
            let transfer = self.normals.has_transfer();
            if transfer {
                self.normals
                    .columns_into(&ax[..len], &ay[..len], &mut scratch.normal_n);
            }
            let loads = if transfer {
                WheelLoads::PerSample(&scratch.normal_n)
            } else {
                WheelLoads::Static(&self.normal_n)
            };
            scratch.wheel_torque.resize_with(n, Vec::new);
            let body = &mut scratch.contact_force;
            for column in body.iter_mut() {
                column.clear();
                column.resize(len, 0.0);
            }
            contact.add_quasi_static_columns(
                [vx, vy, omega],
                &out.wheel_rad_s,
                loads,
                &mut scratch.wheel_torque,
                body,
            );
            // Passive wheels (MODEL.md 3): their load after the driven wheels', their
            // resistance a body force like the contact forces.
            if self.passive.is_empty() {
                // `+ 0.0` as in the sum with the passive wheels' (zero) force: it turns a
                // −0.0 into +0.0, as the per-sample form did.
                for (column, contact) in force.iter_mut().zip(body.iter()) {
                    for (f, b) in column[..len].iter_mut().zip(&contact[..len]) {
                        *f += b + 0.0;
                    }
                }
            } else {
                let points = self.normals.point_count();
                for k in 0..len {
                    let passive_n = &mut self.passive_n;
                    passive_n.clear();
                    passive_n.extend((n..points).map(|i| match loads {
                        WheelLoads::Static(n) => n[i],
                        WheelLoads::PerSample(columns) => columns[i][k],
                    }));
                    let p = self
                        .passive
                        .force(motion.twist_at(k), passive_n, quasi_static_sign);
                    for c in 0..3 {
                        force[c][k] += body[c][k] + p[c];
                    }
                }
            }
        }

        // Steps 4-5 per wheel, then per motor (MODEL.md 1: a motor's torque is the sum
        // of its wheels'): τ_i = [Jᵀ F]_i + I_w φ̈_i (+ contact torque),
        // τ_k = Σ_{i∈G_k} τ_i; the gear of efficiency η asks
        // τ_k / (1 − (1 − η) sgn(τ_k) sgn(φ̇_k)) of the shaft; then
        // I_k = τ_shaft / Kt + I0 sgn(φ̇_k) + b φ̇_k / Kt (step 5), P = U Σ |I_k| (step 6).
        let inv_kt = 1.0 / m.kt_nm_per_a;
        let limit = m.current_limit_a.unwrap_or(f64::INFINITY);
        let motors = robot.motor_count();
        // Slices of one known length let the compiler drop the bounds checks and
        // vectorise.
        let [dvx, dvy, domega] = motion.twist_rate;
        let (dvx, dvy, domega) = (&dvx[..len], &dvy[..len], &domega[..len]);
        let (fx, fy, mz) = (&force[0][..len], &force[1][..len], &force[2][..len]);
        scratch.wheel_tau.resize_with(n, Vec::new);
        for i in 0..n {
            let h = kin.h_rows[i];
            let j = kin.j_cols[i];
            let inertia = robot.wheel_inertia_kgm2(i);
            let tau = &mut scratch.wheel_tau[i];
            refill(
                tau,
                (0..len).map(|k| {
                    let accel = h[0] * dvx[k] + h[1] * dvy[k] + h[2] * domega[k];
                    j[0] * fx[k] + j[1] * fy[k] + j[2] * mz[k] + inertia * accel
                }),
            );
            if contact_torques {
                for (t, d) in tau.iter_mut().zip(&scratch.wheel_torque[i]) {
                    *t += d;
                }
            }
        }
        out.torque_nm.resize_with(motors, Vec::new);
        out.current_a.resize_with(motors, Vec::new);
        let geared = m.gear_ratio != 1.0;
        out.motor_speed_rad_s
            .resize_with(if geared { motors } else { 0 }, Vec::new);
        out.power_w.clear();
        out.power_w.resize(len, 0.0);
        for (g, group) in robot.motors.iter().enumerate() {
            let tau = &mut out.torque_nm[g];
            tau.clear();
            tau.extend_from_slice(&scratch.wheel_tau[group.wheels[0]]);
            for &w in &group.wheels[1..] {
                for (t, o) in tau.iter_mut().zip(&scratch.wheel_tau[w]) {
                    *t += o;
                }
            }
            let rate = &out.wheel_rad_s[group.wheels[0]];
            let current = &mut out.current_a[g];
            refill(
                current,
                tau.iter().zip(rate).map(|(t, w)| {
                    let sign = quasi_static_sign(*w);
                    m.shaft_torque_nm(*t, sign) * inv_kt
                        + m.no_load_current_a * sign
                        + m.viscous_nm_s_per_rad * w * inv_kt
                }),
            );
            for (p, c) in out.power_w.iter_mut().zip(current.iter()) {
                *p += u * c.abs();
            }
            if limit.is_finite() {
                self.over_limit += current.iter().filter(|c| c.abs() > limit).count();
            }
            if geared {
                refill(
                    &mut out.motor_speed_rad_s[g],
                    rate.iter().map(|w| m.gear_ratio * w),
                );
            }
        }
        out.t_s.clear();
        out.t_s.extend_from_slice(motion.t_s);
        out.x_m.clear();
        out.x_m.extend_from_slice(motion.x_m);
        out.y_m.clear();
        out.y_m.extend_from_slice(motion.y_m);
        out.theta_rad.clear();
        out.theta_rad.extend_from_slice(motion.theta_rad);
    }
}

/// Replaces `column`'s values with `values`, keeping its buffer.
fn refill(column: &mut Vec<f64>, values: impl Iterator<Item = f64>) {
    column.clear();
    column.extend(values);
}
