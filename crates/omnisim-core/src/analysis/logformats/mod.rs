//! Robot log formats beyond CSV: ROS 1 bags (v2.0), MCAP (ROS 1, ROS 2 CDR and JSON
//! messages), ROS 2 `.db3` bags (SQLite; the service layer reads the rows, [`db3`] decodes
//! them), PX4 ULog, JSON lines and column JSON, and gzip of any of these, read into named
//! time series.
//!
//! Series are named the way PlotJuggler names them: the topic, then the field path joined
//! by `/` (`/wheel_odom/pose/pose/position/x`, `/joint_states/effort[0]`, and for
//! `sensor_msgs/JointState` also by joint name, `/joint_states/left_wheel/effort`); ULog
//! series have no leading slash (`battery_status/current_a`,
//! `esc_status/esc[0]/esc_current`). Only numeric leaves become series: bool as 0/1, time
//! and duration as seconds; strings and byte arrays are skipped.
//!
//! Time is the message's `header.stamp` where it has one (and it is not zero), else the
//! record's time; ULog uses each message's `timestamp` (µs). Every series is re-based to 0
//! at the log's first stamp, whose absolute value is [`DecodedLog::start_time_abs_s`].
//!
//! Nothing here trusts the file: every length read from it is checked against what
//! remains before anything is allocated, decompressed sizes are capped, and errors name
//! the format and what is wrong without echoing the file's bytes.
//!
//! Like the rest of `analysis`, nothing here knows about the web server or the database.

mod bridge;
pub mod db3;
mod gzip;
mod json;
mod mcapfile;
mod ros1bag;
mod rosmsg;
mod ulog;

pub use bridge::{Bridged, MAX_EXTRA_SERIES, bridge};
pub use db3::Db3Decoder;

use std::collections::{HashMap, HashSet};
use std::fmt;

use serde::{Deserialize, Serialize};

/// A log format, told by magic bytes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub enum Format {
    Csv,
    Ros1Bag,
    Mcap,
    Ros2Db3,
    ULog,
    JsonLines,
    JsonColumns,
    Gzip(Box<Format>),
    Unknown,
}

impl Format {
    /// A short name for people (`ROS 1 bag`, `gzip (MCAP)`).
    pub fn name(&self) -> String {
        match self {
            Format::Csv => "CSV".into(),
            Format::Ros1Bag => "ROS 1 bag".into(),
            Format::Mcap => "MCAP".into(),
            Format::Ros2Db3 => "ROS 2 bag (db3, SQLite)".into(),
            Format::ULog => "PX4 ULog".into(),
            Format::JsonLines => "JSON lines".into(),
            Format::JsonColumns => "column JSON".into(),
            Format::Gzip(inner) => format!("gzip ({})", inner.name()),
            Format::Unknown => "unknown format".into(),
        }
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

/// One topic (ROS), channel (MCAP) or message (ULog) of a log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopicInfo {
    pub name: String,
    pub type_name: String,
    pub messages: u64,
    /// (messages - 1) / duration, when there are two messages or more over a span.
    pub rate_hz: Option<f64>,
    pub duration_s: f64,
}

/// One numeric leaf over time; `t_s` is re-based to 0 at the log's first stamp and sorted.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NamedSeries {
    pub name: String,
    pub t_s: Vec<f64>,
    pub values: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DecodedLog {
    pub format: Format,
    pub topics: Vec<TopicInfo>,
    pub series: Vec<NamedSeries>,
    /// The log's first stamp, s (Unix time for a wall-clock log, sim time otherwise).
    pub start_time_abs_s: Option<f64>,
    pub warnings: Vec<String>,
}

/// How much to keep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecodeOptions {
    /// At most this many series are kept (the first ones met); the others are counted in a
    /// warning. 0 keeps none (topics only).
    pub max_series: usize,
    /// Keep only these series names. Topics none of whose names is selected are counted but
    /// not decoded, so memory is bounded by the selection.
    pub only: Option<Vec<String>>,
    /// Decode only the topics of the message types recognised without a mapping
    /// ([`recognised_topic`]) and the topics of these series names (a `columns`
    /// mapping's); every other topic is counted and listed, not decoded, so memory is
    /// bounded by the selection, not the file (issue 25). None: every topic.
    pub recognised_and: Option<Vec<String>>,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        DecodeOptions {
            max_series: 2000,
            only: None,
            recognised_and: None,
        }
    }
}

/// Whether a topic's type is one [`suggest_roles`] reads without a mapping.
pub fn recognised_topic(topic: &str, type_name: &str) -> bool {
    let ty = normalise_type(type_name);
    match ty.as_str() {
        "sensor_msgs/BatteryState" | "nav_msgs/Odometry" | "sensor_msgs/JointState" => true,
        "geometry_msgs/Twist" | "geometry_msgs/TwistStamped" => topic.contains("cmd_vel"),
        "battery_status" | "esc_status" => true,
        _ => false,
    }
}

/// Whether [`suggest_roles`] finds a current (`total` or `M<k>`) in the log.
pub fn has_recognised_current(log: &DecodedLog) -> bool {
    suggest_roles(log).iter().any(|(role, _)| {
        role == "total"
            || role
                .strip_prefix('M')
                .is_some_and(|k| k.parse::<usize>().is_ok_and(|k| k >= 1))
    })
}

/// What is wrong with a file, and in which format it was read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FormatError {
    pub format: Format,
    pub message: String,
}

impl FormatError {
    fn new(format: Format, message: impl Into<String>) -> Self {
        FormatError {
            format,
            message: clean(&message.into(), 300),
        }
    }
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.format.name(), clean(&self.message, 300))
    }
}

impl std::error::Error for FormatError {}

/// Text from a file made safe to show: control characters replaced, at most `max` chars.
pub(crate) fn clean(text: &str, max: usize) -> String {
    let mut out = String::new();
    for (i, c) in text.chars().enumerate() {
        if i >= max {
            out.push('…');
            break;
        }
        out.push(if c.is_control() { '?' } else { c });
    }
    out
}

/// The first line of a ROS 1 bag (format 2.0).
pub const ROSBAG_MAGIC: &[u8] = b"#ROSBAG V2.0\n";
/// The first bytes of an MCAP file.
pub const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";
const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";
const ULOG_MAGIC: &[u8] = b"ULog\x01\x12\x35";
const GZIP_MAGIC: &[u8] = &[0x1f, 0x8b];

/// The format of a file, by its bytes only (never its name).
pub fn detect(bytes: &[u8]) -> Format {
    detect_depth(bytes, 0)
}

fn detect_depth(bytes: &[u8], depth: usize) -> Format {
    if bytes.starts_with(ROSBAG_MAGIC) {
        return Format::Ros1Bag;
    }
    if bytes.starts_with(MCAP_MAGIC) {
        return Format::Mcap;
    }
    if bytes.starts_with(SQLITE_MAGIC) {
        return Format::Ros2Db3;
    }
    if bytes.starts_with(ULOG_MAGIC) {
        return Format::ULog;
    }
    if bytes.starts_with(GZIP_MAGIC) {
        if depth >= gzip::MAX_DEPTH {
            return Format::Unknown;
        }
        return match gzip::inflate_prefix(bytes, 64 * 1024) {
            Some(inner) => Format::Gzip(Box::new(detect_depth(&inner, depth + 1))),
            None => Format::Unknown,
        };
    }
    if let Some(format) = json::detect(bytes) {
        return format;
    }
    if is_text(&bytes[..bytes.len().min(1024)]) {
        Format::Csv
    } else {
        Format::Unknown
    }
}

/// Whether a file's start is text: UTF-8 (a character cut at the end is fine) without
/// control characters other than tab, line feed, carriage return and form feed.
fn is_text(head: &[u8]) -> bool {
    if head.is_empty() {
        // The CSV reader says what is wrong with an empty file.
        return true;
    }
    // A single-byte text (Windows-1252, as a French or German Excel saves CSV): no
    // control byte but tab, line feed, carriage return and form feed.
    if head
        .iter()
        .all(|&b| b >= 0x20 && b != 0x7f || matches!(b, b'\t' | b'\n' | b'\r' | 0x0c))
    {
        return true;
    }
    let text = match std::str::from_utf8(head) {
        Ok(t) => t,
        Err(e) if e.error_len().is_none() => {
            std::str::from_utf8(&head[..e.valid_up_to()]).unwrap_or_default()
        }
        Err(_) => return false,
    };
    !text.is_empty()
        && text
            .chars()
            .all(|c| !c.is_control() || matches!(c, '\t' | '\n' | '\r' | '\x0c'))
}

/// The inflated bytes of a gzip file (all members, capped at 512 MiB).
pub fn gunzip(bytes: &[u8]) -> Result<Vec<u8>, FormatError> {
    gzip::inflate(bytes).map_err(|m| FormatError::new(Format::Gzip(Box::new(Format::Unknown)), m))
}

/// Reads a log of any supported format (told by [`detect`]) into named series.
pub fn decode(bytes: &[u8], options: &DecodeOptions) -> Result<DecodedLog, FormatError> {
    decode_depth(bytes, options, 0)
}

fn decode_depth(
    bytes: &[u8],
    options: &DecodeOptions,
    depth: usize,
) -> Result<DecodedLog, FormatError> {
    let format = detect_depth(bytes, depth);
    let mut sink = Sink::new(options);
    let result = match &format {
        Format::Ros1Bag => ros1bag::read(bytes, &mut sink),
        Format::Mcap => mcapfile::read(bytes, &mut sink),
        Format::ULog => ulog::read(bytes, &mut sink),
        Format::JsonLines => json::read_lines(bytes, &mut sink),
        Format::JsonColumns => json::read_columns(bytes, &mut sink),
        Format::Gzip(_) => {
            let inflated = gzip::inflate(bytes).map_err(|m| FormatError::new(format.clone(), m))?;
            return match decode_depth(&inflated, options, depth + 1) {
                Ok(mut log) => {
                    log.format = Format::Gzip(Box::new(log.format));
                    Ok(log)
                }
                Err(e) => Err(FormatError {
                    format: Format::Gzip(Box::new(e.format)),
                    message: e.message,
                }),
            };
        }
        // The SQLite file is opened by the service layer, which owns the database crate,
        // and its rows decoded by [`Db3Decoder`].
        Format::Ros2Db3 => Err(
            "a ROS 2 .db3 bag (SQLite) is read from its tables by the service (`omnisim \
             inspect`, the upload and the preview), with `Db3Decoder`, not from bytes here"
                .to_string(),
        ),
        Format::Csv => read_csv(bytes, &mut sink),
        Format::Unknown => Err(
            "not a ROS 1 bag, MCAP, ULog, JSON, gzip or text file (the first bytes match none)"
                .to_string(),
        ),
    };
    match result {
        Ok(()) => Ok(sink.finish(format)),
        Err(m) => Err(FormatError::new(format, m)),
    }
}

/// Reads a ROS 1 bag from a stream, one chunk in memory at a time (an upload spooled to
/// a file): the same log as [`decode`] of its bytes.
pub fn decode_ros1_stream(
    input: impl std::io::Read,
    options: &DecodeOptions,
) -> Result<DecodedLog, FormatError> {
    let mut sink = Sink::new(options);
    match ros1bag::read_stream(input, &mut sink) {
        Ok(()) => Ok(sink.finish(Format::Ros1Bag)),
        Err(m) => Err(FormatError::new(Format::Ros1Bag, m)),
    }
}

/// Reads an MCAP file from a stream, a chunk in memory at a time (an upload spooled to a
/// file); no record or chunk may claim more than 256 MiB.
pub fn decode_mcap_stream(
    input: impl std::io::Read,
    options: &DecodeOptions,
) -> Result<DecodedLog, FormatError> {
    let mut sink = Sink::new(options);
    match mcapfile::read_stream(input, 256 << 20, &mut sink) {
        Ok(()) => Ok(sink.finish(Format::Mcap)),
        Err(m) => Err(FormatError::new(Format::Mcap, m)),
    }
}

/// CSV through the CSV log parser (`csvlog::parse_log`, detection of every column as
/// there): one series per column by its header, in SI units for the roles (s, A, V) and
/// the file's own unit for the other columns.
fn read_csv(bytes: &[u8], sink: &mut Sink) -> Result<(), String> {
    let log = super::csvlog::parse_log(bytes, &super::csvlog::LogOptions::default())
        .map_err(|e| e.to_string())?;
    let topic = sink.topic("csv", "CSV");
    let t_ns: Vec<i64> = log
        .time_s
        .iter()
        .map(|t| (t * 1e9).round() as i64)
        .collect();
    for &t in &t_ns {
        sink.message(topic, t);
    }
    let header = |role: String| log.columns.get(&role).cloned().unwrap_or(role);
    let mut columns: Vec<(String, &[f64])> = log
        .motors
        .iter()
        .map(|(k, v)| (header(format!("M{k}")), v.as_slice()))
        .collect();
    if let Some(v) = &log.total_a {
        columns.push((header("total".into()), v));
    }
    if let Some(v) = &log.voltage_v {
        columns.push((header("voltage".into()), v));
    }
    columns.extend(log.extras.iter().map(|(h, v)| (h.clone(), v.as_slice())));
    for (name, values) in columns {
        let name = clean(&name, 100);
        for (&t, &v) in t_ns.iter().zip(values) {
            if v.is_finite() {
                sink.push("", &name, t, v);
            }
        }
    }
    for w in log.warnings {
        sink.warn(w);
    }
    Ok(())
}

/// A summary like `ros2 bag info`: the format, the duration and one line per topic.
pub fn info_text(log: &DecodedLog) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let duration = log_duration(log);
    let messages: u64 = log.topics.iter().map(|t| t.messages).sum();
    let _ = writeln!(out, "Format:    {}", log.format.name());
    let _ = writeln!(out, "Duration:  {duration:.3} s");
    if let Some(start) = log.start_time_abs_s {
        let _ = writeln!(out, "Start:     {start:.3} s");
    }
    let _ = writeln!(out, "Messages:  {messages}");
    let _ = writeln!(out, "Series:    {}", log.series.len());
    let _ = writeln!(out, "Topics:    {}", log.topics.len());
    let width = log
        .topics
        .iter()
        .take(MAX_INFO_TOPICS)
        .map(|t| clean(&t.name, 60).chars().count())
        .max()
        .unwrap_or(0);
    let type_width = log
        .topics
        .iter()
        .take(MAX_INFO_TOPICS)
        .map(|t| clean(&t.type_name, 60).chars().count())
        .max()
        .unwrap_or(0);
    for topic in log.topics.iter().take(MAX_INFO_TOPICS) {
        let rate = match topic.rate_hz {
            Some(r) => format!("{r:.2} Hz"),
            None => "-".into(),
        };
        let _ = writeln!(
            out,
            "  {:<width$}  {:<type_width$}  {:>8} msgs  {rate}",
            clean(&topic.name, 60),
            clean(&topic.type_name, 60),
            topic.messages,
        );
    }
    if log.topics.len() > MAX_INFO_TOPICS {
        let _ = writeln!(
            out,
            "  … and {} more topics",
            log.topics.len() - MAX_INFO_TOPICS
        );
    }
    if !log.warnings.is_empty() {
        let _ = writeln!(out, "Warnings:  {}", log.warnings.len());
        for w in log.warnings.iter().take(5) {
            let _ = writeln!(out, "  {}", clean(w, 160));
        }
    }
    out
}

const MAX_INFO_TOPICS: usize = 50;

fn log_duration(log: &DecodedLog) -> f64 {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in &log.series {
        if let (Some(a), Some(b)) = (s.t_s.first(), s.t_s.last()) {
            lo = lo.min(*a);
            hi = hi.max(*b);
        }
    }
    let series_span = if hi >= lo { hi - lo } else { 0.0 };
    log.topics
        .iter()
        .map(|t| t.duration_s)
        .fold(series_span, f64::max)
}

/// The topic a series belongs to: the longest topic name that is the series' prefix
/// followed by `/`.
fn topic_of<'a>(log: &'a DecodedLog, series: &str) -> Option<&'a TopicInfo> {
    log.topics
        .iter()
        .filter(|t| {
            series.len() > t.name.len()
                && series.starts_with(t.name.as_str())
                && series.as_bytes()[t.name.len()] == b'/'
        })
        .max_by_key(|t| t.name.len())
}

/// Every series linearly interpolated onto one time base: the series named `time_base`,
/// else the stamps of the fastest topic (its series with the most samples; the densest
/// series when no topic owns one). Outside a series' own span its column is NaN.
/// Returns the headers (series names), the time stamps and one column per header.
pub fn to_table(
    log: &DecodedLog,
    time_base: Option<&str>,
) -> (Vec<String>, Vec<f64>, Vec<Vec<f64>>) {
    let headers: Vec<String> = log.series.iter().map(|s| s.name.clone()).collect();
    let base = time_base
        .and_then(|name| log.series.iter().find(|s| s.name == name))
        .or_else(|| fastest_topic_series(log))
        .or_else(|| densest_series(log));
    let Some(base) = base else {
        return (headers, Vec::new(), vec![Vec::new(); log.series.len()]);
    };
    let times = base.t_s.clone();
    let columns = log
        .series
        .iter()
        .map(|s| times.iter().map(|&t| interpolate(s, t)).collect())
        .collect();
    (headers, times, columns)
}

fn fastest_topic_series(log: &DecodedLog) -> Option<&NamedSeries> {
    let mut topics: Vec<&TopicInfo> = log.topics.iter().filter(|t| t.rate_hz.is_some()).collect();
    topics.sort_by(|a, b| {
        b.rate_hz
            .unwrap_or(0.0)
            .total_cmp(&a.rate_hz.unwrap_or(0.0))
            .then(b.messages.cmp(&a.messages))
    });
    for topic in topics {
        let best = log
            .series
            .iter()
            .filter(|s| topic_of(log, &s.name).is_some_and(|t| t.name == topic.name))
            .max_by_key(|s| s.t_s.len());
        if best.is_some() {
            return best;
        }
    }
    None
}

fn densest_series(log: &DecodedLog) -> Option<&NamedSeries> {
    let rate = |s: &NamedSeries| -> f64 {
        match (s.t_s.first(), s.t_s.last()) {
            (Some(a), Some(b)) if b > a => (s.t_s.len() - 1) as f64 / (b - a),
            _ => 0.0,
        }
    };
    log.series
        .iter()
        .filter(|s| !s.t_s.is_empty())
        .max_by(|a, b| {
            rate(a)
                .total_cmp(&rate(b))
                .then(a.t_s.len().cmp(&b.t_s.len()))
        })
}

/// The value of a (sorted) series at `t`: linear between its neighbours, NaN outside its
/// span.
fn interpolate(series: &NamedSeries, t: f64) -> f64 {
    let ts = &series.t_s;
    let (Some(&first), Some(&last)) = (ts.first(), ts.last()) else {
        return f64::NAN;
    };
    if !(t >= first && t <= last) {
        return f64::NAN;
    }
    // The first index whose time is > t.
    let hi = ts.partition_point(|&x| x <= t);
    if hi == 0 {
        return series.values[0];
    }
    let lo = hi - 1;
    if ts[lo] == t || hi == ts.len() {
        return series.values[lo];
    }
    let (t0, t1) = (ts[lo], ts[hi]);
    let (v0, v1) = (series.values[lo], series.values[hi]);
    if t1 <= t0 {
        return v0;
    }
    v0 + (v1 - v0) * (t - t0) / (t1 - t0)
}

/// Roles of the common message types, without a mapping: `total`, `voltage`, `M1`..,
/// `vx`, `vy`, `omega`, `odom_vx`, `odom_vy`, `odom_omega`, `wheel_speed:<joint>` and
/// `effort:<joint>` (a torque, never a current). Each role is given once, to the first
/// series found for it.
pub fn suggest_roles(log: &DecodedLog) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    let names: HashSet<&str> = log.series.iter().map(|s| s.name.as_str()).collect();
    let add = |out: &mut Vec<(String, String)>, role: String, series: String| {
        if names.contains(series.as_str()) && !out.iter().any(|(r, _)| *r == role) {
            out.push((role, series));
        }
    };
    for topic in &log.topics {
        let ty = normalise_type(&topic.type_name);
        let short = ty.rsplit('/').next().unwrap_or(&ty).to_string();
        let t = &topic.name;
        match ty.as_str() {
            "sensor_msgs/BatteryState" => {
                add(&mut out, "total".into(), format!("{t}/current"));
                add(&mut out, "voltage".into(), format!("{t}/voltage"));
            }
            "geometry_msgs/Twist" | "geometry_msgs/TwistStamped" if t.contains("cmd_vel") => {
                let p = if ty.ends_with("Stamped") {
                    "twist/"
                } else {
                    ""
                };
                add(&mut out, "vx".into(), format!("{t}/{p}linear/x"));
                add(&mut out, "vy".into(), format!("{t}/{p}linear/y"));
                add(&mut out, "omega".into(), format!("{t}/{p}angular/z"));
            }
            "nav_msgs/Odometry" => {
                add(
                    &mut out,
                    "odom_vx".into(),
                    format!("{t}/twist/twist/linear/x"),
                );
                add(
                    &mut out,
                    "odom_vy".into(),
                    format!("{t}/twist/twist/linear/y"),
                );
                add(
                    &mut out,
                    "odom_omega".into(),
                    format!("{t}/twist/twist/angular/z"),
                );
            }
            "sensor_msgs/JointState" => {
                let prefix = format!("{t}/");
                for s in &log.series {
                    let Some(rest) = s.name.strip_prefix(&prefix) else {
                        continue;
                    };
                    if rest.contains('[') {
                        continue;
                    }
                    if let Some(joint) = rest.strip_suffix("/velocity") {
                        add(&mut out, format!("wheel_speed:{joint}"), s.name.clone());
                    } else if let Some(joint) = rest.strip_suffix("/effort") {
                        add(&mut out, format!("effort:{joint}"), s.name.clone());
                    }
                }
            }
            _ if short == "battery_status" && ty == short => {
                add(&mut out, "total".into(), format!("{t}/current_a"));
                add(&mut out, "voltage".into(), format!("{t}/voltage_v"));
            }
            _ if short == "esc_status" && ty == short => {
                let count = log
                    .series
                    .iter()
                    .find(|s| s.name == format!("{t}/esc_count"))
                    .and_then(|s| {
                        s.values
                            .iter()
                            .copied()
                            .filter(|v| v.is_finite())
                            .reduce(f64::max)
                    });
                for i in 0..64usize {
                    if count.is_some_and(|c| i as f64 >= c) {
                        break;
                    }
                    add(
                        &mut out,
                        format!("M{}", i + 1),
                        format!("{t}/esc[{i}]/esc_current"),
                    );
                }
            }
            _ => {}
        }
    }
    out
}

/// `sensor_msgs/msg/BatteryState` → `sensor_msgs/BatteryState`.
pub(crate) fn normalise_type(name: &str) -> String {
    name.trim().replace("/msg/", "/")
}

// ---------------------------------------------------------------------------------------
// What the readers fill: topics, series and warnings.

/// At most this many warnings are kept; the rest are counted.
const MAX_WARNINGS: usize = 30;

struct RawSeries {
    name: String,
    t_ns: Vec<i64>,
    values: Vec<f64>,
}

struct TopicAcc {
    info: TopicInfo,
    first_ns: i64,
    last_ns: i64,
}

/// Collects what a reader finds: topics and their message times, series, warnings.
pub(crate) struct Sink {
    max_series: usize,
    only: Option<HashSet<String>>,
    recognised_and: Option<Vec<String>>,
    series: Vec<RawSeries>,
    index: HashMap<String, usize>,
    dropped: HashSet<String>,
    topics: Vec<TopicAcc>,
    topic_index: HashMap<String, usize>,
    warnings: Vec<String>,
    warned: HashSet<String>,
    more_warnings: usize,
    scratch: String,
}

impl Sink {
    pub(crate) fn new(options: &DecodeOptions) -> Self {
        Sink {
            max_series: options.max_series,
            only: options.only.as_ref().map(|v| v.iter().cloned().collect()),
            recognised_and: options.recognised_and.clone(),
            series: Vec::new(),
            index: HashMap::new(),
            dropped: HashSet::new(),
            topics: Vec::new(),
            topic_index: HashMap::new(),
            warnings: Vec::new(),
            warned: HashSet::new(),
            more_warnings: 0,
            scratch: String::new(),
        }
    }

    /// The topic's index, registered on first sight (the first type given stays).
    pub(crate) fn topic(&mut self, name: &str, type_name: &str) -> usize {
        if let Some(&i) = self.topic_index.get(name) {
            return i;
        }
        let i = self.topics.len();
        self.topics.push(TopicAcc {
            info: TopicInfo {
                name: name.to_string(),
                type_name: type_name.to_string(),
                messages: 0,
                rate_hz: None,
                duration_s: 0.0,
            },
            first_ns: i64::MAX,
            last_ns: i64::MIN,
        });
        self.topic_index.insert(name.to_string(), i);
        i
    }

    /// Whether any series of this topic is wanted (the selection and `max_series`). The
    /// topic is registered first ([`Sink::topic`]): its type decides `recognised_and`.
    pub(crate) fn wants_topic(&self, topic: &str) -> bool {
        if self.max_series == 0 && self.series.is_empty() {
            return false;
        }
        if let Some(names) = &self.recognised_and {
            let type_name = self
                .topic_index
                .get(topic)
                .map_or("", |&i| self.topics[i].info.type_name.as_str());
            let named = names.iter().any(|n| {
                n.len() > topic.len() && n.starts_with(topic) && n.as_bytes()[topic.len()] == b'/'
            });
            if !named && !recognised_topic(topic, type_name) {
                return false;
            }
        }
        match &self.only {
            None => true,
            Some(_) if topic.is_empty() => true,
            Some(only) => only.iter().any(|n| {
                n.len() > topic.len() && n.starts_with(topic) && n.as_bytes()[topic.len()] == b'/'
            }),
        }
    }

    /// Counts one message of a topic at `t_ns`.
    pub(crate) fn message(&mut self, topic: usize, t_ns: i64) {
        let acc = &mut self.topics[topic];
        acc.info.messages += 1;
        acc.first_ns = acc.first_ns.min(t_ns);
        acc.last_ns = acc.last_ns.max(t_ns);
    }

    pub(crate) fn messages(&self) -> u64 {
        self.topics.iter().map(|t| t.info.messages).sum()
    }

    /// One sample of the series `prefix` + `/` + `rel` (just `rel` when `prefix` is empty).
    pub(crate) fn push(&mut self, prefix: &str, rel: &str, t_ns: i64, value: f64) {
        self.scratch.clear();
        self.scratch.push_str(prefix);
        if !prefix.is_empty() && !rel.is_empty() {
            self.scratch.push('/');
        }
        self.scratch.push_str(rel);
        let i = match self.index.get(self.scratch.as_str()) {
            Some(&i) => i,
            None => {
                if let Some(only) = &self.only
                    && !only.contains(self.scratch.as_str())
                {
                    return;
                }
                if self.series.len() >= self.max_series {
                    if self.dropped.len() < 100_000 {
                        self.dropped.insert(self.scratch.clone());
                    }
                    return;
                }
                let i = self.series.len();
                self.series.push(RawSeries {
                    name: self.scratch.clone(),
                    t_ns: Vec::new(),
                    values: Vec::new(),
                });
                self.index.insert(self.scratch.clone(), i);
                i
            }
        };
        let s = &mut self.series[i];
        s.t_ns.push(t_ns);
        s.values.push(value);
    }

    /// A warning, once per text; control characters removed.
    pub(crate) fn warn(&mut self, text: impl Into<String>) {
        let text = clean(&text.into(), 300);
        if self.warned.contains(&text) {
            return;
        }
        if self.warnings.len() >= MAX_WARNINGS {
            self.more_warnings += 1;
            return;
        }
        self.warned.insert(text.clone());
        self.warnings.push(text);
    }

    fn finish(mut self, format: Format) -> DecodedLog {
        let start_ns = self
            .topics
            .iter()
            .filter(|t| t.info.messages > 0)
            .map(|t| t.first_ns)
            .chain(
                self.series
                    .iter()
                    .filter_map(|s| s.t_ns.iter().copied().min()),
            )
            .min();
        if !self.dropped.is_empty() {
            let n = self.dropped.len();
            self.warn(format!(
                "{n} series beyond the first {} were not kept (max_series)",
                self.max_series
            ));
        }
        if self.more_warnings > 0 {
            let n = self.more_warnings;
            self.warnings.push(format!("… and {n} more warnings"));
        }
        let start = start_ns.unwrap_or(0);
        let seconds = |ns: i64| (ns as i128 - start as i128) as f64 / 1e9;
        let topics = self
            .topics
            .into_iter()
            .map(|t| {
                let mut info = t.info;
                if info.messages > 0 {
                    info.duration_s = (t.last_ns as i128 - t.first_ns as i128) as f64 / 1e9;
                    if info.messages >= 2 && info.duration_s > 0.0 {
                        info.rate_hz = Some((info.messages - 1) as f64 / info.duration_s);
                    }
                }
                info
            })
            .collect();
        let series = self
            .series
            .into_iter()
            .map(|s| {
                let mut pairs: Vec<(i64, f64)> = s.t_ns.into_iter().zip(s.values).collect();
                if !pairs.is_sorted_by_key(|p| p.0) {
                    pairs.sort_by_key(|p| p.0);
                }
                NamedSeries {
                    name: s.name,
                    t_s: pairs.iter().map(|p| seconds(p.0)).collect(),
                    values: pairs.iter().map(|p| p.1).collect(),
                }
            })
            .collect();
        DecodedLog {
            format,
            topics,
            series,
            start_time_abs_s: start_ns.map(|ns| ns as f64 / 1e9),
            warnings: self.warnings,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Reading bytes with every length checked.

/// A little-endian reader over a slice; every read checks what remains.
#[derive(Clone)]
pub(crate) struct Bytes<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Bytes<'a> {
    pub(crate) fn new(buf: &'a [u8]) -> Self {
        Bytes { buf, pos: 0 }
    }

    pub(crate) fn pos(&self) -> usize {
        self.pos
    }

    pub(crate) fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.remaining() == 0
    }

    pub(crate) fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if n > self.remaining() {
            return Err(format!(
                "{n} bytes wanted at offset {} but only {} remain (truncated?)",
                self.pos,
                self.remaining()
            ));
        }
        let out = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    pub(crate) fn skip(&mut self, n: usize) -> Result<(), String> {
        self.take(n).map(|_| ())
    }

    pub(crate) fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N)?);
        Ok(out)
    }

    pub(crate) fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(name: &str, t: &[f64], v: &[f64]) -> NamedSeries {
        NamedSeries {
            name: name.into(),
            t_s: t.to_vec(),
            values: v.to_vec(),
        }
    }

    #[test]
    fn interpolation_is_linear_inside_and_nan_outside() {
        let s = series("a", &[1.0, 2.0, 4.0], &[10.0, 20.0, 0.0]);
        assert!(interpolate(&s, 0.5).is_nan());
        assert_eq!(interpolate(&s, 1.0), 10.0);
        assert_eq!(interpolate(&s, 1.5), 15.0);
        assert_eq!(interpolate(&s, 3.0), 10.0);
        assert_eq!(interpolate(&s, 4.0), 0.0);
        assert!(interpolate(&s, 4.5).is_nan());
    }

    #[test]
    fn errors_are_short_and_clean() {
        let e = FormatError::new(Format::Mcap, format!("bad \u{1b}[31m{}", "x".repeat(1000)));
        let text = e.to_string();
        assert!(text.starts_with("MCAP: "));
        assert!(text.chars().count() < 400);
        assert!(!text.chars().any(char::is_control));
    }

    #[test]
    fn text_and_binary_heads() {
        assert!(is_text(b"t,a\n0,1\n"));
        assert!(!is_text(b"\x00\x01\x02"));
        assert!(is_text("é".as_bytes()));
        // A lone byte above 0x7f is Windows-1252 text (0xC3 is Ã): the CSV reader reads
        // such files (a French or German Excel's export).
        assert!(is_text(&"é".as_bytes()[..1]));
        assert!(is_text(b"Intensit\xe9 (A);Zeit\n"));
        // An empty file is the CSV reader's to refuse ("empty file").
        assert_eq!(detect(b""), Format::Csv);
        assert_eq!(detect(b"\x00\x01binary"), Format::Unknown);
    }
}
