//! The `long_jobs` table (issue 16 item 2): queued mode plans and voltage sweeps, their
//! status and progress. A done job's answer goes into `mode_plans` or `voltage_sweeps`
//! in the same transaction that marks it done.

use sqlx::FromRow;

use super::{Pool, Store, now};

pub const MODE_PLAN: &str = "mode_plan";
pub const VOLTAGE_SWEEP: &str = "voltage_sweep";

#[derive(Debug, Clone, FromRow)]
pub struct LongJobRow {
    pub id: String,
    pub kind: String,
    pub status: String,
    pub progress: f64,
    pub attempts: i64,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub request: String,
    pub error: Option<String>,
}

pub async fn insert(pool: &Pool, id: &str, kind: &str, request: &str) -> sqlx::Result<()> {
    sqlx::query(
        "INSERT INTO long_jobs (id, kind, status, created_at, request) \
         VALUES ($1, $2, 'queued', $3, $4)",
    )
    .bind(id)
    .bind(kind)
    .bind(now())
    .bind(request)
    .execute(pool)
    .await?;
    Ok(())
}

pub async fn get(pool: &Pool, id: &str, kind: &str) -> sqlx::Result<Option<LongJobRow>> {
    sqlx::query_as(
        "SELECT id, kind, status, progress, attempts, created_at, started_at, finished_at, \
         request, error FROM long_jobs WHERE id = $1 AND kind = $2",
    )
    .bind(id)
    .bind(kind)
    .fetch_optional(pool)
    .await
}

/// The oldest queued job, marked running (one statement: no other claimer can take it).
pub async fn claim_next(pool: &Pool) -> sqlx::Result<Option<LongJobRow>> {
    // Instances share the table on PostgreSQL: `SKIP LOCKED` lets each take another row.
    let query = if Store::of_pool(pool) == Store::Postgres {
        "UPDATE long_jobs SET status = 'running', started_at = $1, attempts = attempts + 1 \
         WHERE seq = (SELECT seq FROM long_jobs WHERE status = 'queued' ORDER BY seq LIMIT 1 \
         FOR UPDATE SKIP LOCKED) \
         RETURNING id, kind, status, progress, attempts, created_at, started_at, finished_at, \
         request, error"
    } else {
        "UPDATE long_jobs SET status = 'running', started_at = $1, attempts = attempts + 1 \
         WHERE seq = (SELECT seq FROM long_jobs WHERE status = 'queued' ORDER BY seq LIMIT 1) \
         RETURNING id, kind, status, progress, attempts, created_at, started_at, finished_at, \
         request, error"
    };
    sqlx::query_as(query).bind(now()).fetch_optional(pool).await
}

pub async fn set_progress(pool: &Pool, id: &str, progress: f64) -> sqlx::Result<()> {
    sqlx::query("UPDATE long_jobs SET progress = $1 WHERE id = $2 AND status = 'running'")
        .bind(progress)
        .bind(id)
        .execute(pool)
        .await?;
    Ok(())
}

/// running → done, with the answer stored in the kind's own table (`mode_plans.plan` or
/// `voltage_sweeps.result`), in one transaction.
pub async fn finish_done(pool: &Pool, row: &LongJobRow, answer: &str) -> sqlx::Result<()> {
    let finished = now();
    let mut tx = pool.begin().await?;
    let insert = if row.kind == MODE_PLAN {
        "INSERT INTO mode_plans (id, created_at, request, plan) VALUES ($1, $2, $3, $4)"
    } else {
        "INSERT INTO voltage_sweeps (id, created_at, request, result) VALUES ($1, $2, $3, $4)"
    };
    sqlx::query(insert)
        .bind(&row.id)
        .bind(&row.created_at)
        .bind(&row.request)
        .bind(answer)
        .execute(&mut *tx)
        .await?;
    sqlx::query(
        "UPDATE long_jobs SET status = 'done', progress = 1, finished_at = $1 WHERE id = $2",
    )
    .bind(&finished)
    .bind(&row.id)
    .execute(&mut *tx)
    .await?;
    tx.commit().await
}

/// A done job's stored answer (`mode_plans.plan` or `voltage_sweeps.result`) as JSON
/// text; plans and sweeps stored before long jobs existed have no `long_jobs` row.
pub async fn answer(pool: &Pool, id: &str, kind: &str) -> sqlx::Result<Option<String>> {
    let query = if kind == MODE_PLAN {
        "SELECT plan FROM mode_plans WHERE id = $1"
    } else {
        "SELECT result FROM voltage_sweeps WHERE id = $1"
    };
    let row: Option<(String,)> = sqlx::query_as(query).bind(id).fetch_optional(pool).await?;
    Ok(row.map(|(text,)| text))
}

/// queued or running → `failed` (with its error) or `cancelled`; false when it had
/// already ended.
pub async fn finish(
    pool: &Pool,
    id: &str,
    status: &str,
    error: Option<&str>,
) -> sqlx::Result<bool> {
    let done = sqlx::query(
        "UPDATE long_jobs SET status = $1, finished_at = $2, error = $3 \
         WHERE id = $4 AND status IN ('queued', 'running')",
    )
    .bind(status)
    .bind(now())
    .bind(error)
    .bind(id)
    .execute(pool)
    .await?;
    Ok(done.rows_affected() == 1)
}

/// Jobs a stopped process left running are queued again (at start; they are re-run
/// from their stored request, which always gives the same answer).
pub async fn requeue_running(pool: &Pool) -> sqlx::Result<u64> {
    let done = sqlx::query(
        "UPDATE long_jobs SET status = 'queued', started_at = NULL, progress = 0 \
         WHERE status = 'running'",
    )
    .execute(pool)
    .await?;
    Ok(done.rows_affected())
}

/// Queued and running jobs (for `GET /api/health`).
pub async fn pending(pool: &Pool) -> sqlx::Result<(i64, i64)> {
    sqlx::query_as(
        "SELECT CAST(COUNT(CASE WHEN status = 'queued' THEN 1 END) AS BIGINT), \
         CAST(COUNT(CASE WHEN status = 'running' THEN 1 END) AS BIGINT) \
         FROM long_jobs WHERE status IN ('queued', 'running')",
    )
    .fetch_one(pool)
    .await
}
