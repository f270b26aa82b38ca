//! Analysis of simulated series: the run summary and paper B's cost (MODEL.md 4 and 8).
//! Like `model`, nothing here knows about the web server or the database.

pub mod calibration;
pub mod cost;
pub mod csvlog;
pub mod decision;
pub mod fuzzy;
pub mod logformats;
pub mod logmotion;
pub mod metrics;
pub mod summary;
pub mod validation;
