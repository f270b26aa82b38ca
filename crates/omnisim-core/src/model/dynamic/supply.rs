//! The supply (MODEL.md 5): an ideal source U, or a battery (open-circuit voltage and
//! internal resistance, paper A's 14.8 V Li-Po) behind a step-down regulator of given
//! efficiency, or the battery alone. A PWM H-bridge draws the averaged current `d_i I_i`
//! from the bus, so the bus current is `Σ d_i I_i`.

use serde::{Deserialize, Serialize};

/// The supply as a request writes it (`dynamic.supply`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SupplyOptions {
    /// The run's `supply_v`, whatever the load.
    #[default]
    Ideal,
    /// A battery, regulated to the run's `supply_v` or feeding the bus directly.
    Battery {
        /// Open-circuit voltage, V. Default: paper A's 4-cell Li-Po at its nominal 14.8 V.
        #[serde(default = "default_ocv")]
        open_circuit_v: f64,
        /// Internal resistance, Ω. Default 0.1 Ω: four cells of ~25 mΩ, an assumption
        /// (the papers give none).
        #[serde(default = "default_battery_r")]
        internal_resistance_ohm: f64,
        /// Whether a step-down regulator holds the bus at `supply_v` (papers A, B: 12 V,
        /// 15 A). Without it the bus is the battery's terminal voltage.
        #[serde(default = "yes")]
        regulated: bool,
        /// Regulator efficiency in (0, 1]. Default 0.9: paper B's D24V150F, 80-95 %.
        #[serde(default = "default_efficiency")]
        regulator_efficiency: f64,
        /// Least input-output difference of the regulator, V: below `supply_v + dropout_v`
        /// at its input the bus follows the battery down. Default 0.5 V, an assumption.
        #[serde(default = "default_dropout")]
        dropout_v: f64,
    },
}

fn default_ocv() -> f64 {
    14.8
}
fn default_battery_r() -> f64 {
    0.1
}
fn yes() -> bool {
    true
}
fn default_efficiency() -> f64 {
    0.9
}
fn default_dropout() -> f64 {
    0.5
}

/// The supply of one run, in SI units.
#[derive(Debug, Clone, Copy)]
pub enum Supply {
    Ideal {
        bus_v: f64,
    },
    Battery {
        open_circuit_v: f64,
        resistance_ohm: f64,
        /// Regulated bus voltage, or None for the battery alone.
        regulated_v: Option<f64>,
        efficiency: f64,
        dropout_v: f64,
    },
}

/// The battery side at one instant.
#[derive(Debug, Clone, Copy, Default)]
pub struct BatteryState {
    pub current_a: f64,
    pub terminal_v: f64,
    /// Whether the load asks for more than the battery's maximum power V²/4R.
    pub overloaded: bool,
}

impl Supply {
    pub fn new(options: &SupplyOptions, nominal_v: f64) -> Supply {
        match *options {
            SupplyOptions::Ideal => Supply::Ideal { bus_v: nominal_v },
            SupplyOptions::Battery {
                open_circuit_v,
                internal_resistance_ohm,
                regulated,
                regulator_efficiency,
                dropout_v,
            } => Supply::Battery {
                open_circuit_v,
                resistance_ohm: internal_resistance_ohm,
                regulated_v: regulated.then_some(nominal_v),
                efficiency: regulator_efficiency,
                dropout_v,
            },
        }
    }

    pub fn is_ideal(&self) -> bool {
        matches!(self, Supply::Ideal { .. })
    }

    /// The bus voltage before any load: the starting guess of `bus_voltage`.
    pub fn unloaded_v(&self) -> f64 {
        match *self {
            Supply::Ideal { bus_v } => bus_v,
            Supply::Battery {
                open_circuit_v,
                regulated_v,
                dropout_v,
                ..
            } => match regulated_v {
                Some(u) => u.min(open_circuit_v - dropout_v),
                None => open_circuit_v,
            },
        }
    }

    /// The battery's current and terminal voltage when the bus draws `bus_power_w`, and
    /// the bus voltage that follows. The regulator draws `P/η` from the battery (and
    /// returns `η P` while the bus regenerates); the battery delivers
    /// `V_oc I − R I² = P_batt`, so `I = (V_oc − sqrt(V_oc² − 4 R P_batt)) / 2R`.
    #[inline]
    pub fn battery(&self, bus_power_w: f64) -> (BatteryState, f64) {
        match *self {
            Supply::Ideal { bus_v } => (BatteryState::default(), bus_v),
            Supply::Battery {
                open_circuit_v,
                resistance_ohm,
                regulated_v,
                efficiency,
                dropout_v,
            } => {
                let power_w = match regulated_v {
                    Some(_) if bus_power_w >= 0.0 => bus_power_w / efficiency,
                    Some(_) => bus_power_w * efficiency,
                    None => bus_power_w,
                };
                let disc = open_circuit_v * open_circuit_v - 4.0 * resistance_ohm * power_w;
                let overloaded = disc < 0.0;
                let current_a = (open_circuit_v - disc.max(0.0).sqrt()) / (2.0 * resistance_ohm);
                let terminal_v = open_circuit_v - resistance_ohm * current_a;
                let bus_v = match regulated_v {
                    Some(u) => u.min(terminal_v - dropout_v).max(0.0),
                    None => terminal_v.max(0.0),
                };
                (
                    BatteryState {
                        current_a,
                        terminal_v,
                        overloaded,
                    },
                    bus_v,
                )
            }
        }
    }
}
