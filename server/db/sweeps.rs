//! The `sweeps` table and the runs of each sweep (issue 18 item 3). A sweep's runs are
//! ordinary rows of `runs` (the queue), tagged with the sweep's id, a low priority and
//! their values; a sweep is queued in one transaction with all its runs.

use sqlx::FromRow;

use super::runs::SWEEP_PRIORITY;
use super::{Placeholders, Pool, now};

#[derive(Debug, Clone, FromRow)]
pub struct SweepRow {
    pub id: String,
    pub created_at: String,
    pub label: Option<String>,
    pub request: String,
    pub paths: String,
    pub runs: i64,
    #[sqlx(try_from = "super::Flag")]
    pub store_series: bool,
    pub cancelled_at: Option<String>,
}

/// A sweep to store with its runs.
pub struct NewSweep<'a> {
    pub id: &'a str,
    pub label: Option<&'a str>,
    pub request: &'a str,
    /// JSON array of the varied paths.
    pub paths: &'a str,
    pub store_series: bool,
}

/// One expanded run of a sweep.
pub struct NewSweepRun {
    pub id: String,
    pub label: Option<String>,
    pub scenario: Option<String>,
    /// The resolved request (JSON), as `POST /api/runs` stores it.
    pub request: String,
    /// JSON array of the values, in the order of the sweep's paths.
    pub values: String,
}

/// Rows per INSERT statement (10 bound values each). Small: sqlx looks each bound value
/// up by name among the statement's (SQLite's `sqlite3_bind_parameter_name`, a linear
/// search), so a statement's binding costs its values squared: 4 % of a 3 000-run sweep's
/// CPU at 500 rows.
const CHUNK: usize = 20;

/// Stores the sweep and queues all its runs, in one transaction (all or none).
pub async fn insert(
    pool: &Pool,
    sweep: &NewSweep<'_>,
    new_runs: &[NewSweepRun],
) -> sqlx::Result<()> {
    let created_at = now();
    let mut tx = pool.begin().await?;
    sqlx::query(
        "INSERT INTO sweeps (id, created_at, label, request, paths, runs, store_series) \
         VALUES ($1, $2, $3, $4, $5, $6, $7)",
    )
    .bind(sweep.id)
    .bind(&created_at)
    .bind(sweep.label)
    .bind(sweep.request)
    .bind(sweep.paths)
    .bind(new_runs.len() as i64)
    .bind(sweep.store_series)
    .execute(&mut *tx)
    .await?;
    for chunk in new_runs.chunks(CHUNK) {
        let sql = format!(
            "INSERT INTO runs (id, status, label, scenario, request, created_at, priority, \
             sweep_id, sweep_values, store_series) VALUES {}",
            Placeholders::default().rows(chunk.len(), 10)
        );
        let mut q = sqlx::query(sqlx::AssertSqlSafe(sql));
        for run in chunk {
            q = q
                .bind(&run.id)
                .bind("queued")
                .bind(&run.label)
                .bind(&run.scenario)
                .bind(&run.request)
                .bind(&created_at)
                .bind(SWEEP_PRIORITY)
                .bind(sweep.id)
                .bind(&run.values)
                .bind(sweep.store_series);
        }
        q.execute(&mut *tx).await?;
    }
    tx.commit().await
}

const COLUMNS: &str = "id, created_at, label, request, paths, runs, store_series, cancelled_at";

pub async fn get(pool: &Pool, id: &str) -> sqlx::Result<Option<SweepRow>> {
    sqlx::query_as(sqlx::AssertSqlSafe(format!(
        "SELECT {COLUMNS} FROM sweeps WHERE id = $1"
    )))
    .bind(id)
    .fetch_optional(pool)
    .await
}

/// Newest first; `before` is the cursor (a sweep id: UUID v7 ids sort by creation).
pub async fn list(pool: &Pool, before: Option<&str>, limit: i64) -> sqlx::Result<Vec<SweepRow>> {
    let mut p = Placeholders::default();
    let mut sql = format!("SELECT {COLUMNS} FROM sweeps WHERE 1 = 1");
    if before.is_some() {
        sql += &format!(" AND id < {}", p.take());
    }
    sql += &format!(" ORDER BY id DESC LIMIT {}", p.take());
    let mut q = sqlx::query_as(sqlx::AssertSqlSafe(sql));
    if let Some(before) = before {
        q = q.bind(before);
    }
    q.bind(limit).fetch_all(pool).await
}

/// How many of a sweep's runs have each status.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    pub queued: i64,
    pub running: i64,
    pub done: i64,
    pub failed: i64,
    pub cancelled: i64,
}

impl Counts {
    pub fn total(&self) -> i64 {
        self.queued + self.running + self.done + self.failed + self.cancelled
    }

    pub fn finished(&self) -> i64 {
        self.done + self.failed + self.cancelled
    }
}

pub async fn counts(pool: &Pool, id: &str) -> sqlx::Result<Counts> {
    let rows: Vec<(String, i64)> =
        sqlx::query_as("SELECT status, COUNT(*) FROM runs WHERE sweep_id = $1 GROUP BY status")
            .bind(id)
            .fetch_all(pool)
            .await?;
    let mut c = Counts::default();
    for (status, n) in rows {
        match status.as_str() {
            "queued" => c.queued = n,
            "running" => c.running = n,
            "done" => c.done = n,
            "failed" => c.failed = n,
            _ => c.cancelled += n,
        }
    }
    Ok(c)
}

/// One run of a sweep, for its rows and table.
#[derive(Debug, Clone, FromRow)]
pub struct SweepRunRow {
    pub id: String,
    pub status: String,
    pub sweep_values: Option<String>,
    pub summary: Option<String>,
    pub error: Option<String>,
}

/// A sweep's runs in the order they were expanded.
pub async fn runs_of(pool: &Pool, id: &str) -> sqlx::Result<Vec<SweepRunRow>> {
    sqlx::query_as(
        "SELECT id, status, sweep_values, summary, error FROM runs WHERE sweep_id = $1 ORDER BY seq",
    )
    .bind(id)
    .fetch_all(pool)
    .await
}

/// What cancelling a sweep did: the runs it took from the queue and those it stopped.
#[derive(Debug, Default)]
pub struct Cancelled {
    pub queued: u64,
    pub running: Vec<String>,
}

/// Cancels a sweep's queued and running runs (a running one stops at its next sample or
/// its results are dropped, as `POST /api/runs/{id}/cancel` does); None for an unknown
/// sweep.
pub async fn cancel(pool: &Pool, id: &str) -> sqlx::Result<Option<Cancelled>> {
    let mut tx = pool.begin().await?;
    let exists: Option<String> = sqlx::query_scalar("SELECT id FROM sweeps WHERE id = $1")
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?;
    if exists.is_none() {
        return Ok(None);
    }
    let at = now();
    let running: Vec<String> = sqlx::query_scalar(
        "UPDATE runs SET status = 'cancelled', finished_at = $1 \
         WHERE sweep_id = $2 AND status = 'running' RETURNING id",
    )
    .bind(&at)
    .bind(id)
    .fetch_all(&mut *tx)
    .await?;
    let queued = sqlx::query(
        "UPDATE runs SET status = 'cancelled', finished_at = $1 WHERE sweep_id = $2 AND status = 'queued'",
    )
    .bind(&at)
    .bind(id)
    .execute(&mut *tx)
    .await?
    .rows_affected();
    if queued > 0 || !running.is_empty() {
        sqlx::query("UPDATE sweeps SET cancelled_at = $1 WHERE id = $2")
            .bind(&at)
            .bind(id)
            .execute(&mut *tx)
            .await?;
    }
    tx.commit().await?;
    Ok(Some(Cancelled { queued, running }))
}

/// What deleting a sweep did.
#[derive(Debug, Default)]
pub struct Deleted {
    pub queued: u64,
    pub run_ids: Vec<String>,
}

/// Deletes a sweep with its runs and their series (running ones are dropped by their
/// worker, which finds them gone); None for an unknown sweep.
pub async fn delete(pool: &Pool, id: &str) -> sqlx::Result<Option<Deleted>> {
    let mut tx = pool.begin().await?;
    let rows: Vec<(String, String)> =
        sqlx::query_as("SELECT id, status FROM runs WHERE sweep_id = $1")
            .bind(id)
            .fetch_all(&mut *tx)
            .await?;
    let gone = sqlx::query("DELETE FROM sweeps WHERE id = $1")
        .bind(id)
        .execute(&mut *tx)
        .await?
        .rows_affected();
    if gone == 0 {
        return Ok(None);
    }
    // The foreign key cascades to the runs; said here too, so that the store stays right
    // on a connection without foreign keys.
    sqlx::query("DELETE FROM runs WHERE sweep_id = $1")
        .bind(id)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(Some(Deleted {
        queued: rows.iter().filter(|(_, s)| s == "queued").count() as u64,
        run_ids: rows.into_iter().map(|(id, _)| id).collect(),
    }))
}
