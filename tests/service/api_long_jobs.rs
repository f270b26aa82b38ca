//! Mode plans and voltage sweeps as queued long jobs (issue 16 item 2): answered at once
//! with `wait=false`, followed with progress, cancelled, re-run after a kill -9, and
//! never in the way of runs; a client that goes away cancels what it waited for.

use crate::binary;
use crate::common;

use std::process::Stdio;
use std::time::{Duration, Instant};

use common::*;
use serde_json::{Value, json};

fn plan_body() -> Value {
    json!({"scenario": "paperB-mecanum-square-omni", "precision": 0.5, "maneuverability": 0.8})
}

/// Minutes of dynamic simulation: three motions at 16 voltages each.
fn heavy_sweep() -> Value {
    let voltages: Vec<f64> = (0..16).map(|k| 6.0 + 0.5 * k as f64).collect();
    json!({
        "scenarios": ["paperA-mecanum-forward", "paperA-mecanum-lateral", "paperA-mecanum-rotation"],
        "voltages_v": voltages
    })
}

async fn get_json(client: &reqwest::Client, url: &str) -> (u16, Value) {
    let response = client.get(url).send().await.unwrap();
    let status = response.status().as_u16();
    (status, response.json().await.unwrap())
}

/// Polls `url` until `done(view)` holds.
async fn wait_for(
    client: &reqwest::Client,
    url: &str,
    timeout: Duration,
    done: impl Fn(&Value) -> bool,
) -> Value {
    let start = Instant::now();
    loop {
        let (status, view) = get_json(client, url).await;
        assert_eq!(status, 200, "{view}");
        if done(&view) {
            return view;
        }
        assert!(start.elapsed() < timeout, "still {view} after {timeout:?}");
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// `wait=false` answers 202 at once; the plan computed in the background is the one a
/// waiting POST answers (a request always gives the same result).
#[tokio::test]
async fn a_mode_plan_queued_without_waiting_equals_the_waited_one() {
    let app = spawn_app();
    let queued = app
        .post_json("/api/mode-plans?wait=false", &plan_body())
        .await;
    assert_eq!(queued.status, 202, "{}", queued.text);
    let id = queued.json()["id"].as_str().unwrap().to_string();
    assert_eq!(queued.json()["status"], "queued");
    let url = app.url(&format!("/api/mode-plans/{id}"));
    let plan = wait_for(&app.client, &url, Duration::from_secs(120), |v| {
        v["segments"].is_array()
    })
    .await;
    assert_eq!(plan["id"], id.as_str());
    let waited = app.post_json("/api/mode-plans", &plan_body()).await;
    assert_eq!(waited.status, 201, "{}", waited.text);
    let mut waited = waited.json();
    let mut background = plan.clone();
    waited.as_object_mut().unwrap().remove("id");
    background.as_object_mut().unwrap().remove("id");
    assert_eq!(waited, background);
    // A done plan cannot be cancelled.
    let again = app
        .post_json(&format!("/api/mode-plans/{id}/cancel"), &json!({}))
        .await;
    assert_eq!(again.status, 409, "{}", again.text);
    assert_eq!(
        app.post_json("/api/mode-plans/nope/cancel", &json!({}))
            .await
            .status,
        404
    );
}

/// A bad document is still a 422 at its path before anything is queued, and a bad
/// `wait` is a 400 naming it.
#[tokio::test]
async fn bad_requests_are_refused_before_queueing() {
    let app = spawn_app();
    let bad = app
        .post_json(
            "/api/voltage-sweeps?wait=false",
            &json!({"scenarios": ["paperA-mecanum-forward"], "voltages_v": [12.0, -1.0]}),
        )
        .await;
    assert_eq!(bad.status, 422, "{}", bad.text);
    assert_eq!(bad.error_path(), "voltages_v[1]");
    let wait = app
        .post_json("/api/mode-plans?wait=maybe", &plan_body())
        .await;
    assert_eq!(wait.status, 400, "{}", wait.text);
    assert_eq!(wait.error_path(), "wait");
    assert_eq!(app.count_rows("long_jobs").await, 0);
}

/// A running sweep reports progress, stops when cancelled and says so; a paper run
/// submitted while it computes is done before it (long work is not on the runs' threads).
#[tokio::test]
async fn a_running_sweep_reports_progress_and_stops_when_cancelled() {
    let app = spawn_app();
    let queued = app
        .post_json("/api/voltage-sweeps?wait=false", &heavy_sweep())
        .await;
    assert_eq!(queued.status, 202, "{}", queued.text);
    let id = queued.json()["id"].as_str().unwrap().to_string();
    let url = app.url(&format!("/api/voltage-sweeps/{id}"));
    let running = wait_for(&app.client, &url, Duration::from_secs(60), |v| {
        v["status"] == "running" && v["progress"].as_f64().unwrap() > 0.0
    })
    .await;
    assert!(running["progress"].as_f64().unwrap() < 1.0, "{running}");
    // Runs go on beside it.
    let run = app
        .create_run(&json!({"scenario": "paperC-omni-square"}))
        .await;
    let run: Value =
        serde_json::from_str(&app.wait_finished(&run, Duration::from_secs(60)).await).unwrap();
    assert_eq!(run["status"], "done");
    let (_, still) = get_json(&app.client, &url).await;
    assert_eq!(still["status"], "running", "{still}");

    let cancelled = app
        .post_json(&format!("/api/voltage-sweeps/{id}/cancel"), &json!({}))
        .await;
    assert_eq!(cancelled.status, 202, "{}", cancelled.text);
    let view = wait_for(&app.client, &url, Duration::from_secs(10), |v| {
        v["status"] == "cancelled"
    })
    .await;
    assert!(view["finished_at"].is_string(), "{view}");
    assert_eq!(app.count_rows("voltage_sweeps").await, 0);
    // The long-work thread is free again: a small plan is done soon.
    let plan = app.post_json("/api/mode-plans", &plan_body()).await;
    assert_eq!(plan.status, 201, "{}", plan.text);
}

/// A client that stops waiting cancels the job it waited for.
#[tokio::test]
async fn a_client_that_goes_away_cancels_its_job() {
    let app = spawn_app();
    let request = app
        .client
        .post(app.url("/api/voltage-sweeps"))
        .json(&heavy_sweep())
        .send();
    // Gone before the sweep can end.
    let _ = tokio::time::timeout(Duration::from_millis(1500), request).await;
    let start = Instant::now();
    loop {
        let statuses: Vec<(String,)> = {
            let pool = app.pool().await;
            let rows = sqlx::query_as("SELECT status FROM long_jobs")
                .fetch_all(&pool)
                .await
                .unwrap();
            pool.close().await;
            rows
        };
        assert_eq!(statuses.len(), 1);
        if statuses[0].0 == "cancelled" {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "still {statuses:?}"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// kill -9 while a queued sweep runs: the next server queues it again and runs it from
/// its stored request (a second attempt).
#[tokio::test]
async fn a_job_running_at_a_kill_is_queued_again_after_the_restart() {
    let dir = tempfile::tempdir().unwrap();
    let db_url = format!("sqlite://{}", dir.path().join("jobs.db").display());
    let client = reqwest::Client::new();
    let server = binary::ServerProcess::start(&db_url, 1, Stdio::null());
    let answer = client
        .post(format!("{}/api/voltage-sweeps?wait=false", server.base))
        .json(&heavy_sweep())
        .send()
        .await
        .unwrap();
    assert_eq!(answer.status().as_u16(), 202);
    let id = answer.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let url = format!("{}/api/voltage-sweeps/{id}", server.base);
    wait_for(&client, &url, Duration::from_secs(60), |v| {
        v["status"] == "running"
    })
    .await;
    server.kill_9();

    let server = binary::ServerProcess::start(&db_url, 1, Stdio::null());
    let url = format!("{}/api/voltage-sweeps/{id}", server.base);
    let (status, view) = get_json(&client, &url).await;
    assert_eq!(status, 200, "{view}");
    assert!(
        ["queued", "running"].contains(&view["status"].as_str().unwrap()),
        "{view}"
    );
    // Cancel it now: re-running all of it would take minutes; what matters is that it
    // was queued again with a second attempt.
    let view = wait_for(&client, &url, Duration::from_secs(60), |v| {
        v["status"] == "running"
    })
    .await;
    assert_eq!(view["attempts"], 2, "{view}");
    let cancelled = client
        .post(format!("{}/api/voltage-sweeps/{id}/cancel", server.base))
        .send()
        .await
        .unwrap();
    assert_eq!(cancelled.status().as_u16(), 202);
}

/// kill -9 while a calibration waits for the long-work thread: the next server fits it
/// again from its stored request, to the end.
#[tokio::test]
async fn a_calibration_unfinished_at_a_kill_is_fitted_after_the_restart() {
    let dir = tempfile::tempdir().unwrap();
    let db_url = format!("sqlite://{}", dir.path().join("fits.db").display());
    let client = reqwest::Client::new();
    let server = binary::ServerProcess::start(&db_url, 1, Stdio::null());
    // A sweep holds the long-work thread, so the calibration cannot end before the kill.
    let sweep = client
        .post(format!("{}/api/voltage-sweeps?wait=false", server.base))
        .json(&heavy_sweep())
        .send()
        .await
        .unwrap();
    assert_eq!(sweep.status().as_u16(), 202);
    let sweep_id = sweep.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let body = json!({
        "friction": "contact",
        "objective": "means",
        "cases": [{"robot": "paperC-omni-square", "sample_hz": 50.0,
                   "measured": {"mean_abs_current_a": [0.58, 0.50, 0.48, 0.60], "uncertainty_a": 0.0108}}],
        "parameters": [{"path": "friction.mu_roller", "min": 0.0, "max": 0.3, "start": 0.04}]
    });
    let posted = client
        .post(format!("{}/api/calibrations", server.base))
        .json(&body)
        .send()
        .await
        .unwrap();
    assert_eq!(posted.status().as_u16(), 202);
    let id = posted.json::<Value>().await.unwrap()["id"]
        .as_str()
        .unwrap()
        .to_string();
    let (_, before) = get_json(&client, &format!("{}/api/calibrations/{id}", server.base)).await;
    assert!(
        ["queued", "running"].contains(&before["status"].as_str().unwrap()),
        "{before}"
    );
    server.kill_9();

    let server = binary::ServerProcess::start(&db_url, 1, Stdio::null());
    let cancelled = client
        .post(format!(
            "{}/api/voltage-sweeps/{sweep_id}/cancel",
            server.base
        ))
        .send()
        .await
        .unwrap();
    assert_eq!(cancelled.status().as_u16(), 202);
    let url = format!("{}/api/calibrations/{id}", server.base);
    let done = wait_for(&client, &url, Duration::from_secs(300), |v| {
        !["queued", "running"].contains(&v["status"].as_str().unwrap())
    })
    .await;
    assert_eq!(done["status"], "done", "{done}");
    assert_eq!(done["parameters"].as_array().unwrap().len(), 1);
}

/// At most 64 long jobs are queued or running (issue 16 item 2): of 72 submitted at once,
/// exactly 64 are accepted and the others get 429 `queue_full` with `Retry-After`, even
/// though they raced (the count and the insert are one statement). Nothing beyond is stored.
#[tokio::test]
async fn seventy_two_jobs_at_once_leave_exactly_sixty_four_queued() {
    let app = spawn_app();
    let posts = (0..72).map(|_| {
        app.client
            .post(app.url("/api/voltage-sweeps?wait=false"))
            .json(&heavy_sweep())
            .send()
    });
    let answers = futures_util::future::join_all(posts).await;
    let mut accepted = Vec::new();
    let mut refused = 0;
    for answer in answers {
        let answer = answer.unwrap();
        match answer.status().as_u16() {
            202 => accepted.push(answer.json::<Value>().await.unwrap()["id"].clone()),
            429 => {
                assert!(answer.headers().contains_key("retry-after"));
                let body: Value = answer.json().await.unwrap();
                assert_eq!(body["error"]["code"], "queue_full", "{body}");
                refused += 1;
            }
            other => panic!("status {other}: {}", answer.text().await.unwrap()),
        }
    }
    assert_eq!(accepted.len(), 64, "{refused} refused");
    assert_eq!(refused, 8);
    assert_eq!(app.count_rows("long_jobs").await, 64);
    for id in accepted {
        let id = id.as_str().unwrap();
        let answer = app
            .post_json(&format!("/api/voltage-sweeps/{id}/cancel"), &json!({}))
            .await;
        assert_eq!(answer.status, 202, "{}", answer.text);
    }
    // Room again.
    let again = app.post_json("/api/mode-plans", &plan_body()).await;
    assert_eq!(again.status, 201, "{}", again.text);
}
