//! `/api/experiments`: measured current logs (issue 4, API.md "Experiments", MODEL.md 7).
//! An upload is a `multipart/form-data` body (a `file` part, an optional `meta` JSON part)
//! or a raw `text/csv` body with the same options as query parameters. The body is read
//! into one buffer under the upload limit (not the general body limit), parsed on a
//! blocking thread, and stored with its parsed series in one transaction.

use std::collections::BTreeMap;

use axum::body::Body;
use axum::extract::{Path, RawQuery, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use bytes::Bytes;
use futures_util::StreamExt;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use utoipa::{IntoParams, ToSchema};

use super::common::{Params, page_limit, parse_query, seq_cursor};
use crate::analysis::csvlog::{ColumnInfo, CurrentUnit, LogOptions, ParsedLog, TimeUnit};
use crate::db::experiments::{self, Deleted, ExperimentRow, NewExperiment};
use crate::error::{ApiError, ErrorBody, Result};
use crate::log_upload::{SPOOL_BYTES, Spooled, encode_log, parse_info, read_upload, spool_error};
use crate::series::answer::{ExperimentSeriesJson, Format, SeriesQuery};
use crate::series::decoded::Source;
use crate::series::logs::{ParseInfo, Units};
use crate::state::AppState;

/// The options of an upload (the `meta` part, or the query of a raw upload).
#[derive(Debug, Clone, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct ExperimentMeta {
    /// A name for the log (default: the file name).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The robot the log was taken on: a name or a robot document (kept as given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<Object>)]
    pub robot: Option<Value>,
    /// The scenario the log reproduces (kept as given).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<String>,
    /// Supply voltage during the log, V: the default `supply_v` of its validations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub supply_v: Option<f64>,
    /// Role (`time`, `M1`..`Mn`, `total`, `voltage`) → header; overrides detection.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<BTreeMap<String, String>>,
    /// `A`, `mA`, `µA`, or a scale in amperes per count such as `0.01 A` (10 mA counts)
    /// (default: from the headers, else A).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub current_unit: Option<CurrentUnit>,
    /// `s`, `ms`, `us` or `ns` (default: from the units row or the header; else Unix time
    /// stamps are read by their magnitude (ms, µs or ns), other stamps as s, or as ms with
    /// a warning when the steps look like milliseconds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<String>)]
    pub time_unit: Option<TimeUnit>,
    /// Rows of the header: names, then a units row and/or short names (default: detected;
    /// 0 = no header row).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub header_rows: Option<usize>,
    /// Lines at the top of the file to skip first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skip_rows: Option<usize>,
    /// Samples per second of a file without a time column, Hz: data row k is at
    /// t = k / sample_hz (ignored when the file has one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sample_hz: Option<f64>,
}

/// The query of a raw `text/csv` upload: `meta`'s fields, `columns` as
/// `role:header,role:header` or a JSON object, and the file name.
#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct UploadParams {
    pub name: Option<String>,
    /// A robot name.
    pub robot: Option<String>,
    pub scenario: Option<String>,
    pub supply_v: Option<f64>,
    /// `time:t [ms],M1:I1` or `{"time": "t [ms]", "M1": "I1"}`.
    pub columns: Option<String>,
    /// `A`, `mA`, `µA`, or a scale in amperes per count: `0.01 A` for 10 mA counts.
    pub current_unit: Option<String>,
    pub time_unit: Option<String>,
    /// Rows of the header (names, units, short names); default detected, 0 = none.
    pub header_rows: Option<usize>,
    /// Lines at the top of the file to skip first.
    pub skip_rows: Option<usize>,
    /// Samples per second of a file without a time column, Hz.
    pub sample_hz: Option<f64>,
    /// The file name to give the download.
    pub filename: Option<String>,
}

/// An experiment (the answer of the upload and of `GET /api/experiments/{id}`).
#[derive(Debug, Serialize, ToSchema)]
pub struct ExperimentView {
    pub id: String,
    pub name: String,
    pub created_at: String,
    pub filename: Option<String>,
    /// Of the original file, as uploaded.
    pub content_type: String,
    /// Of the original file.
    pub size_bytes: i64,
    pub samples: i64,
    pub duration_s: f64,
    /// Role → the header it was read from.
    pub columns: BTreeMap<String, String>,
    /// The series' columns (SI units): `t_s`, `M1_a`..`Mn_a`, `total_a`, `voltage_v`.
    pub channels: Vec<String>,
    pub units: Units,
    pub delimiter: String,
    pub decimal_comma: bool,
    #[schema(value_type = Option<Object>)]
    pub robot: Option<Value>,
    pub scenario: Option<String>,
    pub supply_v: Option<f64>,
    /// What the parser accepted but a person should know (skipped lines, assumed units).
    pub warnings: Vec<String>,
    /// Every header row of the file (names, units, short names).
    pub header_rows: Vec<Vec<String>>,
    /// Every column in file order: `header`, `aliases` (short names), `unit`, `role`.
    #[schema(value_type = Vec<Object>)]
    pub column_info: Vec<ColumnInfo>,
    /// Motor → the side it was named by in the file (`{"1": "left", "2": "right"}`).
    pub motor_labels: BTreeMap<usize, String>,
    /// The columns kept as they are (not a current, time or voltage), in their own unit:
    /// a run can take its motion from them (`trajectory.from_experiment`).
    pub kept_columns: Vec<String>,
}

impl ExperimentView {
    fn from_row(row: ExperimentRow) -> Result<ExperimentView> {
        let meta: ExperimentMeta = serde_json::from_str(&row.meta)
            .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("experiment meta")))?;
        let parse: ParseInfo = serde_json::from_str(&row.parse)
            .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("experiment parse")))?;
        Ok(ExperimentView {
            id: row.id,
            name: row.name,
            created_at: row.created_at,
            filename: row.filename,
            content_type: row.content_type,
            size_bytes: row.size_bytes,
            samples: row.samples,
            duration_s: row.duration_s,
            columns: parse.columns,
            channels: parse.channels,
            units: parse.units,
            delimiter: parse.delimiter,
            decimal_comma: parse.decimal_comma,
            robot: meta.robot,
            scenario: meta.scenario,
            supply_v: meta.supply_v,
            warnings: parse.warnings,
            header_rows: parse.header_rows,
            column_info: parse.column_info,
            motor_labels: parse.motor_labels,
            kept_columns: parse.kept_columns,
        })
    }
}

#[derive(Serialize, ToSchema)]
pub struct ExperimentList {
    pub items: Vec<ExperimentView>,
    /// Pass as `cursor` for the next page; null on the last.
    pub next_cursor: Option<String>,
}

enum Upload {
    Multipart(String),
    Raw,
}

fn media_type(headers: &HeaderMap) -> Option<String> {
    let value = headers.get(header::CONTENT_TYPE)?.to_str().ok()?;
    Some(value.split(';').next()?.trim().to_ascii_lowercase())
}

fn upload_kind(headers: &HeaderMap) -> Result<Upload> {
    let raw = headers
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    match media_type(headers).as_deref() {
        Some("multipart/form-data") => Ok(Upload::Multipart(raw.to_string())),
        Some(
            "text/csv"
            | "application/csv"
            | "text/plain"
            | "text/tab-separated-values"
            | "text/x-csv"
            // Binary and JSON logs (issue 25): the format comes from the bytes, not this.
            | "application/octet-stream"
            | "application/json"
            | "application/x-ndjson"
            | "application/gzip"
            | "application/x-gzip"
            | "application/x-rosbag"
            | "application/x-mcap",
        ) => Ok(Upload::Raw),
        _ => Err(ApiError::UnsupportedMediaType {
            message:
                "upload a log as `multipart/form-data` (a `file` part) or as the file itself (`text/csv`, `application/octet-stream`, `application/json`, `application/gzip`)"
                    .into(),
            expected: "multipart/form-data, text/csv or application/octet-stream",
        }),
    }
}

fn content_length(headers: &HeaderMap) -> Option<usize> {
    headers
        .get(header::CONTENT_LENGTH)?
        .to_str()
        .ok()?
        .parse()
        .ok()
}

/// Reads a raw body into one buffer of at most `limit` bytes (413 beyond).
async fn read_body(body: Body, limit: usize, hint: Option<usize>) -> Result<Spooled> {
    let mut out = Spooled::new(hint, limit);
    let mut stream = body.into_data_stream();
    while let Some(chunk) = stream.next().await {
        let chunk = chunk.map_err(unreadable)?;
        if out.len() + chunk.len() > limit {
            return Err(ApiError::TooLarge { limit_bytes: limit });
        }
        out.push(&chunk)?;
    }
    Ok(out)
}

fn unreadable(e: impl std::fmt::Display) -> ApiError {
    ApiError::BadRequest {
        code: "unreadable_body",
        message: format!("the body could not be read: {e}"),
        details: json!({}),
    }
}

/// The file, its name and content type, and the options, from a multipart body.
struct Received {
    file: Spooled,
    filename: Option<String>,
    content_type: String,
    meta: ExperimentMeta,
}

const META_LIMIT: usize = 64 * 1024;

async fn read_multipart(
    content_type: &str,
    body: Body,
    limit: usize,
    hint: Option<usize>,
) -> Result<Received> {
    let boundary = multer::parse_boundary(content_type).map_err(|e| ApiError::BadRequest {
        code: "malformed_multipart",
        message: format!("the multipart body has no usable boundary: {e}"),
        details: json!({}),
    })?;
    let constraints = multer::Constraints::new()
        .size_limit(multer::SizeLimit::new().whole_stream(limit as u64 + 64 * 1024));
    let mut parts =
        multer::Multipart::with_constraints(body.into_data_stream(), boundary, constraints);
    let mut file: Option<(Spooled, Option<String>, String)> = None;
    let mut meta = ExperimentMeta::default();
    while let Some(mut field) = parts.next_field().await.map_err(multipart_error(limit))? {
        match field.name() {
            Some("file") => {
                if file.is_some() {
                    return Err(ApiError::invalid(
                        "file",
                        "give one `file` part, not several",
                    ));
                }
                let filename = field.file_name().map(str::to_string);
                let part_type = field
                    .content_type()
                    .map(|m| m.to_string())
                    .filter(|m| m != "application/octet-stream")
                    .unwrap_or_else(|| "text/csv".to_string());
                let mut data = Spooled::new(hint, limit);
                while let Some(chunk) = field.chunk().await.map_err(multipart_error(limit))? {
                    if data.len() + chunk.len() > limit {
                        return Err(ApiError::TooLarge { limit_bytes: limit });
                    }
                    data.push(&chunk)?;
                }
                file = Some((data, filename, part_type));
            }
            Some("meta") => {
                let mut data = Vec::new();
                while let Some(chunk) = field.chunk().await.map_err(multipart_error(limit))? {
                    if data.len() + chunk.len() > META_LIMIT {
                        return Err(ApiError::invalid(
                            "meta",
                            format!("the meta part is larger than {META_LIMIT} bytes"),
                        ));
                    }
                    data.extend_from_slice(&chunk);
                }
                meta = parse_meta(&data)?;
            }
            other => {
                let name = other.unwrap_or("");
                return Err(ApiError::invalid(
                    name,
                    format!("unknown part `{name}`: the parts are `file` and `meta`"),
                ));
            }
        }
    }
    let Some((file, filename, content_type)) = file else {
        return Err(ApiError::invalid(
            "file",
            "the multipart body has no `file` part",
        ));
    };
    Ok(Received {
        file,
        filename,
        content_type,
        meta,
    })
}

fn multipart_error(limit: usize) -> impl Fn(multer::Error) -> ApiError {
    move |e| match e {
        multer::Error::StreamSizeExceeded { .. } | multer::Error::FieldSizeExceeded { .. } => {
            ApiError::TooLarge { limit_bytes: limit }
        }
        other => ApiError::BadRequest {
            code: "malformed_multipart",
            message: format!("the multipart body is malformed: {other}"),
            details: json!({}),
        },
    }
}

/// The `meta` part: 422 with the path (`meta.supply_v`) of a field of the wrong shape.
fn parse_meta(bytes: &[u8]) -> Result<ExperimentMeta> {
    let value: Value = serde_json::from_slice(bytes).map_err(|e| ApiError::Invalid {
        code: "invalid_meta",
        message: format!("the meta part is not JSON: {e}"),
        details: json!({ "path": "meta", "line": e.line(), "column": e.column() }),
    })?;
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." {
            "meta".to_string()
        } else {
            format!("meta.{path}")
        };
        ApiError::invalid(&path, e.inner().to_string())
    })
}

fn query_meta(params: UploadParams) -> Result<(ExperimentMeta, Option<String>)> {
    let time_unit = params
        .time_unit
        .map(|v| {
            serde_json::from_value::<TimeUnit>(Value::String(v)).map_err(|_| {
                ApiError::bad_query("time_unit", "time_unit must be `s`, `ms`, `us` or `ns`")
            })
        })
        .transpose()?;
    let current_unit = params
        .current_unit
        .map(|v| {
            CurrentUnit::parse(&v).ok_or_else(|| {
                ApiError::bad_query(
                    "current_unit",
                    format!(
                        "current_unit must be `A`, `mA`, `µA` or a scale such as `0.01 A` (amperes per count), got `{v}`"
                    ),
                )
            })
        })
        .transpose()?;
    let columns = params
        .columns
        .map(|text| parse_columns_param(&text))
        .transpose()?;
    Ok((
        ExperimentMeta {
            name: params.name,
            robot: params.robot.map(Value::String),
            scenario: params.scenario,
            supply_v: params.supply_v,
            columns,
            current_unit,
            time_unit,
            header_rows: params.header_rows,
            skip_rows: params.skip_rows,
            sample_hz: params.sample_hz,
        },
        params.filename,
    ))
}

/// `time:t [ms],M1:I1` or a JSON object.
fn parse_columns_param(text: &str) -> Result<BTreeMap<String, String>> {
    if text.trim_start().starts_with('{') {
        return serde_json::from_str(text).map_err(|e| {
            ApiError::bad_query(
                "columns",
                format!("columns is not a JSON object of strings: {e}"),
            )
        });
    }
    text.split(',')
        .filter(|pair| !pair.trim().is_empty())
        .map(|pair| {
            let (role, header) = pair.split_once(':').ok_or_else(|| {
                ApiError::bad_query(
                    "columns",
                    format!("`{pair}` is not `role:header` (e.g. `time:t [ms],M1:I1`)"),
                )
            })?;
            Ok((role.trim().to_string(), header.trim().to_string()))
        })
        .collect()
}

fn check_meta(meta: &ExperimentMeta, prefix: &str) -> Result<()> {
    if let Some(name) = &meta.name
        && name.chars().count() > 200
    {
        return Err(ApiError::invalid(
            &format!("{prefix}name"),
            "at most 200 characters",
        ));
    }
    if let Some(v) = meta.supply_v {
        // The range of a run's supply (model/limits.rs): it is the default of validations.
        let mut check = crate::model::error::Checker::default();
        crate::model::limits::check_request_number(
            "supply_v",
            &format!("{prefix}supply_v"),
            v,
            &mut check,
        );
        check.finish()?;
    }
    if let Some(hz) = meta.sample_hz
        && !(hz.is_finite() && (1e-3..=1e7).contains(&hz))
    {
        // Below a row per 1 000 s the stamps run off any log's scale (1e-300 Hz read
        // three rows as 2e300 s).
        return Err(ApiError::invalid(
            &format!("{prefix}sample_hz"),
            format!("must be a number from 0.001 to 1e7 Hz, got {hz}"),
        ));
    }
    Ok(())
}

/// Reads an upload (multipart or raw, under the upload limit) and checks its options: the
/// common part of `POST /api/experiments` and `POST /api/experiments/preview`.
async fn receive(state: &AppState, req: Request) -> Result<Received> {
    let kind = upload_kind(req.headers())?;
    let limit = state.config.upload_limit;
    let hint = content_length(req.headers());
    if let (Some(length), Upload::Raw) = (hint, &kind)
        && length > limit
    {
        return Err(ApiError::TooLarge { limit_bytes: limit });
    }
    if let (Some(length), Upload::Multipart(_)) = (hint, &kind)
        && length > limit + 64 * 1024
    {
        return Err(ApiError::TooLarge { limit_bytes: limit });
    }
    let received = match kind {
        Upload::Raw => {
            let params: UploadParams = parse_query(req.uri().query())?;
            let content_type = req
                .headers()
                .get(header::CONTENT_TYPE)
                .and_then(|v| v.to_str().ok())
                .unwrap_or("text/csv")
                .to_string();
            let (meta, filename) = query_meta(params)?;
            check_meta(&meta, "")?;
            let file = read_body(req.into_body(), limit, hint).await?;
            Received {
                file,
                filename,
                content_type,
                meta,
            }
        }
        Upload::Multipart(content_type) => {
            if req.uri().query().is_some_and(|q| !q.is_empty()) {
                return Err(ApiError::bad_query(
                    "",
                    "a multipart upload takes its options in the `meta` part, not the query",
                ));
            }
            let received = read_multipart(&content_type, req.into_body(), limit, hint).await?;
            check_meta(&received.meta, "meta.")?;
            received
        }
    };
    Ok(received)
}

/// Memory an upload is charged per byte of its body (issue 30 item 1): reading and
/// encoding a CSV log peaked at 6.5× its size for 2 MiB and 3.4× for 22 MB (VmHWM of the
/// debug binary; the one-line `1,` file is refused at its first line, before any row).
const UPLOAD_MEMORY_FACTOR: u64 = 8;

/// [`receive`] within the process-wide memory budget: its declared length (else the
/// in-memory part of a spooled body) is charged before the body is read, and what it
/// turned out to be once read (a chunked body has no length). The charges are held
/// while the upload is parsed and stored.
async fn receive_charged(
    state: &AppState,
    req: Request,
) -> Result<(Received, Vec<crate::jobs::memory::Charge>)> {
    use crate::jobs::memory::REQUEST_WAIT;
    let budget = state.memory.limit();
    let need = |bytes: usize| {
        (bytes as u64)
            .saturating_mul(UPLOAD_MEMORY_FACTOR)
            .min(budget)
    };
    let declared = content_length(req.headers())
        .unwrap_or(SPOOL_BYTES)
        .min(state.config.upload_limit + 64 * 1024);
    let first = state.memory.charge(need(declared), REQUEST_WAIT).await?;
    let received = receive(state, req).await?;
    let more = need(received.file.len()).saturating_sub(first.bytes());
    let mut charges = vec![first];
    if more > 0 {
        charges.push(state.memory.charge(more, REQUEST_WAIT).await?);
    }
    Ok((received, charges))
}

/// The multipart form of an upload, as the OpenAPI document describes it.
#[derive(ToSchema)]
#[allow(dead_code)]
pub struct UploadForm {
    /// The log: CSV, ROS 1 bag, MCAP, ROS 2 bag (db3), PX4 ULog, JSON lines, column JSON,
    /// or gzip of these, read by its magic bytes. Beyond its format the server checks
    /// what a schema cannot state (a CSV's header and columns, increasing time stamps):
    /// 422 with `details.line`/`column` for a bad file.
    #[schema(value_type = String, format = Binary)]
    file: Vec<u8>,
    /// The options, as JSON.
    meta: Option<ExperimentMeta>,
}

/// The parser's options from an upload's meta.
fn log_options(meta: &ExperimentMeta) -> LogOptions {
    LogOptions {
        columns: meta.columns.clone(),
        time_unit: meta.time_unit,
        current_unit: meta.current_unit,
        header_rows: meta.header_rows,
        skip_rows: meta.skip_rows,
        sample_hz: meta.sample_hz,
    }
}

/// Upload a measured log.
#[utoipa::path(post, path = "/api/experiments", tag = "experiments",
    params(UploadParams),
    request_body(description = "`multipart/form-data` with a `file` part (the log) and an optional `meta` part (JSON `ExperimentMeta`), or the log itself (`text/csv`, `application/octet-stream`, `application/json` or `application/gzip`) with the options as query parameters. The log is read by its magic bytes, whatever its name or media type: CSV, ROS 1 bag, MCAP, ROS 2 bag (db3, SQLite), PX4 ULog, JSON lines, column JSON, or gzip of any of these",
        content((String = "text/csv"), (UploadForm = "multipart/form-data"))),
    responses(
        (status = 201, description = "Stored; `Location` names it", body = ExperimentView),
        (status = 400, body = ErrorBody),
        (status = 413, description = "Larger than the upload limit", body = ErrorBody),
        (status = 415, body = ErrorBody),
        (status = 422, description = "A bad file: `details` has `line`, `column`, `column_name` and `expected`; or a bad option (`details.path`)", body = ErrorBody)))]
pub async fn create_experiment(State(state): State<AppState>, req: Request) -> Result<Response> {
    let (received, _memory) = receive_charged(&state, req).await?;
    let Received {
        file,
        filename,
        content_type,
        meta,
    } = received;
    // The quota by the bytes read, not the declared length (a chunked body has none).
    crate::security::check_quota(&state.guard, &state.db, file.len() as u64).await?;
    let options = log_options(&meta);
    // Parse and encode off the async threads; the buffer goes there and comes back.
    let (file, parsed, sha256) = tokio::task::spawn_blocking(move || {
        let mut file = file;
        let parsed = read_upload(&mut file, &options, false).map(|(log, _)| {
            let info = parse_info(&log);
            let samples = log.samples();
            let duration_s = log.duration_s();
            (info, samples, duration_s, encode_log(log))
        });
        // Checked when the file is served (issue 30 item 6).
        let sha256 = if parsed.is_ok() {
            file.sha256_hex().map_err(spool_error)
        } else {
            Ok(String::new())
        };
        (file, parsed, sha256)
    })
    .await
    .map_err(|e| ApiError::Internal(e.into()))?;
    let (info, samples, duration_s, channels) = parsed?;
    let sha256 = sha256?;
    let id = uuid::Uuid::now_v7().to_string();
    let created_at = crate::db::now();
    let name = meta
        .name
        .clone()
        .or_else(|| filename.clone())
        .unwrap_or_else(|| format!("experiment {created_at}"));
    let new = NewExperiment {
        id: id.clone(),
        name,
        created_at,
        filename,
        content_type,
        samples,
        duration_s,
        meta: serde_json::to_string(&meta).map_err(|e| ApiError::Internal(e.into()))?,
        parse: serde_json::to_string(&info).map_err(|e| ApiError::Internal(e.into()))?,
        sha256,
    };
    let mut file = file;
    let size = file.len();
    let chunks = file.chunks().map_err(spool_error)?;
    experiments::insert_chunks(&state.db.writer, &new, size, chunks, channels).await?;
    drop(file);
    let row = experiments::get(&state.db.writer, &id)
        .await?
        .ok_or_else(|| ApiError::Internal(anyhow::anyhow!("a stored experiment is missing")))?;
    let view = ExperimentView::from_row(row)?;
    let location = HeaderValue::from_str(&format!("/api/experiments/{id}"))
        .map_err(|e| ApiError::Internal(e.into()))?;
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        axum::Json(view),
    )
        .into_response())
}

/// Rows of the parsed series that a preview shows.
const PREVIEW_ROWS: usize = 10;

/// What an upload would store, without storing it (`POST /api/experiments/preview`).
#[derive(Debug, Serialize, ToSchema)]
pub struct ExperimentPreview {
    /// What the file was read as, by its magic bytes (issue 25): `CSV`, `ROS 1 bag`,
    /// `MCAP`, `ROS 2 bag (db3, SQLite)`, `PX4 ULog`, `JSON lines`, `column JSON`,
    /// `gzip (…)`.
    pub format: String,
    /// A binary log's topics: `[{name, type_name, messages, rate_hz, duration_s}]`.
    #[schema(value_type = Vec<Object>)]
    pub topics: Vec<crate::analysis::logformats::TopicInfo>,
    /// Role → the header it would be read from (detected, or as `meta.columns` says).
    pub columns: BTreeMap<String, String>,
    /// Every header of the file's header row, in file order (for a headerless file, the
    /// names the parser gives its columns: `time`, `M1`..).
    pub headers: Vec<String>,
    /// The series' columns it would store (SI units): `t_s`, `M1_a`..`Mn_a`, `total_a`, `voltage_v`.
    pub channels: Vec<String>,
    pub units: Units,
    pub delimiter: String,
    pub decimal_comma: bool,
    pub samples: usize,
    pub duration_s: f64,
    pub warnings: Vec<String>,
    /// The first rows (at most 10) as role → value in SI units (s, A, V).
    #[schema(value_type = Vec<Object>)]
    pub rows: Vec<BTreeMap<String, f64>>,
    pub filename: Option<String>,
    /// Of the file as received.
    pub size_bytes: usize,
    /// Every header row as split: the names, then a units row and/or short names.
    pub header_rows: Vec<Vec<String>>,
    /// Every column in file order: `header`, `aliases` (short names), `unit` (as
    /// written, from the units row or the header), `role` (null: kept as it is).
    #[schema(value_type = Vec<Object>)]
    pub column_info: Vec<ColumnInfo>,
    /// The first data rows (at most 10) as text, one cell per header.
    pub first_rows: Vec<Vec<String>>,
    /// Set when no time or no current column was found: `{message, line, expected}`;
    /// `columns` then holds what was found and `samples` is 0. Map the columns by hand
    /// (`meta.columns`) and preview again.
    #[schema(value_type = Option<Object>)]
    pub unmapped: Option<Value>,
    /// The whole log's channels (SI units) downsampled for a plot before storing: at most
    /// [`PREVIEW_PLOT_POINTS`] rows, every channel's extremes kept.
    pub plot: PreviewPlot,
}

/// At most this many rows in a preview's `plot`.
const PREVIEW_PLOT_POINTS: usize = 1500;

/// A preview's downsampled series: `columns` (`t_s`, `M1_a`.., `total_a`, `voltage_v`, the
/// names the stored series will have) and their values; `total_samples` of the whole log.
#[derive(Debug, Serialize, ToSchema)]
pub struct PreviewPlot {
    pub columns: Vec<String>,
    #[schema(value_type = Object)]
    pub data: BTreeMap<String, Vec<f64>>,
    pub total_samples: usize,
}

fn preview_plot(log: &ParsedLog) -> PreviewPlot {
    let mut named: Vec<(String, &Vec<f64>)> = vec![("t_s".to_string(), &log.time_s)];
    for (n, values) in &log.motors {
        named.push((format!("M{n}_a"), values));
    }
    if let Some(v) = &log.total_a {
        named.push(("total_a".to_string(), v));
    }
    if let Some(v) = &log.voltage_v {
        named.push(("voltage_v".to_string(), v));
    }
    let columns: Vec<Vec<f64>> = named.iter().map(|(_, v)| v.to_vec()).collect();
    // The buckets keep the extremes of the total current if there is one, else of M1.
    let key = log
        .total_a
        .as_ref()
        .map_or(1, |_| 1 + log.motors.len())
        .min(columns.len() - 1);
    let rows = crate::series::downsample::pick(&columns, key, PREVIEW_PLOT_POINTS);
    PreviewPlot {
        columns: named.iter().map(|(name, _)| name.clone()).collect(),
        data: named
            .iter()
            .map(|(name, values)| (name.clone(), rows.iter().map(|&k| values[k]).collect()))
            .collect(),
        total_samples: log.samples(),
    }
}

fn preview_rows(log: &ParsedLog) -> Vec<BTreeMap<String, f64>> {
    (0..log.samples().min(PREVIEW_ROWS))
        .map(|k| {
            let mut row = BTreeMap::new();
            row.insert("time".to_string(), log.time_s[k]);
            for (n, values) in &log.motors {
                row.insert(format!("M{n}"), values[k]);
            }
            if let Some(v) = &log.total_a {
                row.insert("total".to_string(), v[k]);
            }
            if let Some(v) = &log.voltage_v {
                row.insert("voltage".to_string(), v[k]);
            }
            row
        })
        .collect()
}

/// Parse a log as an upload would, store nothing, and say what was read.
#[utoipa::path(post, path = "/api/experiments/preview", tag = "experiments",
    params(UploadParams),
    request_body(description = "The same body as `POST /api/experiments`: `multipart/form-data` with a `file` part and an optional `meta` part, or the log itself with the options as query parameters; any format the upload reads (CSV, ROS 1 bag, MCAP, ROS 2 bag (db3, SQLite), PX4 ULog, JSON lines, column JSON, gzip of these)",
        content((String = "text/csv"), (UploadForm = "multipart/form-data"))),
    responses(
        (status = 200, description = "What the upload would store; nothing is stored", body = ExperimentPreview),
        (status = 400, body = ErrorBody),
        (status = 413, description = "Larger than the upload limit", body = ErrorBody),
        (status = 415, body = ErrorBody),
        (status = 422, description = "A bad file: `details` has `line`, `column`, `column_name` and `expected`; or a bad option (`details.path`)", body = ErrorBody)))]
pub async fn preview_experiment(
    State(state): State<AppState>,
    req: Request,
) -> Result<axum::Json<ExperimentPreview>> {
    let (
        Received {
            file,
            filename,
            meta,
            ..
        },
        _memory,
    ) = receive_charged(&state, req).await?;
    let options = log_options(&meta);
    let preview = tokio::task::spawn_blocking(move || -> Result<ExperimentPreview> {
        let mut file = file;
        let (log, format) = read_upload(&mut file, &options, true)?;
        let info = parse_info(&log);
        Ok(ExperimentPreview {
            format: format.format,
            topics: format.topics,
            headers: log.column_info.iter().map(|c| c.header.clone()).collect(),
            header_rows: log.header_rows.clone(),
            column_info: log.column_info.clone(),
            first_rows: log.first_rows.clone(),
            unmapped: log
                .unmapped
                .as_ref()
                .map(|e| json!({"message": e.message, "line": e.line, "expected": e.expected})),
            rows: preview_rows(&log),
            plot: preview_plot(&log),
            samples: log.samples(),
            duration_s: log.duration_s(),
            columns: info.columns,
            channels: info.channels,
            units: info.units,
            delimiter: info.delimiter,
            decimal_comma: info.decimal_comma,
            warnings: info.warnings,
            filename,
            size_bytes: file.len(),
        })
    })
    .await
    .map_err(|e| ApiError::Internal(e.into()))??;
    Ok(axum::Json(preview))
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ListParams {
    /// At most this many (default 100, at most 1000).
    pub limit: Option<i64>,
    /// `next_cursor` of the previous page.
    pub cursor: Option<String>,
}

/// The stored experiments, newest first.
#[utoipa::path(get, path = "/api/experiments", tag = "experiments", params(ListParams),
    responses((status = 200, body = ExperimentList), (status = 400, body = ErrorBody)))]
pub async fn list_experiments(
    State(state): State<AppState>,
    Params(params): Params<ListParams>,
) -> Result<axum::Json<ExperimentList>> {
    let limit = page_limit(params.limit, 100, 1000)?;
    let before = seq_cursor(params.cursor.as_deref())?;
    let rows = experiments::list(&state.db.reader, before, limit + 1).await?;
    let more = rows.len() as i64 > limit;
    let rows: Vec<ExperimentRow> = rows.into_iter().take(limit as usize).collect();
    let next_cursor = if more {
        rows.last().map(|r| r.seq.to_string())
    } else {
        None
    };
    let items = rows
        .into_iter()
        .map(ExperimentView::from_row)
        .collect::<Result<Vec<_>>>()?;
    Ok(axum::Json(ExperimentList { items, next_cursor }))
}

async fn find(state: &AppState, id: &str) -> Result<ExperimentRow> {
    experiments::get(&state.db.reader, id)
        .await?
        .ok_or_else(|| ApiError::not_found("experiment", id))
}

/// One experiment.
#[utoipa::path(get, path = "/api/experiments/{id}", tag = "experiments",
    params(("id" = String, Path, description = "Experiment id")),
    responses((status = 200, body = ExperimentView), (status = 404, body = ErrorBody)))]
pub async fn get_experiment(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<axum::Json<ExperimentView>> {
    Ok(axum::Json(ExperimentView::from_row(
        find(&state, &id).await?,
    )?))
}

/// The original file, byte for byte, with its content type and name.
#[utoipa::path(get, path = "/api/experiments/{id}/file", tag = "experiments",
    params(("id" = String, Path, description = "Experiment id")),
    responses((status = 200, description = "The bytes as uploaded", content_type = "text/csv"),
              (status = 404, body = ErrorBody),
              (status = 500, description = "`stored_file_damaged`: the stored bytes no longer match their size or SHA-256; nothing is served", body = ErrorBody)))]
pub async fn get_file(State(state): State<AppState>, Path(id): Path<String>) -> Result<Response> {
    let row = find(&state, &id).await?;
    let chunks = experiments::file_chunks(&state.db.reader, row.seq).await?;
    let size: usize = chunks.iter().map(Vec::len).sum();
    // A damaged file is reported, never served (issue 30 item 6: a 64-byte overwrite in
    // a chunk passes SQLite's quick_check): its size and its SHA-256 against the stored ones.
    let (chunks, actual) = tokio::task::spawn_blocking(move || {
        use sha2::Digest;
        let mut hash = sha2::Sha256::new();
        for c in &chunks {
            hash.update(c);
        }
        let hex: String = hash.finalize().iter().map(|b| format!("{b:02x}")).collect();
        (chunks, hex)
    })
    .await
    .map_err(|e| ApiError::Internal(e.into()))?;
    let damaged = size as i64 != row.size_bytes
        || row
            .sha256
            .as_deref()
            .is_some_and(|expected| expected != actual);
    if damaged {
        tracing::error!(experiment = %id, size, expected_size = row.size_bytes,
            expected_sha256 = ?row.sha256, actual_sha256 = %actual, "a stored log is damaged");
        return Err(ApiError::WithStatus {
            status: axum::http::StatusCode::INTERNAL_SERVER_ERROR,
            code: "stored_file_damaged".into(),
            message: format!(
                "the stored file of experiment {id} ({}) is damaged: {size} bytes with SHA-256 \
                 {actual}, stored as {} bytes with SHA-256 {}; it is not served. Restore the \
                 store from a backup or upload the log again",
                row.filename.as_deref().unwrap_or("no name"),
                row.size_bytes,
                row.sha256.as_deref().unwrap_or("unknown")
            ),
            details: serde_json::json!({
                "experiment_id": id,
                "filename": row.filename,
                "size_bytes": size,
                "expected_size_bytes": row.size_bytes,
                "sha256": actual,
                "expected_sha256": row.sha256,
            }),
        });
    }
    let filename = row.filename.clone().unwrap_or_else(|| format!("{id}.csv"));
    let disposition = format!(
        "attachment; filename=\"{}\"",
        filename
            .chars()
            .map(
                |c| if c == '"' || c == '\\' || c.is_control() || !c.is_ascii() {
                    '_'
                } else {
                    c
                }
            )
            .collect::<String>()
    );
    // Always CSV (no charset: the bytes are the upload's): echoing the uploader's type
    // (`text/html`) would let a log run as a page.
    let content_type = HeaderValue::from_static("text/csv");
    let stream = futures_util::stream::iter(
        chunks
            .into_iter()
            .map(|c| Ok::<_, std::convert::Infallible>(Bytes::from(c))),
    );
    let mut response = Body::from_stream(stream).into_response();
    let headers = response.headers_mut();
    headers.insert(header::CONTENT_TYPE, content_type);
    headers.insert(header::CONTENT_LENGTH, HeaderValue::from(size));
    if let Ok(v) = HeaderValue::from_str(&disposition) {
        headers.insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(response)
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSeriesParams {
    /// `json` (default) or `csv`.
    #[param(value_type = Option<String>)]
    pub format: Option<Format>,
    /// At most this many samples, within the window when one is given: the first and
    /// last, every channel's extremes, and the total current's (else the last motor's)
    /// lowest and highest sample in `max_points/2` equal buckets.
    pub max_points: Option<usize>,
    /// Only samples at t ≥ `from_s`, s.
    pub from_s: Option<f64>,
    /// Only samples at t ≤ `to_s`, s. With both, `from_s` must not exceed `to_s`: a rule
    /// between two parameters that OpenAPI cannot state (400 `bad_query` at `from_s`).
    pub to_s: Option<f64>,
    /// Also the columns kept as they are (`col:<header>`, in the file's own unit);
    /// default false.
    pub kept_columns: Option<bool>,
}

/// The parsed series in SI units.
#[utoipa::path(get, path = "/api/experiments/{id}/series", tag = "experiments",
    params(("id" = String, Path, description = "Experiment id"), ExperimentSeriesParams),
    responses(
        (status = 200, description = "JSON or CSV with a header row",
         content((ExperimentSeriesJson = "application/json"), (String = "text/csv"))),
        (status = 400, body = ErrorBody), (status = 404, body = ErrorBody)))]
pub async fn get_experiment_series(
    State(state): State<AppState>,
    Path(id): Path<String>,
    RawQuery(query): RawQuery,
) -> Result<Response> {
    let params: ExperimentSeriesParams = parse_query(query.as_deref())?;
    let query = SeriesQuery::new(params.format, params.max_points, params.from_s, params.to_s)?;
    let row = find(&state, &id).await?;
    // A log decoded before (for a window or another answer) is read from memory.
    let decoded_key = format!("experiment:{id}");
    let source = match state.decoded.get(&decoded_key) {
        Some(shared) => Source::Shared(shared),
        None => Source::Raw(experiments::load_raw(&state.db.reader, row.seq).await?),
    };
    let source = crate::series::answer::Source::Experiment {
        id,
        source,
        decoded: state.decoded.clone(),
        decoded_key,
        kept_columns: params.kept_columns.unwrap_or(false),
    };
    crate::series::answer::answer(source, query).await
}

#[derive(Debug, Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct DeleteParams {
    /// Also delete the validations that use the experiment (default false: 409 instead).
    pub cascade: Option<bool>,
}

/// Delete an experiment with its file and series.
#[utoipa::path(delete, path = "/api/experiments/{id}", tag = "experiments",
    params(("id" = String, Path, description = "Experiment id"), DeleteParams),
    responses((status = 204, description = "Deleted"), (status = 400, body = ErrorBody),
              (status = 404, body = ErrorBody),
              (status = 409, description = "Validations use it (`details.validations`); pass `cascade=true` to delete them too", body = ErrorBody)))]
pub async fn delete_experiment(
    State(state): State<AppState>,
    Path(id): Path<String>,
    Params(params): Params<DeleteParams>,
) -> Result<StatusCode> {
    match experiments::delete(&state.db.writer, &id, params.cascade.unwrap_or(false)).await? {
        Deleted::Gone => {
            state.decoded.forget(&format!("experiment:{id}"));
            Ok(StatusCode::NO_CONTENT)
        }
        Deleted::NotFound => Err(ApiError::not_found("experiment", &id)),
        Deleted::InUse(validations) => Err(ApiError::Conflict {
            code: "experiment_in_use",
            message: format!(
                "{} validation(s) use this experiment; delete with `?cascade=true` to remove them too",
                validations.len()
            ),
            details: json!({ "id": id, "validations": validations }),
        }),
    }
}
