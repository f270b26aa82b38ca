//! MODEL.md 1: motor groups (one motor driving several wheels) and gearboxes (constants
//! given at the motor), checked against what must hold: a group's torque and current are
//! the sums of its wheels' (quasi-static exactly, dynamic within 1 %), motor-side and
//! wheel-side constants describe the same robot, and the gear's efficiency divides the
//! driving torque.

use crate::support;

use omnisim::model::dynamic::{DynamicOptions, DynamicRunOptions};
use omnisim::model::friction::FrictionModel;
use omnisim::model::quasistatic::{QuasiStaticOptions, run};
use omnisim::model::robot::Robot;
use omnisim::model::series::Series;
use omnisim::model::trajectory::Trajectory;
use omnisim::simulation::{ModelKind, SimRequest, simulate};
use serde_json::{Value, json};
use support::{assert_close, traj};

/// The 50 kg field platform of the issue: r 0.165 m, track 0.55 m, wheelbase 0.51 m.
fn field_robot(motors: Option<&str>) -> Value {
    let mut layout = json!({"type": "skid_rect", "lx_m": 0.255, "ly_m": 0.275,
        "wheel_radius_m": 0.165, "wheel_mass_kg": 1.5});
    if let Some(m) = motors {
        layout["motors"] = json!(m);
    }
    json!({"name": "field skid", "mass_kg": 50.0, "layout": layout,
        "motor": {"kt_nm_per_a": 1.2, "resistance_ohm": 0.5, "inductance_h": 0.001}})
}

fn square_differential() -> Value {
    json!({"mode": "differential", "limits": {"v_max_m_s": 0.5, "a_max_m_s2": 1.0,
        "omega_max_rad_s": 1.0, "alpha_max_rad_s2": 2.0},
        "segments": [{"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": 1.0},
            {"type": "line", "dx_m": -1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": -1.0}]})
}

fn robot(v: &Value) -> Robot {
    Robot::from_json(v).unwrap()
}

fn quasi(robot: &Robot, t: &Trajectory, friction: FrictionModel) -> Series {
    let o = QuasiStaticOptions {
        friction,
        sample_hz: 1000.0,
        supply_v: 24.0,
    };
    run(robot, t, &o).unwrap().series
}

fn mean_abs(t: &[f64], x: &[f64]) -> f64 {
    let total: f64 = (1..t.len())
        .map(|k| 0.5 * (x[k].abs() + x[k - 1].abs()) * (t[k] - t[k - 1]))
        .sum();
    total / (t[t.len() - 1] - t[0])
}

#[test]
fn per_side_skid_steer_has_two_motors_named_left_and_right() {
    let r = robot(&field_robot(Some("per_side")));
    assert_eq!(r.wheel_count(), 4);
    assert_eq!(r.motor_count(), 2);
    assert_eq!(r.motors[0].name, "left");
    assert_eq!(r.motors[0].wheels, vec![0, 2]);
    assert_eq!(r.motors[1].wheels, vec![1, 3]);
    // Both wheels of a side turn at the side's speed anyway: still a skid-steer robot.
    assert_eq!(r.motion_rank, 2);
    // The explicit list is the same robot.
    let mut explicit = field_robot(None);
    explicit["motors"] =
        json!([{"name": "left", "wheels": [0, 2]}, {"name": "right", "wheels": [1, 3]}]);
    assert_eq!(robot(&explicit).motors, r.motors);
    // Without groups: one motor per wheel, M1..M4.
    let four = robot(&field_robot(None));
    assert_eq!(four.motor_count(), 4);
    assert_eq!(four.motors[3].name, "M4");
}

#[test]
fn two_motor_currents_are_the_sums_of_the_four_motor_side_currents_quasi_static() {
    let t = traj(square_differential());
    let two = robot(&field_robot(Some("per_side")));
    let four = robot(&field_robot(None));
    for friction in [FrictionModel::Seed, FrictionModel::Contact] {
        let a = quasi(&two, &t, friction);
        let b = quasi(&four, &t, friction);
        assert_eq!(a.motor_count(), 2);
        assert_eq!(a.wheel_count(), 4, "w1..w4 stay per wheel");
        assert_eq!(a.wheel_rad_s, b.wheel_rad_s);
        for (k, (p, q)) in [(0, 2), (1, 3)].into_iter().enumerate() {
            for s in 0..a.len() {
                let sum_i = b.current_a[p][s] + b.current_a[q][s];
                let sum_tau = b.torque_nm[p][s] + b.torque_nm[q][s];
                assert!(
                    (a.current_a[k][s] - sum_i).abs() <= 1e-12 * (1.0 + sum_i.abs()),
                    "{friction:?} motor {k} sample {s}: {} vs {sum_i}",
                    a.current_a[k][s]
                );
                assert!((a.torque_nm[k][s] - sum_tau).abs() <= 1e-12 * (1.0 + sum_tau.abs()));
            }
        }
        // The square needs current: the check above is not about zeros.
        assert!(mean_abs(&a.t_s, &a.current_a[0]) > 0.1);
        // Virtual work: the motors deliver what the wheels do.
        for s in (0..a.len()).step_by(97) {
            let motors: f64 = (0..2)
                .map(|k| a.torque_nm[k][s] * a.wheel_rad_s[two.motors[k].wheels[0]][s])
                .sum();
            let wheels: f64 = (0..4)
                .map(|i| b.torque_nm[i][s] * b.wheel_rad_s[i][s])
                .sum();
            assert!((motors - wheels).abs() <= 1e-9 * (1.0 + wheels.abs()));
        }
    }
}

/// In the dynamic model the two robots are not the same machine: one motor carries a
/// side's whole load through one winding (twice the R·I drop, half the braking current
/// when its driver idles at a corner) under the same PI gains, so it follows the
/// profile's transients less stiffly. At steady cruise the side's current is the same;
/// over the whole square the difference is a few % with the default gains (poles near
/// −9 s⁻¹) and a 0.5 Ω winding, and within 1 % with a low-resistance winding and a stiffer
/// loop, which is what this checks.
#[test]
fn two_motor_currents_are_the_sums_of_the_four_motor_side_currents_dynamic() {
    let t = traj(square_differential());
    let stiff = |motors: Option<&str>| {
        let mut doc = field_robot(motors);
        doc["motor"]["resistance_ohm"] = json!(0.05);
        robot(&doc)
    };
    let two = stiff(Some("per_side"));
    let four = stiff(None);
    let o = DynamicRunOptions {
        friction: FrictionModel::Seed,
        sample_hz: 1000.0,
        supply_v: 24.0,
        dynamic: DynamicOptions {
            kp_v_s_per_rad: 10.0,
            ki_v_per_rad: 100.0,
            ..DynamicOptions::default()
        },
    };
    let a = omnisim::model::dynamic::run(&two, &t, &o).unwrap();
    let b = omnisim::model::dynamic::run(&four, &t, &o).unwrap();
    let (sa, sb) = (&a.series, &b.series);
    assert_eq!(sa.motor_count(), 2);
    assert_eq!(sa.wheel_count(), 4);
    assert_eq!(sa.reference.as_ref().unwrap().duty.len(), 2);
    for (k, (p, q)) in [(0, 2), (1, 3)].into_iter().enumerate() {
        let sum: Vec<f64> = (0..sb.len())
            .map(|s| sb.current_a[p][s] + sb.current_a[q][s])
            .collect();
        let m2 = mean_abs(&sa.t_s, &sa.current_a[k]);
        let m4 = mean_abs(&sb.t_s, &sum);
        assert!(m4 > 0.1, "the square draws current");
        assert!(
            (m2 - m4).abs() < 0.01 * m4,
            "motor {k}: mean |I| {m2} vs the side's sum {m4}"
        );
        // Mid-cruise of the first side (t = 1.5 s): the same torque, the same current.
        let s = sa.t_s.iter().position(|t| *t >= 1.5).unwrap();
        assert_close(sa.current_a[k][s], sum[s], 1e-3, "cruise current");
    }
    // The books still close with one current per side.
    let e = a.energy;
    assert!(e.residual_j().abs() < 0.005 * e.terminal_j, "{e:?}");
}

#[test]
fn the_summary_and_the_series_are_per_motor_with_names() {
    let request = SimRequest {
        robot: field_robot(Some("per_side")),
        trajectory: square_differential(),
        model: Some(ModelKind::QuasiStatic),
        friction: None,
        supply_v: None,
        sample_hz: Some(200.0),
        mode: None,
        dynamic: None,
    };
    let r = simulate(&request).unwrap();
    let names: Vec<_> = r.summary.motors.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["left", "right"]);
    assert_eq!(r.summary.motors[1].motor, "M2");
    assert_eq!(
        r.series.column_names().join(","),
        "t_s,x_m,y_m,theta_rad,w1,w2,w3,w4,tau1,tau2,i1,i2,p_w"
    );
    // Each motor turns with its wheels: its revolutions are its first wheel's.
    let wheel_rev = omnisim::analysis::cost::integrate_abs(&r.series.t_s, &r.series.wheel_rad_s[1])
        / (2.0 * std::f64::consts::PI);
    assert_close(
        r.summary.motors[1].revolutions,
        wheel_rev,
        1e-12,
        "revolutions",
    );
    // Without groups the names are M1..Mn.
    let request = SimRequest {
        robot: field_robot(None),
        ..request
    };
    let r = simulate(&request).unwrap();
    let names: Vec<_> = r.summary.motors.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["M1", "M2", "M3", "M4"]);
}

fn refused(robot: Value) -> (String, String) {
    let e = Robot::from_json(&robot).unwrap_err();
    (e.path().to_string(), e.to_string())
}

#[test]
fn a_motor_whose_wheels_differ_in_drive_direction_or_radius_is_refused_with_the_wheels_path() {
    let wheel = |x: f64, y: f64, beta: f64, r: f64| json!({"x_m": x, "y_m": y, "drive_angle_deg": beta, "radius_m": r});
    let doc = |wheels: Value, motors: Value| json!({"mass_kg": 10.0, "wheels": wheels, "motors": motors, "motor": {"kt_nm_per_a": 0.5}});
    let wheels = json!([
        wheel(0.2, 0.2, 0.0, 0.05),
        wheel(0.2, -0.2, 0.0, 0.05),
        wheel(-0.2, 0.2, 0.0, 0.05),
        wheel(-0.2, -0.2, 0.0, 0.05)
    ]);
    // Direction.
    let mut w = wheels.clone();
    w[2]["drive_angle_deg"] = json!(90.0);
    let (path, msg) = refused(doc(w, json!([{"wheels": [0, 2]}, {"wheels": [1, 3]}])));
    assert_eq!(path, "motors[0].wheels[1]", "{msg}");
    assert!(msg.contains("drive direction"), "{msg}");
    // Radius.
    let mut w = wheels.clone();
    w[3]["radius_m"] = json!(0.06);
    let (path, msg) = refused(doc(w, json!([{"wheels": [0, 2]}, {"wheels": [1, 3]}])));
    assert_eq!(path, "motors[1].wheels[1]", "{msg}");
    assert!(msg.contains("radius"), "{msg}");
    // A wheel that does not exist, one driven twice, one driven by none, a repeated name.
    let (path, _) = refused(doc(
        wheels.clone(),
        json!([{"wheels": [0, 2]}, {"wheels": [1, 4]}]),
    ));
    assert_eq!(path, "motors[1].wheels[1]");
    let (path, _) = refused(doc(
        wheels.clone(),
        json!([{"wheels": [0, 2]}, {"wheels": [1, 3, 2]}]),
    ));
    assert_eq!(path, "motors[1].wheels[2]");
    let (path, msg) = refused(doc(
        wheels.clone(),
        json!([{"wheels": [0, 2]}, {"wheels": [1]}]),
    ));
    assert_eq!(path, "motors", "{msg}");
    assert!(msg.contains("wheel 3"), "{msg}");
    let (path, _) = refused(doc(
        wheels.clone(),
        json!([{"name": "a", "wheels": [0, 2]}, {"name": "a", "wheels": [1, 3]}]),
    ));
    assert_eq!(path, "motors[1].name");
    // Grouping a left and a right wheel leaves no turning: refused, not simulated.
    let (path, msg) = refused(doc(
        wheels.clone(),
        json!([{"wheels": [0, 1]}, {"wheels": [2, 3]}]),
    ));
    assert_eq!(path, "motors", "{msg}");
    // The shorthand and the list together.
    let mut both = field_robot(Some("per_side"));
    both["motors"] = json!([{"wheels": [0, 1, 2, 3]}]);
    assert_eq!(refused(both).0, "motors");
}

#[test]
fn a_mecanum_robot_driven_per_side_cannot_move_sideways() {
    // Front and rear Mecanum wheels of a side need opposite speeds to strafe; one motor
    // per side turns them together, so the robot loses vy (MODEL.md 1-2).
    let doc = json!({"mass_kg": 20.0, "motor": {"kt_nm_per_a": 0.5},
        "layout": {"type": "mecanum_rect", "lx_m": 0.2, "ly_m": 0.2, "wheel_radius_m": 0.05, "motors": "per_side"}});
    let r = robot(&doc);
    assert!(!r.is_holonomic());
    assert!(r.unreachable_part([0.0, 1.0, 0.0]) > 0.99);
    assert!(r.unreachable_part([1.0, 0.0, 0.5]) < 1e-9);
    let lateral = json!({"mode": "omni", "segments": [{"type": "line", "dx_m": 0.0, "dy_m": 1.0}]});
    let request = SimRequest {
        robot: doc,
        trajectory: lateral,
        model: None,
        friction: None,
        supply_v: None,
        sample_hz: None,
        mode: None,
        dynamic: None,
    };
    let e = simulate(&request).unwrap_err();
    assert_eq!(e.path(), "trajectory.segments[0]", "{e}");
}

/// A gearbox robot: Kt, Ke and b at the motor.
fn geared(constants_at_motor: bool, efficiency: f64) -> Value {
    let (g, kt_m, ke_m, b_m) = (15.0, 0.04, 0.042, 2e-5);
    let motor = if constants_at_motor {
        json!({"constants_at": "motor", "kt_nm_per_a": kt_m, "ke_v_s_per_rad": ke_m,
            "viscous_nm_s_per_rad": b_m})
    } else {
        json!({"kt_nm_per_a": g * kt_m, "ke_v_s_per_rad": g * ke_m,
            "viscous_nm_s_per_rad": g * g * b_m})
    };
    let mut motor = motor;
    for (k, v) in [
        ("gear_ratio", json!(g)),
        ("gear_efficiency", json!(efficiency)),
        ("rotor_inertia_kgm2", json!(3e-5)),
        ("no_load_current_a", json!(0.15)),
        ("resistance_ohm", json!(0.8)),
        ("inductance_h", json!(0.0005)),
    ] {
        motor[k] = v;
    }
    json!({"mass_kg": 23.0, "motor": motor,
        "layout": {"type": "mecanum_rect", "lx_m": 0.2, "ly_m": 0.2, "wheel_radius_m": 0.05, "wheel_mass_kg": 0.3}})
}

fn square_omni() -> Value {
    json!({"mode": "omni", "segments": [
        {"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": 1.0},
        {"type": "line", "dx_m": -1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": -1.0}]})
}

#[test]
fn motor_side_constants_give_the_same_runs_as_the_same_robot_with_wheel_side_constants() {
    let motor_side = robot(&geared(true, 0.85));
    let wheel_side = robot(&geared(false, 0.85));
    assert_close(
        motor_side.motor.kt_nm_per_a,
        wheel_side.motor.kt_nm_per_a,
        1e-15,
        "Kt at the wheel",
    );
    let t = traj(square_omni());
    for friction in [FrictionModel::Seed, FrictionModel::Contact] {
        let a = quasi(&motor_side, &t, friction);
        let b = quasi(&wheel_side, &t, friction);
        for k in 0..4 {
            for (x, y) in a.current_a[k].iter().zip(&b.current_a[k]) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{x} vs {y}");
            }
        }
    }
    let o = DynamicRunOptions {
        friction: FrictionModel::Seed,
        sample_hz: 500.0,
        supply_v: 12.0,
        dynamic: DynamicOptions::default(),
    };
    let a = omnisim::model::dynamic::run(&motor_side, &t, &o).unwrap();
    let b = omnisim::model::dynamic::run(&wheel_side, &t, &o).unwrap();
    for k in 0..4 {
        let (ma, mb) = (
            mean_abs(&a.series.t_s, &a.series.current_a[k]),
            mean_abs(&b.series.t_s, &b.series.current_a[k]),
        );
        assert!(mb > 0.1);
        assert_close(ma, mb, 1e-9, "dynamic mean |I|");
    }
}

#[test]
fn a_gearbox_reports_motor_side_speeds_and_its_efficiency_divides_the_driving_torque() {
    let t = traj(square_omni());
    let lossy = robot(&geared(true, 0.8));
    let ideal = robot(&geared(true, 1.0));
    let a = quasi(&lossy, &t, FrictionModel::Seed);
    let b = quasi(&ideal, &t, FrictionModel::Seed);
    // motor_speed_k = G φ̇_k, after the per-wheel w columns.
    let names = a.column_names();
    assert!(names.contains(&"motor_speed_4".to_string()), "{names:?}");
    for k in 0..4 {
        for (m, w) in a.motor_speed_rad_s[k].iter().zip(&a.wheel_rad_s[k]) {
            assert_close(*m, 15.0 * w, 1e-15, "motor speed");
        }
    }
    // Driving (τ φ̇ > 0) the shaft supplies τ/η; braking (τ φ̇ < 0) the gear takes its
    // share from the wheel side, τ/(2 − η). I0 and b do not depend on η.
    let (kt, i0, bw) = (
        ideal.motor.kt_nm_per_a,
        ideal.motor.no_load_current_a,
        ideal.motor.viscous_nm_s_per_rad,
    );
    let (mut driving, mut braking) = (0, 0);
    for k in 0..4 {
        for s in 0..a.len() {
            let (tau, w) = (b.torque_nm[k][s], b.wheel_rad_s[k][s]);
            if w.abs() < 1e-3 {
                continue;
            }
            let rest = i0 * w.signum() + bw * w / kt;
            let shaft = if tau * w > 0.0 {
                driving += 1;
                tau / 0.8
            } else {
                braking += 1;
                tau / 1.2
            };
            assert_close(
                a.current_a[k][s],
                shaft / kt + rest,
                1e-12,
                "geared current",
            );
        }
    }
    assert!(
        driving > 100 && braking > 100,
        "{driving} driving, {braking} braking"
    );
    // Without a gearbox there are no motor_speed columns.
    let plain = quasi(
        &robot(&field_robot(None)),
        &traj(square_differential()),
        FrictionModel::Seed,
    );
    assert!(plain.motor_speed_rad_s.is_empty());
    assert!(
        !plain
            .column_names()
            .iter()
            .any(|c| c.starts_with("motor_speed"))
    );
}

/// MODEL.md 4: a dynamic run's `total.energy_j` is ∫ U Σ|I| dt of its own series, as for
/// a quasi-static run; the bus energy (signed: regeneration subtracted) stays in `supply`.
#[test]
fn a_dynamic_runs_total_energy_is_the_integral_of_u_times_the_sum_of_abs_currents() {
    let sc = omnisim::scenarios::find("paperC-omni-square").unwrap();
    let mut request = sc.request();
    request.model = Some(ModelKind::Dynamic);
    let r = simulate(&request).unwrap();
    let s = &r.series;
    let u = r.supply_v;
    let e: f64 = (1..s.len())
        .map(|k| {
            let p = |k: usize| u * s.current_a.iter().map(|c| c[k].abs()).sum::<f64>();
            0.5 * (p(k) + p(k - 1)) * (s.t_s[k] - s.t_s[k - 1])
        })
        .sum();
    let total = &r.summary.total;
    assert_close(total.energy_j, e, 1e-9, "energy_j = ∫ U Σ|I| dt");
    assert_close(
        total.energy_j,
        total.mean_power_w * r.summary.duration_s,
        1e-9,
        "energy = mean power × duration",
    );
    let per_motor: f64 = r.summary.motors.iter().map(|m| m.energy_j).sum();
    assert_close(total.energy_j, per_motor, 1e-9, "Σ motor energies");
    let supply = r.summary.supply.as_ref().unwrap();
    let bus: f64 = (1..s.len())
        .map(|k| 0.5 * (s.power_w[k] + s.power_w[k - 1]) * (s.t_s[k] - s.t_s[k - 1]))
        .sum();
    // The bus energy is a different quantity (duty < 1): named apart, and smaller here.
    assert!(
        supply.bus_energy_j < total.energy_j,
        "{} vs {}",
        supply.bus_energy_j,
        total.energy_j
    );
    assert_close(supply.bus_energy_j, bus, 0.01, "bus energy ≈ ∫ p_w dt");
}
