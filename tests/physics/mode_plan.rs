//! The mode planner (issue 6): per-segment decisions and the mixed plan.

use omnisim::analysis::cost::{CostForm, CostWeights, cost};
use omnisim::analysis::decision::Recommendation;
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

/// Paper B's LOW and HIGH (MODEL.md 8): triangle(0, 0, 0.5) and triangle(0.5, 1, 1).
fn low(x: f64) -> f64 {
    (1.0 - 2.0 * x).max(0.0)
}
fn high(x: f64) -> f64 {
    (2.0 * x - 1.0).max(0.0)
}

/// Issue 29 item 8: each segment says why it got its mode. The memberships are MODEL.md
/// 8's sets at the segment's inputs; the deciding rule favours the chosen mode and its
/// binding clauses' grade is its strength; a choice that costs more energy and more time
/// than the other mode is marked, and the plan warns about it.
#[test]
fn every_segment_says_which_criterion_decided_and_marks_a_choice_worse_on_both() {
    let trajectory = scenarios::find("paperB-mecanum-square-omni")
        .unwrap()
        .trajectory;
    let mut seen_worse = false;
    for (precision, maneuverability) in [(0.5, 0.5), (0.5, 0.8), (0.9, 0.1), (0.1, 0.9), (0.7, 0.3)]
    {
        let p = plan(
            &request(trajectory.clone(), precision, maneuverability),
            |_| {},
        )
        .unwrap();
        for s in &p.segments {
            let r = &s.reason;
            let inputs = [
                ("precision", s.inputs.precision),
                ("energy", s.inputs.energy),
                ("maneuverability", s.inputs.maneuverability),
                ("time", s.inputs.time),
            ];
            for (name, x) in inputs {
                let m = &r.memberships[name];
                assert!(
                    (m["LOW"] - low(x)).abs() < 1e-12,
                    "{name} LOW at {x}: {m:?}"
                );
                assert!(
                    (m["HIGH"] - high(x)).abs() < 1e-12,
                    "{name} HIGH at {x}: {m:?}"
                );
            }
            let (chosen, other) = match s.mode {
                DrivingMode::Omni => (&s.omni, &s.differential),
                DrivingMode::Differential => (&s.differential, &s.omni),
            };
            let worse = chosen.energy_j > other.energy_j * (1.0 + 1e-9)
                && chosen.duration_s > other.duration_s * (1.0 + 1e-9);
            assert_eq!(r.worse_on_both, worse, "segment {}: {r:#?}", s.segment);
            seen_worse |= worse;
            if r.worse_on_both {
                assert!(r.text.contains("less energy and"), "{}", r.text);
            }
            let undecided = s.decision.recommendation == Recommendation::Undecided;
            if undecided {
                // An undecided segment takes the mode of lower cost (the planner's rule).
                assert_eq!(r.decided_by, ["cost"]);
                assert!(chosen.cost <= other.cost, "{r:#?}");
            }
            if let Some(rule) = &r.deciding_rule {
                assert_eq!(rule.favours, s.mode);
                assert!(!rule.binding.is_empty());
                for clause in &rule.binding {
                    let (name, term) = clause.split_once(' ').unwrap();
                    assert!(
                        (r.memberships[name][term] - rule.strength).abs() < 1e-9,
                        "{clause}"
                    );
                    assert!(
                        undecided || r.decided_by.iter().any(|d| d == name),
                        "{:?} {clause}",
                        r.decided_by
                    );
                }
                // The firing strength is the one the decision reports for that rule.
                let fired = s.decision.rules.iter().find(|f| f.id == rule.id).unwrap();
                assert_eq!(fired.strength, rule.strength);
            } else {
                assert!(undecided, "a decided segment names its rule: {r:#?}");
            }
            if let Some(against) = &r.strongest_against {
                assert_ne!(against.favours, s.mode);
            }
            assert!(r.text.starts_with(match s.mode {
                DrivingMode::Omni => "omni: ",
                DrivingMode::Differential => "differential: ",
            }));
        }
        let flagged = p.segments.iter().any(|s| s.reason.worse_on_both);
        assert_eq!(
            flagged,
            p.warnings
                .iter()
                .any(|w| w.contains("more energy and more time")),
            "{:?}",
            p.warnings
        );
    }
    // The case: somewhere on the square the preferences outweigh omni's advantage.
    assert!(
        seen_worse,
        "no segment of the square chose a mode worse on both"
    );
}
