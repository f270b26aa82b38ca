//! The `comparisons` and `comparison_rows` tables: which runs make up a comparison.

use sqlx::FromRow;

use super::{Conn, Pool, now};

#[derive(Debug, Clone, FromRow)]
pub struct ComparisonRow {
    pub id: String,
    pub created_at: String,
    pub label: Option<String>,
    pub request: String,
}

#[derive(Debug, Clone, FromRow)]
pub struct RowRef {
    pub position: i64,
    pub run_id: String,
    pub robot: String,
    pub architecture: String,
    pub mode: String,
}

pub async fn insert(
    conn: &mut Conn,
    id: &str,
    label: Option<&str>,
    request: &str,
) -> sqlx::Result<()> {
    sqlx::query("INSERT INTO comparisons (id, created_at, label, request) VALUES ($1, $2, $3, $4)")
        .bind(id)
        .bind(now())
        .bind(label)
        .bind(request)
        .execute(conn)
        .await?;
    Ok(())
}

pub async fn insert_row(conn: &mut Conn, comparison_id: &str, row: &RowRef) -> sqlx::Result<()> {
    sqlx::query(
        "INSERT INTO comparison_rows (comparison_id, position, run_id, robot, architecture, mode) \
         VALUES ($1, $2, $3, $4, $5, $6)",
    )
    .bind(comparison_id)
    .bind(row.position)
    .bind(&row.run_id)
    .bind(&row.robot)
    .bind(&row.architecture)
    .bind(&row.mode)
    .execute(conn)
    .await?;
    Ok(())
}

pub async fn get(pool: &Pool, id: &str) -> sqlx::Result<Option<ComparisonRow>> {
    sqlx::query_as("SELECT id, created_at, label, request FROM comparisons WHERE id = $1")
        .bind(id)
        .fetch_optional(pool)
        .await
}

/// Comparisons newest first (UUID v7 ids sort by creation), after the id `before`.
pub async fn list(
    pool: &Pool,
    before: Option<&str>,
    limit: i64,
) -> sqlx::Result<Vec<ComparisonRow>> {
    sqlx::query_as(
        "SELECT id, created_at, label, request FROM comparisons \
         WHERE ($1 IS NULL OR id < $1) ORDER BY id DESC LIMIT $2",
    )
    .bind(before)
    .bind(limit)
    .fetch_all(pool)
    .await
}

pub async fn rows(pool: &Pool, id: &str) -> sqlx::Result<Vec<RowRef>> {
    sqlx::query_as(
        "SELECT position, run_id, robot, architecture, mode FROM comparison_rows \
         WHERE comparison_id = $1 ORDER BY position",
    )
    .bind(id)
    .fetch_all(pool)
    .await
}

/// Deletes a comparison and its runs (not while one of them is running).
/// Deletes a comparison and (a cascade) its runs: `None` if there is no such comparison,
/// else its runs that were still queued and the ids of all its runs.
pub async fn delete(pool: &Pool, id: &str) -> sqlx::Result<Option<Deleted>> {
    let mut tx = pool.begin().await?;
    let exists: Option<String> = sqlx::query_scalar("SELECT id FROM comparisons WHERE id = $1")
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?;
    if exists.is_none() {
        return Ok(None);
    }
    let queued: i64 = sqlx::query_scalar(
        "SELECT COUNT(*) FROM runs WHERE comparison_id = $1 AND status = 'queued'",
    )
    .bind(id)
    .fetch_one(&mut *tx)
    .await?;
    let run_ids: Vec<String> = sqlx::query_scalar("SELECT id FROM runs WHERE comparison_id = $1")
        .bind(id)
        .fetch_all(&mut *tx)
        .await?;
    sqlx::query("DELETE FROM comparisons WHERE id = $1")
        .bind(id)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(Some(Deleted {
        queued: queued as u64,
        run_ids,
    }))
}

/// What [`delete`] removed.
pub struct Deleted {
    /// Runs that were still queued (their queue places are free again).
    pub queued: u64,
    /// Every run of the comparison.
    pub run_ids: Vec<String>,
}
