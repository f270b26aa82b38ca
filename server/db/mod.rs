//! The store, set up once: SQLite (the default, embedded) or PostgreSQL (shared by
//! several instances, issue 18), through sqlx's `Any` driver so that one set of queries
//! (with `$1` placeholders, which both accept) serves both; the few statements whose SQL
//! differs ask [`Store`]. Migrations run at start, from `migrations/` for SQLite and
//! `migrations/postgres/` for PostgreSQL.
//!
//! SQLite: WAL, foreign keys, busy timeout; writes go through a one-connection pool
//! (SQLite has one writer anyway; queuing them in the pool avoids `SQLITE_BUSY`), reads
//! through a small pool of their own. PostgreSQL: one pool for both.

pub mod calibrations;
pub mod codec;
pub mod comparisons;
pub mod experiments;
pub mod lease;
pub mod long_jobs;
pub mod runs;
pub mod sweeps;

use std::str::FromStr;
use std::sync::{Arc, RwLock};
use std::time::Duration;

use anyhow::Context;
use futures_util::future::BoxFuture;
use sqlx::any::{AnyPoolOptions, AnyTypeInfoKind};
use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};

/// A pool of connections to the store, whichever it is.
pub type Pool = sqlx::AnyPool;
/// One connection to the store (a transaction derefs to it).
pub type Conn = sqlx::AnyConnection;

/// Which engine the store is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Store {
    Sqlite,
    Postgres,
}

impl Store {
    /// The engine a `--db` URL names: `postgres://` or `postgresql://`, else SQLite.
    pub fn of_url(url: &str) -> Store {
        if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Store::Postgres
        } else {
            Store::Sqlite
        }
    }

    /// The engine behind a pool.
    pub fn of_pool(pool: &Pool) -> Store {
        Store::of_url(pool.connect_options().database_url.as_str())
    }

    /// `sqlite` or `postgres`, as `GET /api/health` reports it.
    pub fn as_str(self) -> &'static str {
        match self {
            Store::Sqlite => "sqlite",
            Store::Postgres => "postgres",
        }
    }
}

/// The two pools of one database (one pool, twice, on PostgreSQL).
#[derive(Clone, Debug)]
pub struct Db {
    pub writer: Pool,
    pub reader: Pool,
    pub store: Store,
    /// What the integrity check of the store found so far (`GET /api/health`).
    pub integrity: Arc<RwLock<Integrity>>,
}

/// How long after the start the background integrity check begins.
pub const CHECK_DELAY: Duration = Duration::from_millis(250);

/// What the integrity check of a SQLite file found: `GET /api/health`'s `integrity`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Integrity {
    /// The background `PRAGMA quick_check` is reading the store.
    Checking,
    Ok,
    /// What `quick_check` reported (its first five lines).
    Damaged(String),
    /// No check: PostgreSQL checks its own pages (`pg_amcheck`), an in-memory store
    /// starts empty.
    NotChecked,
}

impl Integrity {
    /// `checking`, `ok`, `damaged: ...` or `not_checked`.
    pub fn describe(&self) -> String {
        match self {
            Integrity::Checking => "checking".into(),
            Integrity::Ok => "ok".into(),
            Integrity::Damaged(what) => format!("damaged: {what}"),
            Integrity::NotChecked => "not_checked".into(),
        }
    }
}

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations");
static PG_MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/postgres");

/// Connections to PostgreSQL per instance (its workers, the intake, requests).
const PG_CONNECTIONS: u32 = 10;

impl Db {
    /// Opens (creating if missing) and migrates the database at a sqlx URL: SQLite
    /// (`sqlite://FILE`, a path, `sqlite::memory:`) or PostgreSQL (`postgres://...`).
    pub async fn connect(url: &str) -> anyhow::Result<Db> {
        sqlx::any::install_default_drivers();
        match Store::of_url(url) {
            Store::Sqlite => Db::connect_sqlite(url).await,
            Store::Postgres => Db::connect_postgres(url).await,
        }
    }

    async fn connect_postgres(url: &str) -> anyhow::Result<Db> {
        let pool = AnyPoolOptions::new()
            .max_connections(PG_CONNECTIONS)
            .acquire_timeout(Duration::from_secs(30))
            .connect(url)
            .await
            .with_context(|| format!("connecting to the PostgreSQL store `{}`", redact(url)))?;
        // Several instances may start at once: the migrator takes an advisory lock.
        PG_MIGRATOR
            .run(&pool)
            .await
            .context("applying migrations")?;
        Ok(Db {
            writer: pool.clone(),
            reader: pool,
            store: Store::Postgres,
            integrity: Arc::new(RwLock::new(Integrity::NotChecked)),
        })
    }

    async fn connect_sqlite(url: &str) -> anyhow::Result<Db> {
        let options = SqliteConnectOptions::from_str(url)
            .with_context(|| {
                format!("`{url}` is not a SQLite URL (e.g. sqlite://omnisim.db or sqlite::memory:)")
            })?
            .create_if_missing(true)
            .foreign_keys(true)
            .busy_timeout(Duration::from_secs(10));
        let in_memory = url.contains(":memory:") || url.contains("mode=memory");
        // The `Any` driver opens SQLite from a URL: the file exists (created here, with
        // the native driver, which also checks it), the rest is said per connection.
        let any_url = if url.starts_with("sqlite:") {
            url.to_string()
        } else {
            format!("sqlite:{url}")
        };
        let db = if in_memory {
            // Each connection to `sqlite::memory:` would be its own database: use one,
            // kept open for the life of the process.
            let pool = AnyPoolOptions::new()
                .max_connections(1)
                .min_connections(1)
                .idle_timeout(None)
                .max_lifetime(None)
                .after_connect(|conn, _| {
                    Box::pin(async move {
                        sqlx::Executor::execute(
                            &mut *conn,
                            "PRAGMA foreign_keys = ON; PRAGMA busy_timeout = 10000",
                        )
                        .await?;
                        Ok(())
                    })
                })
                .connect(&any_url)
                .await
                .context("opening the in-memory database")?;
            Db {
                writer: pool.clone(),
                reader: pool,
                store: Store::Sqlite,
                integrity: Arc::new(RwLock::new(Integrity::NotChecked)),
            }
        } else {
            let native = options
                .journal_mode(SqliteJournalMode::Wal)
                .synchronous(SqliteSynchronous::Normal);
            {
                let check = SqlitePoolOptions::new()
                    .max_connections(1)
                    .acquire_timeout(Duration::from_secs(30))
                    .connect_with(native)
                    .await
                    .map_err(|e| {
                        anyhow::anyhow!("opening the database `{url}`: {e}. {}", recovery_hint(url))
                    })?;
                let checked = probe(&check, url).await;
                check.close().await;
                checked?;
            }
            // No ping before each use (sqlx's default): a connection to a local file does
            // not go away unseen, and the ping is one more round trip to the connection's
            // thread per statement (issue 31 item 1: a sweep run's claim and store).
            let writer = AnyPoolOptions::new()
                .max_connections(1)
                .min_connections(1)
                .test_before_acquire(false)
                .acquire_timeout(Duration::from_secs(30))
                .after_connect(sqlite_pragmas)
                .connect(&any_url)
                .await
                .map_err(|e| {
                    anyhow::anyhow!("opening the database `{url}`: {e}. {}", recovery_hint(url))
                })?;
            let reader = AnyPoolOptions::new()
                .max_connections(4)
                .test_before_acquire(false)
                .acquire_timeout(Duration::from_secs(30))
                .after_connect(sqlite_pragmas)
                .connect(&any_url)
                .await
                .with_context(|| format!("opening the database `{url}` for reading"))?;
            let db = Db {
                writer,
                reader,
                store: Store::Sqlite,
                // Until `spawn_integrity_check` starts the check: `omnisim migrate` opens
                // the store without one.
                integrity: Arc::new(RwLock::new(Integrity::NotChecked)),
            };
            let mut wal = file_of(url)?
                .context("a SQLite file store has a file")?
                .into_os_string();
            wal.push("-wal");
            tokio::spawn(checkpoint_loop(db.clone(), wal.into()));
            db
        };
        MIGRATOR
            .run(&db.writer)
            .await
            .context("applying migrations")?;
        Ok(db)
    }

    /// The integrity of the store as last checked.
    pub fn integrity(&self) -> Integrity {
        self.integrity
            .read()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    /// Starts `PRAGMA quick_check` of a SQLite file on a connection of its own, in the
    /// background, [`CHECK_DELAY`] after the start: it reads the whole store (~0.05 ms per stored run), which a server
    /// need not wait for to answer (issue 31 item 4); `integrity` says `checking` until
    /// it is done, then `ok` or `damaged: ...` (logged as an error). The start itself
    /// refuses a file whose header, schema or any table's root and first pages do not
    /// read (see `probe`). Nothing for PostgreSQL or an in-memory store.
    pub fn spawn_integrity_check(&self, url: &str) {
        let Ok(Some(_)) = file_of(url) else {
            return;
        };
        let set = {
            let cell = self.integrity.clone();
            move |value: Integrity| {
                *cell
                    .write()
                    .unwrap_or_else(std::sync::PoisonError::into_inner) = value;
            }
        };
        set(Integrity::Checking);
        let url = url.to_string();
        tokio::spawn(async move {
            // After the start: on a small machine the check's reading would otherwise
            // compete with the start itself (and the first requests) for the cores.
            tokio::time::sleep(CHECK_DELAY).await;
            let found = match check(&url).await {
                Ok(()) => Integrity::Ok,
                Err(Damage::Damaged(what)) => {
                    tracing::error!(
                        "the store is damaged (PRAGMA quick_check: {what}). {}",
                        recovery_hint(&url)
                    );
                    Integrity::Damaged(what)
                }
                Err(Damage::Unreadable(e)) => {
                    tracing::error!("checking the store: {e:#}. {}", recovery_hint(&url));
                    Integrity::Damaged(format!("{e:#}"))
                }
            };
            set(found);
        });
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

/// How long a statement waits for a lock another connection holds.
const BUSY_TIMEOUT_MS: u64 = 10_000;

/// The settings of every connection to a SQLite file. Checkpoints (and their fsync) run
/// on a background task, not in the middle of a request's commit: see `checkpoint_loop`.
fn sqlite_pragmas(
    conn: &mut Conn,
    _meta: sqlx::pool::PoolConnectionMetadata,
) -> BoxFuture<'_, Result<(), sqlx::Error>> {
    Box::pin(async move {
        let pragmas = format!(
            "PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}; PRAGMA foreign_keys = ON; \
             PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL; \
             PRAGMA journal_size_limit = {JOURNAL_SIZE_LIMIT}; PRAGMA wal_autocheckpoint = 0"
        );
        sqlx::raw_sql(sqlx::AssertSqlSafe(pragmas))
            .execute(&mut *conn)
            .await?;
        Ok(())
    })
}

/// A PostgreSQL URL without its password, for messages.
pub fn redact(url: &str) -> String {
    let Some(scheme_end) = url.find("://").map(|i| i + 3) else {
        return url.to_string();
    };
    let rest = &url[scheme_end..];
    let authority = rest.find('/').map_or(rest, |i| &rest[..i]);
    match (authority.rfind('@'), authority.find(':')) {
        (Some(at), Some(colon)) if colon < at => format!(
            "{}{}:***{}",
            &url[..scheme_end],
            &authority[..colon],
            &url[scheme_end + at..]
        ),
        _ => url.to_string(),
    }
}

/// `$1, $2, ...`: the placeholders of one statement, numbered on as they are taken (the
/// `Any` driver's query builder writes `?`, which PostgreSQL does not take).
#[derive(Default)]
pub struct Placeholders(usize);

impl Placeholders {
    /// The next placeholder.
    pub fn take(&mut self) -> String {
        self.0 += 1;
        format!("${}", self.0)
    }

    /// `($k, ..., $k+width-1), (...)`: the rows of a multi-row `VALUES`.
    pub fn rows(&mut self, rows: usize, width: usize) -> String {
        let mut out = String::with_capacity(rows * width * 6);
        for r in 0..rows {
            if r > 0 {
                out.push_str(", ");
            }
            out.push('(');
            for c in 0..width {
                if c > 0 {
                    out.push_str(", ");
                }
                out.push_str(&self.take());
            }
            out.push(')');
        }
        out
    }
}

/// A stored flag: an `INTEGER` 0/1 in SQLite, a `BOOLEAN` in PostgreSQL (the `Any`
/// driver decodes neither as the other).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Flag(pub bool);

impl From<Flag> for bool {
    fn from(f: Flag) -> bool {
        f.0
    }
}

impl sqlx::Type<sqlx::Any> for Flag {
    fn type_info() -> sqlx::any::AnyTypeInfo {
        <bool as sqlx::Type<sqlx::Any>>::type_info()
    }

    fn compatible(ty: &sqlx::any::AnyTypeInfo) -> bool {
        matches!(
            ty.kind(),
            AnyTypeInfoKind::Bool
                | AnyTypeInfoKind::SmallInt
                | AnyTypeInfoKind::Integer
                | AnyTypeInfoKind::BigInt
        )
    }
}

impl<'r> sqlx::Decode<'r, sqlx::Any> for Flag {
    fn decode(value: sqlx::any::AnyValueRef<'r>) -> Result<Self, sqlx::error::BoxDynError> {
        if let Ok(b) = <bool as sqlx::Decode<sqlx::Any>>::decode(value.clone()) {
            return Ok(Flag(b));
        }
        <i64 as sqlx::Decode<sqlx::Any>>::decode(value).map(|i| Flag(i != 0))
    }
}

/// What to do about a store that will not open or fails its check.
fn recovery_hint(url: &str) -> String {
    format!(
        "If the file is damaged, stop every server using it and restore a backup with \
         `omnisim restore BACKUP --db {url}` (backups come from `omnisim backup FILE`), \
         or salvage what is readable with `sqlite3 DB .recover | sqlite3 NEW.db`"
    )
}

/// What `quick_check` found wrong, or why it could not run.
enum Damage {
    /// Its first five lines.
    Damaged(String),
    Unreadable(anyhow::Error),
}

/// `PRAGMA quick_check` on `pool`: the whole file's b-trees, pages and records.
async fn quick_check_on(pool: &SqlitePool) -> Result<(), Damage> {
    let rows: Vec<String> = sqlx::query_scalar("PRAGMA quick_check")
        .fetch_all(pool)
        .await
        .map_err(|e| Damage::Unreadable(e.into()))?;
    if rows.len() == 1 && rows[0] == "ok" {
        return Ok(());
    }
    let shown: Vec<&str> = rows.iter().take(5).map(String::as_str).collect();
    Err(Damage::Damaged(format!(
        "{}{}",
        shown.join("; "),
        if rows.len() > 5 { "; ..." } else { "" }
    )))
}

/// `PRAGMA quick_check`: refuses a damaged file (`omnisim backup`, a backup to restore).
async fn quick_check(pool: &SqlitePool, url: &str) -> anyhow::Result<()> {
    match quick_check_on(pool).await {
        Ok(()) => Ok(()),
        Err(Damage::Unreadable(e)) => Err(anyhow::anyhow!(
            "checking the database `{url}`: {e}. {}",
            recovery_hint(url)
        )),
        Err(Damage::Damaged(what)) => Err(anyhow::anyhow!(
            "the database `{url}` is damaged (PRAGMA quick_check: {what}). {}",
            recovery_hint(url)
        )),
    }
}

/// `omnisim check` and the server's background check: `quick_check` of the SQLite file
/// at `url`, on a connection of its own (a server may be running on it).
async fn check(url: &str) -> Result<(), Damage> {
    let options = SqliteConnectOptions::from_str(url)
        .map_err(|e| Damage::Unreadable(e.into()))?
        .create_if_missing(false)
        .busy_timeout(Duration::from_secs(30));
    let pool = SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(options)
        .await
        .map_err(|e| Damage::Unreadable(anyhow::anyhow!("opening the database `{url}`: {e}")))?;
    let checked = quick_check_on(&pool).await.map_err(|damage| match damage {
        Damage::Unreadable(e) => {
            Damage::Unreadable(e.context(format!("checking the database `{url}`")))
        }
        damaged => damaged,
    });
    pool.close().await;
    checked
}

/// `omnisim check`: the whole SQLite store's `quick_check` (while a server runs, too);
/// an error saying what is damaged and how to recover.
pub async fn check_store(url: &str) -> anyhow::Result<()> {
    if Store::of_url(url) == Store::Postgres {
        anyhow::bail!(
            "PostgreSQL checks its own pages: use pg_amcheck (or `omnisim check` on a SQLite store)"
        );
    }
    let Some(file) = file_of(url)? else {
        anyhow::bail!("an in-memory database cannot be checked from another process");
    };
    if !file.is_file() {
        anyhow::bail!("no store {}", file.display());
    }
    match check(url).await {
        Ok(()) => Ok(()),
        Err(Damage::Unreadable(e)) => Err(anyhow::anyhow!("{e:#}. {}", recovery_hint(url))),
        Err(Damage::Damaged(what)) => Err(anyhow::anyhow!(
            "the database `{url}` is damaged (PRAGMA quick_check: {what}). {}",
            recovery_hint(url)
        )),
    }
}

/// What the start checks, in constant time whatever the store holds: the header (the
/// open), the schema (`sqlite_master`) and, for every table, its root page and the pages
/// down to its first row. A file that is no database, a truncated or overwritten schema,
/// or a table whose root is garbage is refused before anything writes to it; damage deep
/// inside a table is what the background `quick_check` reports (`spawn_integrity_check`).
async fn probe(pool: &SqlitePool, url: &str) -> anyhow::Result<()> {
    let damaged = |what: String| {
        anyhow::anyhow!(
            "the database `{url}` is damaged ({what}). {}",
            recovery_hint(url)
        )
    };
    let tables: Vec<String> =
        sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table'")
            .fetch_all(pool)
            .await
            .map_err(|e| damaged(format!("reading the schema: {e}")))?;
    for table in tables {
        let sql = format!("SELECT 1 FROM \"{}\" LIMIT 1", table.replace('"', "\"\""));
        sqlx::query(sqlx::AssertSqlSafe(sql))
            .fetch_optional(pool)
            .await
            .map_err(|e| damaged(format!("reading the table `{table}`: {e}")))?;
    }
    Ok(())
}

/// Bytes the store takes: SQLite's live pages (freed pages, which new data reuses,
/// excluded); PostgreSQL's database size.
pub async fn used_bytes(pool: &Pool) -> sqlx::Result<u64> {
    let sql = match Store::of_pool(pool) {
        Store::Sqlite => {
            "SELECT (p.page_count - f.freelist_count) * s.page_size \
             FROM pragma_page_count() p, pragma_freelist_count() f, pragma_page_size() s"
        }
        Store::Postgres => "SELECT CAST(pg_database_size(current_database()) AS BIGINT)",
    };
    let used: i64 = sqlx::query_scalar(sql).fetch_one(pool).await?;
    Ok(used.max(0) as u64)
}

/// The database file of a sqlx SQLite URL; `None` for an in-memory database or a
/// PostgreSQL store.
pub fn file_of(url: &str) -> anyhow::Result<Option<std::path::PathBuf>> {
    if Store::of_url(url) == Store::Postgres {
        return Ok(None);
    }
    if url.contains(":memory:") || url.contains("mode=memory") {
        return Ok(None);
    }
    let options = SqliteConnectOptions::from_str(url).with_context(|| {
        format!("`{url}` is not a SQLite URL (e.g. sqlite://omnisim.db or sqlite::memory:)")
    })?;
    Ok(Some(options.get_filename().to_path_buf()))
}

/// One server per store: an advisory lock on `DB.lock` (next to the database's canonical
/// path, so a symlink to the store finds the same lock), held for the life of the process,
/// with the holder's pid and address in the file; and a `flock` on the database file
/// itself, which a hard link or a symlink to it cannot escape: `flock` locks the file
/// (its device and inode), not its name (issue 30 item 4).
#[derive(Debug)]
pub struct StoreLock {
    file: std::fs::File,
    /// The database file, open for the life of the lock (its `flock` is released when it
    /// closes, after the store's connections have closed: closing another descriptor of
    /// the file first would drop SQLite's own POSIX locks on it).
    _database: std::fs::File,
    pub path: std::path::PathBuf,
}

impl StoreLock {
    /// Takes the lock of the store at `url` (`None` for an in-memory store), or says
    /// who holds it. `what` describes the holder (e.g. `serving 127.0.0.1:8080`). Creates
    /// the database file (empty, which SQLite reads as an empty database) when missing, so
    /// that it can be locked before anything opens it.
    pub fn acquire(url: &str, what: &str) -> anyhow::Result<Option<StoreLock>> {
        let Some(db) = file_of(url)? else {
            return Ok(None);
        };
        if let Some(dir) = db.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("creating the folder {}", dir.display()))?;
        }
        let database = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&db)
            .with_context(|| format!("opening the store {}", db.display()))?;
        // The name every path to the file agrees on (symlinks resolved).
        let canonical = std::fs::canonicalize(&db)
            .with_context(|| format!("resolving the path of {}", db.display()))?;
        let mut name = canonical.clone().into_os_string();
        name.push(".lock");
        let path = std::path::PathBuf::from(name);
        // No truncate before the lock is ours: the file names the current holder.
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .with_context(|| format!("opening the lock file {}", path.display()))?;
        let in_use = |holder: String| {
            let holder = holder.trim().to_string();
            let also = if canonical == db {
                String::new()
            } else {
                format!(", the file {}", canonical.display())
            };
            anyhow::anyhow!(
                "the store {}{also} is in use by another omnisim process ({}); stop it first, \
                 or give this one another --db",
                db.display(),
                if holder.is_empty() {
                    "holder unknown".to_string()
                } else {
                    holder
                }
            )
        };
        if !try_lock(&file).with_context(|| format!("locking {}", path.display()))? {
            return Err(in_use(std::fs::read_to_string(&path).unwrap_or_default()));
        }
        if !try_lock(&database).with_context(|| format!("locking {}", db.display()))? {
            // Another name of the same file (a hard link): its holder wrote its own
            // lock file, under the name it was given.
            return Err(in_use(file_identity(&database)));
        }
        let lock = StoreLock {
            file,
            _database: database,
            path,
        };
        lock.describe(what)?;
        Ok(Some(lock))
    }

    /// Rewrites what the lock file says about its holder.
    pub fn describe(&self, what: &str) -> anyhow::Result<()> {
        use std::io::{Seek, Write};
        let mut file = &self.file;
        file.set_len(0)?;
        file.rewind()?;
        write!(file, "pid {}, {what}, since {}", std::process::id(), now())?;
        file.flush()?;
        Ok(())
    }
}

/// An exclusive `flock` without waiting: false if another open file holds it. (Not
/// SQLite's own POSIX locks, which a second process could take between transactions.)
#[cfg(target_os = "linux")]
fn try_lock(file: &std::fs::File) -> std::io::Result<bool> {
    use rustix::fs::{FlockOperation, flock};
    match flock(file, FlockOperation::NonBlockingLockExclusive) {
        Ok(()) => Ok(true),
        Err(rustix::io::Errno::WOULDBLOCK) => Ok(false),
        Err(e) => Err(e.into()),
    }
}

/// What a refusal can say of a file whose holder's lock file is under another name: its
/// device and inode, which every hard link shares.
#[cfg(unix)]
fn file_identity(file: &std::fs::File) -> String {
    use std::os::unix::fs::MetadataExt;
    match file.metadata() {
        Ok(m) => format!(
            "holder unknown: another name (a hard link) of this file, device {} inode {}, is \
             locked",
            m.dev(),
            m.ino()
        ),
        Err(_) => "holder unknown".to_string(),
    }
}

#[cfg(not(unix))]
fn file_identity(_file: &std::fs::File) -> String {
    "holder unknown".to_string()
}

#[cfg(not(target_os = "linux"))]
fn try_lock(_file: &std::fs::File) -> std::io::Result<bool> {
    tracing::warn!("no store lock on this platform: do not start two servers on one file");
    Ok(true)
}

/// `omnisim backup FILE`: an online, consistent copy of the store (`VACUUM INTO`), safe
/// while a server writes to it; the copy is checked before it is reported. Returns its
/// size in bytes.
pub async fn backup(url: &str, dest: &std::path::Path) -> anyhow::Result<u64> {
    if Store::of_url(url) == Store::Postgres {
        anyhow::bail!("back up a PostgreSQL store with pg_dump (and restore it with pg_restore)");
    }
    if file_of(url)?.is_none() {
        anyhow::bail!("an in-memory database cannot be backed up from another process");
    }
    if dest.exists() {
        anyhow::bail!("{} exists: give a new file name", dest.display());
    }
    let options = SqliteConnectOptions::from_str(url)?
        .create_if_missing(false)
        .busy_timeout(Duration::from_secs(30));
    let pool = SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(options)
        .await
        .with_context(|| format!("opening the database `{url}`"))?;
    quick_check(&pool, url).await?;
    let dest_text = dest
        .to_str()
        .ok_or_else(|| anyhow::anyhow!("{} is not a UTF-8 path", dest.display()))?;
    sqlx::query("VACUUM INTO ?")
        .bind(dest_text)
        .execute(&pool)
        .await
        .with_context(|| format!("writing the backup {}", dest.display()))?;
    pool.close().await;
    check_backup(dest).await?;
    Ok(std::fs::metadata(dest)?.len())
}

/// A backup opens, passes `quick_check` and is an omnisim store (it has migrations).
async fn check_backup(file: &std::path::Path) -> anyhow::Result<()> {
    let options = SqliteConnectOptions::new()
        .filename(file)
        .read_only(true)
        .create_if_missing(false);
    let pool = SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(options)
        .await
        .with_context(|| format!("opening {}", file.display()))?;
    let label = file.display().to_string();
    let checked = quick_check(&pool, &label).await;
    let tables: i64 = sqlx::query_scalar(
        "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = '_sqlx_migrations'",
    )
    .fetch_one(&pool)
    .await
    .unwrap_or(0);
    pool.close().await;
    checked?;
    if tables == 0 {
        anyhow::bail!(
            "{} is not an omnisim store (no migrations table)",
            file.display()
        );
    }
    Ok(())
}

/// `omnisim restore FILE`: replaces the store at `url` with the backup `src`, while no
/// server holds it. The backup is checked first; the store it replaces is kept beside it
/// as `DB.before-restore-TIME` (with its `-wal`). Returns that name, if there was one.
pub async fn restore(
    url: &str,
    src: &std::path::Path,
) -> anyhow::Result<Option<std::path::PathBuf>> {
    if Store::of_url(url) == Store::Postgres {
        anyhow::bail!("restore a PostgreSQL store with pg_restore (its backups come from pg_dump)");
    }
    let Some(db) = file_of(url)? else {
        anyhow::bail!("restore needs a database file, not an in-memory database");
    };
    let _lock = StoreLock::acquire(url, "restoring a backup")?;
    if !src.is_file() {
        anyhow::bail!("no backup file {}", src.display());
    }
    check_backup(src).await?;
    let with_suffix = |suffix: &str| {
        let mut name = db.clone().into_os_string();
        name.push(suffix);
        std::path::PathBuf::from(name)
    };
    // A fresh, compact copy beside the store, then a rename: never a half-copied store.
    let staging = with_suffix(".restoring");
    let _ = std::fs::remove_file(&staging);
    {
        let options = SqliteConnectOptions::new()
            .filename(src)
            .read_only(true)
            .create_if_missing(false);
        let pool = SqlitePoolOptions::new()
            .max_connections(1)
            .connect_with(options)
            .await?;
        let staging_text = staging
            .to_str()
            .ok_or_else(|| anyhow::anyhow!("{} is not a UTF-8 path", staging.display()))?;
        sqlx::query("VACUUM INTO ?")
            .bind(staging_text)
            .execute(&pool)
            .await
            .with_context(|| format!("copying the backup to {}", staging.display()))?;
        pool.close().await;
    }
    std::fs::File::open(&staging)?.sync_all()?;
    let mut kept = None;
    // The lock creates an empty file where there was none: that is no store to keep.
    if std::fs::metadata(&db).is_ok_and(|m| m.len() == 0) {
        std::fs::remove_file(&db)?;
    }
    if db.exists() {
        let stamp = now().replace([':', '.'], "");
        let old = with_suffix(&format!(".before-restore-{stamp}"));
        std::fs::rename(&db, &old)
            .with_context(|| format!("moving the old store to {}", old.display()))?;
        let wal = with_suffix("-wal");
        if wal.exists() {
            let mut old_wal = old.clone().into_os_string();
            old_wal.push("-wal");
            std::fs::rename(&wal, old_wal)?;
        }
        let _ = std::fs::remove_file(with_suffix("-shm"));
        kept = Some(old);
    }
    std::fs::rename(&staging, &db)
        .with_context(|| format!("moving the restored store to {}", db.display()))?;
    if let Some(Ok(dir)) = db
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map(std::fs::File::open)
    {
        let _ = dir.sync_all();
    }
    Ok(kept)
}

/// Now, RFC 3339 UTC with milliseconds (sorts as text).
pub fn now() -> String {
    let now = time::OffsetDateTime::now_utc();
    let format = time::macros::format_description!(
        "[year]-[month]-[day]T[hour]:[minute]:[second].[subsecond digits:3]Z"
    );
    now.format(&format).unwrap_or_default()
}

/// The size SQLite cuts the WAL file back to when it starts the log over
/// (`journal_size_limit`), and past which [`checkpoint_loop`] makes it start over.
pub const JOURNAL_SIZE_LIMIT: u64 = 64 * 1024 * 1024;

/// How long a RESTART or TRUNCATE checkpoint waits for readers of older snapshots (it
/// holds the writer meanwhile); after a checkpoint that had to give up, the next waits
/// this many ticks, so that a long reader (`omnisim backup`, the integrity check) costs
/// the writer at most a tenth of its time.
const RESET_WAIT_MS: u64 = 200;
const RESET_BACKOFF_TICKS: u32 = 8;

/// Copies the WAL into the database file four times a second, and keeps the WAL file
/// bounded. PASSIVE (on a reader connection) never blocks the writer, but it only copies
/// what no reader still needs and never starts the log over while a reader is reading:
/// under sustained writes and reads it never completes, and the WAL grew without bound
/// (868 MB beside a 391 MB store after 5 000 runs, issue 31). So when the WAL file is past
/// [`JOURNAL_SIZE_LIMIT`], a RESTART checkpoint runs on the writer's own connection: it
/// waits (the busy timeout, [`RESET_WAIT_MS`]) only for the readers already reading older
/// frames, while new readers read the fully copied database file and cannot starve it,
/// and the next write starts the log over at the file's beginning, cutting the file back
/// to the limit (`journal_size_limit`). The writer waits for it as for any write: about
/// 10 ms under load where TRUNCATE, which also cuts the file to zero bytes, held it 45-48
/// ms and put a POST's p99 at 31-37 ms (`cargo bench --bench service`). Once the writes
/// stop (no new frame in a tick, every frame copied), a TRUNCATE brings a WAL file of
/// more than half the limit back to zero bytes: it costs nobody then. Checking the file's
/// size each tick bounds the WAL to the limit plus what a quarter second of writes adds.
async fn checkpoint_loop(db: Db, wal: std::path::PathBuf) {
    let mut tick = tokio::time::interval(Duration::from_millis(250));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut backoff = 0u32;
    // The WAL's frame count at the last tick (PASSIVE's second figure).
    let mut last_frames = None;
    loop {
        tick.tick().await;
        if db.reader.is_closed() || db.writer.is_closed() {
            return;
        }
        let passive: sqlx::Result<(i64, i64, i64)> =
            sqlx::query_as("PRAGMA wal_checkpoint(PASSIVE)")
                .fetch_one(&db.reader)
                .await;
        let frames = match passive {
            Ok((_, frames, copied)) => Some((frames, copied)),
            Err(e) => {
                if db.reader.is_closed() {
                    return;
                }
                tracing::warn!(error = %e, "WAL checkpoint failed");
                None
            }
        };
        // Idle: every frame copied and none added since the last tick.
        let idle = matches!((frames, last_frames), (Some((f, c)), Some(l)) if f == c && f == l);
        last_frames = frames.map(|(f, _)| f);
        if backoff > 0 {
            backoff -= 1;
            continue;
        }
        let size = std::fs::metadata(&wal).map_or(0, |m| m.len());
        let mode = if idle && size > JOURNAL_SIZE_LIMIT / 2 {
            "TRUNCATE"
        } else if size > JOURNAL_SIZE_LIMIT {
            "RESTART"
        } else {
            continue;
        };
        match reset_wal(&db.writer, mode).await {
            Ok(true) => tracing::debug!(wal_bytes = size, mode, "WAL started over"),
            Ok(false) => {
                backoff = RESET_BACKOFF_TICKS;
                tracing::info!(
                    wal_bytes = size,
                    "WAL past its limit while a long reader holds an older snapshot: \
                     starting it over again in 2 s"
                );
            }
            Err(e) => {
                if db.writer.is_closed() {
                    return;
                }
                backoff = RESET_BACKOFF_TICKS;
                tracing::warn!(error = %e, mode, "WAL checkpoint failed");
            }
        }
    }
}

/// `PRAGMA wal_checkpoint(MODE)` (RESTART or TRUNCATE) on the writer's connection with a
/// short busy timeout: true when the WAL was copied and starts over, false when a reader
/// of an older snapshot outlasted the wait.
async fn reset_wal(writer: &Pool, mode: &str) -> sqlx::Result<bool> {
    let mut conn = writer.acquire().await?;
    sqlx::query(sqlx::AssertSqlSafe(format!(
        "PRAGMA busy_timeout = {RESET_WAIT_MS}"
    )))
    .execute(&mut *conn)
    .await?;
    let done: sqlx::Result<(i64, i64, i64)> = sqlx::query_as(sqlx::AssertSqlSafe(format!(
        "PRAGMA wal_checkpoint({mode})"
    )))
    .fetch_one(&mut *conn)
    .await;
    // The writer's own timeout back before anything else uses the connection.
    sqlx::query(sqlx::AssertSqlSafe(format!(
        "PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}"
    )))
    .execute(&mut *conn)
    .await?;
    Ok(done?.0 == 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_number_on_across_rows() {
        let mut p = Placeholders::default();
        assert_eq!(p.take(), "$1");
        assert_eq!(p.rows(2, 3), "($2, $3, $4), ($5, $6, $7)");
        assert_eq!(p.take(), "$8");
    }

    #[test]
    fn the_store_is_named_by_the_url_scheme() {
        assert_eq!(Store::of_url("postgres://u@h/db"), Store::Postgres);
        assert_eq!(Store::of_url("postgresql://h/db"), Store::Postgres);
        assert_eq!(Store::of_url("sqlite://omnisim.db"), Store::Sqlite);
        assert_eq!(Store::of_url("omnisim.db"), Store::Sqlite);
        assert_eq!(Store::of_url("sqlite::memory:"), Store::Sqlite);
    }

    #[test]
    fn a_password_is_not_shown() {
        assert_eq!(
            redact("postgres://omnisim:secret@db:5432/omnisim"),
            "postgres://omnisim:***@db:5432/omnisim"
        );
        assert_eq!(redact("postgres://omnisim@db/x"), "postgres://omnisim@db/x");
        assert_eq!(redact("sqlite://a.db"), "sqlite://a.db");
    }
}
