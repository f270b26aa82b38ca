//! The catalogue of real robots and motors (issue 26): every entry parses and simulates a
//! bundled path; every value has its source and agrees with it; guesses carry priors; a
//! few values copied here from the cited documents; requests name catalogue robots and
//! motors, with overrides.

use omnisim::catalogue::{self, CatalogueRobot};
use omnisim::model::robot::Robot;
use omnisim::scenarios;
use omnisim::simulation::{ModelKind, SimRequest, simulate};
use serde_json::{Value, json};

/// The number at a path like `layout.wheel_radius_m` or `wheels[2].x_m`.
fn at(doc: &Value, path: &str) -> Option<f64> {
    let mut node = doc;
    for part in path.split('.') {
        let (key, index) = match part.find('[') {
            Some(b) => (
                &part[..b],
                part[b + 1..part.len() - 1].parse::<usize>().ok(),
            ),
            None => (part, None),
        };
        node = node.get(key)?;
        if let Some(i) = index {
            node = node.get(i)?;
        }
    }
    node.as_f64()
}

/// Every numeric leaf of a document, by path.
fn leaves(doc: &Value, prefix: &str, out: &mut Vec<String>) {
    match doc {
        Value::Object(o) => {
            for (k, v) in o {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(v, &p, out);
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                leaves(v, &format!("{prefix}[{i}]"), out);
            }
        }
        Value::Number(_) => out.push(prefix.to_string()),
        _ => {}
    }
}

fn robots() -> Vec<CatalogueRobot> {
    let all = catalogue::robots();
    let files = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/catalogue/robots"))
        .unwrap()
        .count();
    assert_eq!(all.len(), files, "every robot file parses");
    // Each entry's file is named by its `name` (the lookup by name reads that file).
    for r in &all {
        let found = catalogue::find_robot(&r.name).unwrap_or_else(|| panic!("{}.json", r.name));
        assert_eq!(&found, r);
    }
    for m in catalogue::motors() {
        assert_eq!(
            catalogue::find_motor(&m.name).as_ref(),
            Some(&m),
            "{}.json",
            m.name
        );
    }
    all
}

#[test]
fn the_catalogue_holds_the_robots_a_lab_has() {
    let names: Vec<String> = robots().into_iter().map(|r| r.name).collect();
    for wanted in [
        "festo-robotino",
        "clearpath-husky",
        "clearpath-jackal",
        "kuka-youbot-base",
        "paperC-omni",
        "paperC-mecanum",
        "turtlebot3-burger",
        "turtlebot3-waffle-pi",
        "kobuki",
    ] {
        assert!(names.iter().any(|n| n == wanted), "{wanted} in {names:?}");
    }
    let motors = catalogue::motors();
    let files = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/catalogue/motors"))
        .unwrap()
        .count();
    assert_eq!(motors.len(), files, "every motor file parses");
    assert!(motors.len() >= 8);
}

#[test]
fn every_catalogue_value_has_a_source_that_gives_the_same_value() {
    for r in robots() {
        let mut paths = Vec::new();
        leaves(&r.robot, "", &mut paths);
        // Motor groups' wheel indices are structure, not measured values.
        paths.retain(|p| !p.starts_with("motors["));
        for path in &paths {
            let sources: Vec<_> = r.sources.iter().filter(|s| &s.path == path).collect();
            assert_eq!(
                sources.len(),
                1,
                "{}: {path} has {} sources",
                r.name,
                sources.len()
            );
            let value = at(&r.robot, path).unwrap();
            assert_eq!(value, sources[0].value, "{}: {path}", r.name);
            assert!(!sources[0].source.trim().is_empty(), "{}: {path}", r.name);
            // A guessed or derived motor or friction value carries a prior for calibration.
            let guessed = matches!(sources[0].kind.as_str(), "guess" | "derived");
            if guessed && (path.starts_with("motor.") || path.starts_with("friction.")) {
                let prior = r.priors.get(path.as_str());
                assert!(
                    prior.is_some_and(|p| p["sd"].as_f64().is_some_and(|sd| sd > 0.0)),
                    "{}: {path} is a {} without a prior",
                    r.name,
                    sources[0].kind
                );
            }
        }
        for s in &r.sources {
            assert!(
                paths.contains(&s.path),
                "{}: a source for {} that is not in the robot",
                r.name,
                s.path
            );
        }
    }
    for m in catalogue::motors() {
        let doc = json!({"motor": m.motor});
        let mut paths = Vec::new();
        leaves(&doc, "", &mut paths);
        for path in &paths {
            let s: Vec<_> = m.sources.iter().filter(|s| &s.path == path).collect();
            assert_eq!(s.len(), 1, "{}: {path}", m.name);
            assert_eq!(at(&doc, path).unwrap(), s[0].value, "{}: {path}", m.name);
        }
    }
}

/// Values copied here by hand from the documents the catalogue cites (not from the
/// catalogue's own files): the test table of issue 26.
#[test]
fn catalogue_values_match_the_cited_documents() {
    let table: [(&str, &str, f64, &str); 9] = [
        (
            "turtlebot3-burger",
            "wheels[0].radius_m",
            0.033,
            "turtlebot3_burger.urdf: wheel cylinder radius 0.033",
        ),
        (
            "turtlebot3-burger",
            "wheels[0].y_m",
            0.08,
            "turtlebot3_burger.urdf: wheel joints at y = ±0.080",
        ),
        (
            "turtlebot3-burger",
            "mass_kg",
            1.0,
            "ROBOTIS e-Manual, TurtleBot3 specifications: 1 kg",
        ),
        (
            "turtlebot3-waffle-pi",
            "mass_kg",
            1.8,
            "ROBOTIS e-Manual, TurtleBot3 specifications: 1.8 kg",
        ),
        (
            "clearpath-husky",
            "mass_kg",
            50.0,
            "Clearpath Husky user manual: 50 kg",
        ),
        (
            "clearpath-husky",
            "supply_v",
            24.0,
            "Clearpath Husky user manual: 24 V sealed lead-acid",
        ),
        (
            "festo-robotino",
            "layout.wheel_radius_m",
            0.04,
            "Robotino API2 OmniDrive: wheel radius 40 mm",
        ),
        (
            "festo-robotino",
            "motor.gear_ratio",
            16.0,
            "Robotino API2 OmniDrive: gear 16",
        ),
        ("paperC-omni", "mass_kg", 23.0, "paper C, Table 3: 23 kg"),
    ];
    for (name, path, value, source) in table {
        let r = catalogue::find_robot(name).unwrap_or_else(|| panic!("{name}"));
        let v = at(&r.robot, path).unwrap_or_else(|| panic!("{name}: {path}"));
        assert!(
            (v - value).abs() <= 1e-9 * value.abs(),
            "{name} {path}: {v}, {source} says {value}"
        );
    }
}

#[test]
fn every_catalogue_robot_simulates_a_bundled_path_in_both_models() {
    for r in robots() {
        let robot = Robot::from_json(&catalogue::expand(&r.robot, "robot").unwrap())
            .unwrap_or_else(|e| panic!("{}: {e}", r.name));
        assert_eq!(robot.architecture.as_str(), r.architecture, "{}", r.name);
        let path = if robot.is_holonomic() {
            "paperC-omni-square"
        } else {
            "paperB-differential-square"
        };
        let scenario = scenarios::find(path).unwrap();
        for model in [ModelKind::QuasiStatic, ModelKind::Dynamic] {
            let run = simulate(&SimRequest {
                robot: r.robot.clone(),
                trajectory: scenario.trajectory.clone(),
                model: Some(model),
                friction: Some(omnisim::model::friction::FrictionModel::Contact),
                supply_v: None,
                sample_hz: Some(200.0),
                mode: None,
                dynamic: None,
            })
            .unwrap_or_else(|e| panic!("{} on {path} ({model:?}): {e}", r.name));
            let e = run.summary.total.energy_j;
            assert!(e.is_finite() && e > 0.0, "{} ({model:?}): {e} J", r.name);
            assert_eq!(run.summary.motors.len(), robot.motor_count());
        }
    }
}

#[test]
fn a_robot_document_names_a_catalogue_motor_and_its_own_fields_win() {
    let doc = json!({"mass_kg": 5.0,
        "layout": {"type": "skid_rect", "lx_m": 0.1, "ly_m": 0.1, "wheel_radius_m": 0.04},
        "motor": {"catalogue": "pololu-37d-50to1-12v", "no_load_current_a": 0.33}});
    let expanded = catalogue::expand(&doc, "robot").unwrap();
    let m = catalogue::find_motor("pololu-37d-50to1-12v").unwrap();
    assert_eq!(expanded["motor"]["kt_nm_per_a"], m.motor["kt_nm_per_a"]);
    assert_eq!(expanded["motor"]["no_load_current_a"], 0.33);
    assert_eq!(expanded["motor"]["name"], "pololu-37d-50to1-12v");
    assert!(Robot::from_json(&expanded).is_ok());
    let bad = json!({"mass_kg": 5.0, "motor": {"catalogue": "no-such-motor"}});
    let err = catalogue::expand(&bad, "robot").unwrap_err().to_string();
    assert!(err.contains("robot.motor.catalogue"), "{err}");
    // Named robots with overrides, and errors with their paths.
    let r = catalogue::resolve_robot(
        &json!("turtlebot3-burger"),
        Some(&json!({"mass_kg": 1.4})),
        "robot",
    )
    .unwrap();
    assert_eq!(r["mass_kg"], 1.4);
    let s = catalogue::resolve_robot(&json!("paperC-omni-square"), None, "robot").unwrap();
    assert_eq!(s, scenarios::find("paperC-omni-square").unwrap().robot);
    let err = catalogue::resolve_robot(&json!("nope"), None, "cases[0].robot")
        .unwrap_err()
        .to_string();
    assert!(err.contains("cases[0].robot"), "{err}");
}
