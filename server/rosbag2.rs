//! ROS 2 `.db3` bags (issue 25): the SQLite file is read here, in the service layer that
//! owns sqlx (below the routes: the upload, the preview and `omnisim inspect` share it), and its rows are decoded by `analysis::logformats::Db3Decoder` (the analysis
//! knows no database crate, `tests/architecture.rs`).
//!
//! The bytes are handed to SQLite as an in-memory, read-only database
//! (`sqlite3_deserialize` through sqlx), so nothing is written to disk and the same
//! SQLite that serves the store reads the bag (one `libsqlite3-sys`, Cargo's `links` rule).
//! A bag left in WAL mode is read as a rollback-journal file (its header's two version
//! bytes set to 1 in our copy): its `-wal` file is not uploaded, and what the main file
//! holds is what there is. The message rows are streamed; the data of a topic that is not
//! wanted is not even fetched.

use futures_util::TryStreamExt;
use sqlx::sqlite::{SqliteConnectOptions, SqliteConnection, SqliteOwnedBuf};
use sqlx::{Connection, Row};

use crate::analysis::logformats::db3::{check_tables, sqlite_error};
use crate::analysis::logformats::{
    self, Db3Decoder, DecodeOptions, DecodedLog, Format, FormatError,
};

/// Reads a log of any binary format that `logformats::detect` told (`format`): a `.db3`
/// bag, or gzip of one, here; every other format by `logformats::decode`. Blocks, like
/// [`read_db3`].
pub fn decode(
    bytes: &[u8],
    format: Format,
    options: &DecodeOptions,
) -> Result<DecodedLog, FormatError> {
    match format {
        Format::Ros2Db3 => read_db3(bytes, options),
        Format::Gzip(inner) if *inner == Format::Ros2Db3 => {
            let inflated = logformats::gunzip(bytes)?;
            let mut log = read_db3(&inflated, options)?;
            log.format = Format::Gzip(Box::new(log.format));
            Ok(log)
        }
        _ => logformats::decode(bytes, options),
    }
}

/// Reads a `.db3` bag from its bytes. Blocks: call it off the async threads (in
/// `spawn_blocking`, or from a program without a runtime, which gets one of its own).
pub fn read_db3(bytes: &[u8], options: &DecodeOptions) -> Result<DecodedLog, FormatError> {
    match tokio::runtime::Handle::try_current() {
        Ok(handle) => handle.block_on(read_db3_async(bytes, options)),
        Err(_) => tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(sqlite_error)?
            .block_on(read_db3_async(bytes, options)),
    }
}

/// Reads a `.db3` bag from its bytes.
pub async fn read_db3_async(
    bytes: &[u8],
    options: &DecodeOptions,
) -> Result<DecodedLog, FormatError> {
    let mut buf = SqliteOwnedBuf::try_from(bytes).map_err(sqlite_error)?;
    // Header bytes 18 and 19 are the file format's write and read versions: 2 is WAL, which
    // an in-memory database cannot be (sqlite.org/fileformat.html, 1.3.3).
    if buf.len() >= 20 && buf[18] == 2 && buf[19] == 2 {
        buf[18] = 1;
        buf[19] = 1;
    }
    let mut conn = SqliteConnection::connect_with(&SqliteConnectOptions::new().in_memory(true))
        .await
        .map_err(sqlite_error)?;
    conn.deserialize(None, buf, true)
        .await
        .map_err(sqlite_error)?;
    let result = read_tables(&mut conn, options).await;
    let _ = conn.close().await;
    result
}

async fn read_tables(
    conn: &mut SqliteConnection,
    options: &DecodeOptions,
) -> Result<DecodedLog, FormatError> {
    let tables: Vec<String> =
        sqlx::query_scalar("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
            .fetch_all(&mut *conn)
            .await
            .map_err(sqlite_error)?;
    check_tables(&tables)?;
    let mut decoder = Db3Decoder::new(options);
    // Definitions by type (ROS 2 Iron and later).
    let mut definitions: Vec<(String, String, String)> = Vec::new();
    if tables.iter().any(|t| t == "message_definitions") {
        let rows = sqlx::query(
            "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions",
        )
        .fetch_all(&mut *conn)
        .await
        .map_err(|e| table_error("message_definitions", e))?;
        for row in rows {
            let get = |i: usize| -> Result<String, FormatError> {
                row.try_get::<Option<String>, _>(i)
                    .map(Option::unwrap_or_default)
                    .map_err(|e| table_error("message_definitions", e))
            };
            definitions.push((
                db3_type(&get(0)?),
                get(1)?,
                get(2)?.chars().take(1 << 20).collect(),
            ));
        }
    }
    let topics = sqlx::query("SELECT id, name, type, serialization_format FROM topics ORDER BY id")
        .fetch_all(&mut *conn)
        .await
        .map_err(|e| table_error("topics", e))?;
    let mut wanted: Vec<i64> = Vec::new();
    for row in topics {
        let id: i64 = row.try_get(0).map_err(|e| table_error("topics", e))?;
        let text = |i: usize| -> Result<String, FormatError> {
            row.try_get::<Option<String>, _>(i)
                .map(Option::unwrap_or_default)
                .map_err(|e| table_error("topics", e))
        };
        let (name, type_name, serialization) = (text(1)?, text(2)?, text(3)?);
        let definition = definitions
            .iter()
            .find(|(t, _, _)| *t == db3_type(&type_name))
            .map(|(_, encoding, text)| (encoding.as_str(), text.as_str()));
        decoder.topic(id, &name, &type_name, &serialization, definition);
        if decoder.wants_topic(&name) {
            wanted.push(id);
        }
    }
    // Only the wanted topics' data leave SQLite; the others give their id and time. The ids
    // are integers read above, so the list is safe to write into the statement.
    let ids = if wanted.is_empty() {
        "NULL".to_string()
    } else {
        wanted
            .iter()
            .map(i64::to_string)
            .collect::<Vec<_>>()
            .join(",")
    };
    let sql = format!(
        "SELECT topic_id, timestamp, CASE WHEN topic_id IN ({ids}) THEN data END FROM messages"
    );
    let mut rows = sqlx::query(sqlx::AssertSqlSafe(sql)).fetch(&mut *conn);
    while let Some(row) = rows
        .try_next()
        .await
        .map_err(|e| table_error("messages", e))?
    {
        let topic_id: i64 = row.try_get(0).map_err(|e| table_error("messages", e))?;
        let timestamp_ns: i64 = row.try_get(1).map_err(|e| table_error("messages", e))?;
        let data: Option<&[u8]> = row.try_get(2).map_err(|e| table_error("messages", e))?;
        decoder.message(topic_id, timestamp_ns, data);
    }
    Ok(decoder.finish())
}

/// `sensor_msgs/msg/JointState` and `sensor_msgs/JointState` are one type.
fn db3_type(name: &str) -> String {
    name.trim().replace("/msg/", "/")
}

fn table_error(table: &str, e: sqlx::Error) -> FormatError {
    sqlite_error(format!("table `{table}`: {e}"))
}
