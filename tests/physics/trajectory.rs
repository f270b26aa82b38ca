//! MODEL.md section 6: profiles, driving modes, the square, arcs and commanded series.

use crate::support;

use omnisim::model::ModelError;
use omnisim::model::trajectory::{Geometry, Profile, Trajectory, wrap_angle};
use omnisim::scenarios;
use proptest::prelude::*;
use serde_json::json;
use support::{assert_close, traj};

#[test]
fn every_square_scenario_closes_on_its_start_pose() {
    let squares: Vec<_> = scenarios::all()
        .into_iter()
        .filter(|s| s.name.contains("square"))
        .collect();
    assert!(squares.len() >= 5, "the bundled squares: {}", squares.len());
    for s in squares {
        let t = Trajectory::from_json(&s.trajectory).unwrap();
        let samples = t.samples(1000.0);
        let (first, last) = (samples[0], samples[samples.len() - 1]);
        for k in 0..2 {
            assert!(
                (first.pose[k] - last.pose[k]).abs() < 1e-9,
                "{}: {:?} vs {:?}",
                s.name,
                first.pose,
                last.pose
            );
        }
        assert!(
            wrap_angle(first.pose[2] - last.pose[2]).abs() < 1e-9,
            "{} heading",
            s.name
        );
        assert!(
            last.twist.iter().all(|v| v.abs() < 1e-9),
            "{} ends at rest",
            s.name
        );
        let distance: f64 = samples
            .windows(2)
            .map(|w| (w[1].pose[0] - w[0].pose[0]).hypot(w[1].pose[1] - w[0].pose[1]))
            .sum();
        assert_close(distance, 4.0, 1e-6, &format!("{} path length", s.name));
        let turns = t
            .primitives()
            .iter()
            .filter(|p| matches!(p.geometry, Geometry::Rotate { .. }))
            .count();
        if t.mode == omnisim::model::DrivingMode::Differential {
            assert_eq!(
                turns, 4,
                "{}: the differential square turns four times",
                s.name
            );
        } else {
            assert_eq!(turns, 0, "{}: the omni square holds its heading", s.name);
        }
    }
}

#[test]
fn the_benchmark_square_lasts_ten_seconds() {
    // 4 sides of 1 m at 0.5 m/s and 1 m/s²: 0.5 s up, 1.5 s cruise, 0.5 s down.
    let t = Trajectory::from_json(&scenarios::find("paperC-mecanum-square").unwrap().trajectory)
        .unwrap();
    assert_close(t.duration_s(), 10.0, 1e-12, "duration");
    assert_eq!(t.sample_count(1000.0), 10_001);
}

proptest! {
    #[test]
    fn profiles_integrate_to_the_segment_length(
        distance in 0.001..5.0f64, v_max in 0.05..2.0f64, a_max in 0.1..5.0f64,
    ) {
        let p = Profile::new(distance, v_max, a_max);
        let steps = 20_000;
        let dt = p.duration_s() / steps as f64;
        let mut integral = 0.0;
        let mut prev = p.at(0.0);
        for k in 1..=steps {
            let now = p.at(k as f64 * dt);
            integral += 0.5 * (prev.1 + now.1) * dt;
            prop_assert!(now.1 <= v_max * (1.0 + 1e-12) && now.2.abs() <= a_max * (1.0 + 1e-12));
            prev = now;
        }
        // The trapezoidal rule is exact on each phase; at the two kinks of v(t) it errs by
        // at most a dt² each.
        let tolerance = 2.0 * a_max * dt * dt + 1e-12;
        prop_assert!((integral - distance).abs() < tolerance, "∫v dt = {integral} vs {distance}");
        prop_assert!((prev.0 - distance).abs() < 1e-12 * (1.0 + distance));
        prop_assert!(prev.1.abs() < 1e-9, "ends at rest");
    }
}

#[test]
fn triangular_profile_when_the_line_is_too_short_for_v_max() {
    let p = Profile::new(0.1, 0.5, 1.0);
    assert_eq!(p.cruise_time_s, 0.0);
    assert_close(p.peak_speed, 0.1f64.sqrt(), 1e-12, "peak = sqrt(D a)");
}

#[test]
fn arc_in_differential_mode_turns_the_heading_with_the_tangent() {
    let t = traj(
        json!({"mode": "differential", "segments": [{"type": "arc", "radius_m": 0.5, "angle_deg": 90.0}]}),
    );
    let samples = t.samples(2000.0);
    let last = samples.last().unwrap();
    assert_close(last.pose[0], 0.5, 1e-9, "x");
    assert_close(last.pose[1], 0.5, 1e-9, "y");
    assert_close(last.pose[2], std::f64::consts::FRAC_PI_2, 1e-9, "heading");
    // At cruise the body sees only forward speed and the centripetal acceleration v²/R.
    let mid = samples[samples.len() / 2];
    assert!(mid.twist[1].abs() < 1e-12);
    assert_close(mid.twist[2], mid.twist[0] / 0.5, 1e-9, "ω = v / R");
    assert_close(
        mid.accel_body[1],
        mid.twist[0].powi(2) / 0.5,
        1e-9,
        "a_y = v² / R",
    );
}

#[test]
fn arc_in_omni_mode_holds_the_heading() {
    let t = traj(
        json!({"mode": "omni", "segments": [{"type": "arc", "radius_m": 0.5, "angle_deg": -180.0}]}),
    );
    let last = *t.samples(1000.0).last().unwrap();
    assert_close(last.pose[0], 0.0, 1e-9, "x");
    assert_close(last.pose[1], -1.0, 1e-9, "y");
    assert_eq!(last.pose[2], 0.0);
}

#[test]
fn commanded_series_integrates_to_the_pose() {
    // 1 s at 0.5 m/s sideways, then a half turn at π rad/s while standing.
    let t = traj(json!({"commanded": [
        {"t_s": 0.0, "vy_m_s": 0.5}, {"t_s": 1.0, "vy_m_s": 0.5},
        {"t_s": 1.0001, "omega_rad_s": std::f64::consts::PI}, {"t_s": 2.0001, "omega_rad_s": std::f64::consts::PI}
    ]}));
    let last = *t.samples(1000.0).last().unwrap();
    assert_close(last.pose[1], 0.5, 1e-3, "y");
    assert_close(last.pose[2], std::f64::consts::PI, 1e-3, "heading");
}

#[test]
fn differential_mode_faces_each_side_and_restores_the_heading() {
    let t = traj(
        json!({"mode": "differential", "segments": [{"type": "line", "dx_m": 0.0, "dy_m": 1.0}]}),
    );
    let turns: Vec<f64> = t
        .primitives()
        .iter()
        .filter_map(|p| match p.geometry {
            Geometry::Rotate { sign, .. } => Some(sign * p.profile.distance),
            _ => None,
        })
        .collect();
    assert_eq!(turns.len(), 2);
    assert_close(
        turns[0],
        std::f64::consts::FRAC_PI_2,
        1e-12,
        "turn to face +y",
    );
    assert_close(turns[1], -std::f64::consts::FRAC_PI_2, 1e-12, "turn back");
}

fn error_path(v: serde_json::Value) -> String {
    match Trajectory::from_json(&v) {
        Ok(_) => panic!("accepted {v}"),
        Err(e) => e.path().to_string(),
    }
}

#[test]
fn invalid_trajectories_name_the_bad_field() {
    assert_eq!(
        error_path(
            json!({"segments": [{"type": "line", "length_m": 1.0}, {"type": "line", "length_m": -1.0}]})
        ),
        "segments[1].length_m"
    );
    assert_eq!(
        error_path(json!({"segments": [{"type": "arc", "radius_m": 0.0, "angle_deg": 90.0}]})),
        "segments[0].radius_m"
    );
    assert_eq!(
        error_path(
            json!({"limits": {"v_max_m_s": -0.5}, "segments": [{"type": "line", "length_m": 1.0}]})
        ),
        "limits.v_max_m_s"
    );
    assert_eq!(error_path(json!({"segments": []})), "segments");
    assert_eq!(
        error_path(json!({"segments": [{"type": "hold", "duration_s": -1.0}]})),
        "segments[0].duration_s"
    );
    assert_eq!(
        error_path(json!({"segments": [{"type": "line"}]})),
        "segments[0].length_m"
    );
    assert_eq!(
        error_path(json!({"commanded": [{"t_s": 0.0}, {"t_s": 1.0}, {"t_s": 0.5}]})),
        "commanded[2].t_s"
    );
    assert_eq!(
        error_path(
            json!({"segments": [{"type": "line", "length_m": 1.0}], "commanded": [{"t_s": 0.0}, {"t_s": 1.0}]})
        ),
        "commanded"
    );
    assert_eq!(
        error_path(json!({"segments": [{"type": "line", "length_m": "far"}]})),
        "segments[0]"
    );
    let e = Trajectory::from_json(&json!({"segments": [{"type": "jump"}]})).unwrap_err();
    assert!(matches!(e, ModelError::Parse { .. }));
    assert!(e.to_string().contains("jump"), "{e}");
    assert_eq!(
        error_path(json!({"mode": "sideways", "segments": []})),
        "mode"
    );
}

/// MODEL.md 4: the robot is at rest at the end of a rest-to-rest segment, so the last
/// sample has zero acceleration (the sampler used to report the deceleration there,
/// a false current spike at the end of every run).
#[test]
fn the_last_sample_of_every_bundled_scenario_has_zero_acceleration() {
    let all = scenarios::all();
    assert!(all.len() >= 8, "bundled: {}", all.len());
    for s in all {
        let t = Trajectory::from_json(&s.trajectory).unwrap();
        for hz in [1000.0, 333.0, 100.0] {
            let c = t.sample_columns(hz);
            let k = c.len() - 1;
            let rates = [c.twist_rate[0][k], c.twist_rate[1][k], c.twist_rate[2][k]];
            let accel = [c.accel_body[0][k], c.accel_body[1][k]];
            assert!(
                rates.iter().chain(&accel).all(|a| *a == 0.0),
                "{} at {hz} Hz: twist rate {rates:?}, body acceleration {accel:?}",
                s.name
            );
            let last = *t.samples(hz).last().unwrap();
            assert_eq!(last.twist_rate, [0.0; 3], "{} sample()", s.name);
            assert_eq!(last.accel_body, [0.0; 2], "{} sample()", s.name);
        }
    }
}
