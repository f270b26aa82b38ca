//! The papers' quasi-static model (MODEL.md section 4): at every sample of the imposed
//! motion, the wheel torques that balance inertia and friction, and the motor currents.

use serde::{Deserialize, Serialize};

use super::error::ModelError;
use super::friction::{
    FrictionModel, NormalForces, SeedFriction, contact_friction, effective_model,
    quasi_static_sign,
};
use super::kinematics::dot3;
use super::robot::Robot;
use super::series::Series;
use super::trajectory::Trajectory;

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
        let off = robot.kinematics.unreachable_part(twist) / scale;
        if off > REACH_TOLERANCE {
            return Err(ModelError::NotDrivable {
                path: trajectory.segment_path(segment),
                message: format!(
                    "a {} robot cannot drive this: it needs a body motion ({:.3} m/s, {:.3} m/s, \
                     {:.3} rad/s) with a sideways part its wheels cannot produce; use mode \
                     `differential`",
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
    check_drivable(robot, trajectory)?;
    let mut warnings = Vec::new();
    let (friction_used, note) = effective_model(robot, options.friction);
    warnings.extend(note);

    let n = robot.wheel_count();
    let kin = &robot.kinematics;
    let seed = SeedFriction::new(robot);
    let normals = NormalForces::new(robot);
    let wheel_inertia: Vec<f64> = (0..n).map(|i| robot.wheel_inertia_kgm2(i)).collect();
    let m = &robot.motor;
    let inv_kt = 1.0 / m.kt_nm_per_a;
    let (mass, iz, u) = (robot.mass_kg, robot.yaw_inertia_kgm2, options.supply_v);

    let samples = trajectory.sample_count(options.sample_hz);
    let mut series = Series::with_capacity(n, samples);
    let mut rates = vec![0.0; n];
    let mut normal_n = normals.at([0.0, 0.0]);
    let mut wheel_torque = vec![0.0; n];
    let mut over_limit = 0usize;
    let limit = m.current_limit_a.unwrap_or(f64::INFINITY);

    trajectory.sample(options.sample_hz, |s| {
        kin.wheel_rates_into(s.twist, &mut rates);
        // Step 2: inertial force; step 3: friction.
        let mut force = [mass * s.accel_body[0], mass * s.accel_body[1], iz * s.twist_rate[2]];
        match friction_used {
            FrictionModel::Seed => {
                let f = seed.force(s.twist);
                force = [force[0] + f[0], force[1] + f[1], force[2] + f[2]];
                wheel_torque.fill(0.0);
            }
            FrictionModel::Contact => {
                if normals.has_transfer() {
                    normals.at_into(s.accel_body, &mut normal_n);
                }
                let c = contact_friction(
                    robot,
                    s.twist,
                    &rates,
                    &normal_n,
                    quasi_static_sign,
                    &mut wheel_torque,
                );
                let f = c.body_force;
                force = [force[0] + f[0], force[1] + f[1], force[2] + f[2]];
            }
        }
        let mut power = 0.0;
        for i in 0..n {
            // Step 4: τ_i = [Jᵀ F]_i + I_w φ̈_i + contact wheel torques.
            let accel = dot3(kin.h_rows[i], s.twist_rate);
            let tau = dot3(kin.j_cols[i], force) + wheel_inertia[i] * accel + wheel_torque[i];
            // Step 5: I = τ / Kt + I0 sgn(φ̇) (+ the motor's viscous loss, 0 by default).
            let rate = rates[i];
            let current = tau * inv_kt
                + m.no_load_current_a * quasi_static_sign(rate)
                + m.viscous_nm_s_per_rad * rate * inv_kt;
            if current.abs() > limit {
                over_limit += 1;
            }
            power += u * current.abs();
            series.wheel_rad_s[i].push(rate);
            series.torque_nm[i].push(tau);
            series.current_a[i].push(current);
        }
        series.t_s.push(s.t_s);
        series.x_m.push(s.pose[0]);
        series.y_m.push(s.pose[1]);
        series.theta_rad.push(s.pose[2]);
        series.power_w.push(power);
    });
    if over_limit > 0 {
        warnings.push(format!(
            "the current exceeds the driver's limit of {limit} A in {over_limit} motor samples; \
             the quasi-static model does not clamp it"
        ));
    }
    Ok(QuasiStaticRun {
        series,
        friction_used,
        warnings,
    })
}
