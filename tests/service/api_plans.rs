//! Stored energy-optimal plans over HTTP (issue 27 items 4 and 5, API.md "Energy-optimal
//! motion"): the list, the per-motor profiles of the plan and of its baseline, progress as
//! Server-Sent Events, and `DELETE`, which stops a running optimiser at once (a cancel was
//! only seen at the end of the front before) and deletes an ended plan.

use crate::common;

use std::time::{Duration, Instant};

use common::*;
use serde_json::{Value, json};

fn small_plan(time_s: f64) -> Value {
    json!({"scenario": "paperC-mecanum-square", "time_s": time_s, "front": {"points": 4},
           "sample_hz": 100, "dynamic_check": false})
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// ∫ Σ_k p_k dt by the trapezoidal rule over a profile's (thinned) samples.
fn energy_of(profile: &Value) -> f64 {
    let t = numbers(&profile["t_s"]);
    profile["power_w"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let p = numbers(p);
            (1..t.len())
                .map(|i| 0.5 * (p[i - 1] + p[i]) * (t[i] - t[i - 1]))
                .sum::<f64>()
        })
        .sum()
}

async fn wait_status(app: &TestApp, id: &str, timeout: Duration, want: &[&str]) -> Value {
    let start = Instant::now();
    loop {
        let v = app.get(&format!("/api/plans/energy/{id}")).await.json();
        if want.contains(&v["status"].as_str().unwrap_or("")) {
            return v;
        }
        assert!(start.elapsed() < timeout, "still {v} after {timeout:?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

/// The list shows every stored plan newest first with its figures, pages by cursor, and a
/// bad `limit` is a 400 naming it. Each plan carries both profiles per motor, and their
/// power integrates to the energies the plan reports.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stored_plans_are_listed_with_their_figures_and_profiles() {
    let app = spawn_app();
    let empty = app.get("/api/plans/energy").await;
    assert_eq!(empty.status, 200, "{}", empty.text);
    assert_eq!(empty.json()["items"], json!([]));
    let mut plans = Vec::new();
    for t in [12.0, 13.0] {
        let answer = app.post_json("/api/plans/energy", &small_plan(t)).await;
        assert_eq!(answer.status, 201, "{}", answer.text);
        plans.push(answer.json());
    }
    let page = app.get("/api/plans/energy").await.json();
    let items = page["items"].as_array().unwrap();
    assert_eq!(items.len(), 2, "{page}");
    assert_eq!(page["next_cursor"], Value::Null);
    // Newest first.
    for (item, plan) in items.iter().zip(plans.iter().rev()) {
        assert_eq!(item["id"], plan["id"]);
        assert_eq!(item["status"], "done");
        assert_eq!(item["energy_j"], plan["energy_j"]);
        assert_eq!(item["time_s"], plan["time_s"]);
        assert_eq!(item["t_star_s"], plan["t_star_s"]);
        assert_eq!(item["saving_pct"], plan["saving_pct"]);
        assert_eq!(item["segments"], 4);
        assert!(item["robot"].as_str().unwrap().contains("ecanum"), "{item}");
    }
    assert_eq!(items[0]["requested_time_s"], 13.0);
    // One path: one key; the robot and the settings to run the profile come with the plan.
    assert_eq!(items[0]["path_key"], items[1]["path_key"]);
    assert_eq!(items[0]["path_key"].as_str().unwrap().len(), 16);
    assert!(plans[0]["robot"]["name"].is_string());
    assert_eq!(plans[0]["sample_hz"], 100.0);
    let first = app.get("/api/plans/energy?limit=1").await.json();
    assert_eq!(first["items"][0]["id"], plans[1]["id"]);
    let cursor = first["next_cursor"]
        .as_str()
        .expect("a next cursor")
        .to_string();
    let second = app
        .get(&format!("/api/plans/energy?limit=1&cursor={cursor}"))
        .await
        .json();
    assert_eq!(second["items"][0]["id"], plans[0]["id"]);
    assert_eq!(second["next_cursor"], Value::Null);
    let bad = app.get("/api/plans/energy?limit=0").await;
    assert_eq!(bad.status, 400, "{}", bad.text);
    assert_eq!(bad.error_path(), "limit");

    // The profiles: every motor's current and power on both, over the same time, the
    // speed within the limit, the path's end reached by both, and the power integrating to
    // the reported energies (the thinned samples' trapezoids: within 2 %).
    let plan = &plans[0];
    let profiles = &plan["profiles"];
    assert_eq!(
        profiles["motors"].as_array().unwrap().len(),
        4,
        "{profiles}"
    );
    for (name, energy) in [
        ("plan", f(&plan["energy_j"])),
        ("baseline", f(&plan["baseline"]["energy_j"])),
    ] {
        let p = &profiles[name];
        let t = numbers(&p["t_s"]);
        assert!(
            t.len() > 100 && t.len() <= 600,
            "{name}: {} samples",
            t.len()
        );
        assert!((t[t.len() - 1] - f(&plan["time_s"])).abs() < 1e-6, "{name}");
        for col in ["current_a", "power_w"] {
            let cols = p[col].as_array().unwrap();
            assert_eq!(cols.len(), 4);
            assert!(cols.iter().all(|c| numbers(c).len() == t.len()));
        }
        let v = numbers(&p["speed_m_s"]);
        assert!(v.iter().all(|&v| v <= 0.5 + 1e-9), "{name}: over v_max");
        assert!(v.iter().any(|&v| v > 0.1), "{name}: never moves");
        let (x, y) = (numbers(&p["x_m"]), numbers(&p["y_m"]));
        assert!(x.iter().cloned().fold(f64::MIN, f64::max) > 0.99, "{name}");
        assert!(y.iter().cloned().fold(f64::MIN, f64::max) > 0.99, "{name}");
        assert!(x[x.len() - 1].abs() < 1e-6 && y[y.len() - 1].abs() < 1e-6);
        let integrated = energy_of(p);
        assert!(
            (integrated - energy).abs() <= 0.02 * energy,
            "{name}: ∫p dt {integrated} J vs {energy} J"
        );
    }
}

/// A queued plan's events: progress first, then `done` carrying the plan as `GET` has it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plan_streams_its_progress_then_the_plan() {
    let app = spawn_app();
    let queued = app
        .post_json("/api/plans/energy?wait=false", &small_plan(12.0))
        .await;
    assert_eq!(queued.status, 202, "{}", queued.text);
    let id = queued.json()["id"].as_str().unwrap().to_string();
    let events = app.get(&format!("/api/plans/energy/{id}/events")).await;
    assert_eq!(events.status, 200);
    assert!(
        events.headers["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/event-stream")
    );
    let text = &events.text;
    let progress = text.find("event: progress").expect("a progress event");
    let done = text.find("event: done").expect("a done event");
    assert!(progress < done, "{text}");
    let data: Value = text[done..]
        .lines()
        .find_map(|l| l.strip_prefix("data: "))
        .map(|d| serde_json::from_str(d).unwrap())
        .unwrap();
    let stored = app.get(&format!("/api/plans/energy/{id}")).await.json();
    assert_eq!(data["energy_j"], stored["energy_j"]);
    assert_eq!(data["id"], id.as_str());
    // An ended plan streams its end at once; an unknown one is a 404.
    let again = app.get(&format!("/api/plans/energy/{id}/events")).await;
    assert!(again.text.contains("event: done"));
    let unknown = app.get("/api/plans/energy/nope/events").await;
    assert_eq!(unknown.status, 404);
}

/// A long front (200 points at 1 kHz on the square, dynamic check on) is cancelled by
/// `DELETE` while it runs: the optimiser stops within about a second, so the next plan
/// is not held up behind it (the runner runs one job at a time). Then `DELETE` of the
/// ended plan deletes it.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn delete_stops_a_running_plan_at_once_and_deletes_an_ended_one() {
    let app = spawn_app();
    // How long a small plan takes on its own here.
    let started = Instant::now();
    let alone = app.post_json("/api/plans/energy", &small_plan(12.0)).await;
    assert_eq!(alone.status, 201, "{}", alone.text);
    let alone_s = started.elapsed().as_secs_f64();

    let heavy = json!({"scenario": "paperC-omni-square", "front": {"points": 200},
                       "sample_hz": 1000});
    let queued = app.post_json("/api/plans/energy?wait=false", &heavy).await;
    assert_eq!(queued.status, 202, "{}", queued.text);
    let id = queued.json()["id"].as_str().unwrap().to_string();
    wait_status(&app, &id, Duration::from_secs(60), &["running"]).await;
    // Let it get into the front.
    tokio::time::sleep(Duration::from_millis(300)).await;
    let cancelled = app.delete(&format!("/api/plans/energy/{id}")).await;
    assert_eq!(cancelled.status, 202, "{}", cancelled.text);
    assert_eq!(cancelled.json()["status"], "cancelled");
    let started = Instant::now();
    let next = app.post_json("/api/plans/energy", &small_plan(12.0)).await;
    let next_s = started.elapsed().as_secs_f64();
    assert_eq!(next.status, 201, "{}", next.text);
    assert!(
        next_s <= alone_s + 1.5,
        "the next plan took {next_s:.2} s (alone {alone_s:.2} s): the cancelled one kept the runner"
    );
    let view = app.get(&format!("/api/plans/energy/{id}")).await.json();
    assert_eq!(view["status"], "cancelled", "{view}");
    let listed = app.get("/api/plans/energy").await.json();
    assert!(
        listed["items"]
            .as_array()
            .unwrap()
            .iter()
            .any(|i| i["id"] == id.as_str() && i["status"] == "cancelled")
    );

    // Ended: deleted, with its answer; then gone.
    let done_id = next.json()["id"].as_str().unwrap().to_string();
    let deleted = app.delete(&format!("/api/plans/energy/{done_id}")).await;
    assert_eq!(deleted.status, 204, "{}", deleted.text);
    assert_eq!(
        app.get(&format!("/api/plans/energy/{done_id}"))
            .await
            .status,
        404
    );
    assert_eq!(
        app.delete(&format!("/api/plans/energy/{done_id}"))
            .await
            .status,
        404
    );
    assert_eq!(
        app.delete(&format!("/api/plans/energy/{id}")).await.status,
        204
    );
}
