//! MODEL.md section 3: the normal-force split, the seed law's cancellations, and the
//! contact model's power identity (with the roller lever torque).

mod support;

use omnisim::model::friction::{ContactModel, NormalForces, SeedFriction, sgn};
use omnisim::model::kinematics::{Kinematics, hub_velocity, roller_speed, slip_speed};
use omnisim::model::robot::{GRAVITY_M_S2, Robot, Wheel};
use proptest::prelude::*;
use serde_json::json;
use support::{assert_close, mecanum};

fn contact_at(robot: &Robot, twist: [f64; 3]) -> ([f64; 3], Vec<f64>) {
    let rates = robot.kinematics.wheel_rates(twist);
    let normals = NormalForces::new(robot).at([0.0, 0.0]);
    let mut torques = vec![0.0; robot.wheel_count()];
    let force = ContactModel::new(robot).terms(twist, &rates, &normals, sgn, &mut torques);
    (force, torques)
}

#[test]
fn mecanum_forward_contact_friction_has_no_lateral_or_yaw_part() {
    let robot = mecanum(0.2, 0.15, 0.05);
    let (force, _) = contact_at(&robot, [0.4, 0.0, 0.0]);
    assert!(
        force[1].abs() < 1e-12,
        "lateral terms must cancel: {force:?}"
    );
    assert!(force[2].abs() < 1e-12, "yaw terms must cancel: {force:?}");
}

#[test]
fn mecanum_lateral_contact_friction_has_no_longitudinal_or_yaw_part() {
    let robot = mecanum(0.2, 0.15, 0.05);
    let (force, torques) = contact_at(&robot, [0.0, 0.4, 0.0]);
    assert!(
        force[0].abs() < 1e-12,
        "longitudinal terms must cancel: {force:?}"
    );
    assert!(force[2].abs() < 1e-12, "yaw terms must cancel: {force:?}");
    assert!(
        force[1] > 0.0,
        "the robot pushes against the rollers' resistance"
    );
    assert!(torques.iter().all(|t| t.abs() > 0.0));
}

#[test]
fn seed_law_terms_follow_the_table_of_model_md() {
    let robot = mecanum(0.2, 0.15, 0.05);
    let seed = SeedFriction::new(&robot);
    let n = robot.mass_kg * GRAVITY_M_S2;
    let (mu_r, mu_s) = (0.05, 0.3);
    let c = std::f64::consts::FRAC_1_SQRT_2;
    let f = seed.force([0.3, -0.2, 0.5]);
    assert_close(f[0], mu_r * n * c, 1e-12, "Fx");
    assert_close(f[1], -mu_s * n * c, 1e-12, "Fy");
    let b = 0.2f64.hypot(0.15);
    assert_close(f[2], (mu_r * c + mu_s * c) * n * b, 1e-12, "Mz");
    // Cancellation: pure forward motion has no lateral term at all.
    assert_eq!(seed.force([0.3, 0.0, 0.0])[1], 0.0);
    assert_eq!(seed.force([0.0, 0.3, 0.0])[0], 0.0);
}

#[test]
fn normal_forces_split_bilinearly_with_offset_and_transfer_load() {
    let robot = Robot::from_json(&json!({
        "mass_kg": 10.0, "com_offset_x_m": 0.02, "com_offset_y_m": -0.01, "com_height_m": 0.1,
        "layout": {"type": "mecanum_rect", "lx_m": 0.2, "ly_m": 0.1, "wheel_radius_m": 0.05},
        "motor": {"kt_nm_per_a": 0.5},
    }))
    .unwrap();
    let nf = NormalForces::new(&robot);
    let w = 10.0 * GRAVITY_M_S2;
    let rest = nf.at([0.0, 0.0]);
    assert_close(rest.iter().sum::<f64>(), w, 1e-12, "ΣN = mg");
    // Front-left: (½ + cx/2lx)(½ + cy/2ly).
    assert_close(
        rest[0],
        w * (0.5 + 0.02 / 0.4) * (0.5 - 0.01 / 0.2),
        1e-12,
        "N1",
    );
    // Moments balance at the centre of mass.
    let mx: f64 = robot
        .wheels
        .iter()
        .zip(&rest)
        .map(|(wh, n)| wh.x_m * n)
        .sum();
    assert_close(mx, w * 0.02, 1e-12, "Σ N x = m g cx");
    // Accelerating forward moves m a h / (4 lx) to each rear wheel.
    let accel = nf.at([2.0, 0.0]);
    let shift = 10.0 * 2.0 * 0.1 / (4.0 * 0.2);
    assert_close(accel[0], rest[0] - shift, 1e-12, "front-left unloads");
    assert_close(accel[2], rest[2] + shift, 1e-12, "rear-left loads");
    let lateral = nf.at([0.0, 1.0]);
    let shift_y = 10.0 * 1.0 * 0.1 / (4.0 * 0.1);
    assert_close(
        lateral[1],
        rest[1] + shift_y,
        1e-12,
        "accelerating left loads the right wheels",
    );
}

fn wheel_strategy() -> impl Strategy<Value = Wheel> {
    (
        -0.5..0.5f64,
        -0.5..0.5f64,
        -3.2..3.2f64,
        prop_oneof![
            Just(0.0),
            Just(45.0),
            Just(-45.0),
            Just(90.0),
            10.0..80.0f64
        ],
        0.02..0.2f64,
    )
        .prop_map(|(x, y, beta, g, r)| Wheel {
            x_m: x,
            y_m: y,
            drive_angle_rad: beta,
            roller_angle_rad: g.to_radians(),
            radius_m: r,
            mass_kg: 0.0,
        })
}

proptest! {
    /// MODEL.md 3: the power supplied against friction is exactly
    /// Σ (μr N r |φ̇| + μroller N |s| + μs N |a·v|) (+ viscous b φ̇²).
    #[test]
    fn contact_friction_power_is_the_sum_of_mu_n_speed(
        wheels in prop::collection::vec(wheel_strategy(), 3..6),
        twist in [-1.0..1.0f64, -1.0..1.0f64, -2.0..2.0f64],
        normals in prop::collection::vec(1.0..50.0f64, 6),
        mu in [0.01..0.1f64, 0.05..0.5f64, 0.01..0.1f64, 0.0..0.01f64],
    ) {
        let kin = Kinematics::new(&wheels);
        prop_assume!(kin.rank == 3);
        let robot = Robot {
            name: "random".into(),
            mass_kg: 10.0,
            yaw_inertia_kgm2: 1.0,
            com_offset_m: [0.0, 0.0],
            com_height_m: 0.0,
            friction: omnisim::model::robot::FrictionParams {
                mu_rolling: mu[0], mu_sliding: mu[1], mu_roller: mu[2], viscous_nm_s_per_rad: mu[3],
            },
            motor: serde_json::from_value(json!({"kt_nm_per_a": 0.5})).unwrap(),
            supply_v: 12.0,
            architecture: omnisim::model::robot::Architecture::Mixed,
            kinematics: kin,
            motors: (0..wheels.len())
                .map(|i| omnisim::model::robot::MotorGroup { name: format!("M{}", i + 1), wheels: vec![i] })
                .collect(),
            reach: nalgebra::Matrix3::identity(),
            motion_rank: 3,
            wheels,
        };
        let rates = robot.kinematics.wheel_rates(twist);
        let mut torques = vec![0.0; robot.wheel_count()];
        let force = ContactModel::new(&robot).terms(twist, &rates, &normals, sgn, &mut torques);
        let supplied: f64 = force.iter().zip(twist).map(|(f, q)| f * q).sum::<f64>()
            + torques.iter().zip(&rates).map(|(t, w)| t * w).sum::<f64>();
        let mut expected = 0.0;
        for (i, w) in robot.wheels.iter().enumerate() {
            let v = hub_velocity(w, twist);
            let n = normals[i];
            expected += mu[0] * n * w.radius_m * rates[i].abs()
                + mu[2] * n * roller_speed(w, v, rates[i]).abs()
                + mu[1] * n * slip_speed(w, v).abs()
                + mu[3] * rates[i] * rates[i];
        }
        prop_assert!((supplied - expected).abs() < 1e-9 * (1.0 + expected), "{supplied} vs {expected}");
    }
}
