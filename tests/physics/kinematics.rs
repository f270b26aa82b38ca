//! MODEL.md section 2: H, J = H⁺, virtual work, the closed forms the papers print.

use crate::support;

use std::f64::consts::FRAC_PI_4;

use omnisim::model::kinematics::Kinematics;
use omnisim::model::robot::{Robot, Wheel};
use proptest::prelude::*;
use serde_json::json;
use support::{assert_close, mecanum, omni_x, skid};

#[test]
fn mecanum_h_and_j_match_the_closed_form_of_model_md() {
    let (lx, ly, r) = (0.195, 0.2, 0.05);
    let robot = mecanum(lx, ly, r);
    let k = lx + ly;
    let h = [
        [1.0, -1.0, -k],
        [1.0, 1.0, k],
        [1.0, 1.0, -k],
        [1.0, -1.0, k],
    ];
    for (i, row) in h.iter().enumerate() {
        for (c, value) in row.iter().enumerate() {
            assert_close(
                robot.kinematics.h[(i, c)],
                value / r,
                1e-12,
                &format!("H[{i},{c}]"),
            );
        }
    }
    let inv_k = 1.0 / k;
    let j = [
        [1.0, 1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0, -1.0],
        [-inv_k, inv_k, -inv_k, inv_k],
    ];
    for (row, expected) in j.iter().enumerate() {
        for (col, e) in expected.iter().enumerate() {
            assert_close(
                robot.kinematics.j[(row, col)],
                r / 4.0 * e,
                1e-12,
                &format!("J[{row},{col}]"),
            );
        }
    }
}

#[test]
fn omni_x_pseudo_inverse_has_rows_r_over_2_and_r_over_4l() {
    let (l, r) = (0.25, 0.05);
    let robot = omni_x(l, r);
    let angles = [FRAC_PI_4, -FRAC_PI_4, 3.0 * FRAC_PI_4, -3.0 * FRAC_PI_4];
    for (i, theta) in angles.iter().enumerate() {
        let j = &robot.kinematics.j;
        assert_close(j[(0, i)], r / 2.0 * -theta.sin(), 1e-12, "vx row");
        assert_close(j[(1, i)], r / 2.0 * theta.cos(), 1e-12, "vy row");
        assert_close(j[(2, i)], r / (4.0 * l), 1e-12, "omega row");
    }
    // Paper C's printed r/4 for the translational rows does not invert H.
    let wrong = r / 4.0;
    assert!((robot.kinematics.j[(0, 1)].abs() - wrong * FRAC_PI_4.sin()).abs() > 1e-3);
}

#[test]
fn skid_steer_has_rank_two_and_cannot_reach_sideways_motion() {
    let robot = skid(0.1, 0.12, 0.03);
    assert_eq!(robot.kinematics.rank, 2);
    assert!(!robot.is_holonomic());
    assert!(robot.kinematics.unreachable_part([0.0, 1.0, 0.0]) > 0.99);
    assert!(robot.kinematics.unreachable_part([1.0, 0.0, 0.5]) < 1e-12);
    // The papers' two-track special case: ω1 = ω3, ω2 = ω4.
    let rates = robot.kinematics.wheel_rates([0.3, 0.0, 0.7]);
    assert_close(rates[0], rates[2], 1e-12, "left side");
    assert_close(rates[1], rates[3], 1e-12, "right side");
}

#[test]
fn kiwi_robot_is_holonomic_with_three_wheels() {
    let robot = Robot::from_json(&json!({
        "mass_kg": 4.0,
        "layout": {"type": "omni_ring", "count": 3, "mount_radius_m": 0.15, "wheel_radius_m": 0.03},
        "motor": {"kt_nm_per_a": 0.3},
    }))
    .unwrap();
    assert_eq!(robot.wheel_count(), 3);
    assert!(robot.is_holonomic());
    let jh = robot.kinematics.jh();
    assert!((jh - nalgebra::Matrix3::identity()).norm() < 1e-12);
}

/// A random wheel: position, drive angle, and a roller angle from the families that occur.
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
            10.0..80.0f64,
            -80.0..-10.0f64
        ],
        0.02..0.2f64,
    )
        .prop_map(|(x, y, beta, gamma_deg, r)| Wheel {
            x_m: x,
            y_m: y,
            drive_angle_rad: beta,
            roller_angle_rad: f64::to_radians(gamma_deg),
            radius_m: r,
            mass_kg: 0.1,
        })
}

fn twist_strategy() -> impl Strategy<Value = [f64; 3]> {
    [-2.0..2.0f64, -2.0..2.0f64, -3.0..3.0f64]
}

proptest! {
    #[test]
    fn j_times_h_is_the_identity_for_holonomic_wheel_sets(
        wheels in prop::collection::vec(wheel_strategy(), 3..7)
    ) {
        let k = Kinematics::new(&wheels);
        prop_assume!(k.rank == 3);
        // Well-conditioned sets only: near-singular ones lose digits in any pseudo-inverse.
        let svd = k.h.clone().svd(false, false);
        prop_assume!(svd.singular_values.min() > 1e-3 * svd.singular_values.max());
        let jh = k.jh();
        prop_assert!((jh - nalgebra::Matrix3::identity()).norm() < 1e-8, "JH = {jh}");
    }

    #[test]
    fn wheel_power_equals_body_power_by_virtual_work(
        wheels in prop::collection::vec(wheel_strategy(), 3..7),
        twist in twist_strategy(),
        force in [-50.0..50.0f64, -50.0..50.0f64, -20.0..20.0f64],
    ) {
        let k = Kinematics::new(&wheels);
        prop_assume!(k.rank == 3);
        let tau = k.wheel_torques(force);
        let rates = k.wheel_rates(twist);
        let wheel_power: f64 = tau.iter().zip(&rates).map(|(t, w)| t * w).sum();
        let body_power = force[0] * twist[0] + force[1] * twist[1] + force[2] * twist[2];
        prop_assert!((wheel_power - body_power).abs() < 1e-7 * (1.0 + body_power.abs()),
            "τ·φ̇ = {wheel_power}, F·q̇ = {body_power}");
    }

    #[test]
    fn skid_steer_virtual_work_holds_for_twists_it_can_drive(
        lx in 0.05..0.5f64, ly in 0.05..0.5f64, r in 0.02..0.2f64,
        vx in -2.0..2.0f64, omega in -3.0..3.0f64,
        force in [-50.0..50.0f64, -50.0..50.0f64, -20.0..20.0f64],
    ) {
        let robot = skid(lx, ly, r);
        let k = &robot.kinematics;
        let twist = [vx, 0.0, omega];
        let tau = k.wheel_torques(force);
        let rates = k.wheel_rates(twist);
        let wheel_power: f64 = tau.iter().zip(&rates).map(|(t, w)| t * w).sum();
        let body_power = force[0] * vx + force[2] * omega;
        prop_assert!((wheel_power - body_power).abs() < 1e-8 * (1.0 + body_power.abs()));
        // Forward kinematics recovers the twist.
        let back = k.body_twist(&rates);
        prop_assert!((back[0] - vx).abs() < 1e-9 && back[1].abs() < 1e-9 && (back[2] - omega).abs() < 1e-9);
    }
}
