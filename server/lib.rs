//! omnisim: current, power and energy of four-wheel skid-steer, Mecanum and omni robots.
//!
//! The service: the HTTP API, the store, the queue and the workers around the core crate
//! (`omnisim-core`: the physics and its evaluation, MODEL.md), re-exported here.

// The physics, the analysis and the log readers live in the core crate (`crates/omnisim-core`),
// which has no web, database or runtime dependency. They are re-exported here so that the
// service's `crate::model::...` and a user's `omnisim::model::...` name the same items.
pub use omnisim_core::{
    analysis, catalogue, model, optimal, planning, plot, scenarios, simulation, sweep, urdf,
};

// The service (issue 3).
pub mod config;
pub mod db;
pub mod error;
pub mod jobs;
pub mod log_upload;
/// The simulation thread pools (runs, and one low-priority thread for long work), below the
/// series layer and the jobs that both run work on them.
pub mod pool;
pub mod rosbag2;
pub mod routes;
pub mod run_request;
pub mod schemas;
pub mod security;
pub mod series;
pub mod startup;
pub mod state;
pub mod sweep_request;
pub mod telemetry;
pub mod transport;
