//! The fuzzy engine against hand-computed cases (MODEL.md 8).

use omnisim::analysis::decision::{Recommendation, decide};
use omnisim::analysis::fuzzy::{
    Defuzzification, FuzzySystem, Implication, Membership, aggregate, defuzzify,
};
use omnisim::model::ModelError;
use serde_json::json;

fn inputs(p: f64, e: f64, m: f64, t: f64) -> Vec<(String, f64)> {
    [
        ("precision", p),
        ("energy", e),
        ("maneuverability", m),
        ("time", t),
    ]
    .iter()
    .map(|(n, v)| (n.to_string(), *v))
    .collect()
}

fn strengths(d: &omnisim::analysis::decision::Decision) -> Vec<f64> {
    d.rules.iter().map(|r| r.strength).collect()
}

/// Centroid of LOW = triangle(0, 0, 0.5) clipped at h, in closed form: a plateau h on
/// [0, x_h] with x_h = 0.5 (1 − h), then μ = 1 − 2x down to 0.5.
fn low_clipped_centroid(h: f64) -> f64 {
    let xh = 0.5 * (1.0 - h);
    let area = h * xh + 0.5 * h * (0.5 - xh);
    let f = |x: f64| x * x / 2.0 - 2.0 * x * x * x / 3.0;
    let moment = h * xh * xh / 2.0 + (f(0.5) - f(xh));
    moment / area
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-12
}

#[test]
fn only_rule_seven_fires_when_the_other_inputs_sit_at_one_half() {
    let d = decide(&FuzzySystem::paper_b(), &inputs(0.5, 0.5, 0.8, 0.5), 0.05).unwrap();
    let s = strengths(&d);
    for (i, v) in s.iter().enumerate() {
        let expected = if i == 6 { 0.6 } else { 0.0 };
        assert!(close(*v, expected), "rule {}: {v}", i + 1);
    }
    let c = low_clipped_centroid(0.6);
    assert!(
        close(d.differential_drive.unwrap(), c),
        "{:?} vs {c}",
        d.differential_drive
    );
    assert!(close(d.omni_drive.unwrap(), 1.0 - c));
    assert_eq!(d.recommendation, Recommendation::Omni);
}

#[test]
fn rules_one_three_five_and_seven_fire_with_their_min_strengths() {
    // LOW(0.2) = 0.6, LOW(0.1) = 0.8, HIGH(0.9) = 0.8, LOW(0.3) = 0.4.
    let d = decide(&FuzzySystem::paper_b(), &inputs(0.2, 0.1, 0.9, 0.3), 0.05).unwrap();
    let expected = [0.6, 0.0, 0.4, 0.0, 0.4, 0.0, 0.8, 0.0, 0.0, 0.0];
    for (i, (got, want)) in strengths(&d).iter().zip(expected).enumerate() {
        assert!(close(*got, want), "rule {}: {got} vs {want}", i + 1);
    }
    // Max aggregation of clips at 0.6, 0.4, 0.4, 0.8 of the same set is the clip at 0.8.
    let c = low_clipped_centroid(0.8);
    assert!(close(d.differential_drive.unwrap(), c));
    assert!(close(d.omni_drive.unwrap(), 1.0 - c));
}

#[test]
fn the_corners_balance_both_outputs_at_one_half() {
    for corner in [0.0, 1.0] {
        let d = decide(
            &FuzzySystem::paper_b(),
            &inputs(corner, corner, corner, corner),
            0.05,
        )
        .unwrap();
        // All 0: rules 5, 8, 9 fire fully; all 1: rules 6, 7, 10. Either way each output is
        // max(LOW, HIGH) unclipped, whose centroid is 0.5 by symmetry.
        assert!(
            close(d.differential_drive.unwrap(), 0.5),
            "{corner}: {:?}",
            d.differential_drive
        );
        assert!(close(d.omni_drive.unwrap(), 0.5));
        assert_eq!(d.recommendation, Recommendation::Undecided);
        let fired: Vec<u32> = d
            .rules
            .iter()
            .filter(|r| r.strength > 0.0)
            .map(|r| r.id)
            .collect();
        assert_eq!(
            fired,
            if corner == 0.0 {
                vec![5, 8, 9]
            } else {
                vec![6, 7, 10]
            }
        );
    }
}

#[test]
fn maneuverability_at_one_half_fires_none_of_rules_seven_to_nine() {
    let d = decide(&FuzzySystem::paper_b(), &inputs(0.3, 0.2, 0.5, 0.1), 0.05).unwrap();
    for r in &d.rules {
        if (1..=4).contains(&r.id) || (7..=9).contains(&r.id) {
            assert_eq!(r.strength, 0.0, "rule {}", r.id);
        }
    }
    // Rule 5: min(LOW(0.2), LOW(0.1)) = min(0.6, 0.8).
    assert!(close(d.rules[4].strength, 0.6));
    assert!(close(
        d.omni_drive.unwrap(),
        1.0 - low_clipped_centroid(0.6)
    ));
}

#[test]
fn when_nothing_fires_the_outputs_are_undefined_not_one_half() {
    let d = decide(&FuzzySystem::paper_b(), &inputs(0.5, 0.5, 0.5, 0.5), 0.05).unwrap();
    assert_eq!(d.differential_drive, None);
    assert_eq!(d.omni_drive, None);
    assert_eq!(d.recommendation, Recommendation::Undecided);
    assert!(d.notes.iter().any(|n| n.contains("undefined")));
    let v = serde_json::to_value(&d).unwrap();
    assert!(v["differential_drive"].is_null() && v["omni_drive"].is_null());
}

#[test]
fn bisector_and_mean_of_maximum_of_a_clipped_triangle() {
    let h = 0.6;
    let shape = aggregate(
        &[(
            Membership::Triangle {
                points: [0.0, 0.0, 0.5],
            },
            h,
        )],
        [0.0, 1.0],
        Implication::Min,
    );
    let xh = 0.5 * (1.0 - h);
    // Mean of maximum: the middle of the plateau [0, x_h].
    assert!(close(
        defuzzify(&shape, Defuzzification::MeanOfMaximum).unwrap(),
        xh / 2.0
    ));
    // Bisector: half of the area lies left of it.
    let b = defuzzify(&shape, Defuzzification::Bisector).unwrap();
    let area = h * xh + 0.5 * h * (0.5 - xh);
    let left = if b <= xh {
        h * b
    } else {
        h * xh + (0.5 - xh) * h * 0.5 - 0.5 * (0.5 - b) * (1.0 - 2.0 * b)
    };
    assert!((left - area / 2.0).abs() < 1e-12, "bisector {b}");
    // Product implication scales instead of clipping: centroid of the full triangle, 1/6.
    let scaled = aggregate(
        &[(
            Membership::Triangle {
                points: [0.0, 0.0, 0.5],
            },
            h,
        )],
        [0.0, 1.0],
        Implication::Product,
    );
    assert!(close(
        defuzzify(&scaled, Defuzzification::Centroid).unwrap(),
        0.5 / 3.0
    ));
}

#[test]
fn the_default_system_round_trips_through_json() {
    let system = FuzzySystem::paper_b();
    let text = serde_json::to_string(&system).unwrap();
    let back = FuzzySystem::from_json(&serde_json::from_str(&text).unwrap()).unwrap();
    assert_eq!(back, system);
    assert_eq!(system.rules.len(), 10);
    assert_eq!(
        system.rules[7].antecedent, system.rules[8].antecedent,
        "rules 8 and 9 are the same rule"
    );
}

fn system_error(patch: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v = serde_json::to_value(FuzzySystem::paper_b()).unwrap();
    patch(&mut v);
    match FuzzySystem::from_json(&v) {
        Ok(_) => panic!("accepted"),
        Err(e) => e.path().to_string(),
    }
}

#[test]
fn user_systems_are_validated_with_paths() {
    assert_eq!(
        system_error(|v| v["rules"][2]["if"][1]["variable"] = json!("speed")),
        "rules[2].if[1].variable"
    );
    assert_eq!(
        system_error(|v| v["rules"][0]["then"][0]["term"] = json!("MEDIUM")),
        "rules[0].then[0].term"
    );
    assert_eq!(
        system_error(|v| v["inputs"][1]["terms"][1]["mf"]["points"] = json!([0.5, 1.0, 1.5])),
        "inputs[1].terms[1].mf.points"
    );
    assert_eq!(system_error(|v| v["rules"] = json!([])), "rules");
    assert_eq!(
        system_error(|v| v["outputs"][0]["universe"] = json!([1.0, 0.0])),
        "outputs[0].universe"
    );
    assert_eq!(
        system_error(|v| v["rules"][9]["weight"] = json!(2.0)),
        "rules[9].weight"
    );
    assert_eq!(
        system_error(|v| v["inputs"][0]["terms"][0]["mf"] = json!({"type": "gauss"})),
        "inputs[0].terms[0].mf.type"
    );
}

#[test]
fn inputs_outside_the_unit_interval_are_refused_not_clamped() {
    let e = decide(&FuzzySystem::paper_b(), &inputs(1.2, 0.5, 0.5, 0.5), 0.05).unwrap_err();
    assert_eq!(e.path(), "precision");
    let e = decide(
        &FuzzySystem::paper_b(),
        &inputs(0.5, -0.1, 0.5, f64::NAN),
        0.05,
    )
    .unwrap_err();
    match e {
        ModelError::Invalid(errors) => {
            let paths: Vec<_> = errors.iter().map(|e| e.path.as_str()).collect();
            assert_eq!(paths, ["energy", "time"]);
        }
        other => panic!("{other:?}"),
    }
    let missing: Vec<(String, f64)> = inputs(0.5, 0.5, 0.5, 0.5).into_iter().take(3).collect();
    assert_eq!(
        decide(&FuzzySystem::paper_b(), &missing, 0.05)
            .unwrap_err()
            .path(),
        "time"
    );
}

#[test]
fn a_user_system_with_trapezoids_and_or_rules_works() {
    let mut v = serde_json::to_value(FuzzySystem::paper_b()).unwrap();
    v["inputs"][2]["terms"][1]["mf"] = json!({"type": "trapezoid", "points": [0.4, 0.6, 1.0, 1.0]});
    v["rules"] = json!([{"id": 1, "if": [{"variable": "maneuverability", "term": "HIGH"}, {"variable": "precision", "term": "LOW"}],
        "connective": "or", "then": [{"variable": "omni_drive", "term": "HIGH"}], "weight": 0.5}]);
    let system = FuzzySystem::from_json(&v).unwrap();
    let d = decide(&system, &inputs(0.9, 0.5, 0.5, 0.5), 0.05).unwrap();
    // OR = max(trap(0.5) = 0.5, LOW(0.9) = 0) = 0.5, times the weight 0.5.
    assert!(close(d.rules[0].strength, 0.25));
    assert_eq!(d.differential_drive, None);
    assert!(d.omni_drive.unwrap() > 0.5);
}
