//! The `long_jobs` table (issue 16 item 2): queued mode plans and voltage sweeps, their
//! status and progress. A done job's answer goes into `mode_plans` or `voltage_sweeps`
//! in the same transaction that marks it done.

use sqlx::FromRow;

use super::lease::{self, Lease, Leased, Reaped};
use super::{Pool, Store, now};

/// The leased rows of `long_jobs`: a running job is its holder's.
const LEASED: Leased = Leased {
    table: "long_jobs",
    key: "id",
    live: "status = 'running'",
};

pub const MODE_PLAN: &str = "mode_plan";
pub const VOLTAGE_SWEEP: &str = "voltage_sweep";
/// An energy-optimal plan (issue 27, MODEL.md 11).
pub const ENERGY_PLAN: &str = "energy_plan";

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

/// Queues a job unless `limit` jobs are already queued or running (false then). The
/// count and the insert are one statement, so two requests cannot both take the last
/// place; on PostgreSQL, where instances insert concurrently, the transaction first takes
/// an advisory lock that orders them.
pub async fn insert_within(
    pool: &Pool,
    id: &str,
    kind: &str,
    request: &str,
    limit: usize,
) -> sqlx::Result<bool> {
    let mut tx = pool.begin().await?;
    if Store::of_pool(pool) == Store::Postgres {
        sqlx::query("SELECT CAST(pg_advisory_xact_lock(hashtext('omnisim_long_jobs')) AS TEXT)")
            .execute(&mut *tx)
            .await?;
    }
    let inserted = sqlx::query(
        "INSERT INTO long_jobs (id, kind, status, created_at, request) \
         SELECT $1, $2, 'queued', $3, $4 \
         WHERE (SELECT COUNT(*) FROM long_jobs WHERE status IN ('queued', 'running')) < $5",
    )
    .bind(id)
    .bind(kind)
    .bind(now())
    .bind(request)
    .bind(limit as i64)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    tx.commit().await?;
    Ok(inserted == 1)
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

/// The oldest queued job, marked running (one statement: no other claimer can take it);
/// on PostgreSQL leased to the holder on the store's clock, as runs are.
pub async fn claim_next(pool: &Pool, lease: Lease<'_>) -> sqlx::Result<Option<LongJobRow>> {
    let returning = "id, kind, status, progress, attempts, created_at, started_at, \
         finished_at, request, error";
    lease::claim_next(pool, "long_jobs", "", "seq", returning, lease).await
}

/// Extends the holder's lease of a running job and stores its progress; false when the
/// job is no longer the holder's (cancelled from any instance, or taken over after the
/// lease ran out). On SQLite only the progress is written, and it is always true.
pub async fn renew_lease(
    pool: &Pool,
    id: &str,
    lease: Lease<'_>,
    progress: f64,
) -> sqlx::Result<bool> {
    if Store::of_pool(pool) == Store::Sqlite {
        set_progress(pool, id, progress).await?;
        return Ok(true);
    }
    let progress = [lease::Bind::Real(progress)];
    lease::renew(
        pool,
        LEASED,
        lease::Bind::Text(id),
        "progress = $2",
        &progress,
        lease,
    )
    .await
}

/// A job whose lease ran out (PostgreSQL): queued again, or failed at the limit.
#[derive(Debug, Clone, FromRow)]
pub struct Expired {
    pub id: String,
    pub status: String,
}

/// Takes back the running jobs whose lease has run out (their instance died): queued
/// again, or failed with `error` once they have had `max_attempts` claims. Nothing on
/// SQLite (a stopped process's jobs are queued again at its next start).
pub async fn reap_expired(
    pool: &Pool,
    max_attempts: i64,
    error: &str,
) -> sqlx::Result<Vec<Expired>> {
    lease::reap_expired(
        pool,
        LEASED,
        Reaped::Released,
        "id, status",
        max_attempts,
        error,
    )
    .await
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
/// `voltage_sweeps.result`), in one transaction; false (nothing stored) when the job is no
/// longer running, or on PostgreSQL no longer the holder's.
pub async fn finish_done(
    pool: &Pool,
    row: &LongJobRow,
    lease: Lease<'_>,
    answer: &str,
) -> sqlx::Result<bool> {
    let finished = now();
    let mut tx = pool.begin().await?;
    let mark = format!(
        "UPDATE long_jobs SET status = 'done', progress = 1, finished_at = $1 \
         WHERE id = $2 AND status = 'running'{}",
        lease::held_by(pool, 3)
    );
    let mut q = sqlx::query(sqlx::AssertSqlSafe(mark))
        .bind(&finished)
        .bind(&row.id);
    if Store::of_pool(pool) == Store::Postgres {
        q = q.bind(lease.holder);
    }
    if q.execute(&mut *tx).await?.rows_affected() == 0 {
        tx.rollback().await?;
        return Ok(false);
    }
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
    tx.commit().await?;
    Ok(true)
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
/// already ended. With `holder` (the runner storing its job's end) on PostgreSQL, only
/// while the job is still that instance's; without (a client's cancel), whoever runs it.
pub async fn finish(
    pool: &Pool,
    id: &str,
    status: &str,
    error: Option<&str>,
    holder: Option<Lease<'_>>,
) -> sqlx::Result<bool> {
    let held = match holder {
        Some(_) => lease::held_by(pool, 5),
        None => String::new(),
    };
    let sql = format!(
        "UPDATE long_jobs SET status = $1, finished_at = $2, error = $3 \
         WHERE id = $4 AND status IN ('queued', 'running'){held}"
    );
    let mut q = sqlx::query(sqlx::AssertSqlSafe(sql))
        .bind(status)
        .bind(now())
        .bind(error)
        .bind(id);
    if let (Some(lease), false) = (holder, held.is_empty()) {
        q = q.bind(lease.holder);
    }
    let done = q.execute(pool).await?;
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

/// A mode plan in the list (`GET /api/mode-plans`): its request, and its status.
#[derive(Debug, Clone, FromRow)]
pub struct ListedPlan {
    pub id: String,
    pub created_at: String,
    pub status: String,
    pub request: String,
}

/// Mode plans, newest first (UUID v7 ids sort by creation): the done ones from
/// `mode_plans` (plans of before the long jobs too), the others from `long_jobs`.
/// `before`: the last id of the previous page.
pub async fn list_mode_plans(
    pool: &Pool,
    before: Option<&str>,
    limit: i64,
) -> sqlx::Result<Vec<ListedPlan>> {
    let sql = format!(
        "SELECT id, created_at, status, request FROM ( \
           SELECT id, created_at, 'done' AS status, request FROM mode_plans \
           UNION ALL \
           SELECT id, created_at, status, request FROM long_jobs \
             WHERE kind = '{MODE_PLAN}' AND status <> 'done' \
         ) AS plans {} ORDER BY id DESC LIMIT {}",
        if before.is_some() {
            "WHERE id < $1"
        } else {
            ""
        },
        if before.is_some() { "$2" } else { "$1" }
    );
    let mut q = sqlx::query_as(sqlx::AssertSqlSafe(sql));
    if let Some(before) = before {
        q = q.bind(before);
    }
    q.bind(limit).fetch_all(pool).await
}

/// One job of a kind in a list, newest first, with its stored answer once done.
#[derive(Debug, Clone, FromRow)]
pub struct ListedJob {
    pub seq: i64,
    pub id: String,
    pub status: String,
    pub progress: f64,
    pub created_at: String,
    pub finished_at: Option<String>,
    pub request: String,
    pub error: Option<String>,
    /// The stored answer (`voltage_sweeps.result` for energy plans and sweeps).
    pub answer: Option<String>,
}

/// Jobs of `kind` (not mode plans: their answers are elsewhere), newest first, those with
/// `seq` below `before` when given; at most `limit`.
pub async fn list_kind(
    pool: &Pool,
    kind: &str,
    before: Option<i64>,
    limit: i64,
) -> sqlx::Result<Vec<ListedJob>> {
    sqlx::query_as(
        "SELECT j.seq, j.id, j.status, j.progress, j.created_at, j.finished_at, j.request, \
         j.error, v.result AS answer FROM long_jobs j LEFT JOIN voltage_sweeps v ON v.id = j.id \
         WHERE j.kind = $1 AND ($2 IS NULL OR j.seq < $2) ORDER BY j.seq DESC LIMIT $3",
    )
    .bind(kind)
    .bind(before)
    .bind(limit)
    .fetch_all(pool)
    .await
}

/// Deletes an ended job of `kind` and its stored answer; false when there is no such job
/// or it is still queued or running.
pub async fn delete_ended(pool: &Pool, id: &str, kind: &str) -> sqlx::Result<bool> {
    let mut tx = pool.begin().await?;
    let gone = sqlx::query(
        "DELETE FROM long_jobs WHERE id = $1 AND kind = $2 \
         AND status IN ('done', 'failed', 'cancelled')",
    )
    .bind(id)
    .bind(kind)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    if gone == 1 && kind != MODE_PLAN {
        sqlx::query("DELETE FROM voltage_sweeps WHERE id = $1")
            .bind(id)
            .execute(&mut *tx)
            .await?;
    }
    tx.commit().await?;
    Ok(gone == 1)
}
