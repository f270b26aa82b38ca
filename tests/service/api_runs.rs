//! Runs over HTTP: create from a scenario and inline, poll to done, summaries equal the
//! core's, series JSON and CSV agree, downsampling keeps peaks, cancel, list, delete, SSE.

use crate::common;

use std::time::Duration;

use common::*;
use serde_json::{Value, json};

const WAIT: Duration = Duration::from_secs(60);

#[tokio::test]
async fn a_run_from_a_scenario_finishes_with_the_cores_summary_byte_for_byte() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 200.0}))
        .await;
    let run = app.wait_finished(&id, WAIT).await;
    let parsed: Value = serde_json::from_str(&run).unwrap();
    assert_eq!(parsed["status"], "done", "{run}");
    assert_eq!(parsed["progress"], 1.0);
    assert!(parsed["finished_at"].is_string());
    assert_eq!(parsed["scenario"], "paperC-omni-square");
    assert_eq!(
        raw_summary(&run),
        core_summary(&scenario_request("paperC-omni-square", 200.0))
    );
}

#[tokio::test]
async fn a_run_from_an_inline_robot_finishes_with_the_cores_summary() {
    let app = spawn_app();
    let body = json!({"robot": inline_robot(), "trajectory": square_trajectory(), "supply_v": 11.1,
                      "sample_hz": 250.0, "friction": "seed", "label": "inline"});
    let id = app.create_run(&body).await;
    let run = app.wait_finished(&id, WAIT).await;
    let request: omnisim::simulation::SimRequest = serde_json::from_value(body).unwrap();
    assert_eq!(raw_summary(&run), core_summary(&request));
    let parsed: Value = serde_json::from_str(&run).unwrap();
    assert_eq!(parsed["label"], "inline");
    assert_eq!(parsed["request"]["supply_v"], 11.1);
}

#[tokio::test]
async fn the_same_request_gives_a_byte_identical_summary_every_time() {
    let app = spawn_app();
    let body = json!({"scenario": "paperC-mecanum-square", "sample_hz": 300.0});
    let ids = [
        app.create_run(&body).await,
        app.create_run(&body).await,
        app.create_run(&body).await,
    ];
    let mut summaries = Vec::new();
    for id in &ids {
        summaries.push(raw_summary(&app.wait_finished(id, WAIT).await));
    }
    assert!(summaries.windows(2).all(|w| w[0] == w[1]));
}

#[tokio::test]
async fn post_answers_202_with_a_location_and_queued_status() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let answer = app
        .post_json("/api/runs", &json!({"scenario": "paperC-omni-square"}))
        .await;
    assert_eq!(answer.status, 202);
    let body = answer.json();
    assert_eq!(body["status"], "queued");
    let id = body["id"].as_str().unwrap();
    assert_eq!(
        answer.headers["location"],
        format!("/api/runs/{id}").as_str()
    );
    assert!(answer.headers.contains_key("x-request-id"));
    let run = app.get_run(id).await;
    assert_eq!(run["status"], "queued");
    assert_eq!(run["progress"], 0.0);
    assert!(run["summary"].is_null() && run["error"].is_null());
}

#[tokio::test]
async fn series_as_json_and_csv_hold_the_same_numbers() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 100.0}))
        .await;
    app.wait_finished(&id, WAIT).await;
    let json_answer = app.get(&format!("/api/runs/{id}/series?format=json")).await;
    assert_eq!(json_answer.status, 200, "{}", json_answer.text);
    let series = json_answer.json();
    let columns: Vec<String> = serde_json::from_value(series["columns"].clone()).unwrap();
    assert_eq!(columns.first().map(String::as_str), Some("t_s"));
    assert_eq!(columns.last().map(String::as_str), Some("p_w"));
    assert!(columns.contains(&"i4".to_string()) && columns.contains(&"tau1".to_string()));

    let csv = app.get(&format!("/api/runs/{id}/series?format=csv")).await;
    assert_eq!(csv.status, 200);
    assert!(
        csv.headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let mut lines = csv.text.lines();
    assert_eq!(lines.next().unwrap(), columns.join(","));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len() as u64, series["samples"].as_u64().unwrap());
    for (c, name) in columns.iter().enumerate() {
        let values = series["data"][name].as_array().unwrap();
        assert_eq!(values.len(), rows.len());
        for (k, v) in values.iter().enumerate() {
            assert_eq!(
                v.as_f64().unwrap().to_bits(),
                rows[k][c].to_bits(),
                "{name}[{k}]"
            );
        }
    }
    // And the same numbers as the core's own series.
    let core =
        omnisim::simulation::simulate(&scenario_request("paperC-omni-square", 100.0)).unwrap();
    assert_eq!(rows.len(), core.series.len());
    assert_eq!(rows[7][12], core.series.current_a[0][7]);
}

#[tokio::test]
async fn downsampled_series_keep_the_peaks_and_fit_max_points() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperC-mecanum-square", "sample_hz": 1000.0}))
        .await;
    let run: Value = serde_json::from_str(&app.wait_finished(&id, WAIT).await).unwrap();
    let full = app.get(&format!("/api/runs/{id}/series")).await.json();
    let small = app
        .get(&format!("/api/runs/{id}/series?max_points=200"))
        .await
        .json();
    assert_eq!(small["downsampled"], true);
    assert!(small["samples"].as_u64().unwrap() <= 200);
    for name in ["p_w", "i1", "i2", "i3", "i4"] {
        let max = |s: &Value| {
            s["data"][name]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .fold(f64::MIN, f64::max)
        };
        assert_eq!(max(&small), max(&full), "{name}");
    }
    let peak = run["summary"]["total"]["peak_power_w"].as_f64().unwrap();
    let small_peak = small["data"]["p_w"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .fold(f64::MIN, f64::max);
    assert!(
        (small_peak - peak).abs() <= 1e-9 * peak.abs().max(1.0),
        "{small_peak} vs {peak}"
    );
    let csv = app
        .get(&format!("/api/runs/{id}/series?format=csv&max_points=200"))
        .await;
    assert_eq!(
        csv.text.lines().count() as u64,
        small["samples"].as_u64().unwrap() + 1
    );
}

#[tokio::test]
async fn a_queued_run_can_be_cancelled_and_then_is_never_run() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square"}))
        .await;
    let answer = app.cancel(&id).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    assert_eq!(answer.json()["status"], "cancelled");
    assert_eq!(app.get_run(&id).await["status"], "cancelled");
    let again = app.cancel(&id).await;
    assert_eq!(again.status, 409);
    assert_eq!(again.json()["error"]["details"]["status"], "cancelled");
    let health = app.get("/api/health").await.json();
    assert_eq!(health["queue"]["queued"], 0);
}

#[tokio::test]
async fn a_running_run_can_be_cancelled_and_stays_cancelled() {
    let app = spawn_app_with(|c| c.workers = Some(1));
    let id = app
        .create_run(
            &json!({"robot": inline_robot(), "trajectory": long_trajectory(), "sample_hz": 5000.0}),
        )
        .await;
    let start = std::time::Instant::now();
    loop {
        let status = app.get_run(&id).await["status"]
            .as_str()
            .unwrap()
            .to_string();
        if status == "running" {
            break;
        }
        assert_eq!(
            status, "queued",
            "the long run finished before it could be cancelled"
        );
        assert!(start.elapsed() < WAIT);
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let answer = app.cancel(&id).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    assert_eq!(answer.json()["status"], "cancelled");
    // A short run queued behind it runs once the worker is free, and the cancelled one
    // never turns done.
    let next = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 100.0}))
        .await;
    let next_run: Value = serde_json::from_str(&app.wait_finished(&next, WAIT).await).unwrap();
    assert_eq!(next_run["status"], "done");
    let run = app.get_run(&id).await;
    assert_eq!(run["status"], "cancelled");
    assert!(run["summary"].is_null());
    assert_eq!(app.get(&format!("/api/runs/{id}/series")).await.status, 409);
}

#[tokio::test]
async fn runs_are_listed_newest_first_with_filters_and_cursor_pages() {
    let app = spawn_app_with(|c| c.workers = Some(0));
    let mut ids = Vec::new();
    for k in 0..5 {
        let label = if k % 2 == 0 { "even" } else { "odd" };
        ids.push(
            app.create_run(&json!({"scenario": "paperC-omni-square", "label": label}))
                .await,
        );
    }
    app.cancel(&ids[4]).await;
    let first = app.get("/api/runs?limit=2").await.json();
    let items: Vec<&str> = first["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    assert_eq!(items, [ids[4].as_str(), ids[3].as_str()]);
    let cursor = first["next_cursor"].as_str().unwrap();
    let second = app
        .get(&format!("/api/runs?limit=2&cursor={cursor}"))
        .await
        .json();
    let items: Vec<&str> = second["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap())
        .collect();
    assert_eq!(items, [ids[2].as_str(), ids[1].as_str()]);
    let cursor = second["next_cursor"].as_str().unwrap();
    let last = app
        .get(&format!("/api/runs?limit=2&cursor={cursor}"))
        .await
        .json();
    assert_eq!(last["items"].as_array().unwrap().len(), 1);
    assert!(last["next_cursor"].is_null());

    let even = app.get("/api/runs?label=even").await.json();
    assert_eq!(even["items"].as_array().unwrap().len(), 3);
    let queued_even = app.get("/api/runs?label=even&status=queued").await.json();
    assert_eq!(queued_even["items"].as_array().unwrap().len(), 2);
    let cancelled = app.get("/api/runs?status=cancelled").await.json();
    assert_eq!(cancelled["items"][0]["id"], ids[4].as_str());
}

#[tokio::test]
async fn a_deleted_run_is_gone_with_its_series() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 100.0}))
        .await;
    app.wait_finished(&id, WAIT).await;
    assert_eq!(app.delete(&format!("/api/runs/{id}")).await.status, 204);
    assert_eq!(app.get(&format!("/api/runs/{id}")).await.status, 404);
    assert_eq!(app.get(&format!("/api/runs/{id}/series")).await.status, 404);
    assert_eq!(app.delete(&format!("/api/runs/{id}")).await.status, 404);
}

#[tokio::test]
async fn events_stream_ends_with_done_and_the_run() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 100.0}))
        .await;
    let answer = tokio::time::timeout(WAIT, app.get(&format!("/api/runs/{id}/events")))
        .await
        .expect("the stream ends");
    assert_eq!(answer.status, 200);
    assert!(
        answer.headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/event-stream")
    );
    let events: Vec<&str> = answer
        .text
        .lines()
        .filter_map(|l| l.strip_prefix("event: "))
        .collect();
    assert_eq!(events.last(), Some(&"done"), "{}", answer.text);
    let data = answer
        .text
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix("data: "))
        .unwrap();
    let run: Value = serde_json::from_str(data).unwrap();
    assert_eq!(run["status"], "done");
    assert!(run["summary"]["total"]["energy_j"].as_f64().unwrap() > 0.0);
}

#[tokio::test]
async fn a_long_run_reports_progress_while_running() {
    let app = spawn_app_with(|c| c.workers = Some(1));
    let id = app
        .create_run(
            &json!({"robot": inline_robot(), "trajectory": long_trajectory(), "sample_hz": 5000.0}),
        )
        .await;
    let answer = tokio::time::timeout(WAIT, app.get(&format!("/api/runs/{id}/events")))
        .await
        .expect("the stream ends");
    let progress: Vec<f64> = answer
        .text
        .lines()
        .collect::<Vec<_>>()
        .windows(2)
        .filter(|w| w[0] == "event: progress")
        .filter_map(|w| w[1].strip_prefix("data: "))
        .map(|d| {
            serde_json::from_str::<Value>(d).unwrap()["progress"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert!(progress.windows(2).all(|w| w[0] <= w[1]), "{progress:?}");
    assert!(
        progress.iter().any(|p| *p > 0.0),
        "no progress reported: {}",
        answer.text
    );
    assert!(answer.text.contains("event: done"));
}

#[tokio::test]
async fn scenarios_are_listed_and_served_whole() {
    let app = spawn_app();
    let list = app.get("/api/scenarios").await;
    assert_eq!(list.status, 200);
    let list = list.json();
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert!(names.contains(&"paperC-omni-square") && names.contains(&"paperC-mecanum-square"));
    for s in list.as_array().unwrap() {
        assert!(s["title"].is_string() && s["source"].is_string() && s["robot"].is_object());
    }
    let one = app.get("/api/scenarios/paperC-omni-square").await.json();
    assert_eq!(one["robot"]["mass_kg"], 23.0);
    assert!(one["trajectory"]["segments"].is_array());
}

#[tokio::test]
async fn health_reports_the_database_and_the_queue() {
    let app = spawn_app_with(|c| c.workers = Some(3));
    let health = app.get("/api/health").await;
    assert_eq!(health.status, 200);
    let health = health.json();
    assert_eq!(health["status"], "ok");
    assert_eq!(health["db"], "ok");
    assert_eq!(health["queue"]["workers"], 3);
    assert!(health["version"].is_string());
}

#[tokio::test]
async fn an_in_memory_database_works() {
    let app = spawn_app_with(|c| c.db = "sqlite::memory:".into());
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 100.0}))
        .await;
    let run: Value = serde_json::from_str(&app.wait_finished(&id, WAIT).await).unwrap();
    assert_eq!(run["status"], "done");
    assert_eq!(
        app.get(&format!("/api/runs/{id}/series?format=csv"))
            .await
            .status,
        200
    );
}

/// The dynamic model reports its progress as it integrates, and a cancel stops it at its
/// next sample: the worker is free again long before the run would have ended.
#[tokio::test]
async fn a_running_dynamic_run_reports_progress_and_stops_at_once_when_cancelled() {
    let app = spawn_app_with(|c| c.workers = Some(1));
    // 300 s of driving and holding: minutes of integration in a debug build, seconds in
    // a release one, either way long enough for two progress readings.
    let mut trajectory = long_trajectory();
    trajectory["segments"][1]["duration_s"] = json!(300.0);
    let id = app
        .create_run(&json!({"robot": inline_robot(), "trajectory": trajectory,
                            "model": "dynamic"}))
        .await;
    let start = std::time::Instant::now();
    let mut readings: Vec<(f64, Duration)> = Vec::new();
    while readings.len() < 2 {
        let run = app.get_run(&id).await;
        let status = run["status"].as_str().unwrap().to_string();
        assert!(
            status == "queued" || status == "running",
            "the long run ended ({status}) before it could be cancelled"
        );
        let p = run["progress"].as_f64().unwrap();
        if status == "running" && p > readings.last().map_or(0.0, |r| r.0) {
            readings.push((p, start.elapsed()));
        }
        assert!(start.elapsed() < WAIT, "no progress reported: {run}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let (p, at) = readings[1];
    assert!(p < 1.0, "{readings:?}");
    // What the run still had to do, at the rate it progressed so far.
    let remaining = at.mul_f64((1.0 - p) / p);
    let cancelled_at = std::time::Instant::now();
    let answer = app.cancel(&id).await;
    assert_eq!(answer.status, 200, "{}", answer.text);
    assert_eq!(answer.json()["status"], "cancelled");
    loop {
        let health = app.get("/api/health").await.json();
        if health["queue"]["running"] == 0 {
            break;
        }
        assert!(cancelled_at.elapsed() < WAIT);
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let freed_after = cancelled_at.elapsed();
    assert!(
        freed_after < remaining / 4,
        "the worker was free {freed_after:?} after the cancel; the run had {remaining:?} to go"
    );
    eprintln!("progress {readings:?}; free {freed_after:?} after the cancel, {remaining:?} to go");
    let run = app.get_run(&id).await;
    assert_eq!(run["status"], "cancelled");
    assert!(run["summary"].is_null());
}

/// Issue 26: the catalogue over HTTP, and a run of a catalogue robot by name with
/// overrides; unknown names are a 404 or a 422 naming the field.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn catalogue_robots_are_listed_and_run_by_name_with_overrides() {
    let app = spawn_app();
    let list = app.get("/api/robots").await;
    assert_eq!(list.status, 200, "{}", list.text);
    let robots = list.json();
    let burger = robots
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == "turtlebot3-burger")
        .expect("listed")
        .clone();
    assert_eq!(burger["architecture"], "differential");
    assert!(burger["sources"].as_array().unwrap().len() > 5);
    let one = app.get("/api/robots/turtlebot3-burger").await;
    assert_eq!(one.status, 200);
    assert_eq!(one.json(), burger);
    assert_eq!(app.get("/api/robots/no-such-robot").await.status, 404);
    let motors = app.get("/api/motors").await;
    assert_eq!(motors.status, 200);
    assert!(motors.json().as_array().unwrap().len() >= 8);
    assert_eq!(app.get("/api/motors/robotis-xl430-w250").await.status, 200);

    let posted = app
        .post_json(
            "/api/runs",
            &json!({"scenario": "paperB-differential-square", "robot": "turtlebot3-burger",
                    "robot_overrides": {"mass_kg": 1.4}, "sample_hz": 200}),
        )
        .await;
    assert_eq!(posted.status, 202, "{}", posted.text);
    let id = posted.json()["id"].as_str().unwrap().to_string();
    let run: Value =
        serde_json::from_str(&app.wait_finished(&id, Duration::from_secs(60)).await).unwrap();
    assert_eq!(run["status"], "done", "{run}");
    assert_eq!(run["request"]["robot"]["mass_kg"], 1.4);
    assert_eq!(run["request"]["robot"]["name"], "TurtleBot3 Burger");
    assert_eq!(run["summary"]["motors"].as_array().unwrap().len(), 2);
    for (body, path) in [
        (
            json!({"scenario": "paperB-differential-square", "robot": "no-such-robot"}),
            "robot",
        ),
        (
            json!({"scenario": "paperB-differential-square", "robot": {"mass_kg": 2.0,
                "layout": {"type": "skid_rect", "lx_m": 0.1, "ly_m": 0.1, "wheel_radius_m": 0.04},
                "motor": {"catalogue": "nope"}}}),
            "robot.motor.catalogue",
        ),
        (
            json!({"trajectory": {"segments": []}, "robot_overrides": {"mass_kg": 1.0}}),
            "robot_overrides",
        ),
    ] {
        let answer = app.post_json("/api/runs", &body).await;
        assert_eq!(answer.status, 422, "{body}: {}", answer.text);
        assert_eq!(answer.error_path(), path, "{body}: {}", answer.text);
    }
}

/// A CSV series answered with gzip (as httpx and browsers ask for it) is whole: the
/// streamed body used to panic when the compression layer polled it after its end, and
/// the first such answer was cut short.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_csv_series_answered_with_gzip_is_whole() {
    use std::io::Read;
    let app = spawn_app();
    let posted = app
        .post_json(
            "/api/runs",
            &json!({"scenario": "paperC-omni-square", "sample_hz": 200}),
        )
        .await;
    let id = posted.json()["id"].as_str().unwrap().to_string();
    app.wait_finished(&id, Duration::from_secs(60)).await;
    // The first answer of the run's CSV is the streamed one (later ones come from the cache).
    let answer = app
        .client
        .get(app.url(&format!("/api/runs/{id}/series?format=csv")))
        .header("accept-encoding", "gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(answer.status().as_u16(), 200);
    assert_eq!(answer.headers()["content-encoding"], "gzip");
    let bytes = answer.bytes().await.expect("the whole body arrives");
    let plain = app
        .get(&format!("/api/runs/{id}/series?format=csv"))
        .await
        .text;
    let mut text = String::new();
    flate2::read::GzDecoder::new(&bytes[..])
        .read_to_string(&mut text)
        .expect("a complete gzip stream");
    assert_eq!(text, plain);
}
