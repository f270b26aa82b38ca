//! The papers' arithmetic and orderings, from the bundled scenarios and the published
//! figures copied from the seeds into `tests/data/seed-figures.json`.

use crate::support;

use omnisim::analysis::cost::{CostForm, CostWeights, cost};
use omnisim::analysis::summary::Summary;
use omnisim::model::sizing::{SizingInput, size};
use omnisim::scenarios;
use omnisim::simulation::{SimResult, simulate};
use serde_json::Value;
use support::assert_close;

fn figures() -> Value {
    serde_json::from_str(include_str!("../data/seed-figures.json")).unwrap()
}

fn run(name: &str) -> SimResult {
    let s = scenarios::find(name).unwrap_or_else(|| panic!("bundled scenario {name}"));
    simulate(&s.request()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn summary(name: &str) -> Summary {
    run(name).summary
}

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}

#[test]
fn paper_a_sizing_chain_for_the_3_kg_robot() {
    let r = size(&SizingInput {
        mass_kg: 3.0,
        wheel_mass_kg: 0.05,
        wheel_radius_m: 0.03,
        wheel_count: 4,
        accel_m_s2: 1.0,
        speed_m_s: 0.5,
        mu: 0.3,
    })
    .unwrap();
    assert_eq!(round2(r.gravity_n), 29.43);
    assert_eq!(round2(r.friction_n), 8.83);
    assert_eq!(round2(r.inertia_n), 3.0);
    assert_close(
        r.resistance_n,
        r.friction_n + r.inertia_n,
        1e-15,
        "F_r = F_f + F_i",
    );
    // Tq_i = n_w · ½ m_w r² · a / r; Tq_t = F_r r + Tq_i.
    assert_close(
        r.wheel_inertia_torque_nm,
        4.0 * 0.5 * 0.05 * 0.03 * 0.03 * (1.0 / 0.03),
        1e-12,
        "Tq_i",
    );
    assert_close(
        r.total_torque_nm,
        r.resistance_n * 0.03 + r.wheel_inertia_torque_nm,
        1e-12,
        "Tq_t",
    );
    // Mechanical power τ·ω with ω in rad/s, not eq. (10)'s torque × rpm.
    assert_close(
        r.mechanical_power_w,
        r.total_torque_nm * 0.5 / 0.03,
        1e-12,
        "P = τ ω",
    );
    assert!((r.mechanical_power_w - r.total_torque_nm * r.wheel_speed_rpm).abs() > 1.0);
    assert!(
        size(&SizingInput {
            mass_kg: -1.0,
            ..SizingInputDefaults::get()
        })
        .is_err()
    );
}

struct SizingInputDefaults;
impl SizingInputDefaults {
    fn get() -> SizingInput {
        SizingInput {
            mass_kg: 3.0,
            wheel_mass_kg: 0.05,
            wheel_radius_m: 0.03,
            wheel_count: 4,
            accel_m_s2: 1.0,
            speed_m_s: 0.5,
            mu: 0.3,
        }
    }
}

#[test]
fn paper_c_currents_are_a_few_tenths_of_an_ampere_and_omni_draws_more_than_mecanum() {
    let omni = summary("paperC-omni-square");
    let mecanum = summary("paperC-mecanum-square");
    for m in omni.motors.iter().chain(&mecanum.motors) {
        assert!(
            (0.1..1.0).contains(&m.mean_abs_current_a),
            "{}: {} A",
            m.motor,
            m.mean_abs_current_a
        );
    }
    assert!(omni.total.mean_power_w > mecanum.total.mean_power_w);
    // Table 7's measured reduction is 30.6 %; the paper's simulated one (24.92 → 14.04 W) 43.7 %.
    let reduction =
        (omni.total.mean_power_w - mecanum.total.mean_power_w) / omni.total.mean_power_w * 100.0;
    assert!((25.0..50.0).contains(&reduction), "reduction {reduction} %");
}

/// The paper C scenarios carry the joint fit of issue 14 (one contact law, one floor and
/// motor set, fitted to the *measured* Tables 5-6; tests/calibration.rs): the paper's
/// simulated column is a comparison, no longer a target (it had the two robots under two
/// different friction laws). The joint fit's ceiling is about 2.1 % per robot.
#[test]
fn paper_c_scenarios_come_within_the_joint_fits_reach_of_the_measured_totals() {
    let f = figures();
    for (name, table) in [
        ("paperC-omni-square", "paperC_table5_omni_balance"),
        ("paperC-mecanum-square", "paperC_table6_mecanum_balance"),
    ] {
        let s = summary(name);
        let measured = f[table]["measured_current_A"]["total"].as_f64().unwrap();
        assert_close(s.total.mean_abs_current_a, measured, 0.025, name);
        // The papers' power column is U · mean|I| at 12 V.
        assert_close(
            s.total.mean_power_w,
            12.0 * s.total.mean_abs_current_a,
            1e-12,
            "12 V estimate",
        );
    }
}

#[test]
fn paper_a_orders_lateral_above_rotation_above_forward_as_measured() {
    let f = figures();
    let measured = |motion: &str| {
        f["paperA_current_vs_voltage_total_A"][motion]["12"][0]
            .as_f64()
            .unwrap()
    };
    assert!(
        measured("lateral") > measured("rotation") && measured("rotation") > measured("forward")
    );
    let sim = |motion: &str| {
        summary(&format!("paperA-mecanum-{motion}"))
            .total
            .mean_abs_current_a
    };
    let (fw, lat, rot) = (sim("forward"), sim("lateral"), sim("rotation"));
    assert!(
        lat > rot && rot > fw,
        "lateral {lat}, rotation {rot}, forward {fw}"
    );
}

#[test]
fn paper_b_differential_driving_costs_more_than_omnidirectional_driving() {
    // Paper B: 19 411 (differential) vs 16 948 (omnidirectional), summed samples.
    let f = figures();
    assert!(
        f["paperB_cost"]["differential"].as_f64() > f["paperB_cost"]["omnidirectional"].as_f64()
    );
    let diff = run("paperB-mecanum-square-differential");
    let omni = run("paperB-mecanum-square-omni");
    assert!(diff.summary.cost.value > omni.summary.cost.value);
    let w = CostWeights::default();
    assert!(
        cost(&diff.series, w, CostForm::SampleSum).value
            > cost(&omni.series, w, CostForm::SampleSum).value
    );
    // The differential square takes longer: four turns in place.
    assert!(diff.summary.duration_s > omni.summary.duration_s + 4.0);
}

#[test]
fn paper_b_skid_steer_turns_draw_more_current_than_its_straight_sides() {
    // Measured: 2.506 A rotating vs 1.442 A forward (one sensor).
    let r = run("paperB-differential-square");
    let s = &r.series;
    let (mut turning, mut straight) = (Vec::new(), Vec::new());
    for k in 0..s.len() {
        let total: f64 = (0..4).map(|i| s.current_a[i][k].abs()).sum();
        let rates: Vec<f64> = (0..4).map(|i| s.wheel_rad_s[i][k]).collect();
        let cruising = rates.iter().all(|w| w.abs() > 1.0);
        if cruising && rates[0] * rates[1] < 0.0 {
            turning.push(total);
        } else if cruising {
            straight.push(total);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(!turning.is_empty() && !straight.is_empty());
    assert!(
        mean(&turning) > mean(&straight),
        "turning {} A vs straight {} A",
        mean(&turning),
        mean(&straight)
    );
}

#[test]
fn every_bundled_scenario_parses_simulates_and_documents_its_assumptions() {
    let names = scenarios::file_names();
    for required in [
        "paperA-mecanum-forward",
        "paperA-mecanum-lateral",
        "paperA-mecanum-rotation",
        "paperB-differential-square",
        "paperB-mecanum-square-differential",
        "paperB-mecanum-square-omni",
        "paperC-omni-square",
        "paperC-mecanum-square",
    ] {
        assert!(
            names.iter().any(|n| n == required),
            "missing scenario {required}"
        );
    }
    for name in names {
        let text = scenarios::raw(&name).unwrap();
        let s =
            omnisim::scenarios::Scenario::parse(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.name, name, "file name and name field agree");
        assert!(
            !s.source.is_empty() && !s.assumptions.is_empty(),
            "{name} documents its source and assumptions"
        );
        let r = simulate(&s.request()).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            r.summary.total.mean_abs_current_a.is_finite()
                && r.summary.total.mean_abs_current_a > 0.0
        );
    }
}
