//! Issue 5 over HTTP: dynamic runs with their settings, and the voltage sweep.

mod common;

use std::time::Duration;

use common::spawn_app;
use serde_json::{Value, json};

#[tokio::test]
async fn a_dynamic_run_fills_tracking_and_the_reference_columns() {
    let app = spawn_app();
    let id = app
        .create_run(
            &json!({"scenario": "paperC-mecanum-square", "model": "dynamic", "sample_hz": 200.0}),
        )
        .await;
    let run: Value =
        serde_json::from_str(&app.wait_finished(&id, Duration::from_secs(60)).await).unwrap();
    assert_eq!(run["status"], "done", "{run}");
    let tracking = &run["summary"]["tracking"];
    assert!(
        tracking["final_error_m"].as_f64().unwrap() < 0.05,
        "{tracking}"
    );
    let series = app
        .get(&format!("/api/runs/{id}/series?format=json"))
        .await
        .json();
    let columns: Vec<&str> = series["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    for c in ["x_ref_m", "y_ref_m", "theta_ref_rad", "u_v"] {
        assert!(columns.contains(&c), "{columns:?}");
    }
    // A bad dynamic setting is a 422 at its path, before anything is queued.
    let bad = app.post_json("/api/runs", &json!({"scenario": "paperC-mecanum-square", "model": "dynamic", "dynamic": {"step_s": -1.0}})).await;
    assert_eq!(bad.status, 422, "{}", bad.text);
    assert!(bad.error_path().starts_with("dynamic"), "{}", bad.text);
}

#[tokio::test]
async fn a_voltage_sweep_draws_more_current_at_higher_voltage_and_is_stored() {
    let app = spawn_app();
    let a = app.post_json("/api/voltage-sweeps", &json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": [6.5, 12.0], "sample_hz": 200.0})).await;
    assert_eq!(a.status, 201, "{}", a.text);
    let v = a.json();
    let points = v["motions"][0]["points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    let current = |k: usize| points[k]["steady_bus_current_a"].as_f64().unwrap();
    assert!(current(1) > current(0), "{points:?}");
    let again = app
        .get(&format!(
            "/api/voltage-sweeps/{}",
            v["id"].as_str().unwrap()
        ))
        .await;
    assert_eq!(again.json(), v);
    let bad = app
        .post_json(
            "/api/voltage-sweeps",
            &json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": [-3.0]}),
        )
        .await;
    assert_eq!(bad.status, 422, "{}", bad.text);
    assert_eq!(
        app.post_json(
            "/api/voltage-sweeps",
            &json!({"scenarios": ["nope"], "voltages_v": [12.0]})
        )
        .await
        .status,
        404
    );
    assert_eq!(
        app.post_json("/api/voltage-sweeps", &json!({"voltages_v": [12.0]}))
            .await
            .status,
        422
    );
}
