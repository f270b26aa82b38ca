//! MODEL.md section 4, checked against what must hold: closed forms, the energy the wheels
//! deliver against friction, mirror symmetry, and determinism.

use crate::support;

use omnisim::model::friction::FrictionModel;
use omnisim::model::quasistatic::{QuasiStaticOptions, run};
use omnisim::model::robot::{GRAVITY_M_S2, Robot};
use omnisim::model::series::Series;
use omnisim::simulation::{SimRequest, simulate};
use proptest::prelude::*;
use serde_json::{Value, json};
use support::{assert_close, traj};

fn options(friction: FrictionModel) -> QuasiStaticOptions {
    QuasiStaticOptions {
        friction,
        sample_hz: 1000.0,
        supply_v: 12.0,
    }
}

/// For energy integrals: the trapezoidal rule is off by ½ m a v dt at each jump of the
/// profile's acceleration, so sample finely.
fn fine(friction: FrictionModel) -> QuasiStaticOptions {
    QuasiStaticOptions {
        sample_hz: 20_000.0,
        ..options(friction)
    }
}

fn robot(layout: Value, friction: Value, motor: Value) -> Robot {
    Robot::from_json(
        &json!({"mass_kg": 20.0, "layout": layout, "friction": friction, "motor": motor}),
    )
    .unwrap()
}

/// ∫ Σ τ_i φ̇_i dt: the mechanical energy the wheels deliver.
fn wheel_work(s: &Series) -> f64 {
    let mut total = 0.0;
    for k in 1..s.len() {
        let dt = s.t_s[k] - s.t_s[k - 1];
        let p = |k: usize| -> f64 {
            (0..s.wheel_count())
                .map(|i| s.torque_nm[i][k] * s.wheel_rad_s[i][k])
                .sum()
        };
        total += 0.5 * (p(k) + p(k - 1)) * dt;
    }
    total
}

fn mean_abs(x: &[f64]) -> f64 {
    x.iter().map(|v| v.abs()).sum::<f64>() / x.len() as f64
}

#[test]
fn mecanum_forward_cruise_current_matches_the_seed_closed_form() {
    let (r, kt, i0) = (0.05, 0.5, 0.1);
    let rb = robot(
        json!({"type": "mecanum_rect", "lx_m": 0.2, "ly_m": 0.15, "wheel_radius_m": r, "wheel_mass_kg": 0.3}),
        json!({"mu_rolling": 0.05, "mu_sliding": 0.3}),
        json!({"kt_nm_per_a": kt, "no_load_current_a": i0}),
    );
    let t = traj(json!({"segments": [{"type": "line", "length_m": 2.0}]}));
    let out = run(&rb, &t, &options(FrictionModel::Seed)).unwrap();
    // Mid-cruise: τ_i = (r/4) μr m g cos 45°, I = τ/Kt + I0.
    let k = out.series.len() / 2;
    let expected = r / 4.0 * 0.05 * 20.0 * GRAVITY_M_S2 * std::f64::consts::FRAC_1_SQRT_2 / kt + i0;
    for i in 0..4 {
        assert_close(
            out.series.current_a[i][k],
            expected,
            1e-12,
            &format!("I{}", i + 1),
        );
    }
    // During acceleration, the inertia of body and wheels adds (r/4) m a + I_w a / r.
    let a = 1.0;
    let i_w = 0.5 * 0.3 * r * r;
    let accel = (r / 4.0 * 20.0 * a + i_w * a / r) / kt + expected;
    assert_close(out.series.current_a[0][100], accel, 1e-12, "accelerating");
}

#[test]
fn wheels_deliver_exactly_the_seed_friction_work_on_a_rest_to_rest_line() {
    let rb = robot(
        json!({"type": "mecanum_rect", "lx_m": 0.2, "ly_m": 0.15, "wheel_radius_m": 0.05, "wheel_mass_kg": 0.3}),
        json!({"mu_rolling": 0.05, "mu_sliding": 0.3}),
        json!({"kt_nm_per_a": 0.5}),
    );
    let n = 20.0 * GRAVITY_M_S2 * std::f64::consts::FRAC_1_SQRT_2;
    for (segment, mu, d) in [
        (json!({"type": "line", "length_m": 1.5}), 0.05, 1.5),
        (json!({"type": "line", "dx_m": 0.0, "dy_m": -1.2}), 0.3, 1.2),
    ] {
        let out = run(
            &rb,
            &traj(json!({"segments": [segment]})),
            &fine(FrictionModel::Seed),
        )
        .unwrap();
        // Kinetic energy (body and wheels) returns to zero: what is left is friction.
        assert_close(wheel_work(&out.series), mu * n * d, 2e-4, "∫τ·φ̇ dt = F_f d");
    }
}

#[test]
fn omni_x_wheels_deliver_the_contact_friction_work() {
    let (mu_r, mu_roller) = (0.03, 0.04);
    let rb = robot(
        json!({"type": "omni_x", "mount_radius_m": 0.25, "wheel_radius_m": 0.05, "wheel_mass_kg": 0.4}),
        json!({"mu_rolling": mu_r, "mu_roller": mu_roller}),
        json!({"kt_nm_per_a": 0.573}),
    );
    let out = run(
        &rb,
        &traj(json!({"segments": [{"type": "line", "dx_m": 1.0, "dy_m": 0.0}]})),
        &fine(FrictionModel::Contact),
    )
    .unwrap();
    // Each hub moves at 45° to its drive direction: r|φ̇| = |s| = v/√2 on every wheel.
    let expected = 20.0 * GRAVITY_M_S2 * (mu_r + mu_roller) * std::f64::consts::FRAC_1_SQRT_2;
    assert_close(wheel_work(&out.series), expected, 2e-4, "∫τ·φ̇ dt");
}

#[test]
fn with_the_seed_coefficients_lateral_mecanum_and_skid_rotation_cost_more_than_forward() {
    let fr = json!({"mu_rolling": 0.05, "mu_sliding": 0.3});
    let motor = json!({"kt_nm_per_a": 0.573});
    let mec = robot(
        json!({"type": "mecanum_rect", "lx_m": 0.1, "ly_m": 0.1, "wheel_radius_m": 0.03}),
        fr.clone(),
        motor.clone(),
    );
    let skid = robot(
        json!({"type": "skid_rect", "lx_m": 0.1, "ly_m": 0.1, "wheel_radius_m": 0.03}),
        fr,
        motor,
    );
    let limits = json!({"v_max_m_s": 0.3, "a_max_m_s2": 1.0, "omega_max_rad_s": 1.5, "alpha_max_rad_s2": 3.0});
    let forward = traj(json!({"limits": limits, "segments": [{"type": "line", "length_m": 1.0}]}));
    let lateral =
        traj(json!({"limits": limits, "segments": [{"type": "line", "dx_m": 0.0, "dy_m": 1.0}]}));
    let rotation = traj(
        json!({"mode": "differential", "limits": limits, "segments": [{"type": "rotate", "angle_deg": 360.0}]}),
    );
    for friction in [FrictionModel::Seed, FrictionModel::Contact] {
        let mean =
            |r: &Robot, t| mean_abs(&run(r, t, &options(friction)).unwrap().series.current_a[0]);
        let (f, l) = (mean(&mec, &forward), mean(&mec, &lateral));
        assert!(
            l > 1.5 * f,
            "{friction:?}: Mecanum lateral {l} A vs forward {f} A"
        );
        let (f, rot) = (mean(&skid, &forward), mean(&skid, &rotation));
        assert!(
            rot > 1.5 * f,
            "{friction:?}: skid rotation {rot} A vs forward {f} A"
        );
    }
}

#[test]
fn a_seed_run_of_an_omni_robot_uses_the_contact_model_and_says_so() {
    let rb = robot(
        json!({"type": "omni_x", "mount_radius_m": 0.25, "wheel_radius_m": 0.05}),
        json!({}),
        json!({"kt_nm_per_a": 0.5}),
    );
    let out = run(
        &rb,
        &traj(json!({"segments": [{"type": "line", "length_m": 1.0}]})),
        &options(FrictionModel::Seed),
    )
    .unwrap();
    assert_eq!(out.friction_used, FrictionModel::Contact);
    assert!(
        out.warnings.iter().any(|w| w.contains("contact")),
        "{:?}",
        out.warnings
    );
}

#[test]
fn the_mecanum_square_mirrored_gives_the_mirrored_wheel_currents() {
    let rb = robot(
        json!({"type": "mecanum_rect", "lx_m": 0.2, "ly_m": 0.15, "wheel_radius_m": 0.05, "wheel_mass_kg": 0.3}),
        json!({}),
        json!({"kt_nm_per_a": 0.5, "no_load_current_a": 0.05}),
    );
    let path = |sign: f64| {
        traj(json!({"segments": [
        {"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": sign},
        {"type": "arc", "radius_m": 0.5, "angle_deg": sign * 90.0}, {"type": "rotate", "angle_deg": sign * 45.0}]}))
    };
    for friction in [FrictionModel::Seed, FrictionModel::Contact] {
        let a = run(&rb, &path(1.0), &options(friction)).unwrap().series;
        let b = run(&rb, &path(-1.0), &options(friction)).unwrap().series;
        // Mirroring about x swaps left and right: M1 ↔ M2, M3 ↔ M4.
        for (i, j) in [(0, 1), (1, 0), (2, 3), (3, 2)] {
            for k in 0..a.len() {
                assert!(
                    (a.current_a[i][k] - b.current_a[j][k]).abs() < 1e-9,
                    "{friction:?} M{} at {k}",
                    i + 1
                );
            }
        }
    }
}

fn mirrored(robot: &Value) -> Value {
    let mut m = robot.clone();
    m["com_offset_y_m"] = json!(-robot["com_offset_y_m"].as_f64().unwrap());
    for w in m["wheels"].as_array_mut().unwrap() {
        for key in ["y_m", "drive_angle_deg", "roller_angle_deg"] {
            w[key] = json!(-w[key].as_f64().unwrap());
        }
    }
    m
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    /// Any robot and path, mirrored about the body x axis, draws the same currents.
    #[test]
    fn mirrored_robot_on_the_mirrored_path_draws_the_same_currents(
        wheels in prop::collection::vec(
            (-0.4..0.4f64, -0.4..0.4f64, -180.0..180.0f64, prop_oneof![Just(45.0), Just(-45.0), Just(90.0), 20.0..70.0f64], 0.03..0.1f64), 3..6),
        cy in -0.05..0.05f64,
        commands in prop::collection::vec([-0.5..0.5f64, -0.5..0.5f64, -1.0..1.0f64], 2..5),
    ) {
        let robot = json!({
            "mass_kg": 12.0, "com_offset_y_m": cy, "com_height_m": 0.1,
            "wheels": wheels.iter().map(|(x, y, b, g, r)| json!({"x_m": x, "y_m": y, "drive_angle_deg": b, "roller_angle_deg": g, "radius_m": r, "mass_kg": 0.2})).collect::<Vec<_>>(),
            "motor": {"kt_nm_per_a": 0.4, "no_load_current_a": 0.05},
        });
        let Ok(original) = Robot::from_json(&robot) else { return Ok(()) };
        prop_assume!(original.is_holonomic());
        let mirror = Robot::from_json(&mirrored(&robot)).unwrap();
        let cmd = |sign: f64| traj(json!({"commanded": commands.iter().enumerate().map(|(k, c)| json!({
            "t_s": k as f64 * 0.5, "vx_m_s": c[0], "vy_m_s": sign * c[1], "omega_rad_s": sign * c[2]})).collect::<Vec<_>>()}));
        let a = run(&original, &cmd(1.0), &options(FrictionModel::Contact)).unwrap().series;
        let b = run(&mirror, &cmd(-1.0), &options(FrictionModel::Contact)).unwrap().series;
        for i in 0..a.wheel_count() {
            for k in 0..a.len() {
                prop_assert!((a.current_a[i][k] - b.current_a[i][k]).abs() < 1e-9 * (1.0 + a.current_a[i][k].abs()),
                    "wheel {i} sample {k}: {} vs {}", a.current_a[i][k], b.current_a[i][k]);
            }
        }
    }
}

#[test]
fn the_same_request_gives_a_byte_identical_summary() {
    let s = omnisim::scenarios::find("paperC-omni-square").unwrap();
    let req: SimRequest = s.request();
    let a = serde_json::to_string(&simulate(&req).unwrap().summary).unwrap();
    let b = serde_json::to_string(&simulate(&req).unwrap().summary).unwrap();
    assert_eq!(a, b);
}

#[test]
fn summary_follows_model_md_definitions() {
    let r = simulate(
        &omnisim::scenarios::find("paperC-mecanum-square")
            .unwrap()
            .request(),
    )
    .unwrap();
    let s = &r.summary;
    let series = &r.series;
    assert_close(s.duration_s, 10.0, 1e-12, "duration");
    assert_close(s.distance_m, 4.0, 1e-9, "distance");
    let mut total_mean = 0.0;
    for (i, m) in s.motors.iter().enumerate() {
        // Mean |I| is the time average; at 1 kHz it equals the sample mean to 1e-3.
        assert_close(
            m.mean_abs_current_a,
            mean_abs(&series.current_a[i]),
            1e-3,
            "mean |I|",
        );
        assert_close(
            m.mean_power_w,
            12.0 * m.mean_abs_current_a,
            1e-12,
            "P = U mean|I|",
        );
        assert_close(m.charge_as, m.mean_abs_current_a * s.duration_s, 1e-12, "Q");
        assert_close(m.energy_j, 12.0 * m.charge_as, 1e-12, "E");
        assert!(m.rms_current_a >= m.mean_abs_current_a && m.peak_current_a >= m.rms_current_a);
        // Revolutions: every wheel of the square rolls 4 m / (2π r) / cos 45° ... here from φ̇.
        assert!(m.revolutions > 4.0 / (2.0 * std::f64::consts::PI * 0.05));
        total_mean += m.mean_abs_current_a;
    }
    assert_close(s.total.mean_abs_current_a, total_mean, 1e-12, "total");
    assert_close(
        s.total.energy_j,
        s.motors.iter().map(|m| m.energy_j).sum::<f64>(),
        1e-9,
        "ΣE",
    );
    let revs: f64 = s.motors.iter().map(|m| m.revolutions).sum();
    let charge: f64 = s.motors.iter().map(|m| m.charge_as).sum();
    assert_close(
        s.cost.value,
        charge + revs + s.duration_s,
        1e-12,
        "cost with weights 1",
    );
}
