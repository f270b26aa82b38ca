//! The cache of rendered run series (issue 3): a cached answer is the rendered one byte
//! for byte, and a run deleted after its series was cached is gone (404), not served
//! from memory.

mod common;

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
