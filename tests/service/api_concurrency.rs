//! 20 clients submit 200 runs at once: each is accepted or told 429, every accepted run
//! finishes, none is lost or duplicated.

use crate::common;

use std::collections::HashSet;
use std::time::{Duration, Instant};

use common::*;
use serde_json::{Value, json};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_hundred_runs_from_twenty_clients_are_accepted_or_refused_and_none_is_lost() {
    let app = spawn_app_with(|c| c.queue_limit = 120);
    let base = app.base.clone();
    let mut clients = Vec::new();
    for c in 0..20 {
        let base = base.clone();
        clients.push(tokio::spawn(async move {
            let client = reqwest::Client::new();
            let sends = (0..10).map(|k| {
                let client = client.clone();
                let base = base.clone();
                async move {
                    let body = json!({"scenario": "paperC-omni-square", "sample_hz": 50.0,
                                      "supply_v": 12.0 + (c * 10 + k) as f64 * 0.01, "label": "burst"});
                    let response = client.post(format!("{base}/api/runs")).json(&body).send().await.unwrap();
                    let status = response.status().as_u16();
                    let retry_after = response.headers().contains_key("retry-after");
                    let body: Value = response.json().await.unwrap();
                    (status, retry_after, body)
                }
            });
            futures_util::future::join_all(sends).await
        }));
    }
    let mut accepted = Vec::new();
    let mut refused = 0;
    for client in clients {
        for (status, retry_after, body) in client.await.unwrap() {
            match status {
                202 => accepted.push(body["id"].as_str().unwrap().to_string()),
                429 => {
                    assert!(retry_after);
                    assert_eq!(body["error"]["code"], "queue_full");
                    refused += 1;
                }
                other => panic!("unexpected {other}: {body}"),
            }
        }
    }
    assert_eq!(accepted.len() + refused, 200);
    assert!(!accepted.is_empty());
    let unique: HashSet<&String> = accepted.iter().collect();
    assert_eq!(unique.len(), accepted.len(), "duplicate ids");

    let start = Instant::now();
    loop {
        let done = app
            .get("/api/runs?label=burst&status=done&limit=500")
            .await
            .json();
        if done["items"].as_array().unwrap().len() == accepted.len() {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "not all accepted runs finished"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let all = app.get("/api/runs?label=burst&limit=500").await.json();
    let listed: HashSet<String> = all["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["id"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(listed, accepted.iter().cloned().collect::<HashSet<_>>());
    for run in all["items"].as_array().unwrap() {
        assert_eq!(run["status"], "done");
        assert_eq!(run["attempts"], 1);
    }
    let health = app.get("/api/health").await.json();
    assert_eq!(health["queue"]["queued"], 0);
    assert_eq!(health["queue"]["running"], 0);
}
