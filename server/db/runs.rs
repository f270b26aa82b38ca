//! The `runs` table: the runs and, through their status, the job queue.

use sqlx::FromRow;

use super::codec::{self, Channel};
use super::{Conn, Placeholders, Pool, Store, now};

#[derive(Debug, Clone, FromRow)]
pub struct RunRow {
    pub seq: i64,
    pub id: String,
    pub status: String,
    pub label: Option<String>,
    pub scenario: Option<String>,
    pub comparison_id: Option<String>,
    pub request: String,
    pub progress: f64,
    pub attempts: i64,
    pub created_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    pub compute_ms: Option<f64>,
    pub error: Option<String>,
    pub summary: Option<String>,
    pub result_meta: Option<String>,
    /// The sweep the run belongs to; None for a run submitted on its own.
    pub sweep_id: Option<String>,
}

/// What a done run used and computed beside its summary (`result_meta`, API.md's
/// `result` of a run): written by the worker, read by the figures and validations.
/// Fields in the order they are stored (by name), so that a stored run reads as before.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunMeta {
    /// The robot's architecture (`skid_steer`, `mecanum`, ...).
    pub architecture: String,
    pub friction: crate::model::friction::FrictionModel,
    pub model: crate::simulation::ModelKind,
    /// The motors in order with the wheels each drives (MODEL.md 1): columns `i1..in`
    /// are per motor. Absent from runs stored before motor groups (issue 13).
    #[serde(default)]
    pub motors: Vec<crate::model::robot::MotorGroup>,
    pub sample_hz: f64,
    pub samples: usize,
    pub supply_v: f64,
    pub warnings: Vec<String>,
    /// Wheels, columns `w1..wN`. Absent from runs stored before motor groups.
    #[serde(default)]
    pub wheels: usize,
}

impl RunMeta {
    /// The stored text.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a run's meta serialises")
    }
}

impl RunRow {
    /// The run's [`RunMeta`]: None until it is done; an error when what is stored does
    /// not read as one.
    pub fn meta(&self) -> serde_json::Result<Option<RunMeta>> {
        self.result_meta
            .as_deref()
            .map(serde_json::from_str)
            .transpose()
    }
}

const COLUMNS: &str = "seq, id, status, label, scenario, comparison_id, request, progress, attempts, \
                       created_at, started_at, finished_at, compute_ms, error, summary, result_meta, \
                       sweep_id";

/// Which runs a listing shows, by whether they belong to a sweep (issue 29 item 9: a
/// sweep's thousands of runs must not bury a user's own).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SweepRuns {
    /// Every run (the API's default: scripts listing runs see them all, as before).
    #[default]
    Include,
    /// Only runs that belong to no sweep.
    Exclude,
    /// Only sweep runs.
    Only,
}

/// A run to queue.
#[derive(Debug, Clone)]
pub struct NewRun {
    pub id: String,
    pub label: Option<String>,
    pub scenario: Option<String>,
    pub comparison_id: Option<String>,
    pub request: String,
}

pub async fn insert(conn: &mut Conn, run: &NewRun) -> sqlx::Result<i64> {
    sqlx::query_scalar(
        "INSERT INTO runs (id, status, label, scenario, comparison_id, request, created_at) \
         VALUES ($1, 'queued', $2, $3, $4, $5, $6) RETURNING seq",
    )
    .bind(&run.id)
    .bind(&run.label)
    .bind(&run.scenario)
    .bind(&run.comparison_id)
    .bind(&run.request)
    .bind(now())
    .fetch_one(conn)
    .await
}

/// Queues several runs in one statement (atomic: all or none).
pub async fn insert_many(pool: &Pool, new_runs: &[NewRun]) -> sqlx::Result<()> {
    if new_runs.is_empty() {
        return Ok(());
    }
    let created_at = now();
    let sql = format!(
        "INSERT INTO runs (id, status, label, scenario, comparison_id, request, created_at) \
         VALUES {}",
        Placeholders::default().rows(new_runs.len(), 7)
    );
    let mut q = sqlx::query(sqlx::AssertSqlSafe(sql));
    for run in new_runs {
        q = q
            .bind(&run.id)
            .bind("queued")
            .bind(&run.label)
            .bind(&run.scenario)
            .bind(&run.comparison_id)
            .bind(&run.request)
            .bind(&created_at);
    }
    q.execute(pool).await?;
    Ok(())
}

pub async fn get(pool: &Pool, id: &str) -> sqlx::Result<Option<RunRow>> {
    sqlx::query_as(sqlx::AssertSqlSafe(format!(
        "SELECT {COLUMNS} FROM runs WHERE id = $1"
    )))
    .bind(id)
    .fetch_optional(pool)
    .await
}

pub async fn by_comparison(pool: &Pool, comparison_id: &str) -> sqlx::Result<Vec<RunRow>> {
    sqlx::query_as(sqlx::AssertSqlSafe(format!(
        "SELECT {COLUMNS} FROM runs WHERE comparison_id = $1 ORDER BY seq"
    )))
    .bind(comparison_id)
    .fetch_all(pool)
    .await
}

/// Newest first; `before` is the cursor (a `seq`).
pub async fn list(
    pool: &Pool,
    status: Option<&str>,
    label: Option<&str>,
    sweep_runs: SweepRuns,
    before: Option<i64>,
    limit: i64,
) -> sqlx::Result<Vec<RunRow>> {
    let mut p = Placeholders::default();
    let mut sql = format!("SELECT {COLUMNS} FROM runs WHERE 1 = 1");
    match sweep_runs {
        SweepRuns::Include => {}
        SweepRuns::Exclude => sql += " AND sweep_id IS NULL",
        SweepRuns::Only => sql += " AND sweep_id IS NOT NULL",
    }
    if status.is_some() {
        sql += &format!(" AND status = {}", p.take());
    }
    if label.is_some() {
        sql += &format!(" AND label = {}", p.take());
    }
    if before.is_some() {
        sql += &format!(" AND seq < {}", p.take());
    }
    sql += &format!(" ORDER BY seq DESC LIMIT {}", p.take());
    let mut q = sqlx::query_as(sqlx::AssertSqlSafe(sql));
    if let Some(status) = status {
        q = q.bind(status);
    }
    if let Some(label) = label {
        q = q.bind(label);
    }
    if let Some(before) = before {
        q = q.bind(before);
    }
    q.bind(limit).fetch_all(pool).await
}

/// A run a worker took from the queue.
#[derive(Debug, Clone, FromRow)]
pub struct Claimed {
    pub seq: i64,
    pub id: String,
    pub request: String,
    /// 0 for an interactive run, [`SWEEP_PRIORITY`] for a sweep's.
    pub priority: i64,
    /// False for a sweep run that keeps its summary only.
    #[sqlx(try_from = "super::Flag")]
    pub store_series: bool,
    /// The sweep it belongs to; None for a run submitted on its own.
    pub sweep_id: Option<String>,
}

/// The columns of a [`Claimed`] run.
const CLAIMED: &str = "seq, id, request, priority, store_series, sweep_id";

/// The priority of sweep runs: claimed after every queued interactive run (priority 0).
pub const SWEEP_PRIORITY: i64 = 10;

pub use super::lease::Lease;
use super::lease::{self, Leased, Reaped};

/// The leased rows of `runs`: a running run is its holder's.
const LEASED: Leased = Leased {
    table: "runs",
    key: "seq",
    live: "status = 'running'",
};

/// Takes the queued run of the lowest priority number (interactive runs before sweep
/// runs), the oldest among them, and marks it running (on PostgreSQL, leased to the
/// holder on the store's clock).
pub async fn claim_next(pool: &Pool, lease: Lease<'_>) -> sqlx::Result<Option<Claimed>> {
    lease::claim_next(
        pool,
        "runs",
        ", progress = 0",
        "priority, seq",
        CLAIMED,
        lease,
    )
    .await
}

/// Claims up to `n` more queued runs of `head`'s sweep after it (same priority, by seq),
/// marked running as [`claim_next`] marks one, in one statement: the runs a worker
/// computes one after the other on one thread and stores in one statement (a sweep's
/// summary-only runs, issue 31 item 1). In seq order; on PostgreSQL leased to the
/// holder, skipping rows another instance is claiming. Empty for a run of no sweep.
pub async fn claim_following(
    pool: &Pool,
    head: &Claimed,
    n: usize,
    lease: Lease<'_>,
) -> sqlx::Result<Vec<Claimed>> {
    let Some(sweep_id) = head.sweep_id.as_deref() else {
        return Ok(Vec::new());
    };
    if n == 0 {
        return Ok(Vec::new());
    }
    let shared = Store::of_pool(pool) == Store::Postgres;
    // SQLite walks `runs_by_sweep` (sweep_id, status, then the rowid: seq) from the head
    // on, in seq order, and stops after n rows.
    let (lease_set, lock, first) = if shared {
        (
            format!(", {}", lease::take(2, 3)),
            " FOR UPDATE SKIP LOCKED",
            4,
        )
    } else {
        (String::new(), "", 2)
    };
    let mut p = Placeholders(first - 1);
    let (sweep, priority, after, limit) = (p.take(), p.take(), p.take(), p.take());
    let sql = format!(
        "UPDATE runs SET status = 'running', started_at = $1, progress = 0, \
         attempts = attempts + 1{lease_set} WHERE seq IN (SELECT seq FROM runs \
         WHERE sweep_id = {sweep} AND status = 'queued' AND priority = {priority} \
         AND seq > {after} ORDER BY seq LIMIT {limit}{lock}) RETURNING {CLAIMED}"
    );
    let mut q = sqlx::query_as(sqlx::AssertSqlSafe(sql)).bind(now());
    if shared {
        q = q.bind(lease.holder).bind(lease.seconds);
    }
    let mut claimed: Vec<Claimed> = q
        .bind(sweep_id)
        .bind(head.priority)
        .bind(head.seq)
        .bind(n as i64)
        .fetch_all(pool)
        .await?;
    claimed.sort_by_key(|c| c.seq);
    Ok(claimed)
}

/// Extends the holder's leases of running runs `seqs` in one statement; gives the seqs
/// still the holder's (the others finished, were cancelled or deleted, or were taken
/// over). All of them on SQLite, where nothing is written.
pub async fn renew_leases(pool: &Pool, seqs: &[i64], lease: Lease<'_>) -> sqlx::Result<Vec<i64>> {
    if Store::of_pool(pool) == Store::Sqlite || seqs.is_empty() {
        return Ok(seqs.to_vec());
    }
    let mut p = Placeholders(2);
    let list: Vec<String> = seqs.iter().map(|_| p.take()).collect();
    let sql = format!(
        "UPDATE runs SET leased_until = now() + make_interval(secs => $1) \
         WHERE leased_by = $2 AND status = 'running' AND seq IN ({}) RETURNING seq",
        list.join(", ")
    );
    let mut q = sqlx::query_scalar(sqlx::AssertSqlSafe(sql))
        .bind(lease.seconds)
        .bind(lease.holder);
    for seq in seqs {
        q = q.bind(*seq);
    }
    q.fetch_all(pool).await
}

/// Extends the holder's lease of a running run; false when the run is no longer its
/// (finished, cancelled, deleted, or taken over after the lease ran out). Always true on
/// SQLite.
pub async fn renew_lease(pool: &Pool, seq: i64, lease: Lease<'_>) -> sqlx::Result<bool> {
    lease::renew(pool, LEASED, lease::Bind::Int(seq), "", &[], lease).await
}

/// A run whose lease ran out (PostgreSQL): queued again, or failed at the limit.
#[derive(Debug, Clone, FromRow)]
pub struct Expired {
    pub id: String,
    pub status: String,
    pub priority: i64,
}

/// Takes back the runs whose lease has run out (their instance died or lost the store):
/// queued again, or failed with `error` once they have had `max_attempts` claims.
pub async fn reap_expired(
    pool: &Pool,
    max_attempts: i64,
    error: &str,
) -> sqlx::Result<Vec<Expired>> {
    let returning = "id, status, priority";
    lease::reap_expired(
        pool,
        LEASED,
        Reaped::Released,
        returning,
        max_attempts,
        error,
    )
    .await
}

/// Stores a finished run's results and series in one transaction; false (and nothing
/// stored) when the run is no longer running (cancelled or deleted meanwhile).
pub async fn finish_done(
    pool: &Pool,
    seq: i64,
    lease: Lease<'_>,
    summary: &str,
    meta: &str,
    compute_ms: f64,
    channels: Option<&[Channel]>,
) -> sqlx::Result<bool> {
    let done = format!(
        "UPDATE runs SET status = 'done', progress = 1, finished_at = $1, summary = $2, \
         result_meta = $3, compute_ms = $4{} WHERE seq = $5 AND status = 'running'{}",
        leased_column(pool),
        lease::held_by(pool, 6)
    );
    let shared = Store::of_pool(pool) == Store::Postgres;
    let statement = |sql: &str| {
        let q = sqlx::query(sqlx::AssertSqlSafe(sql.to_string()))
            .bind(now())
            .bind(summary.to_string())
            .bind(meta.to_string())
            .bind(compute_ms)
            .bind(seq);
        if shared {
            q.bind(lease.holder.to_string())
        } else {
            q
        }
    };
    // Summary only (a sweep run with `store_series: false`): one statement, no
    // transaction around it (one round trip to the writer instead of three).
    let Some(channels) = channels else {
        let updated = statement(&done).execute(pool).await?.rows_affected();
        return Ok(updated == 1);
    };
    let mut tx = pool.begin().await?;
    let updated = statement(&done).execute(&mut *tx).await?.rows_affected();
    if updated == 0 {
        tx.rollback().await?;
        return Ok(false);
    }
    // No earlier attempt can have left series: they are stored in the same transaction
    // that marks the run done, and a done run is never claimed again.
    codec::insert(&mut tx, seq, channels).await?;
    tx.commit().await?;
    Ok(true)
}

/// One run's results, summary only, for [`finish_done_many`].
#[derive(Debug, Clone, Copy)]
pub struct Done<'a> {
    pub seq: i64,
    pub summary: &'a str,
    pub meta: &'a str,
    pub compute_ms: f64,
}

/// Rows per statement of [`finish_done_many`] (4 bound values each; see `sweeps::CHUNK`
/// for why not more).
const DONE_CHUNK: usize = 64;

/// Stores several runs' summaries (runs that keep no series) as [`finish_done`] stores
/// one, in one statement per 64 runs (one transaction); gives the seqs stored (a run
/// no longer running, or on PostgreSQL no longer the holder's, is left as it is).
pub async fn finish_done_many(
    pool: &Pool,
    done: &[Done<'_>],
    lease: Lease<'_>,
) -> sqlx::Result<Vec<i64>> {
    if done.is_empty() {
        return Ok(Vec::new());
    }
    let shared = Store::of_pool(pool) == Store::Postgres;
    let finished_at = now();
    let mut stored = Vec::with_capacity(done.len());
    let chunks = done.chunks(DONE_CHUNK);
    let mut tx = if chunks.len() > 1 {
        Some(pool.begin().await?)
    } else {
        None
    };
    for chunk in done.chunks(DONE_CHUNK) {
        let mut p = Placeholders(if shared { 2 } else { 1 });
        // The types said once, so that PostgreSQL reads the VALUES as the columns'.
        let rows: Vec<String> = chunk
            .iter()
            .map(|_| {
                format!(
                    "(CAST({} AS BIGINT), {}, {}, CAST({} AS DOUBLE PRECISION))",
                    p.take(),
                    p.take(),
                    p.take(),
                    p.take()
                )
            })
            .collect();
        let sql = format!(
            "WITH v (k, summary_v, meta_v, ms_v) AS (VALUES {}) \
             UPDATE runs SET status = 'done', progress = 1, finished_at = $1, \
             summary = v.summary_v, result_meta = v.meta_v, compute_ms = v.ms_v{} \
             FROM v WHERE runs.seq = v.k AND runs.status = 'running'{} RETURNING seq",
            rows.join(", "),
            leased_column(pool),
            if shared {
                " AND runs.leased_by = $2"
            } else {
                ""
            },
        );
        let mut q = sqlx::query_scalar(sqlx::AssertSqlSafe(sql)).bind(finished_at.clone());
        if shared {
            q = q.bind(lease.holder);
        }
        for d in chunk {
            q = q
                .bind(d.seq)
                .bind(d.summary)
                .bind(d.meta)
                .bind(d.compute_ms);
        }
        let seqs: Vec<i64> = match tx.as_mut() {
            Some(tx) => q.fetch_all(&mut **tx).await?,
            None => q.fetch_all(pool).await?,
        };
        stored.extend(seqs);
    }
    if let Some(tx) = tx {
        tx.commit().await?;
    }
    Ok(stored)
}

/// `, leased_until = NULL` where runs have leases (PostgreSQL).
fn leased_column(pool: &Pool) -> &'static str {
    match Store::of_pool(pool) {
        Store::Sqlite => "",
        Store::Postgres => ", leased_until = NULL",
    }
}

pub async fn finish_failed(
    pool: &Pool,
    seq: i64,
    lease: Lease<'_>,
    error: &str,
    compute_ms: f64,
) -> sqlx::Result<bool> {
    let sql = format!(
        "UPDATE runs SET status = 'failed', finished_at = $1, error = $2, compute_ms = $3{} \
         WHERE seq = $4 AND status = 'running'{}",
        leased_column(pool),
        lease::held_by(pool, 5)
    );
    let mut q = sqlx::query(sqlx::AssertSqlSafe(sql))
        .bind(now())
        .bind(error)
        .bind(compute_ms)
        .bind(seq);
    if Store::of_pool(pool) == Store::Postgres {
        q = q.bind(lease.holder);
    }
    Ok(q.execute(pool).await?.rows_affected() == 1)
}

pub async fn set_progress(pool: &Pool, seq: i64, progress: f64) -> sqlx::Result<()> {
    sqlx::query("UPDATE runs SET progress = $1 WHERE seq = $2 AND status = 'running'")
        .bind(progress)
        .bind(seq)
        .execute(pool)
        .await?;
    Ok(())
}

/// What cancelling did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Cancel {
    /// `sweep`: the run belonged to a sweep (its room in the queue is the sweeps').
    WasQueued {
        sweep: bool,
    },
    WasRunning,
    NotFound,
    /// Already finished: the status it has.
    Finished(String),
}

pub async fn cancel(pool: &Pool, id: &str) -> sqlx::Result<Cancel> {
    let mut tx = pool.begin().await?;
    let row: Option<(String, i64)> =
        sqlx::query_as("SELECT status, priority FROM runs WHERE id = $1")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
    let sweep = row.as_ref().is_some_and(|(_, p)| *p > 0);
    let outcome = match row.as_ref().map(|(s, _)| s.as_str()) {
        None => Cancel::NotFound,
        Some(s @ ("queued" | "running")) => {
            sqlx::query("UPDATE runs SET status = 'cancelled', finished_at = $1 WHERE id = $2")
                .bind(now())
                .bind(id)
                .execute(&mut *tx)
                .await?;
            if s == "queued" {
                Cancel::WasQueued { sweep }
            } else {
                Cancel::WasRunning
            }
        }
        Some(other) => Cancel::Finished(other.to_string()),
    };
    tx.commit().await?;
    Ok(outcome)
}

/// What deleting did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Delete {
    /// `sweep`: the run belonged to a sweep.
    Deleted {
        was_queued: bool,
        sweep: bool,
    },
    NotFound,
    Running,
    InComparison(String),
}

pub async fn delete(pool: &Pool, id: &str) -> sqlx::Result<Delete> {
    let mut tx = pool.begin().await?;
    let row: Option<(String, Option<String>, i64)> =
        sqlx::query_as("SELECT status, comparison_id, priority FROM runs WHERE id = $1")
            .bind(id)
            .fetch_optional(&mut *tx)
            .await?;
    let outcome = match row {
        None => Delete::NotFound,
        Some((status, _, _)) if status == "running" => Delete::Running,
        Some((_, Some(comparison), _)) => Delete::InComparison(comparison),
        Some((status, None, priority)) => {
            sqlx::query("DELETE FROM runs WHERE id = $1")
                .bind(id)
                .execute(&mut *tx)
                .await?;
            Delete::Deleted {
                was_queued: status == "queued",
                sweep: priority > 0,
            }
        }
    };
    tx.commit().await?;
    Ok(outcome)
}

/// Puts runs a dead process left `running` back in the queue; returns how many. SQLite
/// only (one process owns the store): on PostgreSQL other instances' runs are running,
/// and a dead instance's come back when their lease runs out.
pub async fn requeue_running(pool: &Pool) -> sqlx::Result<u64> {
    Ok(
        sqlx::query("UPDATE runs SET status = 'queued', progress = 0, started_at = NULL WHERE status = 'running'")
            .execute(pool)
            .await?
            .rows_affected(),
    )
}

/// Puts this instance's running runs back in the queue (shutting down): on SQLite every
/// running run, on PostgreSQL those it holds the lease of.
pub async fn requeue_held(pool: &Pool, holder: &str) -> sqlx::Result<u64> {
    if Store::of_pool(pool) == Store::Sqlite {
        return requeue_running(pool).await;
    }
    Ok(sqlx::query(
        "UPDATE runs SET status = 'queued', progress = 0, started_at = NULL, \
         leased_until = NULL, leased_by = NULL WHERE status = 'running' AND leased_by = $1",
    )
    .bind(holder)
    .execute(pool)
    .await?
    .rows_affected())
}

pub async fn count_status(pool: &Pool, status: &str) -> sqlx::Result<i64> {
    sqlx::query_scalar("SELECT COUNT(*) FROM runs WHERE status = $1")
        .bind(status)
        .fetch_one(pool)
        .await
}

/// Queued runs: (interactive, of sweeps).
pub async fn count_queued(pool: &Pool) -> sqlx::Result<(i64, i64)> {
    sqlx::query_as(
        "SELECT COALESCE(SUM(CASE WHEN priority = 0 THEN 1 ELSE 0 END), 0), \
         COALESCE(SUM(CASE WHEN priority > 0 THEN 1 ELSE 0 END), 0) \
         FROM runs WHERE status = 'queued'",
    )
    .fetch_one(pool)
    .await
}

/// What a done run's series needs to be recomputed when it was not stored: whether it
/// was stored, and the stored request.
pub async fn series_source(pool: &Pool, seq: i64) -> sqlx::Result<Option<(bool, String)>> {
    let row: Option<(super::Flag, String)> =
        sqlx::query_as("SELECT store_series, request FROM runs WHERE seq = $1")
            .bind(seq)
            .fetch_optional(pool)
            .await?;
    Ok(row.map(|(stored, request)| (stored.0, request)))
}

pub async fn seq_of(pool: &Pool, id: &str) -> sqlx::Result<Option<(i64, String)>> {
    sqlx::query_as("SELECT seq, status FROM runs WHERE id = $1")
        .bind(id)
        .fetch_optional(pool)
        .await
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::friction::FrictionModel;
    use crate::model::robot::MotorGroup;
    use crate::simulation::ModelKind;

    fn meta() -> RunMeta {
        RunMeta {
            architecture: "mecanum".into(),
            friction: FrictionModel::Contact,
            model: ModelKind::Dynamic,
            motors: vec![MotorGroup {
                name: "left".into(),
                wheels: vec![0, 2],
            }],
            sample_hz: 1000.0,
            samples: 1234,
            supply_v: 24.5,
            warnings: vec!["w".into()],
            wheels: 4,
        }
    }

    #[test]
    fn a_run_meta_is_stored_as_the_json_object_it_replaced() {
        // The object the worker wrote with `json!` before RunMeta: same text, byte for byte.
        let m = meta();
        let before = serde_json::json!({
            "model": m.model, "friction": m.friction, "supply_v": m.supply_v,
            "sample_hz": m.sample_hz, "samples": m.samples, "architecture": m.architecture,
            "wheels": m.wheels, "motors": m.motors, "warnings": m.warnings,
        })
        .to_string();
        assert_eq!(m.to_json(), before);
    }

    #[test]
    fn a_run_stored_before_motor_groups_reads_and_a_corrupt_meta_is_an_error() {
        let old = r#"{"architecture":"skid_steer","friction":"seed","model":"quasi_static",
            "sample_hz":100.0,"samples":10,"supply_v":12.0,"warnings":[]}"#;
        let read: RunMeta = serde_json::from_str(old).unwrap();
        assert!(read.motors.is_empty() && read.wheels == 0);
        assert_eq!(read.model, ModelKind::QuasiStatic);
        let mut row = RunRow {
            seq: 1,
            id: "r".into(),
            status: "done".into(),
            label: None,
            scenario: None,
            comparison_id: None,
            request: "{}".into(),
            progress: 1.0,
            attempts: 1,
            created_at: String::new(),
            started_at: None,
            finished_at: None,
            compute_ms: None,
            error: None,
            summary: None,
            result_meta: Some(meta().to_json()),
            sweep_id: None,
        };
        assert_eq!(row.meta().unwrap(), Some(meta()));
        row.result_meta = Some(r#"{"architecture": 3}"#.into());
        assert!(row.meta().is_err());
        row.result_meta = None;
        assert_eq!(row.meta().unwrap(), None);
    }
}
