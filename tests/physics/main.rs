//! The tests that need no server: the physics against what must hold (virtual work,
//! J·H = I, energy balance, symmetry), the papers' arithmetic, the log readers, the
//! validation and calibration, and the layering of the sources. One test binary (issue
//! 28 item 7), each module as its own file was before; `cargo nextest run --test physics`.

#[path = "../support/mod.rs"]
mod support;

mod architecture;
mod calibration;
mod catalogue;
mod csvlog;
mod csvlog_fuzz;
mod csvlog_shapes;
mod friction;
mod fuzz_documents;
mod fuzzy;
mod kinematics;
mod mode_plan;
mod motor_groups;
mod papers;
mod quasi_static;
mod robot_validation;
mod summary_stream;
mod trajectory;
mod validation;
mod validation_reference;
