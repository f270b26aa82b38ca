//! Helpers shared by the physics tests: robots and trajectories built in code.
#![allow(dead_code)]

use omnisim::model::robot::Robot;
use omnisim::model::trajectory::Trajectory;
use serde_json::{Value, json};

pub fn motor() -> Value {
    json!({"kt_nm_per_a": 0.5, "no_load_current_a": 0.0})
}

pub fn mecanum(lx: f64, ly: f64, r: f64) -> Robot {
    Robot::from_json(&json!({
        "mass_kg": 20.0,
        "layout": {"type": "mecanum_rect", "lx_m": lx, "ly_m": ly, "wheel_radius_m": r},
        "motor": motor(),
    }))
    .expect("valid mecanum robot")
}

pub fn skid(lx: f64, ly: f64, r: f64) -> Robot {
    Robot::from_json(&json!({
        "mass_kg": 20.0,
        "layout": {"type": "skid_rect", "lx_m": lx, "ly_m": ly, "wheel_radius_m": r},
        "motor": motor(),
    }))
    .expect("valid skid robot")
}

pub fn omni_x(l: f64, r: f64) -> Robot {
    Robot::from_json(&json!({
        "mass_kg": 20.0,
        "layout": {"type": "omni_x", "mount_radius_m": l, "wheel_radius_m": r},
        "motor": motor(),
    }))
    .expect("valid omni robot")
}

pub fn traj(v: Value) -> Trajectory {
    Trajectory::from_json(&v).expect("valid trajectory")
}

pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

#[track_caller]
pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(close(a, b, tol), "{what}: {a} vs {b} (tol {tol})");
}
