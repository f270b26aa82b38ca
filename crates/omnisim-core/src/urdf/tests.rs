//! Unit tests of the URDF import's helpers (the whole import is tested in tests/service/urdf.rs).
use super::*;

#[test]
fn drive_direction_is_axle_cross_up() {
    assert_eq!(drive_angle_deg(Vector3::y()), 0.0);
    assert_eq!(drive_angle_deg(-Vector3::y()), 180.0);
    assert_eq!(drive_angle_deg(Vector3::x()), -90.0);
    assert_eq!(drive_angle_deg(-Vector3::x()), 90.0);
    // TurtleBot3: axis z after rpy (−1.57, 0, 0).
    let r = Pose::from_origin([0.0; 3], [-1.57, 0.0, 0.0]).r;
    assert_eq!(drive_angle_deg(r * Vector3::z()), 0.0);
}

#[test]
fn rpy_is_fixed_axis_roll_pitch_yaw() {
    let p = Pose::from_origin([0.0; 3], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
    let x = p.r * Vector3::x();
    assert!((x - Vector3::y()).norm() < 1e-12, "{x}");
    // Roll first: roll −90° sends z to +y, then yaw 90° sends +y to −x.
    let p = Pose::from_origin(
        [0.0; 3],
        [
            -std::f64::consts::FRAC_PI_2,
            0.0,
            std::f64::consts::FRAC_PI_2,
        ],
    );
    let z = p.r * Vector3::z();
    assert!((z + Vector3::x()).norm() < 1e-12, "{z}");
}

#[test]
fn snapping_keeps_decimal_literals() {
    assert_eq!(snap(0.08 + 1e-17, 1e-9), 0.08);
    assert_eq!(snap(-0.081, 1e-9), -0.081);
    assert_eq!(snap(-1e-13, 1e-9), 0.0);
    assert_eq!(clean(0.023 + 0.010 - 0.010), 0.023);
    assert_eq!(clean(-0.004 - (0.023 - 0.033)), 0.006);
    // A value with more digits than noise keeps them.
    assert_eq!(clean(-0.17320508075688773), -0.17320508075688773);
    assert_eq!(significant(58.6363, 4), 58.64);
    assert_eq!(significant(0.0081234, 3), 0.00812);
}

#[test]
fn numbers_are_exactly_n_finite() {
    assert_eq!(numbers::<3>(" 0 0.08\t0.023 "), Some([0.0, 0.08, 0.023]));
    assert_eq!(numbers::<3>("0 0"), None);
    assert_eq!(numbers::<3>("0 0 0 0"), None);
    assert_eq!(numbers::<1>("nan"), None);
    assert_eq!(numbers::<1>("1e400"), None);
}
