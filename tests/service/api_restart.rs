//! Restart recovery with the real binary: queue 50 runs, kill -9 the process mid-run,
//! start it again on the same file; all 50 finish with the summaries of a clean run.

use crate::binary;
use crate::common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use binary::ServerProcess;
use common::*;
use serde_json::{Value, json};

/// The binary on a free port, checking the address it prints.
fn start_server(db_url: &str) -> ServerProcess {
    let started = Instant::now();
    let server = ServerProcess::start(db_url, 2, Stdio::null());
    assert!(
        server.base.starts_with("http://127.0.0.1:"),
        "{}",
        server.base
    );
    eprintln!("started in {:?}", started.elapsed());
    server
}

fn body(k: usize) -> Value {
    let scenario = if k % 2 == 0 {
        "paperC-omni-square"
    } else {
        "paperC-mecanum-square"
    };
    json!({"scenario": scenario, "supply_v": 10.0 + (k % 5) as f64, "sample_hz": 250.0, "label": format!("r{k}")})
}

fn expected_summary(k: usize) -> String {
    let b = body(k);
    let mut request = scenario_request(b["scenario"].as_str().unwrap(), 250.0);
    request.supply_v = b["supply_v"].as_f64();
    core_summary(&request)
}

#[tokio::test]
async fn runs_survive_a_kill_9_and_finish_after_the_restart() {
    let dir = tempfile::tempdir().unwrap();
    let db_url = format!("sqlite://{}", dir.path().join("restart.db").display());
    let client = reqwest::Client::new();

    let server = start_server(&db_url);
    let mut ids = Vec::new();
    for k in 0..50 {
        let answer = client
            .post(format!("{}/api/runs", server.base))
            .json(&body(k))
            .send()
            .await
            .unwrap();
        assert_eq!(answer.status().as_u16(), 202);
        let created: Value = answer.json().await.unwrap();
        ids.push(created["id"].as_str().unwrap().to_string());
    }
    // Kill it while runs are running: after a few are done, well before all are.
    let start = Instant::now();
    loop {
        let health: Value = client
            .get(format!("{}/api/health", server.base))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let done = 50
            - health["queue"]["queued"].as_u64().unwrap()
            - health["queue"]["running"].as_u64().unwrap();
        if done >= 3 && health["queue"]["running"].as_u64().unwrap() > 0 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "no progress: {health}"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    server.kill_9();

    let server = start_server(&db_url);
    let app_base = server.base.clone();
    let start = Instant::now();
    let mut summaries = Vec::new();
    for id in &ids {
        loop {
            let text = client
                .get(format!("{app_base}/api/runs/{id}"))
                .send()
                .await
                .unwrap()
                .text()
                .await
                .unwrap();
            let run: Value = serde_json::from_str(&text).unwrap();
            if run["status"] == "done" {
                summaries.push(raw_summary(&text));
                break;
            }
            assert!(
                run["status"] == "queued" || run["status"] == "running",
                "run {id} ended {}",
                run["status"]
            );
            assert!(
                start.elapsed() < Duration::from_secs(120),
                "run {id} never finished"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
    for (k, summary) in summaries.iter().enumerate() {
        assert_eq!(summary, &expected_summary(k), "run {k}");
    }
    // Nothing lost, nothing duplicated.
    let list: Value = client
        .get(format!("{app_base}/api/runs?limit=500"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let mut listed: Vec<String> = list["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap().to_string())
        .collect();
    listed.sort();
    let mut expected = ids.clone();
    expected.sort();
    assert_eq!(listed, expected);
    let retried = list["items"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["attempts"].as_i64() > Some(1))
        .count();
    assert!(retried >= 1, "no run was re-run after the kill");
    drop(server);
}

#[tokio::test]
async fn the_binary_is_ready_quickly_and_answers_health_and_healthcheck() {
    let dir = tempfile::tempdir().unwrap();
    let db_url = format!("sqlite://{}", dir.path().join("fresh.db").display());
    let started = Instant::now();
    let server = start_server(&db_url);
    let health = reqwest::get(format!("{}/api/health", server.base))
        .await
        .unwrap();
    let ready = started.elapsed();
    assert_eq!(health.status().as_u16(), 200);
    eprintln!("start to ready: {ready:?}");
    let addr = server.base.trim_start_matches("http://").to_string();
    let status = Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .args(["healthcheck", "--addr", &addr])
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    drop(server);
    let status = Command::new(env!("CARGO_BIN_EXE_omnisim"))
        .args(["healthcheck", "--addr", &addr, "--timeout-s", "0.5"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .unwrap();
    assert!(!status.success());
}

#[tokio::test]
async fn sigterm_stops_the_server_gracefully_and_keeps_queued_runs() {
    let dir = tempfile::tempdir().unwrap();
    let db_url = format!("sqlite://{}", dir.path().join("term.db").display());
    let client = reqwest::Client::new();
    let server = start_server(&db_url);
    let mut ids = Vec::new();
    for k in 0..10 {
        let created: Value = client
            .post(format!("{}/api/runs", server.base))
            .json(&body(k))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        ids.push(created["id"].as_str().unwrap().to_string());
    }
    let pid = server.child.id().to_string();
    let killed = Command::new("kill").args(["-TERM", &pid]).status().unwrap();
    assert!(killed.success());
    let mut server = server;
    let exit = server.child.wait().unwrap();
    assert!(exit.success(), "{exit:?}");
    let server = start_server(&db_url);
    for id in &ids {
        let start = Instant::now();
        loop {
            let run: Value = client
                .get(format!("{}/api/runs/{id}", server.base))
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if run["status"] == "done" {
                break;
            }
            assert!(start.elapsed() < Duration::from_secs(60), "{run}");
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}
