//! The `calibrations` table (issue 14): one row per fit, its request, progress and result.

use sqlx::FromRow;

use super::lease::{self, Lease, Leased, Reaped};

/// The leased rows of `calibrations`: a queued or running fit is its holder's (a queued
/// one is leased from its insert, to the instance that will fit it).
const LEASED: Leased = Leased {
    table: "calibrations",
    key: "id",
    live: "status IN ('queued', 'running')",
};
use super::{Pool, Store, now};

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

/// A queued calibration; on PostgreSQL leased to the instance that will fit it, so that
/// another takes it over if that instance dies before or while fitting it.
pub async fn insert(
    pool: &Pool,
    id: &str,
    label: Option<&str>,
    request: &str,
    lease: Lease<'_>,
) -> sqlx::Result<()> {
    let q = match Store::of_pool(pool) {
        Store::Sqlite => sqlx::query(
            "INSERT INTO calibrations (id, created_at, status, label, request) \
             VALUES ($1, $2, 'queued', $3, $4)",
        ),
        Store::Postgres => sqlx::query(
            "INSERT INTO calibrations (id, created_at, status, label, request, leased_by, \
             leased_until) VALUES ($1, $2, 'queued', $3, $4, $5, \
             now() + make_interval(secs => $6))",
        ),
    };
    let q = q.bind(id).bind(now()).bind(label).bind(request);
    let q = match Store::of_pool(pool) {
        Store::Sqlite => q,
        Store::Postgres => q.bind(lease.holder).bind(lease.seconds),
    };
    q.execute(pool).await?;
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

/// queued → running; false when the row is gone or no longer queued (cancelled). On
/// PostgreSQL the start counts as a claim (`attempts`) and renews the holder's lease.
pub async fn start(pool: &Pool, id: &str, lease: Lease<'_>) -> sqlx::Result<bool> {
    let done = match Store::of_pool(pool) {
        Store::Sqlite => {
            sqlx::query(
                "UPDATE calibrations SET status = 'running', started_at = $1 \
                 WHERE id = $2 AND status = 'queued'",
            )
            .bind(now())
            .bind(id)
            .execute(pool)
            .await?
        }
        Store::Postgres => {
            sqlx::query(sqlx::AssertSqlSafe(format!(
                "UPDATE calibrations SET status = 'running', started_at = $1, \
                 attempts = attempts + 1, {} WHERE id = $2 AND status = 'queued'",
                lease::take(3, 4)
            )))
            .bind(now())
            .bind(id)
            .bind(lease.holder)
            .bind(lease.seconds)
            .execute(pool)
            .await?
        }
    };
    Ok(done.rows_affected() == 1)
}

/// Renews the holder's lease of a calibration it fits and stores its progress (so any
/// instance can show it); false when it is no longer the holder's (cancelled from any
/// instance, or taken over). Always true on SQLite (no leases; nothing is written).
pub async fn renew_lease(
    pool: &Pool,
    id: &str,
    lease: Lease<'_>,
    progress: Option<&str>,
) -> sqlx::Result<bool> {
    let set = "progress = COALESCE($2, progress)";
    let progress = [lease::Bind::MaybeText(progress)];
    lease::renew(pool, LEASED, lease::Bind::Text(id), set, &progress, lease).await
}

/// Takes over the unfinished calibrations whose lease ran out (PostgreSQL; their instance
/// died): queued again and leased to `lease.holder`, which fits them, or failed with
/// `error` once they have had `max_attempts` starts. Gives the taken-over ones as
/// `(id, request)`. Nothing on SQLite (see [`requeue_unfinished`]).
pub async fn take_over_expired(
    pool: &Pool,
    lease: Lease<'_>,
    max_attempts: i64,
    error: &str,
) -> sqlx::Result<Vec<(String, String)>> {
    let taken = Reaped::TakenOver(lease);
    let returning = "id, request, status";
    let rows: Vec<(String, String, String)> =
        lease::reap_expired(pool, LEASED, taken, returning, max_attempts, error).await?;
    Ok(rows
        .into_iter()
        .filter(|(_, _, status)| status == "queued")
        .map(|(id, request, _)| (id, request))
        .collect())
}

pub async fn set_progress(pool: &Pool, id: &str, progress: &str) -> sqlx::Result<()> {
    sqlx::query("UPDATE calibrations SET progress = $1 WHERE id = $2 AND status = 'running'")
        .bind(progress)
        .bind(id)
        .execute(pool)
        .await?;
    Ok(())
}

/// running (or queued) → a final status with its result or error. With `holder` (the
/// fit storing its end) on PostgreSQL, only while the calibration is that instance's;
/// without (a client's cancel), whoever fits it.
pub async fn finish(
    pool: &Pool,
    id: &str,
    status: &str,
    result: Option<&str>,
    error: Option<&str>,
    holder: Option<Lease<'_>>,
) -> sqlx::Result<bool> {
    let held = match holder {
        Some(_) => lease::held_by(pool, 6),
        None => String::new(),
    };
    let sql = format!(
        "UPDATE calibrations SET status = $1, finished_at = $2, result = $3, error = $4 \
         WHERE id = $5 AND status IN ('queued', 'running'){held}"
    );
    let mut q = sqlx::query(sqlx::AssertSqlSafe(sql))
        .bind(status)
        .bind(now())
        .bind(result)
        .bind(error)
        .bind(id);
    if let (Some(lease), false) = (holder, held.is_empty()) {
        q = q.bind(lease.holder);
    }
    let done = q.execute(pool).await?;
    Ok(done.rows_affected() == 1)
}

pub async fn delete(pool: &Pool, id: &str) -> sqlx::Result<bool> {
    let done = sqlx::query("DELETE FROM calibrations WHERE id = $1")
        .bind(id)
        .execute(pool)
        .await?;
    Ok(done.rows_affected() == 1)
}
