//! Issue 30 item 6: a 64-byte overwrite inside a stored log passed `quick_check` and was
//! served. Each log's original bytes are stored with their SHA-256 and checked when
//! served: a damaged file is a 500 `stored_file_damaged` naming the experiment, its
//! file and both checksums, never the damaged bytes.

use crate::common;

use common::*;

fn log_text() -> Vec<u8> {
    let mut text = String::from("time_s,M1 [A],M2 [A]\n");
    for k in 0..400 {
        text.push_str(&format!(
            "{},{},{}\n",
            k as f64 * 0.01,
            0.1 + k as f64 * 1e-3,
            0.2
        ));
    }
    text.into_bytes()
}

#[tokio::test]
async fn a_damaged_stored_log_is_reported_not_served() {
    let app = spawn_app();
    let file = log_text();
    let answer = app.upload_multipart("bench.csv", &file, None).await;
    assert_eq!(answer.status, 201, "{}", answer.text);
    let id = answer.json()["id"].as_str().unwrap().to_string();
    // Intact: served byte for byte.
    let served = app.get_bytes(&format!("/api/experiments/{id}/file")).await;
    assert_eq!(served.status, 200);
    assert_eq!(served.body, file);

    // 64 bytes overwritten in the middle of the stored chunk, the size unchanged (what a
    // torn write or a bad sector leaves; SQLite's page checks do not see it).
    let pool = app.pool().await;
    let mut chunk: Vec<u8> = sqlx::query_scalar(
        "SELECT f.data FROM experiment_files f JOIN experiments e ON e.seq = f.experiment_seq \
         WHERE e.id = $1 AND f.idx = 0",
    )
    .bind(&id)
    .fetch_one(&pool)
    .await
    .unwrap();
    for b in &mut chunk[1000..1064] {
        *b = b'9';
    }
    sqlx::query(
        "UPDATE experiment_files SET data = $1 WHERE idx = 0 AND experiment_seq = \
         (SELECT seq FROM experiments WHERE id = $2)",
    )
    .bind(chunk)
    .bind(&id)
    .execute(&pool)
    .await
    .unwrap();
    pool.close().await;

    let answer = app.get(&format!("/api/experiments/{id}/file")).await;
    assert_eq!(answer.status, 500, "{}", answer.text);
    assert_eq!(
        answer.error_code(),
        "stored_file_damaged",
        "{}",
        answer.text
    );
    let error = &answer.json()["error"];
    let message = error["message"].as_str().unwrap();
    assert!(
        message.contains(&id) && message.contains("bench.csv"),
        "{message}"
    );
    assert_eq!(error["details"]["experiment_id"], id.as_str());
    assert_eq!(
        error["details"]["expected_sha256"].as_str().unwrap().len(),
        64,
        "{error}"
    );
    assert_ne!(
        error["details"]["sha256"],
        error["details"]["expected_sha256"]
    );
    assert!(
        !answer.text.contains("9999999999"),
        "the damaged bytes are not served"
    );
    // The rest of the server is unaffected.
    assert_eq!(app.get(&format!("/api/experiments/{id}")).await.status, 200);
}
