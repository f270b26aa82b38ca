//! The mode planner (issue 6): per-segment decisions and the mixed plan.

use omnisim::analysis::cost::{CostForm, CostWeights, cost};
use omnisim::model::DrivingMode;
use omnisim::planning::{ModePlanRequest, plan};
use omnisim::scenarios;
use omnisim::simulation::{SimRequest, simulate};
use serde_json::json;

fn request(trajectory: serde_json::Value, precision: f64, maneuverability: f64) -> ModePlanRequest {
    ModePlanRequest {
        robot: scenarios::find("paperB-mecanum-square-omni").unwrap().robot,
        trajectory,
        precision,
        maneuverability,
        friction: None,
        supply_v: None,
        sample_hz: None,
        weights: None,
        system: None,
        margin: None,
    }
}

#[test]
fn a_long_straight_goes_differential_and_a_lateral_offset_goes_omni() {
    let trajectory = json!({"segments": [
        {"type": "line", "dx_m": 3.0, "dy_m": 0.0},
        {"type": "line", "dx_m": 0.0, "dy_m": 0.3},
    ]});
    let p = plan(&request(trajectory, 0.5, 0.8), |_| {}).unwrap();
    let straight = &p.segments[0];
    let lateral = &p.segments[1];
    // On the straight both modes cost the same: the omni mode brings no advantage.
    assert!(
        (straight.inputs.energy - 1.0).abs() < 1e-9 && (straight.inputs.time - 1.0).abs() < 1e-9
    );
    assert_eq!(straight.mode, DrivingMode::Differential, "{straight:#?}");
    // Sideways, the differential mode needs two turns: omni is much faster.
    assert!(lateral.inputs.time < 0.5, "{:?}", lateral.inputs);
    assert_eq!(lateral.mode, DrivingMode::Omni, "{lateral:#?}");
    assert_eq!(
        p.mixed_trajectory.modes.as_deref(),
        Some(&[DrivingMode::Differential, DrivingMode::Omni][..])
    );
    let worse = p.plans.differential.cost.max(p.plans.omni.cost);
    assert!(p.plans.mixed.cost <= worse + 1e-9, "{:?}", p.plans);
}

#[test]
fn the_mixed_plan_is_never_worse_than_the_worse_pure_plan() {
    let paths = [
        json!({"segments": [{"type": "line", "dx_m": 1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": 1.0},
                            {"type": "line", "dx_m": -1.0, "dy_m": 0.0}, {"type": "line", "dx_m": 0.0, "dy_m": -1.0}]}),
        json!({"segments": [{"type": "line", "dx_m": 2.0, "dy_m": 0.5}, {"type": "arc", "radius_m": 0.6, "angle_deg": 120.0},
                            {"type": "line", "dx_m": -0.4, "dy_m": 0.2}]}),
    ];
    for trajectory in paths {
        for (precision, maneuverability) in [(0.1, 0.9), (0.9, 0.1), (0.5, 0.5), (0.2, 0.6)] {
            let p = plan(
                &request(trajectory.clone(), precision, maneuverability),
                |_| {},
            )
            .unwrap();
            let worse = p.plans.differential.cost.max(p.plans.omni.cost);
            assert!(
                p.plans.mixed.cost <= worse + 1e-9,
                "p={precision} m={maneuverability}: {:?}",
                p.plans
            );
        }
    }
}

#[test]
fn the_paper_b_square_plan_reports_progress_and_both_pure_plans() {
    let trajectory = scenarios::find("paperB-mecanum-square-omni")
        .unwrap()
        .trajectory;
    let mut seen = Vec::new();
    let p = plan(&request(trajectory, 0.5, 0.8), |f| seen.push(f)).unwrap();
    assert_eq!(p.segments.len(), 4);
    assert!(seen.windows(2).all(|w| w[0] < w[1]) && (seen.last().unwrap() - 1.0).abs() < 1e-12);
    // Paper B: differential driving costs more than omnidirectional on the square.
    assert!(p.plans.differential.cost > p.plans.omni.cost);
}

#[test]
fn a_skid_steer_robot_cannot_be_planned() {
    let mut r = request(
        json!({"segments": [{"type": "line", "length_m": 1.0}]}),
        0.5,
        0.5,
    );
    r.robot = scenarios::find("paperB-differential-square").unwrap().robot;
    assert_eq!(plan(&r, |_| {}).unwrap_err().path(), "robot");
    let mut r = request(
        json!({"segments": [{"type": "line", "length_m": 1.0}]}),
        1.5,
        0.5,
    );
    assert_eq!(plan(&r, |_| {}).unwrap_err().path(), "precision");
    r.precision = 0.5;
    r.trajectory = json!({"segments": [{"type": "line", "length_m": -1.0}]});
    assert_eq!(
        plan(&r, |_| {}).unwrap_err().path(),
        "trajectory.segments[0].length_m"
    );
}

#[test]
fn cost_terms_of_a_run_with_known_currents() {
    // Constant cruise with friction only, where every current is known exactly.
    let robot = json!({"mass_kg": 10.0, "layout": {"type": "mecanum_rect", "lx_m": 0.2, "ly_m": 0.2, "wheel_radius_m": 0.05},
        "friction": {"mu_rolling": 0.05, "mu_sliding": 0.3}, "motor": {"kt_nm_per_a": 0.5, "no_load_current_a": 0.2}});
    // 2 s at a constant 0.5 m/s forward, commanded (no acceleration).
    let trajectory =
        json!({"commanded": [{"t_s": 0.0, "vx_m_s": 0.5}, {"t_s": 2.0, "vx_m_s": 0.5}]});
    let r = simulate(&SimRequest {
        robot,
        trajectory,
        model: None,
        friction: None,
        supply_v: None,
        sample_hz: Some(100.0),
        mode: None,
        dynamic: None,
    })
    .unwrap();
    let current = 0.05 / 4.0 * 0.05 * 10.0 * 9.81 * std::f64::consts::FRAC_1_SQRT_2 / 0.5 + 0.2;
    let c = cost(
        &r.series,
        CostWeights {
            current: 2.0,
            rotations: 3.0,
            time: 5.0,
        },
        CostForm::Integral,
    );
    assert!(
        (c.terms.current - 4.0 * current * 2.0).abs() < 1e-9,
        "{:?}",
        c.terms
    );
    let revolutions = 4.0 * (0.5 / 0.05) * 2.0 / (2.0 * std::f64::consts::PI);
    assert!((c.terms.rotations - revolutions).abs() < 1e-9);
    assert!((c.terms.time_s - 2.0).abs() < 1e-12);
    assert!((c.value - (2.0 * c.terms.current + 3.0 * revolutions + 5.0 * 2.0)).abs() < 1e-9);
    // The paper's sample sum: 201 samples of 4 equal currents.
    let s = cost(&r.series, CostWeights::default(), CostForm::SampleSum);
    assert!((s.terms.current - 201.0 * 4.0 * current).abs() < 1e-9);
}
