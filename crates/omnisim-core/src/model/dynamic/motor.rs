//! The DC motor and its driver (MODEL.md 5), one per motor (group), referred to the wheel:
//! `L dI/dt = V − R I − Ke φ̇` with the terminal voltage `V = d·U_bus`, the motor torque
//! `Kt I − τ_loss(φ̇)` with `τ_loss = Kt I0 sgn(φ̇) + b φ̇`, a gear of efficiency η, and the
//! driver's current limit.

use crate::model::robot::MotorParams;

/// One motor's constants, with the speed scale of its regularised sign.
#[derive(Debug, Clone, Copy)]
pub struct Motor {
    pub kt_nm_per_a: f64,
    pub ke_v_s_per_rad: f64,
    pub resistance_ohm: f64,
    pub inv_inductance_per_h: f64,
    /// Kt·I0, the Coulomb part of the motor's own loss, N·m.
    pub coulomb_loss_nm: f64,
    pub viscous_nm_s_per_rad: f64,
    pub current_limit_a: f64,
    pub gear_efficiency: f64,
    pub regeneration: bool,
    /// 1/φ̇_ε: the wheel rate whose contact speed is v_ε, inverted (rad/s)⁻¹.
    pub inv_rate_eps_s_per_rad: f64,
}

/// What the driver and the motor do at one instant.
#[derive(Debug, Clone, Copy, Default)]
pub struct MotorState {
    /// Duty actually applied, in [−1, 1] (after the current limit).
    pub duty: f64,
    /// dI/dt, A/s.
    pub current_rate_a_s: f64,
    /// Torque delivered to the wheel, N·m (after the motor's loss and the gear).
    pub wheel_torque_nm: f64,
    /// τ_loss φ̇ + gear loss, W: mechanical losses of motor and gear.
    pub loss_w: f64,
    /// Whether the limit capped the voltage upward (+1), downward (−1), or not (0).
    pub limited: i8,
}

impl Motor {
    pub fn new(m: &MotorParams, wheel_radius_m: f64, sign_speed_m_s: f64) -> Motor {
        Motor {
            kt_nm_per_a: m.kt_nm_per_a,
            ke_v_s_per_rad: m.ke(),
            resistance_ohm: m.resistance_ohm,
            inv_inductance_per_h: 1.0 / m.inductance_h,
            coulomb_loss_nm: m.kt_nm_per_a * m.no_load_current_a,
            viscous_nm_s_per_rad: m.viscous_nm_s_per_rad,
            current_limit_a: m.current_limit_a.unwrap_or(f64::INFINITY),
            gear_efficiency: m.gear_efficiency,
            regeneration: m.regeneration,
            inv_rate_eps_s_per_rad: wheel_radius_m / sign_speed_m_s,
        }
    }

    /// The motor at current `current_a`, wheel rate `rate_rad_s`, commanded duty
    /// `duty` and bus voltage `bus_v`.
    ///
    /// The driver's current limit acts on the average terminal voltage: it never applies
    /// more than `R·I_lim + Ke φ̇`, the voltage that would hold the limit at this speed,
    /// so the current approaches the limit with the time constant L/R and never crosses
    /// it. (A cycle-by-cycle chopper reaches the limit sooner; its average is this.) This
    /// keeps the right-hand side free of a fast current loop, so the step is not set by it.
    #[inline]
    pub fn evaluate(&self, current_a: f64, rate_rad_s: f64, duty: f64, bus_v: f64) -> MotorState {
        let emf_v = self.ke_v_s_per_rad * rate_rad_s;
        let mut volts = duty * bus_v;
        let mut limited = 0;
        if self.current_limit_a.is_finite() {
            let cap = self.resistance_ohm * self.current_limit_a;
            if volts > emf_v + cap {
                volts = emf_v + cap;
                limited = 1;
            } else if volts < emf_v - cap {
                volts = emf_v - cap;
                limited = -1;
            }
        }
        let duty = if bus_v > 0.0 { volts / bus_v } else { 0.0 };
        let current_rate_a_s =
            (volts - self.resistance_ohm * current_a - emf_v) * self.inv_inductance_per_h;
        // The regularised sign of MODEL.md 3 at the wheel's contact speed.
        let sign = (rate_rad_s * self.inv_rate_eps_s_per_rad).tanh();
        let loss_nm = self.coulomb_loss_nm * sign + self.viscous_nm_s_per_rad * rate_rad_s;
        let shaft_nm = self.kt_nm_per_a * current_a - loss_nm;
        // Gear friction proportional to the torque it carries and opposing the motion:
        // η τ when the motor drives the wheel, (2 − η) τ ≈ τ/η when the wheel drives it.
        let gear_nm = (1.0 - self.gear_efficiency) * shaft_nm.abs() * sign;
        MotorState {
            duty,
            current_rate_a_s,
            wheel_torque_nm: shaft_nm - gear_nm,
            loss_w: (loss_nm + gear_nm) * rate_rad_s,
            limited,
        }
    }
}
