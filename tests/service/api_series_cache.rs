//! The cache of rendered run series (issue 3): a cached answer is the rendered one byte
//! for byte, and a run deleted after its series was cached is gone (404), not served
//! from memory.

use crate::common;

use std::time::Duration;

use common::*;
use serde_json::json;

const WAIT: Duration = Duration::from_secs(60);

#[tokio::test]
async fn a_run_deleted_after_its_series_was_cached_is_not_found() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 100.0}))
        .await;
    app.wait_finished(&id, WAIT).await;
    for query in ["format=csv", "format=json", "format=csv&max_points=50"] {
        let path = format!("/api/runs/{id}/series?{query}");
        let first = app.get_bytes(&path).await;
        assert_eq!(first.status, 200, "{query}");
        let cached = app.get_bytes(&path).await;
        assert_eq!(cached.status, 200, "{query}");
        assert_eq!(cached.body, first.body, "{query}: the cached answer");
        assert_eq!(
            cached.headers["content-type"], first.headers["content-type"],
            "{query}"
        );
    }
    assert_eq!(app.delete(&format!("/api/runs/{id}")).await.status, 204);
    for query in ["format=csv", "format=json", "format=csv&max_points=50"] {
        let answer = app.get(&format!("/api/runs/{id}/series?{query}")).await;
        assert_eq!(answer.status, 404, "{query}: {}", answer.text);
    }
}

/// Zoom windows read a decoded copy kept in memory: a window answered from it equals the
/// same window cut from the whole answer, and a deleted run or log is gone from it too.
#[tokio::test]
async fn zoom_windows_from_the_kept_decoded_series_equal_the_whole_and_go_with_deletion() {
    let app = spawn_app();
    let id = app
        .create_run(&json!({"scenario": "paperC-omni-square", "sample_hz": 200.0}))
        .await;
    app.wait_finished(&id, WAIT).await;
    let whole = app.get(&format!("/api/runs/{id}/series")).await.json();
    let t: Vec<f64> = serde_json::from_value(whole["data"]["t_s"].clone()).unwrap();
    let p: Vec<f64> = serde_json::from_value(whole["data"]["p_w"].clone()).unwrap();
    for _ in 0..2 {
        // The first request decodes and keeps the series, the second reads it kept.
        let window = app
            .get(&format!("/api/runs/{id}/series?from_s=2&to_s=4"))
            .await
            .json();
        let wt: Vec<f64> = serde_json::from_value(window["data"]["t_s"].clone()).unwrap();
        let wp: Vec<f64> = serde_json::from_value(window["data"]["p_w"].clone()).unwrap();
        let inside: Vec<usize> = (0..t.len())
            .filter(|&k| (2.0..=4.0).contains(&t[k]))
            .collect();
        assert_eq!(wt, inside.iter().map(|&k| t[k]).collect::<Vec<_>>());
        assert_eq!(wp, inside.iter().map(|&k| p[k]).collect::<Vec<_>>());
    }
    assert_eq!(app.delete(&format!("/api/runs/{id}")).await.status, 204);
    let gone = app
        .get(&format!("/api/runs/{id}/series?from_s=2&to_s=4"))
        .await;
    assert_eq!(gone.status, 404, "{}", gone.text);

    let log = "time_s,M1 [A]\n0,1\n1,2\n2,3\n3,4\n";
    let upload = app.upload_csv(log.as_bytes(), "").await;
    assert_eq!(upload.status, 201, "{}", upload.text);
    let exp = upload.json()["id"].as_str().unwrap().to_string();
    for _ in 0..2 {
        let window = app
            .get(&format!("/api/experiments/{exp}/series?from_s=1&to_s=2"))
            .await
            .json();
        assert_eq!(window["data"]["t_s"], json!([1.0, 2.0]));
        assert_eq!(window["data"]["M1_a"], json!([2.0, 3.0]));
    }
    assert_eq!(
        app.delete(&format!("/api/experiments/{exp}")).await.status,
        204
    );
    let gone = app
        .get(&format!("/api/experiments/{exp}/series?from_s=1&to_s=2"))
        .await;
    assert_eq!(gone.status, 404, "{}", gone.text);
}

/// Deleting a comparison deletes its runs (a cascade in the database): their series,
/// cached or just computed, are gone with them.
#[tokio::test]
async fn the_runs_of_a_deleted_comparison_are_not_served_from_memory() {
    let app = spawn_app();
    let answer = app
        .post_json(
            "/api/comparisons",
            &json!({"scenario": "paperC-omni-square",
                    "robots": ["paperC-omni-square", "paperC-mecanum-square"],
                    "sample_hz": 100.0}),
        )
        .await;
    assert_eq!(answer.status, 202, "{}", answer.text);
    let created = answer.json();
    let comparison = created["id"].as_str().unwrap().to_string();
    let runs: Vec<String> = serde_json::from_value(created["runs"].clone()).unwrap();
    for id in &runs {
        app.wait_finished(id, WAIT).await;
    }
    // The first run's answers are cached; the second's series is only what its worker kept.
    for query in ["format=csv", "format=json", "from_s=1&to_s=2"] {
        let path = format!("/api/runs/{}/series?{query}", runs[0]);
        assert_eq!(app.get_bytes(&path).await.status, 200, "{query}");
    }
    assert_eq!(
        app.delete(&format!("/api/comparisons/{comparison}"))
            .await
            .status,
        204
    );
    for id in &runs {
        assert_eq!(app.get(&format!("/api/runs/{id}")).await.status, 404);
        for query in ["format=csv", "format=json", "from_s=1&to_s=2"] {
            let answer = app.get(&format!("/api/runs/{id}/series?{query}")).await;
            assert_eq!(answer.status, 404, "{id} {query}: {}", answer.text);
        }
    }
}
