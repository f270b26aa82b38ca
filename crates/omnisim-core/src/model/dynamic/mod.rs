//! The dynamic model (MODEL.md section 5, with sections 2-3 for kinematics and friction):
//! per-motor DC motors and drivers (`motor`), wheel-speed control (`control`), the supply
//! (`supply`), the rigid platform (`platform`), integrated in time by `integrator`.
//!
//! State: world pose (x, y, θ), body twist q̇ = (vx, vy, ω), one current and one PI
//! integrator per motor, and energy accumulators integrated with the same RK4 stages so
//! the balance of MODEL.md 5 can be checked to the integrator's accuracy.
//!
//! Choices MODEL.md leaves open, and why:
//! - **Regularised sign**: `tanh(v / v_ε)`, v_ε = `sign_speed_m_s` (default 1 mm/s, as
//!   MODEL.md 3 says) at the *contact*: wheel rates use `r φ̇`, the seed law's ω uses `b ω`
//!   (b the contact distance), so every sign switches at the same ground speed.
//! - **Idle**: a reference counts as zero below φ̇_ε = v_ε / r. A wheel's integrator is
//!   reset at the start of every step in which its reference is zero or changes sign (the
//!   robot stops at each corner), since exact zeros fall between steps.
//! - **Step reference**: each piece of the path runs at its profile's peak speed from its
//!   start time for distance/peak, then rests (`Trajectory::step_reference`): same path and
//!   end pose, the speeds applied at once.
//! - **Load transfer** (contact model with `com_height_m` > 0) uses the body acceleration of
//!   the previous right-hand-side evaluation: N depends on the acceleration friction helps
//!   set, and one evaluation of lag (< 1 ms) avoids an algebraic loop.
//! - **Current limit**: see `motor::Motor::evaluate` (the average voltage is capped).
//! - **Regeneration**: with `motor.regeneration` false a driver never feeds the bus: its
//!   negative `d_i I_i` is dissipated in the driver (reported as `braking_dissipated_j`).
//!   The motor side is the same either way.
//! - **Battery**: the bus voltage and the duty depend on each other (d = u/U_bus), so each
//!   evaluation solves for U_bus by four fixed-point passes (a contraction: R_b Σ|I|/V ≪ 1).
//! - **Gear**: reflected rotor inertia is lumped at the wheel as in MODEL.md 4 (once per
//!   motor); the gear loss is `(1 − η) |τ| sgn(φ̇)`, see `motor` (the quasi-static model
//!   solves the same law for the shaft torque, `MotorParams::shaft_torque_nm`).
//! - **Motor groups** (MODEL.md 1): one current and one PI per motor; a motor's speed is
//!   its first wheel's, `h_k · q̇`, and the group's other wheels agree on the drivable
//!   twists (`Robot::reach`, see `platform`).
//!
//! Outputs: the series columns of API.md with `p_w` the **real input power** at the bus,
//! `U_bus Σ d_i I_i` (negative while regenerating); `u_v` the bus voltage; `d1..dn` the
//! applied duties; `tau1..taun` the torque each drive delivers to its wheel (after motor
//! and gear losses); `x_ref_m, y_ref_m, theta_ref_rad` the reference pose. The SUMMARY's
//! per-motor and total `mean_power_w` stay the papers' estimate `U · mean|I|`; the real
//! input power and the bus energy are in its `supply` block, named apart (MODEL.md 5).

pub mod control;
pub mod integrator;
pub mod motor;
pub mod platform;
pub mod supply;

use serde::{Deserialize, Serialize};

use self::control::{ControlKind, Controller};
use self::integrator::{Rk4, System, default_step_s, spectral_radius};
use self::motor::Motor;
use self::platform::Platform;
use self::supply::{Supply, SupplyOptions};
use super::error::{Checker, ModelError};
use super::friction::{FrictionModel, effective_model};
use super::quasistatic::check_drivable;
use super::robot::Robot;
use super::series::{Reference, Series};
use super::trajectory::Trajectory;
use super::watch::Watch;

/// Which reference the wheels follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceKind {
    /// The profiled trajectory (MODEL.md 6).
    #[default]
    Profiled,
    /// Each piece's speed applied at once: the inrush at every start.
    Step,
}

/// The request's `dynamic` block. Every field has a default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicOptions {
    #[serde(default)]
    pub control: ControlKind,
    #[serde(default)]
    pub reference: ReferenceKind,
    /// Largest integration step, s. Default: automatic, `min(1 ms, 1/ρ)` (see `integrator`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_s: Option<f64>,
    /// PI proportional gain, V per rad/s of wheel-speed error. Default 2.
    #[serde(default = "default_kp")]
    pub kp_v_s_per_rad: f64,
    /// PI integral gain, V per rad of integrated wheel-speed error. Default 20.
    #[serde(default = "default_ki")]
    pub ki_v_per_rad: f64,
    /// Open-loop duty magnitude in (0, 1]: the fraction of the bus voltage applied.
    #[serde(default = "one")]
    pub open_loop_duty: f64,
    /// v_ε of the regularised sign, m/s (MODEL.md 3: default 1 mm/s).
    #[serde(default = "default_sign_speed")]
    pub sign_speed_m_s: f64,
    #[serde(default)]
    pub supply: SupplyOptions,
}

// The default gains give, with paper C's motor (R 0.94 Ω, Kt 0.573 N·m/A) and a quarter of
// the 23 kg robot per wheel, closed-loop poles near −95 and −9 s⁻¹ (overdamped), and with
// paper A's 3 kg robot −520 and −8 s⁻¹: fast enough to follow the 1 m/s² profile, slower
// than the electrical pole R/L, for both.
fn default_kp() -> f64 {
    2.0
}
fn default_ki() -> f64 {
    20.0
}
fn one() -> f64 {
    1.0
}
fn default_sign_speed() -> f64 {
    1e-3
}

impl Default for DynamicOptions {
    fn default() -> Self {
        DynamicOptions {
            control: ControlKind::default(),
            reference: ReferenceKind::default(),
            step_s: None,
            kp_v_s_per_rad: default_kp(),
            ki_v_per_rad: default_ki(),
            open_loop_duty: 1.0,
            sign_speed_m_s: default_sign_speed(),
            supply: SupplyOptions::default(),
        }
    }
}

/// Most integration steps one run may take (a guard against a tiny `step_s`).
pub const MAX_STEPS: f64 = 2e7;

impl DynamicOptions {
    /// Checks the fields; paths are relative to the `dynamic` block (`step_s`).
    pub fn validate(&self, duration_s: f64) -> Result<(), ModelError> {
        let mut check = Checker::default();
        if let Some(h) = self.step_s {
            check.positive("step_s", h);
            if h.is_finite() && h > 0.0 {
                if h > 0.01 {
                    check.fail("step_s", format!("must be at most 0.01 s (10 ms), got {h}"));
                } else if duration_s / h > MAX_STEPS {
                    check.fail(
                        "step_s",
                        format!(
                            "{duration_s:.1} s at {h} s is more than {MAX_STEPS:e} steps; use a \
                             longer step"
                        ),
                    );
                }
            }
        }
        check.non_negative("kp_v_s_per_rad", self.kp_v_s_per_rad);
        check.non_negative("ki_v_per_rad", self.ki_v_per_rad);
        check.positive("open_loop_duty", self.open_loop_duty);
        if self.open_loop_duty > 1.0 {
            check.fail(
                "open_loop_duty",
                format!("must be at most 1, got {}", self.open_loop_duty),
            );
        }
        check.positive("sign_speed_m_s", self.sign_speed_m_s);
        if let SupplyOptions::Battery {
            open_circuit_v,
            internal_resistance_ohm,
            regulated: _,
            regulator_efficiency,
            dropout_v,
        } = self.supply
        {
            check.positive("supply.open_circuit_v", open_circuit_v);
            check.positive("supply.internal_resistance_ohm", internal_resistance_ohm);
            check.positive("supply.regulator_efficiency", regulator_efficiency);
            if regulator_efficiency > 1.0 {
                check.fail(
                    "supply.regulator_efficiency",
                    format!("must be at most 1, got {regulator_efficiency}"),
                );
            }
            check.non_negative("supply.dropout_v", dropout_v);
        }
        check.finish()
    }
}

/// Everything one dynamic run needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicRunOptions {
    pub friction: FrictionModel,
    /// Output sampling rate, Hz.
    pub sample_hz: f64,
    /// Nominal supply voltage: the ideal source or the regulator's output, V.
    pub supply_v: f64,
    pub dynamic: DynamicOptions,
}

/// Energies over the run, J, integrated with the model's own RK4 stages.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EnergyBalance {
    /// ∫ Σ d_i U_bus I_i dt: delivered to the motor terminals.
    pub terminal_j: f64,
    /// ∫ U_bus · (bus current) dt: drawn from the bus (regeneration only where allowed).
    pub bus_j: f64,
    /// ∫ R Σ I² dt.
    pub copper_loss_j: f64,
    /// ∫ Σ (τ_loss φ̇ + gear loss) dt.
    pub motor_loss_j: f64,
    /// ∫ (F_f · q̇ + Σ τ_f φ̇) dt: work against friction.
    pub friction_work_j: f64,
    /// Change of ½ q̇ᵀ (M + Hᵀ I_w H) q̇.
    pub kinetic_change_j: f64,
    /// Change of Σ ½ L I².
    pub magnetic_change_j: f64,
    /// Returned to the bus by regenerating drivers.
    pub regenerated_j: f64,
    /// Braking energy the non-regenerating drivers dissipated.
    pub braking_dissipated_j: f64,
    /// Drawn from the battery's open-circuit source, V_oc ∫ I_batt dt (battery runs).
    pub battery_j: f64,
}

impl EnergyBalance {
    /// terminal − (copper + motor losses + friction + ΔKE + Δmagnetic), J. With Kt = Ke
    /// this is only the integrator's error.
    pub fn residual_j(&self) -> f64 {
        self.terminal_j
            - (self.copper_loss_j
                + self.motor_loss_j
                + self.friction_work_j
                + self.kinetic_change_j
                + self.magnetic_change_j)
    }
}

/// The supply block of a dynamic run's SUMMARY (MODEL.md 5: real and nominal, named apart).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[cfg_attr(feature = "openapi", schema(as = Supply))]
pub struct SupplyReport {
    /// The nominal U of the papers' estimate, V.
    pub nominal_v: f64,
    /// ∫ U_bus Σ d_i I_i dt, J.
    pub bus_energy_j: f64,
    /// bus_energy_j / duration: the real mean input power, W.
    pub mean_input_power_w: f64,
    /// U · Σ mean|I_i|: the papers' estimate (an upper bound at duty < 1), W.
    pub nominal_mean_power_w: f64,
    /// Time average of Σ d_i I_i, A: what one sensor in the supply line reads.
    pub mean_bus_current_a: f64,
    /// Time average of Σ d_i I_i over the middle half of the run (from 25 % to 75 % of
    /// its duration), A: the steady reading of paper A's supply-line sensor, which a
    /// voltage sweep reports per voltage. None in runs stored before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steady_bus_current_a: Option<f64>,
    pub peak_bus_current_a: f64,
    /// Largest real input power U_bus Σ d_i I_i, W (the largest `p_w`).
    #[serde(default)]
    pub peak_input_power_w: f64,
    pub min_bus_v: f64,
    pub regenerated_j: f64,
    pub braking_dissipated_j: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery_energy_j: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_battery_v: Option<f64>,
    /// The largest integration step used, s.
    pub step_s: f64,
}

/// A finished dynamic run.
#[derive(Debug, Clone)]
pub struct DynamicRun {
    pub series: Series,
    pub friction_used: FrictionModel,
    pub warnings: Vec<String>,
    pub energy: EnergyBalance,
    pub supply: SupplyReport,
    /// Per sample, the bus current Σ d_i I_i, A (the supply-line sensor).
    pub bus_current_a: Vec<f64>,
    /// Per sample, the battery terminal voltage (battery runs), V.
    pub battery_v: Option<Vec<f64>>,
}

/// Offsets into the flat state vector.
const POSE: usize = 0;
const TWIST: usize = 3;
const CURRENT: usize = 6;
/// Energy accumulators after the currents and integrators.
const E_TERMINAL: usize = 0;
const E_BUS: usize = 1;
const E_COPPER: usize = 2;
const E_MOTOR: usize = 3;
const E_FRICTION: usize = 4;
const E_REGEN: usize = 5;
const E_BRAKE: usize = 6;
const E_BATTERY: usize = 7;
const ENERGIES: usize = 8;

/// What gets recorded at an output sample.
#[derive(Debug, Default)]
struct Recorder {
    series: Series,
    bus_current_a: Vec<f64>,
    battery_v: Vec<f64>,
    duty: Vec<Vec<f64>>,
    u_v: Vec<f64>,
    limited_samples: usize,
    overloaded_samples: usize,
    /// G when it is not 1: record the motor-side speeds.
    gear_ratio: Option<f64>,
}

/// The model as a first-order system for the integrator.
struct Model<'a> {
    platform: Platform,
    motors: Vec<Motor>,
    controller: Controller,
    supply: Supply,
    reference: &'a Trajectory,
    /// φ̇_ε per motor: references below it count as zero.
    idle_rad_s: Vec<f64>,
    /// Force the PI on with zero reference (the linearisation for the step size).
    probe: bool,
    /// Number of motors (currents, integrators); the wheels are `platform.h_rows`.
    n: usize,
    /// Reference motor (wheel-side) rates cached for one stage time.
    ref_t_s: f64,
    ref_rates: Vec<f64>,
    ref_largest: f64,
    /// (t, largest, rates) for the last three reference times.
    ref_cache: [(f64, f64, Vec<f64>); 3],
    ref_next: usize,
    /// Each motor's reference at the start of the step being reset.
    reset_first: Vec<f64>,
    accel_body: [f64; 2],
    // Scratch, one entry per wheel.
    rates: Vec<f64>,
    friction_torque: Vec<f64>,
    normals: Vec<f64>,
    // Scratch, one entry per motor.
    motor_rates: Vec<f64>,
    wheel_torque: Vec<f64>,
    duty: Vec<f64>,
    bus_part: Vec<f64>,
    record: Option<Recorder>,
    recording: bool,
}

impl Model<'_> {
    fn integ(&self) -> usize {
        CURRENT + self.n
    }
    fn energy(&self) -> usize {
        CURRENT + 2 * self.n
    }
    fn dim(&self) -> usize {
        CURRENT + 2 * self.n + ENERGIES
    }

    /// Reference wheel rates at t. A step needs them at t, t + h/2 and t + h, first for the
    /// integrator reset and then for RK4's four stages: three cached times save the
    /// trajectory lookups.
    fn reference_at(&mut self, t_s: f64) {
        if t_s == self.ref_t_s {
            return;
        }
        if let Some(slot) = self.ref_cache.iter().position(|c| c.0 == t_s) {
            let (_, largest, rates) = &self.ref_cache[slot];
            self.ref_t_s = t_s;
            self.ref_largest = *largest;
            self.ref_rates.copy_from_slice(rates);
            return;
        }
        self.ref_t_s = t_s;
        let twist = if self.probe {
            [0.0; 3]
        } else {
            self.reference.twist_at(t_s)
        };
        let mut largest: f64 = 0.0;
        for (r, h) in self.ref_rates.iter_mut().zip(&self.platform.motor_rows) {
            *r = h[0] * twist[0] + h[1] * twist[1] + h[2] * twist[2];
            largest = largest.max(r.abs());
        }
        self.ref_largest = largest;
        let slot = self.ref_next;
        self.ref_next = (slot + 1) % self.ref_cache.len();
        let entry = &mut self.ref_cache[slot];
        entry.0 = if self.probe { f64::NAN } else { t_s };
        entry.1 = largest;
        entry.2.copy_from_slice(&self.ref_rates);
    }

    /// Resets the integrator of every wheel whose reference is zero or changes sign in
    /// [t, t + h] (MODEL.md 5: the driver idles at each stop).
    fn reset_integrators(&mut self, t_s: f64, h_s: f64, x: &mut [f64]) {
        let z = self.integ();
        for (j, t) in [t_s, t_s + 0.5 * h_s, t_s + h_s].into_iter().enumerate() {
            self.reference_at(t);
            for i in 0..self.n {
                let r = self.ref_rates[i];
                if j == 0 {
                    self.reset_first[i] = r;
                }
                if r.abs() <= self.idle_rad_s[i] || r * self.reset_first[i] < 0.0 {
                    x[z + i] = 0.0;
                }
            }
        }
    }
}

impl System for Model<'_> {
    fn rates(&mut self, t_s: f64, x: &[f64], dx: &mut [f64]) {
        let n = self.n;
        let zi = self.integ();
        let ei = self.energy();
        self.reference_at(t_s);
        let twist = [x[TWIST], x[TWIST + 1], x[TWIST + 2]];
        for (r, h) in self.rates.iter_mut().zip(&self.platform.h_rows) {
            *r = h[0] * twist[0] + h[1] * twist[1] + h[2] * twist[2];
        }
        // A motor's wheels turn at its speed (MODEL.md 1: φ̇_i = φ̇_k on the drivable twists).
        for (r, h) in self.motor_rates.iter_mut().zip(&self.platform.motor_rows) {
            *r = h[0] * twist[0] + h[1] * twist[1] + h[2] * twist[2];
        }
        let idle_scale = if self.probe { -1.0 } else { 1.0 };

        // The bus voltage: one pass for an ideal source, a fixed point for a battery.
        let mut bus_v = self.supply.unloaded_v();
        let passes = if self.supply.is_ideal() { 1 } else { 4 };
        let mut battery = Default::default();
        let mut used_v = bus_v;
        let (mut copper_w, mut motor_loss_w) = (0.0, 0.0);
        for pass in 0..passes {
            used_v = bus_v;
            let last = pass + 1 == passes;
            let mut bus_power_w = 0.0;
            for i in 0..n {
                let m = &self.motors[i];
                let current = x[CURRENT + i];
                let cmd = self.controller.command(
                    self.ref_rates[i],
                    self.motor_rates[i],
                    x[zi + i],
                    m.ke_v_s_per_rad,
                    bus_v,
                    self.ref_largest,
                    idle_scale * self.idle_rad_s[i],
                );
                let st = m.evaluate(current, self.motor_rates[i], cmd.duty, bus_v);
                let part = st.duty * current;
                let to_bus = if m.regeneration { part } else { part.max(0.0) };
                bus_power_w += bus_v * to_bus;
                if last {
                    self.duty[i] = st.duty;
                    self.bus_part[i] = part;
                    self.wheel_torque[i] = st.wheel_torque_nm;
                    dx[CURRENT + i] = st.current_rate_a_s;
                    dx[zi + i] = self.controller.integral_rate(
                        &cmd,
                        self.ref_rates[i] - self.motor_rates[i],
                        st.limited,
                    );
                    if self.recording && st.limited != 0 {
                        if let Some(r) = self.record.as_mut() {
                            r.limited_samples += 1;
                        }
                    }
                    motor_loss_w += st.loss_w;
                    copper_w += m.resistance_ohm * current * current;
                }
            }
            if !self.supply.is_ideal() {
                let (b, v) = self.supply.battery(bus_power_w);
                battery = b;
                bus_v = v;
            }
        }
        let bus_v = used_v;
        dx[ei + E_MOTOR] = motor_loss_w;
        dx[ei + E_COPPER] = copper_w;

        // Friction and the platform.
        let force = self.platform.friction(
            twist,
            &self.rates,
            self.accel_body,
            &mut self.normals,
            &mut self.friction_torque,
        );
        let mass = self.platform.mass_kg;
        let omega = twist[2];
        let mut q = [
            -force[0] + mass * omega * twist[1],
            -force[1] - mass * omega * twist[0],
            -force[2],
        ];
        let mut friction_w = force[0] * twist[0] + force[1] * twist[1] + force[2] * twist[2];
        for (i, h) in self.platform.h_rows.iter().enumerate() {
            let f = self.friction_torque[i];
            q[0] -= h[0] * f;
            q[1] -= h[1] * f;
            q[2] -= h[2] * f;
            friction_w += f * self.rates[i];
        }
        // Each motor drives its group through the group's common row (virtual power:
        // τ_k φ̇_k = τ_k h_k · q̇).
        for (k, h) in self.platform.motor_rows.iter().enumerate() {
            let t = self.wheel_torque[k];
            q[0] += h[0] * t;
            q[1] += h[1] * t;
            q[2] += h[2] * t;
        }
        let a = &self.platform.accel_map;
        let accel = [
            a[(0, 0)] * q[0] + a[(0, 1)] * q[1] + a[(0, 2)] * q[2],
            a[(1, 0)] * q[0] + a[(1, 1)] * q[1] + a[(1, 2)] * q[2],
            a[(2, 0)] * q[0] + a[(2, 1)] * q[1] + a[(2, 2)] * q[2],
        ];
        self.accel_body = [accel[0] - omega * twist[1], accel[1] + omega * twist[0]];
        let (s, c) = x[POSE + 2].sin_cos();
        dx[POSE] = c * twist[0] - s * twist[1];
        dx[POSE + 1] = s * twist[0] + c * twist[1];
        dx[POSE + 2] = omega;
        dx[TWIST..TWIST + 3].copy_from_slice(&accel);

        // Bus and supply energy rates.
        let mut terminal = 0.0;
        let mut regen = 0.0;
        let mut brake = 0.0;
        let mut bus_current = 0.0;
        for (m, &part) in self.motors.iter().zip(&self.bus_part) {
            terminal += part;
            if part < 0.0 {
                if m.regeneration {
                    regen -= part;
                } else {
                    brake -= part;
                }
            }
            bus_current += if m.regeneration { part } else { part.max(0.0) };
        }
        dx[ei + E_TERMINAL] = bus_v * terminal;
        dx[ei + E_BUS] = bus_v * bus_current;
        dx[ei + E_FRICTION] = friction_w;
        dx[ei + E_REGEN] = bus_v * regen;
        dx[ei + E_BRAKE] = bus_v * brake;
        dx[ei + E_BATTERY] = match self.supply {
            Supply::Battery { open_circuit_v, .. } => open_circuit_v * battery.current_a,
            Supply::Ideal { .. } => 0.0,
        };

        if self.recording {
            self.recording = false;
            let rec = self.record.as_mut().expect("recorder");
            let s = &mut rec.series;
            s.t_s.push(t_s);
            s.x_m.push(x[POSE]);
            s.y_m.push(x[POSE + 1]);
            s.theta_rad.push(x[POSE + 2]);
            for (col, r) in s.wheel_rad_s.iter_mut().zip(&self.rates) {
                col.push(*r);
            }
            for i in 0..n {
                s.torque_nm[i].push(self.wheel_torque[i]);
                s.current_a[i].push(x[CURRENT + i]);
                rec.duty[i].push(self.duty[i]);
            }
            if let Some(g) = rec.gear_ratio {
                for (col, r) in s.motor_speed_rad_s.iter_mut().zip(&self.motor_rates) {
                    col.push(g * r);
                }
            }
            s.power_w.push(bus_v * bus_current);
            rec.bus_current_a.push(bus_current);
            rec.u_v.push(bus_v);
            rec.battery_v.push(battery.terminal_v);
            if battery.overloaded {
                rec.overloaded_samples += 1;
            }
        }
    }
}

/// The reference the controller follows (MODEL.md 5): the profiled trajectory or its steps.
fn reference_of(trajectory: &Trajectory, d: &DynamicOptions) -> Trajectory {
    match d.reference {
        ReferenceKind::Profiled => trajectory.clone(),
        ReferenceKind::Step => trajectory.step_reference(),
    }
}

/// The model of one run, at rest, before its step is chosen.
fn new_model<'a>(
    robot: &Robot,
    reference: &'a Trajectory,
    options: &DynamicRunOptions,
    friction_used: FrictionModel,
) -> Model<'a> {
    let d = &options.dynamic;
    let n = robot.motor_count();
    let wheels = robot.wheel_count();
    let radius = |k: usize| robot.wheels[robot.motors[k].wheels[0]].radius_m;
    let motors: Vec<Motor> = (0..n)
        .map(|k| Motor::new(&robot.motor, radius(k), d.sign_speed_m_s))
        .collect();
    Model {
        platform: Platform::new(robot, friction_used, d.sign_speed_m_s),
        motors,
        controller: Controller {
            kind: d.control,
            kp_v_s_per_rad: d.kp_v_s_per_rad,
            ki_v_per_rad: d.ki_v_per_rad,
            open_loop_duty: d.open_loop_duty,
        },
        supply: Supply::new(&d.supply, options.supply_v),
        reference,
        idle_rad_s: (0..n).map(|k| d.sign_speed_m_s / radius(k)).collect(),
        probe: false,
        n,
        ref_t_s: f64::NAN,
        ref_rates: vec![0.0; n],
        ref_largest: 0.0,
        ref_cache: std::array::from_fn(|_| (f64::NAN, 0.0, vec![0.0; n])),
        ref_next: 0,
        reset_first: vec![0.0; n],
        accel_body: [0.0; 2],
        rates: vec![0.0; wheels],
        friction_torque: vec![0.0; wheels],
        normals: vec![0.0; wheels + robot.passive.len()],
        motor_rates: vec![0.0; n],
        wheel_torque: vec![0.0; n],
        duty: vec![0.0; n],
        bus_part: vec![0.0; n],
        record: None,
        recording: false,
    }
}

/// The largest integration step, s: `dynamic.step_s`, or the default from the robot's
/// fastest mode (MODEL.md 5). 422 at `robot` when that default would take more than
/// [`MAX_STEPS`] steps over `duration_s`.
fn max_step_s(
    model: &mut Model<'_>,
    d: &DynamicOptions,
    duration_s: f64,
) -> Result<f64, ModelError> {
    let h_max = match d.step_s {
        Some(h) => h,
        None => default_step_s(fastest_mode_per_s(model)),
    };
    // Bounded work (issue 16): a robot whose fastest mode is extreme (a tiny mass or
    // inductance beside a strong motor) would need a step so small that the run never
    // ends; the same limit as for a given `step_s`.
    if d.step_s.is_none() && duration_s / h_max > MAX_STEPS {
        return Err(ModelError::invalid(
            "robot",
            format!(
                "the robot's fastest dynamic mode needs an integration step of {h_max:.3e} s: \
                 {duration_s:.1} s would take more than {MAX_STEPS:e} steps; check the motor \
                 and mass fields, or give dynamic.step_s"
            ),
        ));
    }
    Ok(h_max)
}

/// The step check [`run_watched`] makes before it integrates, without integrating: the
/// default step stays within [`MAX_STEPS`] over the trajectory (issue 30 item 3: a run the
/// model would refuse is refused before it is queued, not after its 202). The options
/// are [`DynamicOptions::validate`]'s to check.
pub fn check_steps(
    robot: &Robot,
    trajectory: &Trajectory,
    options: &DynamicRunOptions,
) -> Result<(), ModelError> {
    let d = &options.dynamic;
    if d.step_s.is_some() {
        return Ok(());
    }
    let (friction_used, _) = effective_model(robot, options.friction);
    let reference = reference_of(trajectory, d);
    let mut model = new_model(robot, &reference, options, friction_used);
    // The largest row sum of |J| bounds its spectral radius from above: when even that
    // bound keeps within the steps, the eigenvalues (a Schur decomposition that can take
    // a second in a debug build) are not needed to know the run is accepted.
    let jac = linearised(&mut model);
    let bound_per_s = jac
        .row_iter()
        .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let duration_s = trajectory.duration_s();
    if bound_per_s.is_finite() && duration_s / default_step_s(bound_per_s) <= MAX_STEPS {
        return Ok(());
    }
    max_step_s(&mut model, d, duration_s).map(|_| ())
}

/// Runs the dynamic model (MODEL.md 5) along `trajectory`.
pub fn run(
    robot: &Robot,
    trajectory: &Trajectory,
    options: &DynamicRunOptions,
) -> Result<DynamicRun, ModelError> {
    let run = run_watched(robot, trajectory, options, &Watch::default())?;
    Ok(run.expect("a run nobody can cancel is not cancelled"))
}

/// [`run`], reporting its progress to `watch` and stopping (`Ok(None)`) once it is
/// cancelled there.
pub fn run_watched(
    robot: &Robot,
    trajectory: &Trajectory,
    options: &DynamicRunOptions,
    watch: &Watch,
) -> Result<Option<DynamicRun>, ModelError> {
    check_drivable(robot, trajectory)?;
    options
        .dynamic
        .validate(trajectory.duration_s())
        .map_err(|e| e.prefixed("dynamic"))?;
    let d = &options.dynamic;
    let mut warnings = Vec::new();
    let (friction_used, note) = effective_model(robot, options.friction);
    warnings.extend(note);
    let reference = reference_of(trajectory, d);
    let mut model = new_model(robot, &reference, options, friction_used);
    let n = robot.motor_count();
    let wheels = robot.wheel_count();
    let dim = model.dim();
    let h_max = max_step_s(&mut model, d, trajectory.duration_s())?;

    // The output grid is the quasi-static one: t_k = k / sample_hz, and the end time.
    let ref_cols = reference.sample_columns(options.sample_hz);
    let len = ref_cols.len();
    let gear_ratio = (robot.motor.gear_ratio != 1.0).then_some(robot.motor.gear_ratio);
    let mut series = Series::with_capacity(wheels, n, len);
    series.motors = robot.motors.clone();
    if gear_ratio.is_some() {
        series.motor_speed_rad_s = (0..n).map(|_| Vec::with_capacity(len)).collect();
    }
    let mut rec = Recorder {
        series,
        duty: (0..n).map(|_| Vec::with_capacity(len)).collect(),
        gear_ratio,
        ..Recorder::default()
    };
    rec.bus_current_a.reserve(len);
    rec.u_v.reserve(len);
    model.record = Some(rec);

    let mut x = vec![0.0; dim];
    x[POSE..POSE + 3].copy_from_slice(&trajectory.start);
    let mut rk4 = Rk4::new(dim);
    let mut scratch = vec![0.0; dim];
    let mut step_used: f64 = 0.0;
    for k in 0..len {
        // Often enough for a progress bar, rarely enough to cost nothing.
        if k % 64 == 0 {
            if watch.is_cancelled() {
                return Ok(None);
            }
            watch.report(k as f64 / len as f64);
        }
        let t = ref_cols.t_s[k];
        if k + 1 == len {
            model.recording = true;
            model.rates(t, &x, &mut scratch);
            break;
        }
        let span = ref_cols.t_s[k + 1] - t;
        let substeps = ((span / h_max) - 1e-9).ceil().max(1.0) as usize;
        let h = span / substeps as f64;
        step_used = step_used.max(h);
        for j in 0..substeps {
            let ts = t + j as f64 * h;
            model.reset_integrators(ts, h, &mut x);
            model.recording = j == 0;
            rk4.step(&mut model, ts, h, &mut x);
        }
    }

    let rec = model.record.take().expect("recorder");
    let ei = model.energy();
    let twist_end = [x[TWIST], x[TWIST + 1], x[TWIST + 2]];
    let magnetic_end: f64 = (0..n)
        .map(|i| 0.5 * robot.motor.inductance_h * x[CURRENT + i] * x[CURRENT + i])
        .sum();
    let energy = EnergyBalance {
        terminal_j: x[ei + E_TERMINAL],
        bus_j: x[ei + E_BUS],
        copper_loss_j: x[ei + E_COPPER],
        motor_loss_j: x[ei + E_MOTOR],
        friction_work_j: x[ei + E_FRICTION],
        kinetic_change_j: model.platform.kinetic_energy_j(twist_end),
        magnetic_change_j: magnetic_end,
        regenerated_j: x[ei + E_REGEN],
        braking_dissipated_j: x[ei + E_BRAKE],
        battery_j: x[ei + E_BATTERY],
    };

    let Recorder {
        mut series,
        bus_current_a,
        battery_v,
        duty,
        u_v,
        limited_samples,
        overloaded_samples,
        gear_ratio: _,
    } = rec;
    series.reference = Some(Reference {
        x_ref_m: ref_cols.x_m,
        y_ref_m: ref_cols.y_m,
        theta_ref_rad: ref_cols.theta_rad,
        u_v,
        duty,
    });
    let duration_s = series.t_s.last().copied().unwrap_or(0.0);
    let t = &series.t_s;
    let time_mean = |v: &[f64]| {
        let total: f64 = t
            .windows(2)
            .zip(v.windows(2))
            .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
            .sum();
        if duration_s > 0.0 {
            total / duration_s
        } else {
            0.0
        }
    };
    let mean_abs_total: f64 = series
        .current_a
        .iter()
        .map(|c| time_mean(&c.iter().map(|v| v.abs()).collect::<Vec<_>>()))
        .sum();
    let battery = !model.supply.is_ideal();
    let supply = SupplyReport {
        nominal_v: options.supply_v,
        bus_energy_j: energy.bus_j,
        mean_input_power_w: if duration_s > 0.0 {
            energy.bus_j / duration_s
        } else {
            0.0
        },
        nominal_mean_power_w: options.supply_v * mean_abs_total,
        mean_bus_current_a: time_mean(&bus_current_a),
        steady_bus_current_a: Some(middle_half_mean(t, &bus_current_a)),
        peak_bus_current_a: bus_current_a.iter().fold(0.0, |m, v| f64::max(m, v.abs())),
        peak_input_power_w: series.power_w.iter().copied().fold(0.0, f64::max),
        min_bus_v: series
            .reference
            .as_ref()
            .map(|r| r.u_v.iter().copied().fold(f64::INFINITY, f64::min))
            .unwrap_or(options.supply_v),
        regenerated_j: energy.regenerated_j,
        braking_dissipated_j: energy.braking_dissipated_j,
        battery_energy_j: battery.then_some(energy.battery_j),
        min_battery_v: battery.then(|| battery_v.iter().copied().fold(f64::INFINITY, f64::min)),
        step_s: step_used.max(if len == 1 { h_max } else { 0.0 }),
    };

    if limited_samples > 0 {
        warnings.push(format!(
            "the driver's current limit of {} A capped the voltage in {limited_samples} motor \
             samples",
            robot.motor.current_limit_a.unwrap_or(f64::INFINITY)
        ));
    }
    if overloaded_samples > 0 {
        warnings.push(format!(
            "the load asked for more than the battery's maximum power in {overloaded_samples} \
             samples; its current was capped at V_oc / 2R"
        ));
    }
    if d.control == ControlKind::OpenLoop {
        warnings.push(
            "open-loop voltage control: the robot runs at the speed the voltage gives, not the \
             reference's; the tracking error shows how far it went"
                .to_string(),
        );
    }
    if (robot.motor.ke() - robot.motor.kt_nm_per_a).abs() > 1e-9 * robot.motor.kt_nm_per_a {
        warnings.push(
            "Ke differs from Kt: the motor converts Ke·φ̇·I of electrical power into Kt·I·φ̇ of \
             mechanical power, so the energy balance does not close"
                .to_string(),
        );
    }
    watch.report(1.0);
    Ok(Some(DynamicRun {
        series,
        friction_used,
        warnings,
        energy,
        supply,
        bus_current_a,
        battery_v: battery.then_some(battery_v),
    }))
}

/// ρ of the Jacobian of (q̇, I, z) at rest, with the PI switched on against a zero
/// reference and every regularised sign at its steepest: the fastest mode the step has to
/// follow, s⁻¹ (central differences, much smaller than v_ε).
fn fastest_mode_per_s(model: &mut Model<'_>) -> f64 {
    spectral_radius(&linearised(model))
}

/// The Jacobian of the rates in the twist, the currents and the integrators at rest
/// (central differences), the linearisation whose spectral radius sets the step.
fn linearised(model: &mut Model<'_>) -> nalgebra::DMatrix<f64> {
    let n = model.n;
    let dim = model.dim();
    let vars: Vec<usize> = (TWIST..CURRENT + 2 * n).collect();
    let m = vars.len();
    let delta = |v: usize| -> f64 { if v < CURRENT { 1e-6 * 1e-3 } else { 1e-6 } };
    model.probe = true;
    let mut jac = nalgebra::DMatrix::zeros(m, m);
    let mut plus = vec![0.0; dim];
    let mut minus = vec![0.0; dim];
    for (c, &v) in vars.iter().enumerate() {
        let mut x = vec![0.0; dim];
        let h = delta(v);
        x[v] = h;
        model.ref_t_s = f64::NAN;
        model.rates(0.0, &x, &mut plus);
        x[v] = -h;
        model.ref_t_s = f64::NAN;
        model.rates(0.0, &x, &mut minus);
        for (r, &u) in vars.iter().enumerate() {
            jac[(r, c)] = (plus[u] - minus[u]) / (2.0 * h);
        }
    }
    model.probe = false;
    model.ref_t_s = f64::NAN;
    model.accel_body = [0.0; 2];
    jac
}

/// One point of a voltage sweep (paper A's Figures 9-11).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    pub supply_v: f64,
    /// Time average of the bus current Σ d_i I_i over the middle half of the run, A: the
    /// steady reading of paper A's one supply-line sensor.
    pub steady_bus_current_a: f64,
    /// Time average of the bus current over the whole run, A.
    pub mean_bus_current_a: f64,
    /// Σ_i mean|I_i| over the whole run, A (the papers' per-motor sum).
    pub mean_abs_current_a: f64,
    pub peak_bus_current_a: f64,
    /// Real mean input power, W.
    pub mean_input_power_w: f64,
}

impl SweepPoint {
    /// A voltage sweep's point is the supply block of the run at that voltage: a voltage
    /// sweep is a parameter sweep over `supply_v` (`POST /api/sweeps`) that reports these
    /// summary fields.
    pub fn of_run(supply_v: f64, supply: &SupplyReport) -> SweepPoint {
        SweepPoint {
            supply_v,
            steady_bus_current_a: supply.steady_bus_current_a.unwrap_or(0.0),
            mean_bus_current_a: supply.mean_bus_current_a,
            mean_abs_current_a: supply.nominal_mean_power_w / supply_v,
            peak_bus_current_a: supply.peak_bus_current_a,
            mean_input_power_w: supply.mean_input_power_w,
        }
    }
}

/// Time average of `v` over the middle half of `t` (from 25 % to 75 % of the duration),
/// trapezoidal over the steps whose midpoint lies in it; 0 for a run of no duration.
fn middle_half_mean(t: &[f64], v: &[f64]) -> f64 {
    let duration = t.last().copied().unwrap_or(0.0);
    let (a, b) = (0.25 * duration, 0.75 * duration);
    let (mut sum, mut span) = (0.0, 0.0);
    for k in 1..t.len() {
        let mid = 0.5 * (t[k] + t[k - 1]);
        if mid >= a && mid <= b {
            let dt = t[k] - t[k - 1];
            sum += 0.5 * (v[k] + v[k - 1]) * dt;
            span += dt;
        }
    }
    if span > 0.0 { sum / span } else { 0.0 }
}

/// Runs one motion at each supply voltage (the ideal source's, or the regulator's output)
/// and returns current vs voltage: paper A's forward, lateral and rotation figures, one
/// call per motion. Paper A drove its robot at a fixed voltage: use `control: open_loop`.
pub fn voltage_sweep(
    robot: &Robot,
    trajectory: &Trajectory,
    options: &DynamicRunOptions,
    voltages_v: &[f64],
) -> Result<Vec<SweepPoint>, ModelError> {
    let points = voltage_sweep_watched(robot, trajectory, options, voltages_v, &Watch::default())?;
    Ok(points.expect("a sweep nobody can cancel is not cancelled"))
}

/// [`voltage_sweep`], stopping (`Ok(None)`) at the next output sample once `watch` is
/// cancelled (a time budget spent, a client gone).
pub fn voltage_sweep_watched(
    robot: &Robot,
    trajectory: &Trajectory,
    options: &DynamicRunOptions,
    voltages_v: &[f64],
    watch: &Watch,
) -> Result<Option<Vec<SweepPoint>>, ModelError> {
    let mut check = Checker::default();
    if voltages_v.is_empty() {
        check.fail("voltages_v", "give at least one voltage");
    }
    for (i, &v) in voltages_v.iter().enumerate() {
        check.positive(format!("voltages_v[{i}]"), v);
    }
    check.finish()?;
    let mut points = Vec::with_capacity(voltages_v.len());
    // Each point reports within its share of the sweep, so the sweep's progress only
    // grows (it went back to 0 at each point).
    let whole = watch.span();
    for (j, &supply_v) in voltages_v.iter().enumerate() {
        let options = DynamicRunOptions {
            supply_v,
            ..*options
        };
        watch.set_span(whole.part(j, voltages_v.len()));
        // The point reports its own progress to `watch` and stops when it is cancelled.
        let out = run_watched(robot, trajectory, &options, watch);
        watch.set_span(whole);
        let Some(out) = out? else { return Ok(None) };
        points.push(SweepPoint::of_run(supply_v, &out.supply));
    }
    Ok(Some(points))
}
