//! Several omnisim instances on one PostgreSQL store (issue 18 items 2 and 4): the real
//! binary, twice, on a fresh database of the test cluster (`OMNISIM_TEST_PG`, which
//! scripts/test.sh starts). Every run submitted to either is computed exactly once; a run
//! whose instance is killed is taken over by the other once its lease runs out; SSE on one
//! instance follows a run the other computes; a sweep's runs spread over both.

use crate::binary;
use crate::common::pg;

use std::process::Stdio;
use std::time::{Duration, Instant};

use binary::ServerProcess;
use serde_json::{Value, json};

/// The test cluster. The tests are `#[ignore]`d without one: `scripts/test.sh` starts a
/// cluster and runs them with `--run-ignored all`; by hand, give `OMNISIM_TEST_PG` and
/// `--include-ignored` (issue 28: a test that returns early passes without checking).
fn cluster() -> String {
    pg::cluster_url()
        .expect("no PostgreSQL test cluster: set OMNISIM_TEST_PG (scripts/test.sh starts one)")
}

async fn pool(url: &str) -> sqlx::AnyPool {
    sqlx::any::install_default_drivers();
    sqlx::AnyPool::connect(url)
        .await
        .expect("the test opens the store")
}

async fn post(client: &reqwest::Client, base: &str, path: &str, body: &Value) -> (u16, Value) {
    let r = client
        .post(format!("{base}{path}"))
        .json(body)
        .send()
        .await
        .expect("POST");
    let status = r.status().as_u16();
    (status, r.json().await.expect("JSON"))
}

async fn get(client: &reqwest::Client, base: &str, path: &str) -> Value {
    client
        .get(format!("{base}{path}"))
        .send()
        .await
        .expect("GET")
        .json()
        .await
        .expect("JSON")
}

/// A run that takes a while: 60 s of driving and holding at 5 kHz.
fn long_run() -> Value {
    json!({
        "robot": {
            "name": "inline mecanum",
            "mass_kg": 23.0,
            "size_m": {"length_m": 0.493, "width_m": 0.454},
            "layout": {"type": "mecanum_rect", "lx_m": 0.19, "ly_m": 0.2, "wheel_radius_m": 0.05},
            "friction": {"mu_rolling": 0.05, "mu_sliding": 0.3, "mu_roller": 0.03},
            "motor": {"kt_nm_per_a": 0.573, "resistance_ohm": 0.94, "no_load_current_a": 0.1},
            "supply_v": 12.0
        },
        "trajectory": {
            "mode": "omni",
            "limits": {"v_max_m_s": 0.5, "a_max_m_s2": 1.0},
            "segments": [{"type": "line", "dx_m": 0.5, "dy_m": 0.0},
                         {"type": "hold", "duration_s": 60.0}]
        },
        "sample_hz": 5000.0
    })
}

/// Waits until `sql` (one i64) gives `want`, or panics after `timeout`.
async fn wait_count(pool: &sqlx::AnyPool, sql: &'static str, want: i64, timeout: Duration) {
    let start = Instant::now();
    loop {
        let n: i64 = sqlx::query_scalar(sql).fetch_one(pool).await.unwrap();
        if n == want {
            return;
        }
        assert!(
            start.elapsed() < timeout,
            "{sql}: {n}, not {want}, after {timeout:?}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

#[tokio::test]
#[ignore = "needs a PostgreSQL test cluster (OMNISIM_TEST_PG); scripts/test.sh runs it"]
async fn runs_submitted_to_two_instances_all_finish_exactly_once() {
    let cluster = cluster();
    let db = pg::TempDatabase::create(&cluster);
    let a = ServerProcess::start(&db.url, 1, Stdio::inherit());
    let b = ServerProcess::start(&db.url, 1, Stdio::inherit());
    let client = reqwest::Client::new();
    let mut ids = Vec::new();
    for k in 0..500 {
        let base = if k % 2 == 0 { &a.base } else { &b.base };
        let body = json!({"scenario": "paperC-omni-square", "sample_hz": 10.0 + (k % 7) as f64});
        let (status, created) = post(&client, base, "/api/runs", &body).await;
        assert_eq!(status, 202, "{created}");
        ids.push(created["id"].as_str().unwrap().to_string());
    }
    let store = pool(&db.url).await;
    wait_count(
        &store,
        "SELECT COUNT(*) FROM runs WHERE status = 'done'",
        500,
        Duration::from_secs(240),
    )
    .await;
    // Exactly once: one claim each, one set of series each, and nothing else in the table.
    let total: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM runs")
        .fetch_one(&store)
        .await
        .unwrap();
    assert_eq!(total, 500);
    let claims: Vec<i64> = sqlx::query_scalar("SELECT attempts FROM runs")
        .fetch_all(&store)
        .await
        .unwrap();
    assert!(claims.iter().all(|&n| n == 1), "{claims:?}");
    let channel_sets: Vec<i64> = sqlx::query_scalar(
        "SELECT COUNT(DISTINCT s.idx) * 1000000 + COUNT(*) FROM runs r \
         JOIN run_series s ON s.run_seq = r.seq GROUP BY r.seq",
    )
    .fetch_all(&store)
    .await
    .unwrap();
    assert_eq!(channel_sets.len(), 500);
    assert!(
        channel_sets.iter().all(|&v| v / 1_000_000 == v % 1_000_000),
        "a channel stored twice"
    );
    // Both instances computed: each holder took a share.
    let per_holder: Vec<i64> =
        sqlx::query_scalar("SELECT COUNT(*) FROM runs GROUP BY leased_by ORDER BY 1")
            .fetch_all(&store)
            .await
            .unwrap();
    assert_eq!(per_holder.len(), 2, "{per_holder:?}");
    assert!(per_holder[0] >= 50, "{per_holder:?}");
    // Either instance answers for any run.
    for id in [&ids[0], &ids[1], &ids[499]] {
        for base in [&a.base, &b.base] {
            let run = get(&client, base, &format!("/api/runs/{id}")).await;
            assert_eq!(run["status"], "done", "{run}");
        }
    }
    store.close().await;
}

#[tokio::test]
#[ignore = "needs a PostgreSQL test cluster (OMNISIM_TEST_PG); scripts/test.sh runs it"]
async fn a_run_of_an_instance_killed_mid_run_is_taken_over_after_its_lease() {
    let cluster = cluster();
    let db = pg::TempDatabase::create(&cluster);
    let lease = ["--lease-s", "1"];
    let a = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &lease);
    let client = reqwest::Client::new();
    let (status, created) = post(&client, &a.base, "/api/runs", &long_run()).await;
    assert_eq!(status, 202, "{created}");
    let long_id = created["id"].as_str().unwrap().to_string();
    // Two short runs queued behind it: accepted, so they must not be lost either.
    let mut short = Vec::new();
    for _ in 0..2 {
        let body = json!({"scenario": "paperC-omni-square", "sample_hz": 20.0});
        let (status, created) = post(&client, &a.base, "/api/runs", &body).await;
        assert_eq!(status, 202);
        short.push(created["id"].as_str().unwrap().to_string());
    }
    let start = Instant::now();
    loop {
        let run = get(&client, &a.base, &format!("/api/runs/{long_id}")).await;
        if run["status"] == "running" {
            break;
        }
        assert_eq!(run["status"], "queued", "{run}");
        assert!(start.elapsed() < Duration::from_secs(30));
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    a.kill_9();
    let b = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &lease);
    for id in short.iter().chain([&long_id]) {
        let start = Instant::now();
        loop {
            let run = get(&client, &b.base, &format!("/api/runs/{id}")).await;
            if run["status"] == "done" {
                break;
            }
            assert!(
                run["status"] == "queued" || run["status"] == "running",
                "{run}"
            );
            assert!(start.elapsed() < Duration::from_secs(180), "{run}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }
    let store = pool(&db.url).await;
    let attempts: i64 = sqlx::query_scalar("SELECT attempts FROM runs WHERE id = $1")
        .bind(&long_id)
        .fetch_one(&store)
        .await
        .unwrap();
    assert_eq!(
        attempts, 2,
        "claimed by the killed instance, then by the other"
    );
    store.close().await;
}

#[tokio::test]
#[ignore = "needs a PostgreSQL test cluster (OMNISIM_TEST_PG); scripts/test.sh runs it"]
async fn a_run_whose_instances_keep_dying_fails_at_the_attempt_limit_with_a_clear_error() {
    let cluster = cluster();
    let db = pg::TempDatabase::create(&cluster);
    let flags = ["--lease-s", "1", "--max-attempts", "2"];
    let client = reqwest::Client::new();
    let mut id = String::new();
    for attempt in 1..=2 {
        let a = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &flags);
        if attempt == 1 {
            let (status, created) = post(&client, &a.base, "/api/runs", &long_run()).await;
            assert_eq!(status, 202);
            id = created["id"].as_str().unwrap().to_string();
        }
        let start = Instant::now();
        loop {
            let run = get(&client, &a.base, &format!("/api/runs/{id}")).await;
            if run["status"] == "running" && run["attempts"].as_i64().unwrap_or(attempt) >= attempt
            {
                break;
            }
            assert!(start.elapsed() < Duration::from_secs(30), "{run}");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        a.kill_9();
    }
    // A third instance with no workers: its ticker still takes back expired leases.
    let c = ServerProcess::start_with(&db.url, 0, Stdio::inherit(), &flags);
    let start = Instant::now();
    let run = loop {
        let run = get(&client, &c.base, &format!("/api/runs/{id}")).await;
        if run["status"] != "running" {
            break run;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "{run}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert_eq!(run["status"], "failed", "{run}");
    assert_eq!(run["error"]["code"], "worker_lost", "{run}");
    assert!(
        run["error"]["message"]
            .as_str()
            .unwrap()
            .contains("claimed 2 times"),
        "{run}"
    );
}

#[tokio::test]
#[ignore = "needs a PostgreSQL test cluster (OMNISIM_TEST_PG); scripts/test.sh runs it"]
async fn sse_on_one_instance_follows_a_run_the_other_computes() {
    let cluster = cluster();
    let db = pg::TempDatabase::create(&cluster);
    // A computes nothing (no workers): whatever progress its stream shows, B computed.
    let a = ServerProcess::start(&db.url, 0, Stdio::inherit());
    let b = ServerProcess::start(&db.url, 1, Stdio::inherit());
    let client = reqwest::Client::new();
    let (status, created) = post(&client, &a.base, "/api/runs", &long_run()).await;
    assert_eq!(status, 202);
    let id = created["id"].as_str().unwrap();
    let text = tokio::time::timeout(
        Duration::from_secs(180),
        client
            .get(format!("{}/api/runs/{id}/events", a.base))
            .send()
            .await
            .expect("the stream opens")
            .text(),
    )
    .await
    .expect("the stream ends")
    .expect("a body");
    let lines: Vec<&str> = text.lines().collect();
    let progress: Vec<f64> = lines
        .windows(2)
        .filter(|w| w[0] == "event: progress")
        .filter_map(|w| w[1].strip_prefix("data: "))
        .map(|d| {
            serde_json::from_str::<Value>(d).unwrap()["progress"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert!(
        progress.iter().any(|&p| p > 0.0 && p < 1.0),
        "no progress of the run in A's stream: {text}"
    );
    assert!(progress.windows(2).all(|w| w[0] <= w[1]), "{progress:?}");
    let last = lines
        .iter()
        .rposition(|l| l.starts_with("event: "))
        .unwrap();
    assert_eq!(lines[last], "event: done", "{text}");
    let done: Value =
        serde_json::from_str(lines[last + 1].strip_prefix("data: ").unwrap()).unwrap();
    assert_eq!(done["status"], "done");
    drop(b);
}

#[tokio::test]
#[ignore = "needs a PostgreSQL test cluster (OMNISIM_TEST_PG); scripts/test.sh runs it"]
async fn a_sweep_spreads_over_both_instances_workers() {
    let cluster = cluster();
    let db = pg::TempDatabase::create(&cluster);
    let a = ServerProcess::start(&db.url, 1, Stdio::inherit());
    let b = ServerProcess::start(&db.url, 1, Stdio::inherit());
    let client = reqwest::Client::new();
    let masses: Vec<f64> = (0..200).map(|k| 15.0 + 0.1 * k as f64).collect();
    let body = json!({"base": {"scenario": "paperC-omni-square", "sample_hz": 50.0},
                      "grid": {"robot.mass_kg": masses}});
    let (status, created) = post(&client, &a.base, "/api/sweeps", &body).await;
    assert_eq!(status, 202, "{created}");
    let id = created["id"].as_str().unwrap();
    let start = Instant::now();
    loop {
        // Progress of the whole sweep, from either instance.
        let sweep = get(&client, &b.base, &format!("/api/sweeps/{id}")).await;
        if sweep["status"] == "done" {
            assert_eq!(sweep["done"], 200, "{sweep}");
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(240), "{sweep}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let store = pool(&db.url).await;
    let per_holder: Vec<i64> = sqlx::query_scalar(
        "SELECT COUNT(*) FROM runs WHERE sweep_id = $1 AND status = 'done' \
         GROUP BY leased_by ORDER BY 1",
    )
    .bind(id)
    .fetch_all(&store)
    .await
    .unwrap();
    assert_eq!(per_holder.len(), 2, "{per_holder:?}");
    assert_eq!(per_holder.iter().sum::<i64>(), 200);
    assert!(
        per_holder[0] >= 20,
        "one instance took almost all: {per_holder:?}"
    );
    store.close().await;
}

/// Issue 31 item 1: an instance killed while it holds batches of a summary-only sweep's
/// runs (claimed in one statement, leased together): once their leases run out the other
/// instance runs them again, and every run ends done exactly once.
#[tokio::test]
#[ignore = "needs a PostgreSQL test cluster (OMNISIM_TEST_PG); scripts/test.sh runs it"]
async fn a_batch_of_sweep_runs_of_a_killed_instance_is_taken_over_after_its_leases() {
    let cluster = cluster();
    let db = pg::TempDatabase::create(&cluster);
    let lease = ["--lease-s", "1"];
    let a = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &lease);
    let client = reqwest::Client::new();
    let masses: Vec<f64> = (0..400).map(|k| 20.0 + 0.01 * k as f64).collect();
    let body = json!({"base": {"scenario": "paperC-omni-square", "sample_hz": 200.0},
                      "grid": {"robot.mass_kg": masses}});
    let (status, created) = post(&client, &a.base, "/api/sweeps", &body).await;
    assert_eq!(status, 202, "{created}");
    let id = created["id"].as_str().unwrap().to_string();
    let path = format!("/api/sweeps/{id}?rows=false");
    let start = Instant::now();
    loop {
        let s = get(&client, &a.base, &path).await;
        // More runs `running` than the worker's two loops hold one at a time: a batch.
        if s["done"].as_i64().unwrap() >= 20 && s["running"].as_i64().unwrap() >= 3 {
            assert!(s["queued"].as_i64().unwrap() > 0, "finished: {s}");
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "no batch: {s}");
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    a.kill_9();
    let b = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &lease);
    let start = Instant::now();
    loop {
        let s = get(&client, &b.base, &path).await;
        if s["status"] == "done" {
            assert_eq!(s["done"], 400, "{s}");
            break;
        }
        assert!(start.elapsed() < Duration::from_secs(180), "{s}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let store = pool(&db.url).await;
    let rerun: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM runs WHERE sweep_id = $1 AND status = 'done' AND attempts = 2",
    )
    .bind(&id)
    .fetch_one(&store)
    .await
    .unwrap();
    assert!(
        rerun >= 2,
        "the killed instance's batch was not run again: {rerun}"
    );
    store.close().await;
}

/// Minutes of dynamic simulation on the long-work thread: three motions at 16 voltages.
fn heavy_voltage_sweep() -> Value {
    let voltages: Vec<f64> = (0..16).map(|k| 6.0 + 0.5 * k as f64).collect();
    json!({
        "scenarios": ["paperA-mecanum-forward", "paperA-mecanum-lateral", "paperA-mecanum-rotation"],
        "voltages_v": voltages
    })
}

/// A small fit: one published-means case, one parameter. It waits on the long-work
/// thread behind a running voltage sweep, so it cannot end while the sweep runs.
fn small_calibration() -> Value {
    json!({
        "friction": "contact",
        "objective": "means",
        "cases": [{"robot": "paperC-omni-square", "sample_hz": 50.0,
                   "measured": {"mean_abs_current_a": [0.58, 0.50, 0.48, 0.60], "uncertainty_a": 0.0108}}],
        "parameters": [{"path": "friction.mu_roller", "min": 0.0, "max": 0.3, "start": 0.04}]
    })
}

/// Polls `base + path` until `done(view)` holds, or panics after `timeout`.
async fn wait_view(
    client: &reqwest::Client,
    base: &str,
    path: &str,
    timeout: Duration,
    done: impl Fn(&Value) -> bool,
) -> Value {
    let start = Instant::now();
    loop {
        let view = get(client, base, path).await;
        if done(&view) {
            return view;
        }
        assert!(
            start.elapsed() < timeout,
            "{path} after {timeout:?}: {view}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

/// Queues a heavy voltage sweep on `base` and waits until it runs there, then queues a
/// calibration behind it on the same instance: `(sweep id, calibration id)`.
async fn sweep_then_fit(client: &reqwest::Client, base: &str) -> (String, String) {
    let (status, sweep) = post(
        client,
        base,
        "/api/voltage-sweeps?wait=false",
        &heavy_voltage_sweep(),
    )
    .await;
    assert_eq!(status, 202, "{sweep}");
    let sweep_id = sweep["id"].as_str().unwrap().to_string();
    let path = format!("/api/voltage-sweeps/{sweep_id}");
    wait_view(client, base, &path, Duration::from_secs(60), |v| {
        v["status"] == "running"
    })
    .await;
    let (status, fit) = post(client, base, "/api/calibrations", &small_calibration()).await;
    assert_eq!(status, 202, "{fit}");
    (sweep_id, fit["id"].as_str().unwrap().to_string())
}

async fn attempts_of(store: &sqlx::AnyPool, table: &'static str, id: &str) -> i64 {
    let sql = match table {
        "long_jobs" => "SELECT attempts FROM long_jobs WHERE id = $1",
        _ => "SELECT attempts FROM calibrations WHERE id = $1",
    };
    sqlx::query_scalar(sql)
        .bind(id)
        .fetch_one(store)
        .await
        .unwrap()
}

/// Long jobs and calibrations have leases like runs (issue 16 item 5, issue 18 item 2):
/// another instance shows a calibration the first is fitting as it is (not as
/// interrupted), and when the first is killed the other takes over both the voltage sweep
/// it was running and the calibration it held, once their leases run out.
#[tokio::test]
#[ignore = "needs a PostgreSQL test cluster (OMNISIM_TEST_PG); scripts/test.sh runs it"]
async fn long_jobs_and_calibrations_of_a_killed_instance_are_taken_over() {
    let cluster = cluster();
    let db = pg::TempDatabase::create(&cluster);
    let lease = ["--lease-s", "1"];
    let a = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &lease);
    let client = reqwest::Client::new();
    let (sweep_id, fit_id) = sweep_then_fit(&client, &a.base).await;
    let sweep_path = format!("/api/voltage-sweeps/{sweep_id}");
    let fit_path = format!("/api/calibrations/{fit_id}");
    let store = pool(&db.url).await;
    let start = Instant::now();
    while attempts_of(&store, "calibrations", &fit_id).await < 1 {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the fit never started"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }

    // Seen from a second instance, the fit is running, and stays so.
    let b = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &lease);
    for _ in 0..3 {
        let seen = get(&client, &b.base, &fit_path).await;
        assert_eq!(seen["status"], "running", "{seen}");
        tokio::time::sleep(Duration::from_millis(300)).await;
    }

    a.kill_9();
    // The sweep is taken over (a second claim, by b) ...
    let start = Instant::now();
    while attempts_of(&store, "long_jobs", &sweep_id).await < 2 {
        let v = get(&client, &b.base, &sweep_path).await;
        assert!(
            ["running", "queued"].contains(&v["status"].as_str().unwrap()),
            "{v}"
        );
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "not taken over: {v}"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    wait_view(
        &client,
        &b.base,
        &sweep_path,
        Duration::from_secs(60),
        |v| v["status"] == "running",
    )
    .await;
    // ... and cancelled there, which frees b's long-work thread for the fit.
    let (status, cancelled) = post(
        &client,
        &b.base,
        &format!("{sweep_path}/cancel"),
        &json!({}),
    )
    .await;
    assert_eq!(status, 202, "{cancelled}");
    let done = wait_view(&client, &b.base, &fit_path, Duration::from_secs(300), |v| {
        !["queued", "running"].contains(&v["status"].as_str().unwrap())
    })
    .await;
    assert_eq!(done["status"], "done", "{done}");
    assert_eq!(done["parameters"].as_array().unwrap().len(), 1, "{done}");
    assert_eq!(
        attempts_of(&store, "calibrations", &fit_id).await,
        2,
        "started by the killed instance, then by the other"
    );
    store.close().await;
}

/// A cancel sent to one instance stops the long job and the calibration another
/// instance is computing: that instance's next lease renewal finds them ended, and its
/// long-work thread is free again (a small plan it alone can run then finishes, though
/// the cancelled sweep had minutes of work left).
#[tokio::test]
#[ignore = "needs a PostgreSQL test cluster (OMNISIM_TEST_PG); scripts/test.sh runs it"]
async fn a_cancel_on_one_instance_stops_the_long_work_of_the_other() {
    let cluster = cluster();
    let db = pg::TempDatabase::create(&cluster);
    let lease = ["--lease-s", "1"];
    let a = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &lease);
    let client = reqwest::Client::new();
    let (sweep_id, fit_id) = sweep_then_fit(&client, &a.base).await;
    let sweep_path = format!("/api/voltage-sweeps/{sweep_id}");
    let fit_path = format!("/api/calibrations/{fit_id}");

    let b = ServerProcess::start_with(&db.url, 1, Stdio::inherit(), &lease);
    let (status, view) = post(&client, &b.base, &format!("{fit_path}/cancel"), &json!({})).await;
    assert_eq!(status, 202, "{view}");
    let (status, view) = post(
        &client,
        &b.base,
        &format!("{sweep_path}/cancel"),
        &json!({}),
    )
    .await;
    assert_eq!(status, 202, "{view}");
    b.kill_9();

    // Only a is left: its long-work thread must be free for a small plan.
    let plan =
        json!({"scenario": "paperB-mecanum-square-omni", "precision": 0.5, "maneuverability": 0.8});
    let response = client
        .post(format!("{}/api/mode-plans", a.base))
        .json(&plan)
        .timeout(Duration::from_secs(90))
        .send()
        .await
        .expect("the plan is answered while the cancelled sweep would still run");
    assert_eq!(response.status().as_u16(), 201);
    let swept = get(&client, &a.base, &sweep_path).await;
    assert_eq!(swept["status"], "cancelled", "{swept}");
    let fitted = get(&client, &a.base, &fit_path).await;
    assert_eq!(fitted["status"], "cancelled", "{fitted}");
    assert!(
        fitted["parameters"].is_null(),
        "a cancelled fit stores no result: {fitted}"
    );
    let store = pool(&db.url).await;
    let stored: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM voltage_sweeps")
        .fetch_one(&store)
        .await
        .unwrap();
    assert_eq!(stored, 0, "the cancelled sweep is not stored");
    store.close().await;
}
