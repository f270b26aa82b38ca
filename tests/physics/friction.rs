//! MODEL.md section 3: the normal-force split, the seed law's cancellations, and the
//! contact model's power identity (with the roller lever torque).

use crate::support;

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

/// A robot on `wheels` (each its own motor) with the friction coefficients `mu` (μr, μs,
/// μroller, viscous), for the contact law's property tests.
fn random_robot(wheels: Vec<Wheel>, mu: [f64; 4]) -> Robot {
    Robot {
        passive: Vec::new(),
        name: "random".into(),
        mass_kg: 10.0,
        yaw_inertia_kgm2: 1.0,
        com_offset_m: [0.0, 0.0],
        com_height_m: 0.0,
        friction: omnisim::model::robot::FrictionParams {
            mu_rolling: mu[0],
            mu_sliding: mu[1],
            mu_roller: mu[2],
            viscous_nm_s_per_rad: mu[3],
            mu_caster: 0.0,
        },
        motor: serde_json::from_value(json!({"kt_nm_per_a": 0.5})).unwrap(),
        supply_v: 12.0,
        architecture: omnisim::model::robot::Architecture::Mixed,
        kinematics: Kinematics::new(&wheels),
        motors: (0..wheels.len())
            .map(|i| omnisim::model::robot::MotorGroup {
                name: format!("M{}", i + 1),
                wheels: vec![i],
            })
            .collect(),
        reach: nalgebra::Matrix3::identity(),
        motion_rank: 3,
        wheels,
    }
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
        prop_assume!(Kinematics::new(&wheels).rank == 3);
        let robot = random_robot(wheels, mu);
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

/// A speed for the column-form check: ordinary values, and the edges of the quasi-static
/// sign (zeros of both signs, the deadband's edge and just inside it).
fn edgy_speed(scale: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -scale..scale,
        1 => Just(0.0),
        1 => Just(-0.0),
        1 => Just(omnisim::model::friction::SPEED_DEADBAND),
        1 => Just(-omnisim::model::friction::SPEED_DEADBAND),
        1 => Just(0.5e-6),
    ]
}

proptest! {
    /// The quasi-static model computes the contact law a chunk at a time, wheel after
    /// wheel (`add_quasi_static_columns`): each sample's torques and body force are
    /// `terms`'s at that sample to the last bit, with static loads or one column each.
    #[test]
    fn the_contact_law_over_a_chunk_is_terms_at_every_sample_bit_for_bit(
        wheels in prop::collection::vec(wheel_strategy(), 3..6),
        twists in prop::collection::vec([edgy_speed(1.0), edgy_speed(1.0), edgy_speed(2.0)], 1..40),
        normals in prop::collection::vec(0.0..50.0f64, 6),
        transfer in prop::bool::ANY,
        mu in [0.01..0.1f64, 0.05..0.5f64, 0.01..0.1f64, 0.0..0.01f64],
    ) {
        use omnisim::model::friction::{WheelLoads, quasi_static_sign};
        let n = wheels.len();
        let robot = random_robot(wheels, mu);
        let contact = ContactModel::new(&robot);
        let len = twists.len();
        let column = |c: usize| twists.iter().map(|t| t[c]).collect::<Vec<f64>>();
        let (vx, vy, omega) = (column(0), column(1), column(2));
        let rates: Vec<Vec<f64>> = (0..n)
            .map(|i| twists.iter().map(|t| robot.kinematics.wheel_rates(*t)[i]).collect())
            .collect();
        // Per-sample loads: the static ones scaled by a different factor each sample.
        let load = |i: usize, k: usize| {
            if transfer { normals[i] * (0.5 + k as f64 / len as f64) } else { normals[i] }
        };
        let load_columns: Vec<Vec<f64>> =
            (0..n).map(|i| (0..len).map(|k| load(i, k)).collect()).collect();
        let loads = if transfer {
            WheelLoads::PerSample(&load_columns)
        } else {
            WheelLoads::Static(&normals)
        };
        let mut torque = vec![Vec::new(); n];
        let mut body = [vec![0.0; len], vec![0.0; len], vec![0.0; len]];
        contact.add_quasi_static_columns([&vx, &vy, &omega], &rates, loads, &mut torque, &mut body);
        for (k, twist) in twists.iter().enumerate() {
            let rates_k: Vec<f64> = rates.iter().map(|r| r[k]).collect();
            let normals_k: Vec<f64> = (0..n).map(|i| load(i, k)).collect();
            let mut torques_k = vec![0.0; n];
            let f = contact.terms(*twist, &rates_k, &normals_k, quasi_static_sign, &mut torques_k);
            for c in 0..3 {
                prop_assert_eq!(body[c][k].to_bits(), f[c].to_bits(), "force {} at {}", c, k);
            }
            for i in 0..n {
                prop_assert_eq!(torque[i][k].to_bits(), torques_k[i].to_bits(), "wheel {} at {}", i, k);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Passive wheels (issue 26, MODEL.md 3): casters and ball casters carry their share of
// the weight and add their rolling resistance; they are not driven and have no row of H.

/// A TurtleBot-like robot: two driven wheels on the y axis, a ball caster behind, and a
/// swivel caster in front (so the load split over four points is the least-norm one).
fn two_wheels_on_casters(mu_caster: f64, com_x: f64) -> Robot {
    Robot::from_json(&json!({
        "name": "diff-on-casters", "mass_kg": 4.0, "com_offset_x_m": com_x,
        "wheels": [
            {"x_m": 0.0, "y_m": 0.115, "radius_m": 0.035, "mass_kg": 0.1},
            {"x_m": 0.0, "y_m": -0.115, "radius_m": 0.035, "mass_kg": 0.1},
            {"x_m": -0.12, "y_m": 0.0, "radius_m": 0.01, "passive": "ball_caster"},
            {"x_m": 0.12, "y_m": 0.0, "radius_m": 0.02, "passive": "caster"}
        ],
        "motors": [{"name": "left", "wheels": [0]}, {"name": "right", "wheels": [1]}],
        "friction": {"mu_rolling": 0.015, "mu_caster": mu_caster},
        "motor": {"kt_nm_per_a": 0.9, "resistance_ohm": 8.0, "no_load_current_a": 0.1},
        "supply_v": 12.0
    }))
    .expect("a two-wheel robot on casters is a robot")
}

#[test]
fn the_load_shares_of_driven_and_passive_wheels_carry_the_weight_and_its_moments() {
    for com_x in [0.0, 0.03, -0.05] {
        let robot = two_wheels_on_casters(0.02, com_x);
        assert_eq!(robot.wheel_count(), 2, "two driven wheels: two rows of H");
        assert_eq!(robot.passive.len(), 2);
        let normals = NormalForces::new(&robot);
        assert_eq!(normals.point_count(), 4);
        let n = normals.at([0.0, 0.0]);
        let points: Vec<[f64; 2]> = robot
            .wheels
            .iter()
            .map(|w| [w.x_m, w.y_m])
            .chain(robot.passive.iter().map(|p| [p.x_m, p.y_m]))
            .collect();
        let weight = robot.mass_kg * GRAVITY_M_S2;
        let sum: f64 = n.iter().sum();
        let mx: f64 = n.iter().zip(&points).map(|(n, p)| n * p[0]).sum();
        let my: f64 = n.iter().zip(&points).map(|(n, p)| n * p[1]).sum();
        assert_close(sum, weight, 1e-12, "Σ N = m g");
        assert_close(mx, weight * com_x, 1e-12, "Σ N x = m g cx");
        assert_close(my, 0.0, 1e-12, "Σ N y = m g cy");
        assert!(n.iter().all(|&v| v > 0.0), "{n:?}");
        // Symmetric about x: the two driven wheels carry the same.
        assert_close(n[0], n[1], 1e-12, "left = right");
    }
}

#[test]
fn a_casters_resistance_adds_exactly_its_power_mu_n_v() {
    use omnisim::model::friction::PassiveFriction;
    let robot = two_wheels_on_casters(0.04, 0.02);
    let normals = NormalForces::new(&robot);
    let shares: Vec<f64> = (2..4).map(|i| normals.static_share(i)).collect();
    let passive = PassiveFriction::new(&robot);
    for twist in [
        [0.3, 0.0, 0.0],
        [0.2, 0.0, 1.1],
        [0.0, 0.0, -2.0],
        [-0.25, 0.0, 0.4],
    ] {
        let f = passive.force(twist, &shares, sgn);
        let power = f[0] * twist[0] + f[1] * twist[1] + f[2] * twist[2];
        let expected: f64 = robot
            .passive
            .iter()
            .zip(&shares)
            .map(|(p, n)| {
                let v = [twist[0] - twist[2] * p.y_m, twist[1] + twist[2] * p.x_m];
                0.04 * n * v[0].hypot(v[1])
            })
            .sum();
        assert_close(power, expected, 1e-12, "F·q̇ = Σ μc N_c |v_c|");
    }
}

/// The same through the quasi-static model (MODEL.md 4): the wheels supply what the
/// casters resist, by virtual work τ·φ̇ = F·q̇ on a drivable twist, so at every sample
/// Σ (τ_i(μc) − τ_i(0)) φ̇_i = Σ μc N_c |v_c|, for both friction laws.
#[test]
fn the_wheels_supply_the_casters_resistance_in_the_quasi_static_model() {
    use omnisim::model::friction::FrictionModel;
    use omnisim::simulation::{ModelKind, SimRequest, simulate};
    let doc = |mu: f64| {
        let mut v = json!({
            "name": "diff-on-casters", "mass_kg": 4.0, "com_offset_x_m": 0.02,
            "wheels": [
                {"x_m": 0.0, "y_m": 0.115, "radius_m": 0.035, "mass_kg": 0.1},
                {"x_m": 0.0, "y_m": -0.115, "radius_m": 0.035, "mass_kg": 0.1},
                {"x_m": -0.12, "y_m": 0.0, "radius_m": 0.01, "passive": "ball_caster"},
                {"x_m": 0.12, "y_m": 0.0, "radius_m": 0.02, "passive": "caster"}
            ],
            "motors": [{"name": "left", "wheels": [0]}, {"name": "right", "wheels": [1]}],
            "friction": {"mu_rolling": 0.015},
            "motor": {"kt_nm_per_a": 0.9, "resistance_ohm": 8.0, "no_load_current_a": 0.1},
            "supply_v": 12.0
        });
        v["friction"]["mu_caster"] = json!(mu);
        v
    };
    let commanded: Vec<serde_json::Value> = (0..=40)
        .map(|k| {
            let t = k as f64 * 0.1;
            json!({"t_s": t, "vx_m_s": 0.2 + 0.05 * t.sin(), "vy_m_s": 0.0, "omega_rad_s": 0.8 * (0.7 * t).cos()})
        })
        .collect();
    for law in [FrictionModel::Contact, FrictionModel::Seed] {
        let run = |mu: f64| {
            simulate(&SimRequest {
                robot: doc(mu),
                trajectory: json!({"commanded": commanded}),
                model: Some(ModelKind::QuasiStatic),
                friction: Some(law),
                supply_v: None,
                sample_hz: Some(50.0),
                mode: None,
                dynamic: None,
            })
            .expect("runs")
        };
        let (with, without) = (run(0.05), run(0.0));
        let robot = two_wheels_on_casters(0.05, 0.02);
        let normals = NormalForces::new(&robot);
        let t = &with.series.t_s;
        let mut checked = 0;
        for k in 0..t.len() {
            // The twist the model drove: φ̇ → q̇ = J φ̇.
            let rates: Vec<f64> = (0..2).map(|i| with.series.wheel_rad_s[i][k]).collect();
            let twist = robot.kinematics.body_twist(&rates);
            let extra: f64 = (0..2)
                .map(|i| (with.series.torque_nm[i][k] - without.series.torque_nm[i][k]) * rates[i])
                .sum();
            // No centre-of-mass height: no load transfer, the static shares throughout.
            let n = normals.at([0.0, 0.0]);
            let expected: f64 = robot
                .passive
                .iter()
                .enumerate()
                .map(|(j, p)| {
                    let v = [twist[0] - twist[2] * p.y_m, twist[1] + twist[2] * p.x_m];
                    0.05 * n[2 + j] * v[0].hypot(v[1])
                })
                .sum();
            assert_close(extra, expected, 1e-9, &format!("{law:?} sample {k}"));
            checked += 1;
        }
        assert!(checked > 100, "{checked}");
    }
}

#[test]
fn a_two_wheel_robot_on_casters_runs_in_both_models_and_its_kinematics_invert() {
    use omnisim::simulation::{ModelKind, SimRequest, simulate};
    let robot = two_wheels_on_casters(0.02, 0.0);
    // H is 2 × 3 of rank 2: J H = I on the drivable twists (vx, ω), H J = I₂.
    for twist in [[0.3, 0.0, 0.0], [0.0, 0.0, 1.0], [0.2, 0.0, -0.5]] {
        let rates = robot.kinematics.wheel_rates(twist);
        assert_eq!(rates.len(), 2);
        let back = robot.kinematics.body_twist(&rates);
        for c in 0..3 {
            assert_close(back[c], twist[c], 1e-12, "J H q̇ = q̇");
        }
    }
    assert!(!robot.is_holonomic());
    let mut energies = Vec::new();
    for model in [ModelKind::QuasiStatic, ModelKind::Dynamic] {
        let run = simulate(&SimRequest {
            robot: json!({
                "mass_kg": 4.0,
                "wheels": [
                    {"x_m": 0.0, "y_m": 0.115, "radius_m": 0.035, "mass_kg": 0.1},
                    {"x_m": 0.0, "y_m": -0.115, "radius_m": 0.035, "mass_kg": 0.1},
                    {"x_m": -0.12, "y_m": 0.0, "radius_m": 0.01, "passive": "ball_caster"}
                ],
                "motors": [{"name": "left", "wheels": [0]}, {"name": "right", "wheels": [1]}],
                "motor": {"kt_nm_per_a": 0.9, "resistance_ohm": 8.0, "no_load_current_a": 0.1},
                "supply_v": 12.0
            }),
            trajectory: json!({"segments": [
                {"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "rotate", "angle_deg": 90.0},
                {"type": "line", "dx_m": 0.0, "dy_m": 1.0}],
                "limits": {"v_max_m_s": 0.25, "a_max_m_s2": 0.5, "omega_max_rad_s": 1.5, "alpha_max_rad_s2": 3.0}}),
            model: Some(model),
            friction: None,
            supply_v: None,
            sample_hz: Some(200.0),
            mode: None,
            dynamic: None,
        })
        .expect("runs");
        assert_eq!(run.summary.motors.len(), 2);
        assert!(run.summary.total.energy_j > 0.0);
        energies.push(run.summary.total.energy_j);
    }
    // The papers' U·|I| energy of both models agrees to a few per cent on this slow path.
    let ratio = energies[1] / energies[0];
    assert!((0.8..1.25).contains(&ratio), "{energies:?}");
}

#[test]
fn passive_wheels_are_listed_after_the_driven_ones_and_two_must_be_driven() {
    let base = |wheels: serde_json::Value| {
        Robot::from_json(&json!({
            "mass_kg": 4.0, "wheels": wheels,
            "motor": {"kt_nm_per_a": 0.9}
        }))
    };
    let caster = json!({"x_m": -0.1, "y_m": 0.0, "radius_m": 0.01, "passive": "caster"});
    let wheel = |y: f64| json!({"x_m": 0.0, "y_m": y, "radius_m": 0.03});
    let err = base(json!([caster, wheel(0.1), wheel(-0.1)]))
        .unwrap_err()
        .to_string();
    assert!(err.contains("wheels[1].passive"), "{err}");
    let err = base(json!([wheel(0.1), caster, caster]))
        .unwrap_err()
        .to_string();
    assert!(err.contains("at least 2 driven wheels"), "{err}");
    let err = base(json!([wheel(0.1), wheel(-0.1)]))
        .unwrap_err()
        .to_string();
    assert!(err.contains("at least 3 wheels"), "{err}");
    assert!(base(json!([wheel(0.1), wheel(-0.1), caster])).is_ok());
}
