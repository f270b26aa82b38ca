//! omnisim: current, power and energy of four-wheel skid-steer, Mecanum and omni robots.
//!
//! `model` and `analysis` are the physics and its evaluation (MODEL.md); they know
//! nothing of the web or the database. `simulation` runs one request end to end and
//! `scenarios` holds the bundled experiments of the source papers.

pub mod analysis;
pub mod catalogue;
pub mod model;
/// Energy-optimal motion (MODEL.md 11, issue 27): pure, like `model` and `planning`.
pub mod optimal;
pub mod planning;
/// Figures (plotters), with no web or database types.
pub mod plot;
pub mod scenarios;
pub mod simulation;
/// URDF import (issue 26 item 3): a robot document from a robot description, pure.
pub mod urdf;

// The service (issue 3).
pub mod config;
pub mod db;
pub mod error;
pub mod jobs;
pub mod rosbag2;
pub mod routes;
pub mod run_request;
pub mod schemas;
pub mod security;
pub mod series;
pub mod startup;
pub mod state;
pub mod telemetry;
pub mod transport;
