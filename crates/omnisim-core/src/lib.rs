//! omnisim-core: the physics and analysis of omnisim, for four-wheel skid-steer, Mecanum
//! and omni robots (MODEL.md), usable as a library.
//!
//! `model` is the physics, one module per MODEL.md section; `analysis` is what is computed
//! from runs and logs (summary, cost, fuzzy decision, validation, calibration, the log
//! readers); `simulation` runs one request end to end; `scenarios` holds the bundled
//! experiments of the source papers. None of it knows the web, a database or an async
//! runtime: this crate has no such dependency (the layer rule is Cargo's).
//!
//! The README's program, run as a test: simulate a bundled scenario and read what each
//! motor drew. The energy is MODEL.md 4's U · Σ ∫|I_k| dt, so it is the supply voltage
//! times the motors' summed charge.
//!
//! ```
//! use omnisim_core::{scenarios, simulation};
//!
//! let scenario = scenarios::find("paperC-omni-square").expect("bundled");
//! let result = simulation::simulate(&scenario.request()).unwrap();
//! for m in &result.summary.motors {
//!     println!("{}: mean |I| {:.3} A, peak {:.3} A", m.name, m.mean_abs_current_a, m.peak_current_a);
//! }
//! let charge_as: f64 = result.summary.motors.iter().map(|m| m.charge_as).sum();
//! let energy_j = result.summary.total.energy_j;
//! assert!((energy_j - result.supply_v * charge_as).abs() <= 1e-9 * energy_j);
//! ```

pub mod analysis;
/// The sourced catalogue of robots and motors (issue 26), embedded.
pub mod catalogue;
pub mod model;
/// Energy-optimal motion (MODEL.md 11, issue 27).
pub mod optimal;
/// The per-segment driving-mode planner (MODEL.md 8).
pub mod planning;
/// Figures (plotters).
pub mod plot;
pub mod scenarios;
pub mod simulation;
/// Parameter sweeps: a base request's varied paths expanded run by run, and their table.
pub mod sweep;
/// URDF import (issue 26 item 3): a robot document from a robot description.
pub mod urdf;
