//! An uploaded log read whatever its format (issue 25), below the routes: the format
//! detected by its magic bytes, a CSV's first line checked against the column limit before
//! any row is split, a ROS 1 bag or MCAP past 8 MiB spooled to an unlinked temporary file
//! and decoded from there a record at a time, every other format read whole, and the
//! parsed log encoded as the store keeps it. `routes/experiments.rs` receives the body and
//! answers; this reads it.

use std::borrow::Cow;

use crate::analysis::csvlog::{
    CurrentUnit, LogOptions, ParsedLog, TimeUnit, parse_log, parse_table, preview_log,
    preview_table,
};
use crate::db::codec::{Channel, XOR_LZ4, encode_column};
use crate::db::experiments;
use crate::error::{ApiError, Result};
use crate::series::logs::{ParseInfo, Units};
use crate::series::stored::KEPT_PREFIX;

/// The column limit of the CSV reader checked on the first line of text (not a `#`
/// comment) before any row is split (issue 30 item 1): a one-line `1,1,1,...` of 30 MB
/// cost 2.57 GB before the reader's own check at its header refused it. Counted without
/// allocating, outside double quotes, for the delimiter that gives the most fields (the
/// reader's: comma, semicolon, tab), after the `skip_rows` the upload asks to skip; a
/// line over the limit cannot be a header within it, whatever rows follow.
pub fn first_line_width(
    file: &[u8],
    skip_rows: usize,
) -> std::result::Result<(), crate::analysis::csvlog::CsvError> {
    use crate::analysis::csvlog::{CsvError, MAX_COLUMNS};
    let file = file.strip_prefix(b"\xef\xbb\xbf").unwrap_or(file);
    let Some((number, line)) = file
        .split(|b| *b == b'\n')
        .enumerate()
        .skip(skip_rows)
        .find(|(_, l)| {
            let t = l.trim_ascii();
            !t.is_empty() && !t.starts_with(b"#")
        })
    else {
        return Ok(());
    };
    let width = [b',', b';', b'\t']
        .iter()
        .map(|d| {
            // Trailing empty columns are the reader's to drop: not counted.
            let end = line
                .iter()
                .rposition(|b| b != d && !b.is_ascii_whitespace())
                .map_or(0, |k| k + 1);
            let mut quoted = false;
            1 + line[..end]
                .iter()
                .filter(|b| {
                    if **b == b'"' {
                        quoted = !quoted;
                    }
                    !quoted && *b == d
                })
                .count()
        })
        .max()
        .unwrap_or(1);
    if width > MAX_COLUMNS {
        return Err(CsvError {
            line: number as u64 + 1,
            column: Some(MAX_COLUMNS + 1),
            column_name: None,
            message: format!(
                "the first line has {width} fields; at most {MAX_COLUMNS} columns are read"
            ),
            expected: format!("at most {MAX_COLUMNS} columns"),
        });
    }
    Ok(())
}

/// The series' column name of a role.
pub fn channel_names(log: &ParsedLog) -> Vec<String> {
    let mut names = vec!["t_s".to_string()];
    names.extend(log.motors.iter().map(|(n, _)| format!("M{n}_a")));
    if log.total_a.is_some() {
        names.push("total_a".into());
    }
    if log.voltage_v.is_some() {
        names.push("voltage_v".into());
    }
    names
}

/// Encodes a parsed log's channels, consuming it so that each column is freed once encoded;
/// the kept non-current columns go last, as `col:<header>` in their own unit.
pub fn encode_log(log: ParsedLog) -> Vec<Channel> {
    let mut names = channel_names(&log);
    names.extend(log.extras.iter().map(|(h, _)| format!("{KEPT_PREFIX}{h}")));
    let mut columns = vec![log.time_s];
    columns.extend(log.motors.into_iter().map(|(_, v)| v));
    columns.extend(log.total_a);
    columns.extend(log.voltage_v);
    columns.extend(log.extras.into_iter().map(|(_, v)| v));
    names
        .into_iter()
        .zip(columns)
        .map(|(name, values)| Channel {
            name,
            codec: XOR_LZ4,
            samples: values.len(),
            data: encode_column(&values),
        })
        .collect()
}

pub fn parse_info(log: &ParsedLog) -> ParseInfo {
    let time = if log.warnings.iter().any(|w| w.contains("clock times")) {
        "clock".to_string()
    } else {
        match log.time_unit.unwrap_or(TimeUnit::S) {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
            TimeUnit::Ns => "ns",
        }
        .to_string()
    };
    let current = log.current_unit.unwrap_or(CurrentUnit::A).label();
    ParseInfo {
        columns: log.columns.clone(),
        channels: channel_names(log),
        units: Units { time, current },
        delimiter: log.delimiter.to_string(),
        decimal_comma: log.decimal_comma,
        warnings: log.warnings.clone(),
        header_rows: log.header_rows.clone(),
        column_info: log.column_info.clone(),
        motor_labels: log.motor_labels.clone(),
        kept_columns: log.extras.iter().map(|(h, _)| h.clone()).collect(),
    }
}

/// What an upload was read as (issue 25): the format by its magic bytes, and a binary
/// log's topics.
#[derive(Debug, Clone, Default)]
pub struct UploadFormat {
    /// `CSV`, `ROS 1 bag`, `MCAP`, `ROS 2 bag (db3, SQLite)`, `PX4 ULog`, `JSON lines`,
    /// `column JSON`, `gzip (…)`.
    pub format: String,
    /// The topics (or ULog messages) of a binary log: name, type, messages, rate, duration.
    pub topics: Vec<crate::analysis::logformats::TopicInfo>,
}

/// Reads an upload whatever its format (issue 25): CSV (or gzip of CSV) with the user's
/// options; a ROS 1 bag, MCAP, ROS 2 `.db3` bag, PX4 ULog or JSON log decoded from the
/// definitions it carries, bridged to the CSV reader's typed table (`logformats::bridge`)
/// and read by the same stages after the rows, so a bag and its CSV export give the same
/// experiment. A refusal names the
/// format and what the file holds, never its bytes.
pub fn read_upload(
    file: &mut Spooled,
    options: &LogOptions,
    preview: bool,
) -> Result<(ParsedLog, UploadFormat)> {
    use crate::analysis::logformats::{self, Format};
    // A ROS 1 bag or MCAP spooled to disk is decoded from there, a chunk at a time (issue 25);
    // every other file is read into memory, as the readers of those formats take it.
    if let Spooled::Disk { .. } = file {
        let head = file.head(64 * 1024).map_err(spool_error)?;
        let format = logformats::detect(&head);
        if matches!(format, Format::Ros1Bag | Format::Mcap) {
            let decode = |options: &logformats::DecodeOptions| {
                let reader = file.reader().map_err(|e| logformats::FormatError {
                    format: format.clone(),
                    message: format!("the spooled upload cannot be read ({e})"),
                })?;
                if format == Format::Mcap {
                    logformats::decode_mcap_stream(reader, options)
                } else {
                    logformats::decode_ros1_stream(reader, options)
                }
            };
            return read_binary(decode, options, preview);
        }
    }
    let bytes = file.load().map_err(spool_error)?;
    read_upload_bytes(bytes, options, preview)
}

pub fn read_with(bytes: &[u8], options: &LogOptions, preview: bool) -> Result<ParsedLog> {
    Ok(if preview {
        preview_log(bytes, options)?
    } else {
        parse_log(bytes, options)?
    })
}

pub fn read_upload_bytes(
    file: &[u8],
    options: &LogOptions,
    preview: bool,
) -> Result<(ParsedLog, UploadFormat)> {
    use crate::analysis::logformats::{self, Format};
    let read_csv = |bytes: &[u8], options: &LogOptions| read_with(bytes, options, preview);
    let refuse = |message: String| ApiError::invalid("file", message);
    let read_csv = |bytes: &[u8], options: &LogOptions| -> Result<ParsedLog> {
        first_line_width(bytes, options.skip_rows.unwrap_or(0))?;
        read_csv(bytes, options)
    };
    match logformats::detect(file) {
        Format::Csv => Ok((
            read_csv(file, options)?,
            UploadFormat {
                format: "CSV".into(),
                topics: Vec::new(),
            },
        )),
        Format::Gzip(inner) if *inner == Format::Csv => {
            let text = logformats::gunzip(file).map_err(|e| refuse(e.to_string()))?;
            let mut log = read_csv(&text, options)?;
            log.warnings.insert(0, "read as gzip of a CSV file".into());
            Ok((
                log,
                UploadFormat {
                    format: "gzip (CSV)".into(),
                    topics: Vec::new(),
                },
            ))
        }
        Format::Unknown => Err(refuse(
            "not a log omnisim reads: the first bytes match none of CSV (text), ROS 1 bag, MCAP, ROS 2 bag (db3), PX4 ULog, JSON lines, column JSON, or gzip of these".into(),
        )),
        format => {
            let decode = |o: &logformats::DecodeOptions| {
                crate::rosbag2::decode(file, format.clone(), o)
            };
            read_binary(decode, options, preview)
        }
    }
}

/// A binary log through the CSV pipeline: decoded by `decode` in one pass that keeps only
/// the recognised types' topics and the mapped ones (memory bounded by the selection, not
/// the file); a log with no current there is decoded again whole, its series names then
/// read as headers. Bridged to one table (`logformats::bridge`) and read by the CSV reader.
pub fn read_binary(
    mut decode: impl FnMut(
        &crate::analysis::logformats::DecodeOptions,
    ) -> std::result::Result<
        crate::analysis::logformats::DecodedLog,
        crate::analysis::logformats::FormatError,
    >,
    options: &LogOptions,
    preview: bool,
) -> Result<(ParsedLog, UploadFormat)> {
    use crate::analysis::logformats::{self, DecodeOptions};
    let refuse = |message: String| ApiError::invalid("file", message);
    let mapped: Vec<String> = options
        .columns
        .iter()
        .flatten()
        .filter(|(role, _)| *role != "time")
        .map(|(_, name)| name.clone())
        .collect();
    let selective = DecodeOptions {
        recognised_and: Some(mapped.clone()),
        ..DecodeOptions::default()
    };
    let mut decoded = decode(&selective).map_err(|e| refuse(e.to_string()))?;
    if mapped.is_empty() && !logformats::has_recognised_current(&decoded) {
        decoded = decode(&DecodeOptions::default()).map_err(|e| refuse(e.to_string()))?;
    }
    let format = decoded.format.name();
    let bridged = logformats::bridge(&decoded, options.columns.as_ref())
        .map_err(|e| refuse(e.to_string()))?;
    let table_options = LogOptions {
        columns: (!bridged.columns.is_empty()).then(|| bridged.columns.clone()),
        time_unit: Some(TimeUnit::S),
        header_rows: Some(1),
        skip_rows: None,
        sample_hz: None,
        current_unit: options.current_unit,
    };
    let mut log = if preview {
        preview_table(&bridged.table, &table_options)?
    } else {
        parse_table(&bridged.table, &table_options)?
    };
    let mut notes = vec![format!(
        "read as {format}: {} topics, {} series; the table's columns are series named topic/field",
        decoded.topics.len(),
        decoded.series.len()
    )];
    notes.extend(decoded.warnings.iter().cloned());
    notes.extend(bridged.warnings);
    log.warnings.splice(0..0, notes);
    Ok((
        log,
        UploadFormat {
            format,
            topics: decoded.topics,
        },
    ))
}

/// Past this many bytes a ROS 1 bag or MCAP upload is spooled to an anonymous temporary
/// file.
pub const SPOOL_BYTES: usize = 8 << 20;

/// Whether an upload's first bytes are of a format read from a stream (ROS 1 bag, MCAP).
pub fn streamable(head: &[u8]) -> bool {
    use crate::analysis::logformats::{MCAP_MAGIC, ROSBAG_MAGIC};
    head.starts_with(ROSBAG_MAGIC) || head.starts_with(MCAP_MAGIC)
}

/// An upload's file (issue 25): in memory, or for a ROS 1 bag or MCAP past [`SPOOL_BYTES`]
/// in an anonymous temporary file (`tempfile`: created unlinked, so it is gone when dropped, whatever
/// happens), from which a ROS 1 bag is decoded and the file stored a chunk at a time.
#[derive(Debug)]
pub enum Spooled {
    Memory(Vec<u8>),
    Disk { file: std::fs::File, len: usize },
}

impl Spooled {
    pub fn new(hint: Option<usize>, limit: usize) -> Self {
        // The announced length, as before: pages not written are not resident, and a bag
        // leaves this buffer for the spool after its first 8 MiB.
        Spooled::Memory(Vec::with_capacity(hint.unwrap_or(0).min(limit)))
    }

    pub fn len(&self) -> usize {
        match self {
            Spooled::Memory(v) => v.len(),
            Spooled::Disk { len, .. } => *len,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Appends a piece of the body (a few KB; writes to the page cache).
    pub fn push(&mut self, chunk: &[u8]) -> Result<()> {
        use std::io::Write;
        match self {
            // Only a ROS 1 bag or an MCAP file is read from a file; any other format stays
            // in memory, as its reader takes bytes (a spool would only add a write and a
            // read).
            Spooled::Memory(v) if v.len() + chunk.len() <= SPOOL_BYTES || !streamable(v) => {
                v.extend_from_slice(chunk);
            }
            Spooled::Memory(v) => {
                let mut file = tempfile::tempfile().map_err(spool_error)?;
                file.write_all(v).map_err(spool_error)?;
                file.write_all(chunk).map_err(spool_error)?;
                let len = v.len() + chunk.len();
                *self = Spooled::Disk { file, len };
            }
            Spooled::Disk { file, len } => {
                file.write_all(chunk).map_err(spool_error)?;
                *len += chunk.len();
            }
        }
        Ok(())
    }

    /// The first `n` bytes (fewer if the file is shorter).
    pub fn head(&mut self, n: usize) -> std::io::Result<Vec<u8>> {
        use std::io::Read;
        let mut out = Vec::new();
        self.reader()?.take(n as u64).read_to_end(&mut out)?;
        Ok(out)
    }

    /// A reader from the start.
    pub fn reader(&mut self) -> std::io::Result<Box<dyn std::io::Read + Send + '_>> {
        use std::io::{Seek, SeekFrom};
        match self {
            Spooled::Memory(v) => Ok(Box::new(&v[..])),
            Spooled::Disk { file, .. } => {
                file.seek(SeekFrom::Start(0))?;
                Ok(Box::new(std::io::BufReader::with_capacity(1 << 20, &*file)))
            }
        }
    }

    /// The whole file in memory, for the readers that take bytes.
    pub fn load(&mut self) -> std::io::Result<&[u8]> {
        if let Spooled::Disk { len, .. } = self {
            use std::io::Read;
            let mut bytes = Vec::with_capacity(*len);
            self.reader()?.read_to_end(&mut bytes)?;
            *self = Spooled::Memory(bytes);
        }
        match self {
            Spooled::Memory(v) => Ok(v),
            Spooled::Disk { .. } => unreachable!("loaded above"),
        }
    }

    /// The file's SHA-256 as hex (issue 30 item 6), read a buffer at a time.
    pub fn sha256_hex(&mut self) -> std::io::Result<String> {
        use sha2::Digest;
        use std::io::Read;
        let mut hasher = sha2::Sha256::new();
        let mut reader = self.reader()?;
        let mut buffer = vec![0u8; 1 << 16];
        loop {
            let n = reader.read(&mut buffer)?;
            if n == 0 {
                break;
            }
            hasher.update(&buffer[..n]);
        }
        Ok(hasher
            .finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect())
    }

    /// The file in chunks of `FILE_CHUNK_BYTES`, to store it.
    pub fn chunks(&mut self) -> std::io::Result<FileChunks<'_>> {
        use std::io::Read;
        let size = experiments::FILE_CHUNK_BYTES;
        let chunks: FileChunks<'_> = match self {
            Spooled::Memory(v) => Box::new(
                v.chunks(size)
                    .map(|c| Ok::<_, std::io::Error>(Cow::Borrowed(c))),
            ),
            Spooled::Disk { .. } => {
                let mut reader = self.reader()?;
                Box::new(std::iter::from_fn(move || {
                    let mut chunk = Vec::with_capacity(size);
                    match reader.by_ref().take(size as u64).read_to_end(&mut chunk) {
                        Ok(0) => None,
                        Ok(_) => Some(Ok(Cow::Owned(chunk))),
                        Err(e) => Some(Err(e)),
                    }
                }))
            }
        };
        Ok(chunks)
    }
}

type FileChunks<'a> = Box<dyn Iterator<Item = std::io::Result<Cow<'a, [u8]>>> + Send + 'a>;

pub fn spool_error(e: std::io::Error) -> ApiError {
    ApiError::Internal(anyhow::anyhow!("spooling the upload: {e}"))
}
