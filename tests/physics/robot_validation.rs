//! Invalid robot documents: every one is refused with the JSON path of the bad field.

use omnisim::model::robot::{Robot, RobotDoc};
use omnisim::model::{Architecture, ModelError};
use omnisim::simulation::{SimRequest, prepare};
use serde_json::{Value, json};

fn wheel(x: f64, y: f64, r: f64) -> Value {
    json!({"x_m": x, "y_m": y, "drive_angle_deg": 0.0, "roller_angle_deg": 45.0, "radius_m": r})
}

fn robot_with(patch: impl FnOnce(&mut Value)) -> Value {
    let mut robot = json!({
        "mass_kg": 10.0,
        "wheels": [wheel(0.2, 0.2, 0.05), wheel(0.2, -0.2, 0.05), wheel(-0.2, 0.2, 0.05), wheel(-0.2, -0.2, 0.05)],
        "motor": {"kt_nm_per_a": 0.5},
    });
    robot["wheels"][0]["roller_angle_deg"] = json!(-45.0);
    robot["wheels"][3]["roller_angle_deg"] = json!(-45.0);
    patch(&mut robot);
    robot
}

fn paths(v: Value) -> Vec<String> {
    match Robot::from_json(&v) {
        Ok(_) => panic!("accepted {v}"),
        Err(ModelError::Invalid(errors)) => errors.into_iter().map(|e| e.path).collect(),
        Err(e) => vec![e.path().to_string()],
    }
}

#[test]
fn the_reference_robot_is_valid_and_mecanum() {
    let r = Robot::from_json(&robot_with(|_| {})).unwrap();
    assert_eq!(r.architecture, Architecture::Mecanum);
    assert!(r.is_holonomic());
    // Default yaw inertia: a box over the wheels' footprint, m (l² + w²) / 12.
    assert!((r.yaw_inertia_kgm2 - 10.0 * (0.16 + 0.16) / 12.0).abs() < 1e-12);
}

#[test]
fn negative_mass_names_mass_kg() {
    assert_eq!(
        paths(robot_with(|r| r["mass_kg"] = json!(-3.0))),
        ["mass_kg"]
    );
}

#[test]
fn zero_wheel_radius_names_the_wheel() {
    assert_eq!(
        paths(robot_with(|r| r["wheels"][2]["radius_m"] = json!(0.0))),
        ["wheels[2].radius_m"]
    );
}

#[test]
fn fewer_than_three_wheels_is_refused() {
    let p = paths(robot_with(|r| {
        r["wheels"].as_array_mut().unwrap().truncate(2);
    }));
    assert_eq!(p, ["wheels"]);
}

#[test]
fn a_wheel_set_of_rank_below_two_is_refused() {
    // Three conventional wheels at one point, all driving forward: only vx is reachable.
    let p = paths(robot_with(|r| {
        r["wheels"] = json!([
            {"x_m": 0.0, "y_m": 0.0, "radius_m": 0.05},
            {"x_m": 0.0, "y_m": 0.0, "radius_m": 0.05},
            {"x_m": 0.0, "y_m": 0.0, "radius_m": 0.08},
        ]);
    }));
    assert_eq!(p, ["wheels"]);
}

#[test]
fn nan_and_infinite_values_are_refused() {
    let mut doc: RobotDoc = serde_json::from_value(robot_with(|_| {})).unwrap();
    doc.mass_kg = f64::NAN;
    doc.com_offset_x_m = f64::INFINITY;
    match Robot::from_doc(&doc) {
        Err(ModelError::Invalid(errors)) => {
            let p: Vec<_> = errors.iter().map(|e| e.path.as_str()).collect();
            assert_eq!(p, ["mass_kg", "com_offset_x_m"]);
            assert!(errors[0].message.contains("finite"));
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn every_bad_field_is_listed_not_only_the_first() {
    let p = paths(robot_with(|r| {
        r["mass_kg"] = json!(0.0);
        r["motor"]["kt_nm_per_a"] = json!(-1.0);
        r["friction"] = json!({"mu_rolling": -0.1});
        r["wheels"][1]["roller_angle_deg"] = json!(120.0);
    }));
    assert_eq!(
        p,
        [
            "mass_kg",
            "friction.mu_rolling",
            "motor.kt_nm_per_a",
            "wheels[1].roller_angle_deg"
        ]
    );
}

#[test]
fn layout_errors_name_the_layout_field() {
    let v = json!({"mass_kg": 5.0, "layout": {"type": "mecanum_rect", "lx_m": 0.2, "ly_m": -0.1, "wheel_radius_m": 0.0}, "motor": {"kt_nm_per_a": 0.5}});
    assert_eq!(paths(v), ["layout.ly_m", "layout.wheel_radius_m"]);
    let v = json!({"mass_kg": 5.0, "layout": {"type": "omni_ring", "count": 2, "mount_radius_m": 0.2, "wheel_radius_m": 0.03}, "motor": {"kt_nm_per_a": 0.5}});
    assert_eq!(paths(v), ["layout.count"]);
    let v = json!({"mass_kg": 5.0, "layout": {"type": "hexagon"}, "motor": {"kt_nm_per_a": 0.5}});
    assert_eq!(paths(v), ["layout.type"]);
    // Shape errors inside a layout keep their path.
    let v = json!({"mass_kg": 5.0, "layout": {"type": "omni_x", "mount_radius_m": 0.2, "wheel_radius_m": "big"}, "motor": {"kt_nm_per_a": 0.5}});
    assert_eq!(paths(v), ["layout.wheel_radius_m"]);
    let v = json!({"mass_kg": 5.0, "layout": {"type": "skid_rect", "lx_m": 0.2, "ly_m": 0.1}, "motor": {"kt_nm_per_a": 0.5}});
    assert_eq!(paths(v), ["layout.wheel_radius_m"]);
    let v = json!({"mass_kg": 5.0, "layout": {"type": "skid_rect", "lx_m": 0.2, "ly_m": 0.1, "wheel_radius_m": 0.03, "radius": 1}, "motor": {"kt_nm_per_a": 0.5}});
    assert_eq!(paths(v), ["layout.radius"]);
}

#[test]
fn shape_errors_name_the_field_serde_could_not_read() {
    assert_eq!(
        paths(robot_with(|r| r["mass_kg"] = json!("heavy"))),
        ["mass_kg"]
    );
    assert_eq!(
        paths(robot_with(|r| r["wheels"][1]["radius_m"] = json!(null))),
        ["wheels[1].radius_m"]
    );
    // A unit-less name is a typo of a field that carries its unit.
    let p = paths(robot_with(|r| r["mass"] = json!(3.0)));
    assert_eq!(p.len(), 1);
    let e = Robot::from_json(&robot_with(|r| r["mass"] = json!(3.0))).unwrap_err();
    assert!(e.to_string().contains("mass"), "{e}");
    assert_eq!(
        paths(robot_with(|r| {
            r.as_object_mut().unwrap().remove("motor");
        })),
        ["motor"]
    );
    assert_eq!(
        paths(robot_with(|r| {
            r["motor"].as_object_mut().unwrap().remove("kt_nm_per_a");
        })),
        ["motor.kt_nm_per_a"]
    );
}

#[test]
fn both_layout_and_wheels_is_refused() {
    let p = paths(robot_with(|r| {
        r["layout"] = json!({"type": "omni_x", "mount_radius_m": 0.2, "wheel_radius_m": 0.05});
    }));
    assert_eq!(p, ["layout"]);
}

#[test]
fn a_request_prefixes_robot_and_trajectory_paths() {
    let req = |robot: Value, trajectory: Value| SimRequest {
        robot,
        trajectory,
        model: None,
        friction: None,
        supply_v: None,
        sample_hz: None,
        mode: None,
        dynamic: None,
    };
    let good_traj = json!({"segments": [{"type": "line", "length_m": 1.0}]});
    let e = prepare(&req(
        robot_with(|r| r["wheels"][2]["radius_m"] = json!(0.0)),
        good_traj.clone(),
    ))
    .unwrap_err();
    assert_eq!(e.path(), "robot.wheels[2].radius_m");
    let e = prepare(&req(
        robot_with(|_| {}),
        json!({"segments": [{"type": "rotate", "angle_deg": "x"}]}),
    ))
    .unwrap_err();
    assert_eq!(e.path(), "trajectory.segments[0]");
    let mut r = req(robot_with(|_| {}), good_traj.clone());
    r.sample_hz = Some(0.0);
    assert_eq!(prepare(&r).unwrap_err().path(), "sample_hz");
    let mut r = req(robot_with(|_| {}), good_traj);
    r.supply_v = Some(-12.0);
    assert_eq!(prepare(&r).unwrap_err().path(), "supply_v");
}

#[test]
fn a_skid_steer_robot_cannot_drive_sideways() {
    let robot = json!({"mass_kg": 5.0, "layout": {"type": "skid_rect", "lx_m": 0.1, "ly_m": 0.1, "wheel_radius_m": 0.03}, "motor": {"kt_nm_per_a": 0.5}});
    let trajectory = json!({"mode": "omni", "segments": [{"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": 1.0}]});
    let request = SimRequest {
        robot,
        trajectory,
        model: None,
        friction: None,
        supply_v: None,
        sample_hz: None,
        mode: None,
        dynamic: None,
    };
    let e = omnisim::simulation::simulate(&request).unwrap_err();
    match &e {
        ModelError::NotDrivable { path, message } => {
            assert_eq!(path, "trajectory.segments[1]");
            assert!(message.contains("differential"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    // The same path in differential mode is fine.
    let mut ok = request.clone();
    ok.mode = Some(omnisim::model::DrivingMode::Differential);
    assert!(omnisim::simulation::simulate(&ok).is_ok());
}
