//! Leased queue rows (issue 28 item 4): runs, long jobs and calibrations are claimed by
//! one instance of a shared (PostgreSQL) store at a time, under a lease on the store's
//! clock (`leased_by`, `leased_until`) that the holder renews and the others reap when it
//! runs out. The SQL of a lease is written once here; each table's module says which
//! rows, keys and columns. SQLite's queue belongs to one process and has no leases: a
//! renewal is always granted and nothing is ever reaped.

use std::future::Future;
use std::time::Duration;

use sqlx::any::AnyRow;

use super::{Pool, Store, now};

/// Who holds a claimed row and for how long: the lease of a shared (PostgreSQL) queue.
#[derive(Debug, Clone, Copy)]
pub struct Lease<'a> {
    /// The instance's id.
    pub holder: &'a str,
    pub seconds: f64,
}

/// `leased_by = $h, leased_until = now() + make_interval(secs => $s)`: a lease taken
/// (or taken again) on the store's clock.
pub fn take(holder: usize, seconds: usize) -> String {
    format!("leased_by = ${holder}, leased_until = now() + make_interval(secs => ${seconds})")
}

/// `AND leased_by = $N` on PostgreSQL: only the holder of a row's lease stores its end
/// (an instance that lost its lease while computing drops its results); nothing on
/// SQLite.
pub fn held_by(pool: &Pool, n: usize) -> String {
    match Store::of_pool(pool) {
        Store::Sqlite => String::new(),
        Store::Postgres => format!(" AND leased_by = ${n}"),
    }
}

/// A value a lease statement binds beside the lease.
#[derive(Debug, Clone, Copy)]
pub enum Bind<'a> {
    Int(i64),
    Real(f64),
    Text(&'a str),
    MaybeText(Option<&'a str>),
}

fn bind<'q>(
    q: sqlx::query::Query<'q, sqlx::Any, sqlx::any::AnyArguments>,
    value: Bind<'q>,
) -> sqlx::query::Query<'q, sqlx::Any, sqlx::any::AnyArguments> {
    match value {
        Bind::Int(v) => q.bind(v),
        Bind::Real(v) => q.bind(v),
        Bind::Text(v) => q.bind(v),
        Bind::MaybeText(v) => q.bind(v),
    }
}

/// The leased rows of one table: which row (`key` column), while which statuses it is
/// the holder's (`live`, an SQL condition on `status`).
#[derive(Debug, Clone, Copy)]
pub struct Leased {
    pub table: &'static str,
    pub key: &'static str,
    pub live: &'static str,
}

/// Extends the holder's lease of row `key` and sets `set` (`progress = $2`, each
/// placeholder numbered from 2 in order) with `values`; false when the row is no longer
/// the holder's (finished, cancelled from any instance, deleted, or taken over after the
/// lease ran out). Always true on SQLite, where nothing is written.
pub async fn renew(
    pool: &Pool,
    rows: Leased,
    key: Bind<'_>,
    set: &str,
    values: &[Bind<'_>],
    lease: Lease<'_>,
) -> sqlx::Result<bool> {
    if Store::of_pool(pool) == Store::Sqlite {
        return Ok(true);
    }
    let n = 2 + values.len();
    let set = if set.is_empty() {
        String::new()
    } else {
        format!(", {set}")
    };
    let sql = format!(
        "UPDATE {table} SET leased_until = now() + make_interval(secs => $1){set} \
         WHERE {key} = ${n} AND {live} AND leased_by = ${holder}",
        table = rows.table,
        key = rows.key,
        live = rows.live,
        holder = n + 1,
    );
    let mut q = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(lease.seconds);
    for v in values {
        q = bind(q, *v);
    }
    let renewed = bind(q, key)
        .bind(lease.holder)
        .execute(pool)
        .await?
        .rows_affected();
    Ok(renewed == 1)
}

/// What becomes of a reaped row beside its status.
#[derive(Debug, Clone, Copy)]
pub enum Reaped<'a> {
    /// Released: progress 0, no lease (a worker claims it again).
    Released,
    /// Leased at once to this holder, which runs it (a calibration taken over).
    TakenOver(Lease<'a>),
}

/// Takes back the rows whose lease has run out (their instance died or lost the
/// store): queued again, or failed with `error` once they have had `max_attempts`
/// claims; gives the `returning` columns of each. One statement (`FOR UPDATE SKIP
/// LOCKED`: two instances reaping at once take different rows). Nothing on SQLite (a
/// stopped process's rows are queued again at its next start).
pub async fn reap_expired<R>(
    pool: &Pool,
    rows: Leased,
    then: Reaped<'_>,
    returning: &str,
    max_attempts: i64,
    error: &str,
) -> sqlx::Result<Vec<R>>
where
    R: for<'r> sqlx::FromRow<'r, AnyRow> + Send + Unpin,
{
    if Store::of_pool(pool) == Store::Sqlite {
        return Ok(Vec::new());
    }
    let after = match then {
        Reaped::Released => "progress = 0, leased_until = NULL, leased_by = NULL".to_string(),
        Reaped::TakenOver(_) => take(4, 5),
    };
    let sql = format!(
        "UPDATE {table} SET \
         status = CASE WHEN attempts >= $1 THEN 'failed' ELSE 'queued' END, \
         error = CASE WHEN attempts >= $1 THEN $2 ELSE error END, \
         finished_at = CASE WHEN attempts >= $1 THEN $3 ELSE NULL END, \
         started_at = CASE WHEN attempts >= $1 THEN started_at ELSE NULL END, \
         {after} \
         WHERE {key} IN (SELECT {key} FROM {table} WHERE {live} \
         AND leased_until < now() FOR UPDATE SKIP LOCKED) \
         RETURNING {returning}",
        table = rows.table,
        key = rows.key,
        live = rows.live,
    );
    let q = sqlx::query_as(sqlx::AssertSqlSafe(sql))
        .bind(max_attempts)
        .bind(error)
        .bind(now());
    match then {
        Reaped::Released => q.fetch_all(pool).await,
        Reaped::TakenOver(lease) => {
            q.bind(lease.holder)
                .bind(lease.seconds)
                .fetch_all(pool)
                .await
        }
    }
}

/// Takes the first queued row of `rows` in `order` and marks it running (`started_at`,
/// one more attempt, and `set`), giving its `returning` columns; on PostgreSQL leased to
/// the holder, skipping rows another instance is claiming (`SKIP LOCKED`). One
/// statement: no other claimer can take the same row.
pub async fn claim_next<R>(
    pool: &Pool,
    table: &str,
    set: &str,
    order: &str,
    returning: &str,
    lease: Lease<'_>,
) -> sqlx::Result<Option<R>>
where
    R: for<'r> sqlx::FromRow<'r, AnyRow> + Send + Unpin,
{
    let head = format!(
        "UPDATE {table} SET status = 'running', started_at = $1{set}, attempts = attempts + 1"
    );
    match Store::of_pool(pool) {
        Store::Sqlite => {
            sqlx::query_as(sqlx::AssertSqlSafe(format!(
                "{head} WHERE seq = (SELECT seq FROM {table} \
                 WHERE status = 'queued' ORDER BY {order} LIMIT 1) RETURNING {returning}"
            )))
            .bind(now())
            .fetch_optional(pool)
            .await
        }
        // Instances share the queue: `SKIP LOCKED` lets each take another row instead of
        // waiting for the one a second instance is claiming. One statement, so the row
        // lock lasts only as long as the claim.
        Store::Postgres => {
            sqlx::query_as(sqlx::AssertSqlSafe(format!(
                "{head}, {lease} WHERE seq = (SELECT seq FROM {table} WHERE status = 'queued' \
                 ORDER BY {order} LIMIT 1 FOR UPDATE SKIP LOCKED) RETURNING {returning}",
                lease = take(2, 3)
            )))
            .bind(now())
            .bind(lease.holder)
            .bind(lease.seconds)
            .fetch_optional(pool)
            .await
        }
    }
}

/// Keeps a lease: calls `renew` every `every` until it answers false (the row is no
/// longer the holder's), then returns. A renewal that fails (the store does not answer)
/// goes to `failed` and is tried again at the next tick: the work goes on meanwhile.
pub async fn renew_until_lost<F, Fut>(every: Duration, mut renew: F, failed: impl Fn(sqlx::Error))
where
    F: FnMut() -> Fut,
    Fut: Future<Output = sqlx::Result<bool>>,
{
    loop {
        tokio::time::sleep(every).await;
        match renew().await {
            Ok(true) => {}
            Ok(false) => return,
            Err(e) => failed(e),
        }
    }
}
