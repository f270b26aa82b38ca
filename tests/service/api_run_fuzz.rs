//! Issue 30 item 3: no run ends "done" with a null figure. A fuzzed corpus of run
//! requests (numbers drawn over the whole range of f64, inside and far outside the
//! limits of `model/limits.rs`) is posted to the real server: each is either refused at
//! POST with a 422 that names a field, or accepted and then done with every figure of
//! its summary a finite number. A 202 followed by a failed run counts as a failure too
//! (what the model would refuse must be refused before the 202).

use crate::common;

use std::time::Duration;

use common::*;
use proptest::prelude::*;
use serde_json::{Value, json};

/// A positive number anywhere in f64: log-uniform over 1e-320..1e308, plus the edges.
fn any_positive() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => (-320.0f64..308.0).prop_map(|e| 10f64.powf(e)),
        1 => Just(f64::MAX),
        1 => Just(1.7e308),
        1 => Just(f64::MIN_POSITIVE),
    ]
}

/// Log-uniform in [lo, hi].
fn within(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo.log10()..hi.log10()).prop_map(|e| 10f64.powf(e))
}

#[derive(Debug, Clone)]
struct Case {
    dynamic: bool,
    supply_v: Option<f64>,
    sample_hz: Option<f64>,
    mass_kg: f64,
    kt_nm_per_a: f64,
    resistance_ohm: f64,
    v_max_m_s: f64,
}

fn cases() -> impl Strategy<Value = Case> {
    (
        any::<bool>(),
        prop::option::of(prop_oneof![1 => any_positive(), 5 => within(1.0, 200.0)]),
        prop::option::of(prop_oneof![1 => any_positive(), 5 => within(1.0, 2000.0)]),
        prop_oneof![1 => any_positive(), 5 => within(1.0, 200.0)],
        prop_oneof![1 => any_positive(), 5 => within(0.01, 5.0)],
        prop_oneof![1 => any_positive(), 5 => within(0.1, 10.0)],
        prop_oneof![1 => any_positive(), 5 => within(0.05, 2.0)],
    )
        .prop_map(
            |(dynamic, supply_v, sample_hz, mass_kg, kt_nm_per_a, resistance_ohm, v_max_m_s)| {
                Case {
                    dynamic,
                    supply_v,
                    sample_hz,
                    mass_kg,
                    kt_nm_per_a,
                    resistance_ohm,
                    v_max_m_s,
                }
            },
        )
}

fn body(case: &Case) -> Value {
    let mut robot = inline_robot();
    robot["mass_kg"] = json!(case.mass_kg);
    robot["motor"]["kt_nm_per_a"] = json!(case.kt_nm_per_a);
    robot["motor"]["resistance_ohm"] = json!(case.resistance_ohm);
    let mut body = json!({
        "robot": robot,
        "trajectory": {
            "mode": "omni",
            "limits": {"v_max_m_s": case.v_max_m_s, "a_max_m_s2": 1.0},
            "segments": [{"type": "line", "dx_m": 0.3, "dy_m": 0.0}]
        },
        "model": if case.dynamic { "dynamic" } else { "quasi_static" },
    });
    if let Some(v) = case.supply_v {
        body["supply_v"] = json!(v);
    }
    if let Some(hz) = case.sample_hz {
        body["sample_hz"] = json!(hz);
    }
    body
}

/// The paths of every `null` in `value` (a non-finite number serialises as `null`).
fn nulls(value: &Value, path: String, out: &mut Vec<String>) {
    match value {
        Value::Null => out.push(path),
        Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                nulls(item, format!("{path}[{i}]"), out);
            }
        }
        Value::Object(map) => {
            for (k, v) in map {
                nulls(v, format!("{path}.{k}"), out);
            }
        }
        _ => {}
    }
}

/// `Ok(true)` for a run done with every figure, `Ok(false)` for a 422 at a path.
async fn check(app: &TestApp, case: &Case) -> Result<bool, String> {
    let request = body(case);
    let answer = app.post_json("/api/runs", &request).await;
    match answer.status {
        422 => {
            if answer.error_path().is_empty() {
                return Err(format!("a 422 without details.path: {}", answer.text));
            }
            return Ok(false);
        }
        202 => {}
        other => return Err(format!("status {other}: {}", answer.text)),
    }
    let id = answer.json()["id"].as_str().unwrap().to_string();
    let run: Value =
        serde_json::from_str(&app.wait_finished(&id, Duration::from_secs(120)).await).unwrap();
    if run["status"] != "done" {
        return Err(format!(
            "accepted, then {}: {}",
            run["status"], run["error"]
        ));
    }
    let mut found = Vec::new();
    nulls(&run["summary"], "summary".into(), &mut found);
    // A quasi-static run has no tracking report (MODEL.md 5 tracks a reference).
    found.retain(|p| p != "summary.tracking" || case.dynamic);
    if !found.is_empty() {
        return Err(format!("done with null figures at {found:?}"));
    }
    Ok(true)
}

#[test]
fn no_accepted_run_ends_done_with_a_null_figure() {
    let app = spawn_app();
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let config = ProptestConfig {
        cases: 64,
        // Each case is a request to a server; shrinking a failure costs a few more.
        max_shrink_iters: 32,
        ..ProptestConfig::default()
    };
    // The issue's own inputs first (a fixed corpus), then the random ones.
    let nominal = Case {
        dynamic: false,
        supply_v: None,
        sample_hz: Some(100.0),
        mass_kg: 23.0,
        kt_nm_per_a: 0.573,
        resistance_ohm: 0.94,
        v_max_m_s: 0.5,
    };
    for case in [
        Case {
            supply_v: Some(1.7e308),
            ..nominal.clone()
        },
        Case {
            supply_v: Some(1e300),
            ..nominal.clone()
        },
        Case {
            supply_v: Some(f64::MAX),
            dynamic: true,
            ..nominal.clone()
        },
        Case {
            sample_hz: Some(1e-300),
            ..nominal.clone()
        },
        Case {
            sample_hz: Some(1e-300),
            dynamic: true,
            ..nominal.clone()
        },
        Case {
            mass_kg: 1e-300,
            ..nominal.clone()
        },
        Case {
            kt_nm_per_a: 1e300,
            dynamic: true,
            ..nominal.clone()
        },
        nominal.clone(),
    ] {
        if let Err(e) = runtime.block_on(check(&app, &case)) {
            panic!("{case:?}: {e}");
        }
    }
    let accepted = std::cell::Cell::new(0usize);
    let refused = std::cell::Cell::new(0usize);
    let mut runner = proptest::test_runner::TestRunner::new(config);
    let result = runner.run(&cases(), |case| {
        let outcome = runtime.block_on(check(&app, &case));
        let health = runtime.block_on(app.get("/api/health")).status;
        assert_eq!(health, 200, "the server stays up");
        match outcome {
            Ok(true) => accepted.set(accepted.get() + 1),
            Ok(false) => refused.set(refused.get() + 1),
            Err(e) => return Err(TestCaseError::fail(format!("{case:?}: {e}"))),
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    // The corpus must reach both sides, refusals and real runs, or it tests nothing.
    eprintln!("accepted {}, refused {}", accepted.get(), refused.get());
    assert!(
        accepted.get() >= 5,
        "too few accepted runs: {}",
        accepted.get()
    );
    assert!(refused.get() >= 5, "too few refusals: {}", refused.get());
}
