//! Issue 5 over HTTP: dynamic runs with their settings, and the voltage sweep.

use crate::common;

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
    // The derived energy column integrates the sampled bus power (`p_w` of a dynamic run):
    // it ends within 0.1 % of the bus energy the model integrates over its own steps
    // (MODEL.md 5; 2e-5 at 200 Hz here).
    let energy = app
        .get(&format!(
            "/api/runs/{id}/series?columns=t_s,e_j&max_points=500"
        ))
        .await
        .json();
    let e_end = energy["data"]["e_j"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .as_f64()
        .unwrap();
    let bus_j = run["summary"]["supply"]["bus_energy_j"].as_f64().unwrap();
    assert!(bus_j > 0.0, "{run}");
    assert!(
        (e_end - bus_j).abs() <= 1e-3 * bus_j,
        "e_j ends at {e_end} J, bus {bus_j} J"
    );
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

/// MODEL.md 5 over HTTP: a log of one supply-line current is compared with the stored
/// dynamic run's bus current Σ d_i·I_i. A log made from the run's own series (the `d` and
/// `i` columns it serves) agrees to the CSV's rounding; the same log against a
/// quasi-static run of the path (no duty) is compared with Σ|I_i| and disagrees.
#[tokio::test]
async fn a_total_only_log_is_compared_with_the_dynamic_runs_bus_current() {
    let app = spawn_app();
    let body = json!({"scenario": "paperC-mecanum-square", "model": "dynamic", "sample_hz": 100.0});
    let id = app.create_run(&body).await;
    let run: Value =
        serde_json::from_str(&app.wait_finished(&id, Duration::from_secs(60)).await).unwrap();
    assert_eq!(run["status"], "done", "{run}");
    let series = app
        .get(&format!("/api/runs/{id}/series?format=json"))
        .await
        .json();
    let column = |name: &str| -> Vec<f64> {
        series["data"][name]
            .as_array()
            .unwrap_or_else(|| panic!("no column {name}"))
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let (t, d, i): (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>) = (
        column("t_s"),
        (1..=4).map(|k| column(&format!("d{k}"))).collect(),
        (1..=4).map(|k| column(&format!("i{k}"))).collect(),
    );
    let mut csv = String::from("time [s],I_bus [A]\n");
    for (n, t) in t.iter().enumerate() {
        let bus: f64 = (0..4).map(|k| d[k][n] * i[k][n]).sum();
        csv.push_str(&format!("{t},{bus}\n"));
    }
    let log = app.upload_csv(csv.as_bytes(), "").await;
    assert_eq!(log.status, 201, "{}", log.text);
    let log_id = log.json()["id"].as_str().unwrap().to_string();
    let options = json!({"max_lag_s": 0.0});
    let v = app
        .post_json(
            "/api/validations",
            &json!({"run_id": id, "experiment_id": log_id, "options": options}),
        )
        .await;
    assert_eq!(v.status, 201, "{}", v.text);
    let v = v.json();
    assert!(
        v["total"]["rmse_a"].as_f64().unwrap() < 1e-6,
        "{}",
        v["total"]
    );
    assert!(
        v["total"]["pearson"].as_f64().unwrap() > 0.999_999,
        "{}",
        v["total"]
    );

    let quasi = app
        .create_run(&json!({"scenario": "paperC-mecanum-square", "sample_hz": 100.0}))
        .await;
    app.wait_finished(&quasi, Duration::from_secs(60)).await;
    let q = app
        .post_json(
            "/api/validations",
            &json!({"run_id": quasi, "experiment_id": log_id, "options": options}),
        )
        .await;
    assert_eq!(q.status, 201, "{}", q.text);
    let q = q.json();
    assert!(
        q["total"]["rmse_a"].as_f64().unwrap() > 0.01,
        "{}",
        q["total"]
    );
    assert!(
        q["warnings"].to_string().contains("upper bound"),
        "{}",
        q["warnings"]
    );
}
