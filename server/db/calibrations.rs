//! The `calibrations` table (issue 14): one row per fit, its request, progress and result.

use sqlx::FromRow;

use super::{Pool, now};

#[derive(Debug, Clone, FromRow)]
pub struct CalibrationRow {
    pub id: String,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub status: String,
    pub label: Option<String>,
    pub request: String,
    pub progress: Option<String>,
    pub result: Option<String>,
    pub error: Option<String>,
}

pub async fn insert(pool: &Pool, id: &str, label: Option<&str>, request: &str) -> sqlx::Result<()> {
    sqlx::query(
        "INSERT INTO calibrations (id, created_at, status, label, request) \
         VALUES ($1, $2, 'queued', $3, $4)",
    )
    .bind(id)
    .bind(now())
    .bind(label)
    .bind(request)
    .execute(pool)
    .await?;
    Ok(())
}

pub async fn get(pool: &Pool, id: &str) -> sqlx::Result<Option<CalibrationRow>> {
    sqlx::query_as(
        "SELECT id, created_at, started_at, finished_at, status, label, request, progress, \
         result, error FROM calibrations WHERE id = $1",
    )
    .bind(id)
    .fetch_optional(pool)
    .await
}

/// Newest first (UUID v7 ids sort by creation), after the id `before`.
pub async fn list(
    pool: &Pool,
    before: Option<&str>,
    limit: i64,
) -> sqlx::Result<Vec<CalibrationRow>> {
    sqlx::query_as(
        "SELECT id, created_at, started_at, finished_at, status, label, request, progress, \
         result, error FROM calibrations WHERE ($1 IS NULL OR id < $1) \
         ORDER BY id DESC LIMIT $2",
    )
    .bind(before)
    .bind(limit)
    .fetch_all(pool)
    .await
}

/// Calibrations left queued or running by a stopped process, marked queued again:
/// `(id, request)` oldest first.
pub async fn requeue_unfinished(pool: &Pool) -> sqlx::Result<Vec<(String, String)>> {
    sqlx::query(
        "UPDATE calibrations SET status = 'queued', started_at = NULL WHERE status = 'running'",
    )
    .execute(pool)
    .await?;
    sqlx::query_as("SELECT id, request FROM calibrations WHERE status = 'queued' ORDER BY id")
        .fetch_all(pool)
        .await
}

/// queued → running; false when the row is gone or no longer queued (cancelled).
pub async fn start(pool: &Pool, id: &str) -> sqlx::Result<bool> {
    let done = sqlx::query(
        "UPDATE calibrations SET status = 'running', started_at = $1 \
         WHERE id = $2 AND status = 'queued'",
    )
    .bind(now())
    .bind(id)
    .execute(pool)
    .await?;
    Ok(done.rows_affected() == 1)
}

pub async fn set_progress(pool: &Pool, id: &str, progress: &str) -> sqlx::Result<()> {
    sqlx::query("UPDATE calibrations SET progress = $1 WHERE id = $2 AND status = 'running'")
        .bind(progress)
        .bind(id)
        .execute(pool)
        .await?;
    Ok(())
}

/// running (or queued) → a final status with its result or error.
pub async fn finish(
    pool: &Pool,
    id: &str,
    status: &str,
    result: Option<&str>,
    error: Option<&str>,
) -> sqlx::Result<bool> {
    let done = sqlx::query(
        "UPDATE calibrations SET status = $1, finished_at = $2, result = $3, error = $4 \
         WHERE id = $5 AND status IN ('queued', 'running')",
    )
    .bind(status)
    .bind(now())
    .bind(result)
    .bind(error)
    .bind(id)
    .execute(pool)
    .await?;
    Ok(done.rows_affected() == 1)
}

pub async fn delete(pool: &Pool, id: &str) -> sqlx::Result<bool> {
    let done = sqlx::query("DELETE FROM calibrations WHERE id = $1")
        .bind(id)
        .execute(pool)
        .await?;
    Ok(done.rows_affected() == 1)
}
