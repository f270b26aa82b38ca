//! The `experiments` tables: a measured log's row, its original bytes in chunks and its
//! parsed series (one BLOB per channel, the codec of `run_series`); and `validations`.

use sqlx::FromRow;

use super::codec::Channel;
use super::{Placeholders, Pool};

/// The original file is stored in chunks of this size (see the migration).
pub const FILE_CHUNK_BYTES: usize = 1024 * 1024;

#[derive(Debug, Clone, FromRow)]
pub struct ExperimentRow {
    pub seq: i64,
    pub id: String,
    pub name: String,
    pub created_at: String,
    pub filename: Option<String>,
    pub content_type: String,
    pub size_bytes: i64,
    pub samples: i64,
    pub duration_s: f64,
    pub meta: String,
    pub parse: String,
    /// The SHA-256 of the original file (hex); `None` for logs stored before issue 30.
    pub sha256: Option<String>,
}

const COLUMNS: &str = "seq, id, name, created_at, filename, content_type, size_bytes, samples, \
                       duration_s, meta, parse, sha256";

/// An experiment to store.
pub struct NewExperiment {
    pub id: String,
    pub name: String,
    pub created_at: String,
    pub filename: Option<String>,
    pub content_type: String,
    pub samples: usize,
    pub duration_s: f64,
    pub meta: String,
    pub parse: String,
    /// The SHA-256 of the original file, hex ([`sha256_hex`]).
    pub sha256: String,
}

/// The SHA-256 of `bytes` as lowercase hex, as stored with each log.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Stores an experiment, its file and its channels in one transaction: all or nothing.
pub async fn insert(
    pool: &Pool,
    new: &NewExperiment,
    file: &[u8],
    channels: Vec<Channel>,
) -> sqlx::Result<i64> {
    let chunks = file
        .chunks(FILE_CHUNK_BYTES)
        .map(|c| Ok::<_, std::io::Error>(std::borrow::Cow::Borrowed(c)));
    insert_chunks(pool, new, file.len(), chunks, channels).await
}

/// [`insert`] with the file given as its chunks (at most [`FILE_CHUNK_BYTES`] each) of
/// `size` bytes in all, e.g. read one at a time from an upload spooled to disk.
pub async fn insert_chunks<'a>(
    pool: &Pool,
    new: &NewExperiment,
    size: usize,
    chunks: impl Iterator<Item = std::io::Result<std::borrow::Cow<'a, [u8]>>>,
    channels: Vec<Channel>,
) -> sqlx::Result<i64> {
    let file_len = size;
    let mut tx = pool.begin().await?;
    let seq: i64 = sqlx::query_scalar(
        "INSERT INTO experiments (id, name, created_at, filename, content_type, size_bytes, \
         samples, duration_s, meta, parse, sha256) VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, \
         $10, $11) RETURNING seq",
    )
    .bind(&new.id)
    .bind(&new.name)
    .bind(&new.created_at)
    .bind(&new.filename)
    .bind(&new.content_type)
    .bind(file_len as i64)
    .bind(new.samples as i64)
    .bind(new.duration_s)
    .bind(&new.meta)
    .bind(&new.parse)
    .bind(&new.sha256)
    .fetch_one(&mut *tx)
    .await?;
    // One chunk per statement: the driver copies each bound BLOB, so only one chunk is
    // ever duplicated at a time.
    for (idx, chunk) in chunks.enumerate() {
        let chunk = chunk.map_err(sqlx::Error::Io)?;
        sqlx::query("INSERT INTO experiment_files (experiment_seq, idx, data) VALUES ($1, $2, $3)")
            .bind(seq)
            .bind(idx as i64)
            .bind(chunk.into_owned())
            .execute(&mut *tx)
            .await?;
    }
    for (idx, ch) in channels.into_iter().enumerate() {
        sqlx::query(
            "INSERT INTO experiment_series (experiment_seq, idx, name, codec, samples, data) \
             VALUES ($1, $2, $3, $4, $5, $6)",
        )
        .bind(seq)
        .bind(idx as i64)
        .bind(ch.name)
        .bind(ch.codec)
        .bind(ch.samples as i64)
        .bind(ch.data)
        .execute(&mut *tx)
        .await?;
    }
    tx.commit().await?;
    Ok(seq)
}

pub async fn get(pool: &Pool, id: &str) -> sqlx::Result<Option<ExperimentRow>> {
    sqlx::query_as(sqlx::AssertSqlSafe(format!(
        "SELECT {COLUMNS} FROM experiments WHERE id = $1"
    )))
    .bind(id)
    .fetch_optional(pool)
    .await
}

/// Newest first; `before` is the cursor (a `seq`).
pub async fn list(
    pool: &Pool,
    before: Option<i64>,
    limit: i64,
) -> sqlx::Result<Vec<ExperimentRow>> {
    let mut p = Placeholders::default();
    let mut sql = format!("SELECT {COLUMNS} FROM experiments WHERE 1 = 1");
    if before.is_some() {
        sql += &format!(" AND seq < {}", p.take());
    }
    sql += &format!(" ORDER BY seq DESC LIMIT {}", p.take());
    let mut q = sqlx::query_as(sqlx::AssertSqlSafe(sql));
    if let Some(before) = before {
        q = q.bind(before);
    }
    q.bind(limit).fetch_all(pool).await
}

/// The original file's chunks, in order.
pub async fn file_chunks(pool: &Pool, seq: i64) -> sqlx::Result<Vec<Vec<u8>>> {
    sqlx::query_scalar("SELECT data FROM experiment_files WHERE experiment_seq = $1 ORDER BY idx")
        .bind(seq)
        .fetch_all(pool)
        .await
}

/// The raw channels (decode them off the async threads with `codec::decode`).
pub async fn load_raw(pool: &Pool, seq: i64) -> sqlx::Result<Vec<(String, String, i64, Vec<u8>)>> {
    sqlx::query_as(
        "SELECT name, codec, samples, data FROM experiment_series WHERE experiment_seq = $1 \
         ORDER BY idx",
    )
    .bind(seq)
    .fetch_all(pool)
    .await
}

/// Ids of the validations that use an experiment, oldest first.
pub async fn validations_of(pool: &Pool, seq: i64) -> sqlx::Result<Vec<String>> {
    sqlx::query_scalar("SELECT id FROM validations WHERE experiment_seq = $1 ORDER BY seq")
        .bind(seq)
        .fetch_all(pool)
        .await
}

/// What a delete did.
pub enum Deleted {
    Gone,
    NotFound,
    /// Validations use it (and `cascade` was not asked for): their ids.
    InUse(Vec<String>),
}

/// Deletes an experiment (its file and series go with it); with `cascade`, the
/// validations that use it too. Checked and done in one transaction.
pub async fn delete(pool: &Pool, id: &str, cascade: bool) -> sqlx::Result<Deleted> {
    let mut tx = pool.begin().await?;
    let Some(seq): Option<i64> = sqlx::query_scalar("SELECT seq FROM experiments WHERE id = $1")
        .bind(id)
        .fetch_optional(&mut *tx)
        .await?
    else {
        return Ok(Deleted::NotFound);
    };
    let users: Vec<String> =
        sqlx::query_scalar("SELECT id FROM validations WHERE experiment_seq = $1 ORDER BY seq")
            .bind(seq)
            .fetch_all(&mut *tx)
            .await?;
    if !users.is_empty() {
        if !cascade {
            return Ok(Deleted::InUse(users));
        }
        sqlx::query("DELETE FROM validations WHERE experiment_seq = $1")
            .bind(seq)
            .execute(&mut *tx)
            .await?;
    }
    sqlx::query("DELETE FROM experiments WHERE seq = $1")
        .bind(seq)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(Deleted::Gone)
}

#[derive(Debug, Clone, FromRow)]
pub struct ValidationRow {
    pub id: String,
    pub run_id: String,
    pub experiment_id: String,
    pub architecture: String,
    pub result: String,
}

pub struct NewValidation<'a> {
    pub id: &'a str,
    pub run_id: &'a str,
    pub experiment_seq: i64,
    pub architecture: &'a str,
    pub result: &'a str,
}

/// Stores a validation; false when its experiment was deleted in the meantime.
pub async fn insert_validation(pool: &Pool, v: &NewValidation<'_>) -> sqlx::Result<bool> {
    let done = sqlx::query(
        "INSERT INTO validations (id, created_at, run_id, experiment_seq, architecture, result) \
         SELECT $1, $2, $3, seq, $4, $5 FROM experiments WHERE seq = $6",
    )
    .bind(v.id)
    .bind(super::now())
    .bind(v.run_id)
    .bind(v.architecture)
    .bind(v.result)
    .bind(v.experiment_seq)
    .execute(pool)
    .await?;
    Ok(done.rows_affected() == 1)
}

/// Validations newest first, after the one with `before_seq` (cursor pages); with `seq`.
pub async fn list_validations(
    pool: &Pool,
    before_seq: Option<i64>,
    limit: i64,
) -> sqlx::Result<Vec<(i64, String)>> {
    sqlx::query_as(
        "SELECT seq, result FROM validations WHERE ($1 IS NULL OR seq < $1) \
         ORDER BY seq DESC LIMIT $2",
    )
    .bind(before_seq)
    .bind(limit)
    .fetch_all(pool)
    .await
}

pub async fn get_validation(pool: &Pool, id: &str) -> sqlx::Result<Option<ValidationRow>> {
    sqlx::query_as(
        "SELECT v.id, v.run_id, e.id AS experiment_id, v.architecture, v.result \
         FROM validations v JOIN experiments e ON e.seq = v.experiment_seq WHERE v.id = $1",
    )
    .bind(id)
    .fetch_optional(pool)
    .await
}
