//! Wheel-speed control (MODEL.md 5): per-wheel PI with back-EMF feed-forward and
//! anti-windup, duty saturated to [−1, 1]; or open-loop constant voltage. While a wheel's
//! reference speed is zero the driver idles (duty 0) and its integrator is reset, because
//! a PI held against near-Coulomb friction at a stop keeps its integrated torque and the
//! results then depend on the friction smoothing and the gains (MODEL.md 5: by ~30 %).

use serde::{Deserialize, Serialize};

/// How the duty is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ControlKind {
    /// PI on each wheel's speed with back-EMF feed-forward.
    #[default]
    Pi,
    /// A constant voltage, `open_loop_duty · U_bus`, on every wheel that has to turn, in
    /// the direction (and the ratio between wheels) of the reference: paper A's experiments.
    OpenLoop,
}

/// A PI or open-loop controller for all wheels.
#[derive(Debug, Clone, Copy)]
pub struct Controller {
    pub kind: ControlKind,
    /// Kp, V per rad/s of speed error.
    pub kp_v_s_per_rad: f64,
    /// Ki, V per rad of integrated speed error.
    pub ki_v_per_rad: f64,
    /// Open-loop duty magnitude, in (0, 1].
    pub open_loop_duty: f64,
}

/// The controller's wish for one wheel before the driver's current limit.
#[derive(Debug, Clone, Copy)]
pub struct Command {
    /// Duty in [−1, 1].
    pub duty: f64,
    /// The unsaturated duty (PI), to decide whether to integrate.
    pub duty_raw: f64,
    pub idle: bool,
}

impl Controller {
    /// The command of wheel i. `reference_rad_s` is its reference rate, `largest_rad_s`
    /// the largest |reference| of all wheels (open loop), `idle_rad_s` the rate below which
    /// a reference counts as zero (the regularised sign's φ̇_ε).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn command(
        &self,
        reference_rad_s: f64,
        rate_rad_s: f64,
        integral_rad: f64,
        ke_v_s_per_rad: f64,
        bus_v: f64,
        largest_rad_s: f64,
        idle_rad_s: f64,
    ) -> Command {
        let idle_cmd = Command {
            duty: 0.0,
            duty_raw: 0.0,
            idle: true,
        };
        match self.kind {
            ControlKind::Pi => {
                if reference_rad_s.abs() <= idle_rad_s || bus_v <= 0.0 {
                    return idle_cmd;
                }
                let volts = ke_v_s_per_rad * reference_rad_s
                    + self.kp_v_s_per_rad * (reference_rad_s - rate_rad_s)
                    + self.ki_v_per_rad * integral_rad;
                let duty_raw = volts / bus_v;
                Command {
                    duty: duty_raw.clamp(-1.0, 1.0),
                    duty_raw,
                    idle: false,
                }
            }
            ControlKind::OpenLoop => {
                if largest_rad_s <= idle_rad_s {
                    return idle_cmd;
                }
                let duty = self.open_loop_duty * reference_rad_s / largest_rad_s;
                Command {
                    duty,
                    duty_raw: duty,
                    idle: false,
                }
            }
        }
    }

    /// dz/dt of wheel i's integrator: the speed error, except while idle, open loop, or
    /// when the duty is saturated (or the driver limits the current) in the direction the
    /// error would push it further: conditional integration, the anti-windup.
    #[inline]
    pub fn integral_rate(&self, cmd: &Command, error_rad_s: f64, limited: i8) -> f64 {
        if cmd.idle || self.kind == ControlKind::OpenLoop {
            return 0.0;
        }
        let up = cmd.duty_raw >= 1.0 || limited > 0;
        let down = cmd.duty_raw <= -1.0 || limited < 0;
        if (up && error_rad_s > 0.0) || (down && error_rad_s < 0.0) {
            0.0
        } else {
            error_rad_s
        }
    }
}
