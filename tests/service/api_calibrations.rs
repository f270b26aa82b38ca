//! `/api/calibrations` over HTTP (issue 14): a fit queued, followed over SSE to its end,
//! stored and listed; a fit to an uploaded log recovers the value the log was made with;
//! cancel and delete; bad requests are 4xx naming the field, and store nothing.

use crate::common;

use std::time::{Duration, Instant};

use common::*;
use omnisim::analysis::calibration::apply_path;
use omnisim::simulation::simulate;
use serde_json::{Value, json};

async fn wait_calibration(app: &TestApp, id: &str) -> Value {
    let start = Instant::now();
    loop {
        let v = app.get(&format!("/api/calibrations/{id}")).await.json();
        if !matches!(v["status"].as_str(), Some("queued" | "running")) {
            return v;
        }
        assert!(start.elapsed() < Duration::from_secs(300), "{v}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

fn paper_c_means_body() -> Value {
    json!({
        "friction": "contact",
        "objective": "means",
        "cases": [
            {"robot": "paperC-omni-square", "sample_hz": 100.0,
             "measured": {"mean_abs_current_a": [0.58, 0.50, 0.48, 0.60], "uncertainty_a": 0.0108}},
            {"robot": "paperC-mecanum-square", "sample_hz": 100.0,
             "measured": {"mean_abs_current_a": [0.41, 0.36, 0.33, 0.38], "uncertainty_a": 0.0074}}
        ],
        "parameters": [
            {"path": "friction.mu_roller", "min": 0.0, "max": 0.3, "start": 0.04},
            {"path": "motor.kt_nm_per_a", "min": 0.2, "max": 1.5}
        ],
        "label": "paper C"
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_calibration_is_queued_streams_its_progress_and_is_stored_with_its_uncertainty() {
    let app = spawn_app();
    let posted = app
        .post_json("/api/calibrations", &paper_c_means_body())
        .await;
    assert_eq!(posted.status, 202, "{}", posted.text);
    let id = posted.json()["id"].as_str().unwrap().to_string();
    assert_eq!(
        posted.headers["location"].to_str().unwrap(),
        format!("/api/calibrations/{id}")
    );
    // The event stream ends with the final event, whose data is the calibration.
    let events = app.get(&format!("/api/calibrations/{id}/events")).await;
    assert_eq!(events.status, 200);
    assert!(events.text.contains("event: done"), "{}", events.text);
    let v = wait_calibration(&app, &id).await;
    assert_eq!(v["status"], "done", "{v}");
    assert_eq!(v["label"], "paper C");
    let params = v["parameters"].as_array().unwrap();
    // μroller belongs to the wheel (MODEL.md 10): one value per wheel type; Kt to the
    // motor both robots share.
    assert_eq!(params.len(), 3, "{v}");
    for p in params {
        let value = p["value"].as_f64().unwrap();
        assert!(value >= p["min"].as_f64().unwrap() && value <= p["max"].as_f64().unwrap());
    }
    let owners: Vec<(String, String)> = params
        .iter()
        .map(|p| {
            (
                p["belongs_to"].as_str().unwrap().into(),
                p["of"].as_str().unwrap().into(),
            )
        })
        .collect();
    assert!(
        owners.contains(&("wheel_type".into(), "omni".into())),
        "{owners:?}"
    );
    assert!(
        owners.contains(&("wheel_type".into(), "mecanum".into())),
        "{owners:?}"
    );
    assert!(owners.iter().any(|(b, _)| b == "motor"), "{owners:?}");
    assert!(v["verdict"] == "ok" || v["verdict"] == "failed", "{v}");
    assert_eq!(v["correlation"].as_array().unwrap().len(), 3);
    assert!(v["cost"]["end"].as_f64().unwrap() <= v["cost"]["start"].as_f64().unwrap());
    assert!(v["iterations"].as_u64().unwrap() >= 1);
    assert!(v["progress"]["iteration"].as_u64().unwrap() >= 1);
    // The fitted robots are ready to run: one of them as a run gives the after-balance.
    let case = &v["cases"][1];
    let run = app
        .post_json(
            "/api/runs",
            &json!({"robot": case["robot"], "scenario": "paperC-mecanum-square",
                    "friction": "contact", "sample_hz": 100.0}),
        )
        .await;
    assert_eq!(run.status, 202, "{}", run.text);
    let run_id = run.json()["id"].as_str().unwrap().to_string();
    app.wait_finished(&run_id, Duration::from_secs(60)).await;
    let finished = app.get_run(&run_id).await;
    assert_eq!(finished["status"], "done", "{finished}");
    let summary = &finished["summary"];
    let total = summary["total"]["mean_abs_current_a"].as_f64().unwrap();
    let after = case["after"]["total"]["simulated_mean_abs_a"]
        .as_f64()
        .unwrap();
    assert!((total - after).abs() < 1e-9 * after, "{total} vs {after}");
    // Listed, newest first; deleted, then gone.
    let list = app.get("/api/calibrations?limit=5").await.json();
    assert_eq!(list["items"][0]["id"], id.as_str());
    assert_eq!(
        app.delete(&format!("/api/calibrations/{id}")).await.status,
        204
    );
    assert_eq!(
        app.get(&format!("/api/calibrations/{id}")).await.status,
        404
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_fit_to_an_uploaded_log_recovers_the_roller_resistance_it_was_made_with() {
    let app = spawn_app();
    // The log: the Mecanum square at 100 Hz with μroller = 0.05, contact law.
    let scenario = omnisim::scenarios::find("paperC-mecanum-square").unwrap();
    let mut request = scenario.request();
    request.sample_hz = Some(100.0);
    apply_path(&mut request.robot, "friction.mu_roller", 0.05).unwrap();
    let run = simulate(&request).unwrap();
    let mut csv = String::from("time_s,M1,M2,M3,M4\n");
    for k in 0..run.series.t_s.len() {
        csv.push_str(&format!("{}", run.series.t_s[k]));
        for m in 0..4 {
            // A deterministic ±0.02 A "noise".
            let noise = 0.02 * (((k * 7 + m * 3) % 5) as f64 - 2.0) / 2.0;
            csv.push_str(&format!(",{}", run.series.current_a[m][k] + noise));
        }
        csv.push('\n');
    }
    let upload = app.upload_csv(csv.as_bytes(), "").await;
    assert_eq!(upload.status, 201, "{}", upload.text);
    let experiment = upload.json()["id"].as_str().unwrap().to_string();
    let body = json!({
        "cases": [{"experiment_id": experiment, "robot": "paperC-mecanum-square", "sample_hz": 100.0}],
        "parameters": [{"path": "friction.mu_roller", "min": 0.0, "max": 0.2, "start": 0.02}],
        "objective": "waveform",
        "options": {"validation": {"max_lag_s": 0.0}}
    });
    let posted = app.post_json("/api/calibrations", &body).await;
    assert_eq!(posted.status, 202, "{}", posted.text);
    let v = wait_calibration(&app, posted.json()["id"].as_str().unwrap()).await;
    assert_eq!(v["status"], "done", "{v}");
    let p = &v["parameters"][0];
    let (value, se) = (
        p["value"].as_f64().unwrap(),
        p["std_error"].as_f64().unwrap(),
    );
    assert!((value - 0.05).abs() <= 3.0 * se, "{value} ± {se}");
    let case = &v["cases"][0];
    assert_eq!(case["experiment_id"], experiment.as_str());
    let before = case["before"]["motors"][0]["rmse_a"].as_f64().unwrap();
    let after = case["after"]["motors"][0]["rmse_a"].as_f64().unwrap();
    assert!(after < before && after < 0.03, "{before} → {after}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_running_calibration_can_be_cancelled_and_not_deleted_until_then() {
    let app = spawn_app();
    let mut body = paper_c_means_body();
    body["model"] = json!("dynamic");
    body["cases"][0]["sample_hz"] = json!(1000.0);
    body["cases"][1]["sample_hz"] = json!(1000.0);
    let posted = app.post_json("/api/calibrations", &body).await;
    assert_eq!(posted.status, 202, "{}", posted.text);
    let id = posted.json()["id"].as_str().unwrap().to_string();
    let refused = app.delete(&format!("/api/calibrations/{id}")).await;
    assert_eq!(refused.status, 409, "{}", refused.text);
    let cancelled = app
        .post_json(&format!("/api/calibrations/{id}/cancel"), &json!({}))
        .await;
    assert_eq!(cancelled.status, 202, "{}", cancelled.text);
    let v = wait_calibration(&app, &id).await;
    assert_eq!(v["status"], "cancelled", "{v}");
    let again = app
        .post_json(&format!("/api/calibrations/{id}/cancel"), &json!({}))
        .await;
    assert_eq!(again.status, 409);
    assert_eq!(
        app.delete(&format!("/api/calibrations/{id}")).await.status,
        204
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_calibration_requests_name_the_field_and_store_nothing() {
    let app = spawn_app();
    let base = paper_c_means_body();
    let mut cases: Vec<(Value, u16, &str)> = Vec::new();
    let mut b = base.clone();
    b["parameters"][0]["min"] = json!(0.5);
    cases.push((b, 422, "parameters[0].min"));
    let mut b = base.clone();
    b["parameters"][0]["path"] = json!("friction.mu_bogus");
    cases.push((b, 422, "parameters[0].path"));
    let mut b = base.clone();
    b["parameters"][0]["path"] = json!("mass_kg.x");
    cases.push((b, 422, "parameters[0].path"));
    let mut b = base.clone();
    b["cases"][0]["measured"]["mean_abs_current_a"] = json!([0.5, 0.5]);
    cases.push((b, 422, "cases[0].measured.mean_abs_current_a"));
    let mut b = base.clone();
    b["objective"] = json!("waveform");
    cases.push((b, 422, "cases[0]"));
    let mut b = base.clone();
    b["cases"][0]["measured"]["uncertainty_a"] = json!(0.0);
    cases.push((b, 422, "cases[0].measured.uncertainty_a"));
    let mut b = base.clone();
    b["cases"][0]["robot"] = json!("no-such-scenario");
    cases.push((b, 422, "cases[0].robot"));
    let mut b = base.clone();
    b["cases"][0] = json!({"experiment_id": "nope", "robot": "paperC-omni-square"});
    cases.push((b, 404, "cases[0].experiment_id"));
    let mut b = base.clone();
    b["parameters"][0]["bogus"] = json!(1);
    cases.push((b, 422, "parameters[0]"));
    // Issue 24: physical bounds, priors, groups, ties and held-out cases.
    let mut b = base.clone();
    b["parameters"][0]["min"] = json!(-0.1);
    cases.push((b, 422, "parameters[0].min"));
    let mut b = base.clone();
    b["parameters"][1]["prior"] = json!({"mean": 0.5, "sd": 0.0});
    cases.push((b, 422, "parameters[1].prior.sd"));
    let mut b = base.clone();
    b["parameters"][0]["group"] = json!([0, 7]);
    cases.push((b, 422, "parameters[0].group[1]"));
    let mut b = base.clone();
    b["parameters"][0]["belongs_to"] = json!("ceiling");
    cases.push((b, 422, "parameters[0].belongs_to"));
    let mut b = base.clone();
    b["ties"] = json!(["motor.ke_v_s_per_rad"]);
    cases.push((b, 422, "ties[0]"));
    let mut b = base.clone();
    b["cases"][0]["holdout"] = json!(true);
    b["cases"][1]["holdout"] = json!(true);
    cases.push((b, 422, "cases"));
    for (body, status, path) in cases {
        let answer = app.post_json("/api/calibrations", &body).await;
        assert_eq!(answer.status, status, "{body}: {}", answer.text);
        assert!(
            answer.error_path().starts_with(path),
            "{body}: path {} vs {path}",
            answer.error_path()
        );
    }
    assert_eq!(app.count_rows("calibrations").await, 0);
    assert_eq!(app.get("/api/calibrations/nope").await.status, 404);
}

/// A case's motion may come from the log itself (`trajectory.from_experiment`, as a run
/// takes it): the log's commanded twist drives the fit, the stored request records the
/// trajectory it became, and a bad column is a 422 under the case's path.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_case_takes_its_motion_from_the_logs_commanded_twist() {
    let app = spawn_app();
    let scenario = omnisim::scenarios::find("paperC-mecanum-square").unwrap();
    let mut request = scenario.request();
    request.sample_hz = Some(100.0);
    apply_path(&mut request.robot, "friction.mu_roller", 0.05).unwrap();
    let run = simulate(&request).unwrap();
    let motion = omnisim::model::trajectory::Trajectory::from_json(&request.trajectory)
        .unwrap()
        .sample_columns(100.0);
    assert_eq!(motion.t_s.len(), run.series.t_s.len());
    let mut csv = String::from("time_s,vx,vy,omega,M1,M2,M3,M4\n");
    for k in 0..run.series.t_s.len() {
        csv.push_str(&format!(
            "{},{},{},{}",
            run.series.t_s[k], motion.twist[0][k], motion.twist[1][k], motion.twist[2][k]
        ));
        for m in 0..4 {
            csv.push_str(&format!(",{}", run.series.current_a[m][k]));
        }
        csv.push('\n');
    }
    let upload = app.upload_csv(csv.as_bytes(), "").await;
    assert_eq!(upload.status, 201, "{}", upload.text);
    let experiment = upload.json()["id"].as_str().unwrap().to_string();
    let body = |columns: Value| {
        json!({
            "cases": [{"experiment_id": experiment, "robot": "paperC-mecanum-square", "sample_hz": 100.0,
                       "trajectory": {"from_experiment": experiment, "source": "commanded_twist", "columns": columns}}],
            "parameters": [{"path": "friction.mu_roller", "min": 0.0, "max": 0.2, "start": 0.02}],
            "objective": "waveform",
            "options": {"validation": {"max_lag_s": 0.05}}
        })
    };
    let bad = app
        .post_json(
            "/api/calibrations",
            &body(json!({"vx": "nope", "vy": "vy", "omega": "omega"})),
        )
        .await;
    assert_eq!(bad.status, 422, "{}", bad.text);
    assert_eq!(
        bad.error_path(),
        "cases[0].trajectory.columns.vx",
        "{}",
        bad.text
    );
    let listed = app.get("/api/calibrations").await.json();
    assert_eq!(
        listed["items"].as_array().map(Vec::len),
        Some(0),
        "{listed}"
    );

    let posted = app
        .post_json(
            "/api/calibrations",
            &body(json!({"vx": "vx", "vy": "vy", "omega": "omega"})),
        )
        .await;
    assert_eq!(posted.status, 202, "{}", posted.text);
    let v = wait_calibration(&app, posted.json()["id"].as_str().unwrap()).await;
    assert_eq!(v["status"], "done", "{v}");
    // The log's twist, sampled at 100 Hz, is the scenario's motion up to the
    // interpolation of its corners: the roller resistance comes back within 10 %.
    let value = v["parameters"][0]["value"].as_f64().unwrap();
    assert!((value - 0.05).abs() < 0.005, "μroller {value}");
    let case = &v["cases"][0];
    let before = case["before"]["motors"][0]["rmse_a"].as_f64().unwrap();
    let after = case["after"]["motors"][0]["rmse_a"].as_f64().unwrap();
    assert!(after < before, "{before} → {after}");
    // What was fitted is on record: the commanded trajectory the log became.
    let stored = &v["request"]["cases"][0]["trajectory"];
    assert!(stored.get("from_experiment").is_none(), "{stored}");
    let samples = stored["commanded"]
        .as_array()
        .expect("a commanded trajectory");
    assert_eq!(samples.len(), run.series.t_s.len(), "{}", samples.len());
}

/// Issue 24 over HTTP: a held-out case is predicted with the fitted values, not fitted;
/// each value says what it belongs to, and the answer carries the verdict.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_held_out_case_is_predicted_and_every_value_says_what_it_belongs_to() {
    let app = spawn_app();
    let mut body = paper_c_means_body();
    body["cases"][0]["holdout"] = json!(true);
    body["parameters"] = json!([
        {"path": "friction.mu_roller", "min": 0.0, "max": 0.3, "start": 0.04, "belongs_to": "floor"},
        {"path": "motor.no_load_current_a", "min": 0.0, "max": 0.6, "start": 0.2,
         "prior": {"mean": 0.2, "sd": 0.05, "source": "a data sheet"}}
    ]);
    body["ties"] = json!(["motor.ke_v_s_per_rad = motor.kt_nm_per_a"]);
    let posted = app.post_json("/api/calibrations", &body).await;
    assert_eq!(posted.status, 202, "{}", posted.text);
    let id = posted.json()["id"].as_str().unwrap().to_string();
    let v = wait_calibration(&app, &id).await;
    assert_eq!(v["status"], "done", "{v}");
    let params = v["parameters"].as_array().unwrap();
    assert_eq!(params[0]["belongs_to"], "floor", "{v}");
    assert_eq!(params[1]["belongs_to"], "motor");
    assert_eq!(params[1]["prior"]["sd"], 0.05);
    // Both cases share the floor and the motor; only the Mecanum case is fitted.
    assert_eq!(params[0]["cases"], json!([0, 1]));
    assert_eq!(v["cases"][0]["holdout"], true);
    assert_eq!(v["cases"][1]["holdout"], false);
    // The held-out robot runs with the fitted values: its "after" is the prediction.
    let fitted = params[0]["value"].as_f64().unwrap();
    assert_eq!(
        v["cases"][0]["robot"]["friction"]["mu_roller"]
            .as_f64()
            .unwrap(),
        fitted
    );
    assert!(v["cases"][0]["after"]["total"]["simulated_mean_abs_a"].is_number());
    assert!(
        matches!(v["verdict"].as_str(), Some("ok" | "failed")),
        "{v}"
    );
    assert!(v["verdict_reasons"].is_array());
    assert!(v["rank"].as_u64().unwrap() >= 1);
}
