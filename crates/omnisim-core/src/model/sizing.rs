//! Paper A's torque-sizing chain (its eq. 1-10, MODEL.md section 4): the torque and
//! mechanical power a four-wheel robot needs at one operating point, to pick motors.
//! Paper A's eq. (10) multiplies torque by rpm; mechanical power is τ·ω with ω in rad/s.

use serde::{Deserialize, Serialize};

use super::error::{Checker, ModelError};
use super::robot::GRAVITY_M_S2;

/// One operating point.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SizingInput {
    /// Total mass including the wheels, kg.
    pub mass_kg: f64,
    /// Mass of one wheel, kg.
    pub wheel_mass_kg: f64,
    pub wheel_radius_m: f64,
    #[serde(default = "four")]
    pub wheel_count: usize,
    /// Acceleration of the operating point, m/s² (paper A: 1).
    pub accel_m_s2: f64,
    /// Travel speed of the operating point, m/s.
    pub speed_m_s: f64,
    /// Friction coefficient of eq. (2); paper A uses μs = 0.3.
    pub mu: f64,
}

fn four() -> usize {
    4
}

/// Every intermediate of the chain, named after paper A's symbols.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct SizingResult {
    /// G = m g (eq. 1), N.
    pub gravity_n: f64,
    /// F_f = μ N with N = G (eq. 2), N.
    pub friction_n: f64,
    /// F_i = m a (eq. 3), N.
    pub inertia_n: f64,
    /// F_r = F_f + F_i (eq. 4), N.
    pub resistance_n: f64,
    /// I = ½ m_w r² (eq. 7), kg·m².
    pub wheel_inertia_kgm2: f64,
    /// ε = a / r, rad/s².
    pub wheel_angular_accel_rad_s2: f64,
    /// Tq_i = n_w I ε (eq. 5-6), N·m.
    pub wheel_inertia_torque_nm: f64,
    /// Tq_r = F_r r (eq. 9), N·m.
    pub resistance_torque_nm: f64,
    /// Tq_t = Tq_r + Tq_i (eq. 8), N·m: all wheels together.
    pub total_torque_nm: f64,
    /// Tq_t / n_w, N·m: what one motor must give.
    pub wheel_torque_nm: f64,
    /// ω = v / r, rad/s.
    pub wheel_speed_rad_s: f64,
    /// n = 60 ω / 2π, rpm.
    pub wheel_speed_rpm: f64,
    /// P_m = Tq_t ω (eq. 10 with ω in rad/s), W.
    pub mechanical_power_w: f64,
}

pub fn size(input: &SizingInput) -> Result<SizingResult, ModelError> {
    let mut check = Checker::default();
    check.positive("mass_kg", input.mass_kg);
    check.non_negative("wheel_mass_kg", input.wheel_mass_kg);
    check.positive("wheel_radius_m", input.wheel_radius_m);
    if input.wheel_count == 0 {
        check.fail("wheel_count", "must be at least 1");
    }
    check.non_negative("accel_m_s2", input.accel_m_s2);
    check.non_negative("speed_m_s", input.speed_m_s);
    check.non_negative("mu", input.mu);
    check.finish()?;

    let r = input.wheel_radius_m;
    let gravity_n = input.mass_kg * GRAVITY_M_S2;
    let friction_n = input.mu * gravity_n;
    let inertia_n = input.mass_kg * input.accel_m_s2;
    let resistance_n = friction_n + inertia_n;
    let wheel_inertia_kgm2 = 0.5 * input.wheel_mass_kg * r * r;
    let wheel_angular_accel_rad_s2 = input.accel_m_s2 / r;
    let wheel_inertia_torque_nm =
        input.wheel_count as f64 * wheel_inertia_kgm2 * wheel_angular_accel_rad_s2;
    let resistance_torque_nm = resistance_n * r;
    let total_torque_nm = resistance_torque_nm + wheel_inertia_torque_nm;
    let wheel_speed_rad_s = input.speed_m_s / r;
    Ok(SizingResult {
        gravity_n,
        friction_n,
        inertia_n,
        resistance_n,
        wheel_inertia_kgm2,
        wheel_angular_accel_rad_s2,
        wheel_inertia_torque_nm,
        resistance_torque_nm,
        total_torque_nm,
        wheel_torque_nm: total_torque_nm / input.wheel_count as f64,
        wheel_speed_rad_s,
        wheel_speed_rpm: wheel_speed_rad_s * 60.0 / (2.0 * std::f64::consts::PI),
        mechanical_power_w: total_torque_nm * wheel_speed_rad_s,
    })
}
