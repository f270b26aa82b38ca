//! The SQLite store, set up once: WAL, foreign keys, busy timeout, migrations at start.
//! Writes go through a one-connection pool (SQLite has one writer anyway; queuing them in
//! the pool avoids `SQLITE_BUSY`), reads through a small pool of their own.

pub mod calibrations;
pub mod comparisons;
pub mod experiments;
pub mod runs;
pub mod series;

use std::str::FromStr;
use std::time::Duration;

use anyhow::Context;
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};

/// The two pools of one database.
#[derive(Clone, Debug)]
pub struct Db {
    pub writer: SqlitePool,
    pub reader: SqlitePool,
}

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");

impl Db {
    /// Opens (creating if missing) and migrates the database at a sqlx SQLite URL.
    pub async fn connect(url: &str) -> anyhow::Result<Db> {
        let options = SqliteConnectOptions::from_str(url)
            .with_context(|| {
                format!("`{url}` is not a SQLite URL (e.g. sqlite://omnisim.db or sqlite::memory:)")
            })?
            .create_if_missing(true)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(10));
        let in_memory = url.contains(":memory:") || url.contains("mode=memory");
        let db = if in_memory {
            // Each connection to `sqlite::memory:` would be its own database: use one,
            // kept open for the life of the process.
            let pool = SqlitePoolOptions::new()
                .max_connections(1)
                .min_connections(1)
                .idle_timeout(None)
                .max_lifetime(None)
                .connect_with(options)
                .await
                .context("opening the in-memory database")?;
            Db {
                writer: pool.clone(),
                reader: pool,
            }
        } else {
            let options = options
                .journal_mode(SqliteJournalMode::Wal)
                .synchronous(SqliteSynchronous::Normal)
                .pragma("journal_size_limit", (64 * 1024 * 1024).to_string())
                // Checkpoints (and their fsync) run on a background task, not in the
                // middle of a request's commit: see `checkpoint_loop`.
                .pragma("wal_autocheckpoint", "0");
            let writer = SqlitePoolOptions::new()
                .max_connections(1)
                .min_connections(1)
                .acquire_timeout(Duration::from_secs(30))
                .connect_with(options.clone())
                .await
                .with_context(|| format!("opening the database `{url}`"))?;
            let reader = SqlitePoolOptions::new()
                .max_connections(4)
                .acquire_timeout(Duration::from_secs(30))
                .connect_with(options)
                .await
                .with_context(|| format!("opening the database `{url}` for reading"))?;
            let db = Db { writer, reader };
            tokio::spawn(checkpoint_loop(db.reader.clone()));
            db
        };
        MIGRATOR
            .run(&db.writer)
            .await
            .context("applying migrations")?;
        Ok(db)
    }

    pub async fn ping(&self) -> bool {
        sqlx::query_scalar::<_, i64>("SELECT 1")
            .fetch_one(&self.reader)
            .await
            .is_ok()
    }

    pub async fn close(&self) {
        self.reader.close().await;
        self.writer.close().await;
    }
}

/// Now, RFC 3339 UTC with milliseconds (sorts as text).
pub fn now() -> String {
    let now = time::OffsetDateTime::now_utc();
    let format = time::macros::format_description!(
        "[year]-[month]-[day]T[hour]:[minute]:[second].[subsecond digits:3]Z"
    );
    now.format(&format).unwrap_or_default()
}

/// Copies the WAL into the database file four times a second. PASSIVE never blocks the
/// writer; once a checkpoint has caught up, the next write starts the WAL file over.
async fn checkpoint_loop(reader: SqlitePool) {
    let mut tick = tokio::time::interval(Duration::from_millis(250));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        tick.tick().await;
        if reader.is_closed() {
            return;
        }
        if let Err(e) = sqlx::query("PRAGMA wal_checkpoint(PASSIVE)")
            .execute(&reader)
            .await
        {
            if reader.is_closed() {
                return;
            }
            tracing::warn!(error = %e, "WAL checkpoint failed");
        }
    }
}
