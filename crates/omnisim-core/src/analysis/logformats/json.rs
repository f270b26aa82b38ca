//! JSON logs: JSON lines (one object per line) and column JSON (`{"t": [...], "a": [...]}`
//! or `{"columns": {...}}`, or a single array of row objects), and the JSON messages of an
//! MCAP channel.
//!
//! The time key is the first of `t`, `time`, `timestamp`, `stamp`, `t_s` present: a number
//! (seconds; a Unix stamp in ms, µs or ns is told by its size, except for `t_s`) or an
//! object `{sec, nanosec}` / `{secs, nsecs}`. Nested objects are flattened with `/`,
//! arrays as `[i]`; numbers and bools (0/1) become series, strings and nulls do not. A row
//! with a string `topic` puts its series under that topic (`/battery/current`).

use serde_json::{Map, Value};

use super::rosmsg::MAX_ARRAY_LEAVES;
use super::{Format, Sink, clean};

const TIME_KEYS: [&str; 5] = ["t", "time", "timestamp", "stamp", "t_s"];
const TOPIC: &str = "json";

/// JSON lines, column JSON, or None when the text does not start with `{` or `[`.
pub(crate) fn detect(bytes: &[u8]) -> Option<Format> {
    let head = &bytes[..bytes.len().min(1 << 20)];
    let head = head.strip_prefix(b"\xef\xbb\xbf").unwrap_or(head);
    let start = head.iter().position(|b| !b.is_ascii_whitespace())?;
    let head = &head[start..];
    match head.first()? {
        b'[' => Some(Format::JsonColumns),
        b'{' => {
            let end = head.iter().position(|&b| b == b'\n').unwrap_or(head.len());
            let first = &head[..end];
            let Ok(Value::Object(obj)) = serde_json::from_slice::<Value>(first) else {
                return Some(Format::JsonColumns);
            };
            let more = head[end..]
                .split(|&b| b == b'\n')
                .map(|l| l.trim_ascii())
                .find(|l| !l.is_empty());
            match more {
                Some(l) if l.starts_with(b"{") => Some(Format::JsonLines),
                Some(_) => Some(Format::JsonColumns),
                None if obj.contains_key("columns") || obj.values().any(Value::is_array) => {
                    Some(Format::JsonColumns)
                }
                None => Some(Format::JsonLines),
            }
        }
        _ => None,
    }
}

/// How to turn a time value into ns: ns per unit.
#[derive(Clone, Copy)]
struct TimeScale(i64);

impl TimeScale {
    fn guess(key: &str, first: f64, sink: &mut Sink) -> TimeScale {
        if key == "t_s" {
            return TimeScale(1_000_000_000);
        }
        let a = first.abs();
        let (scale, unit) = if a > 1e17 {
            (1, "ns")
        } else if a > 1e14 {
            (1_000, "µs")
        } else if a > 1e11 {
            (1_000_000, "ms")
        } else {
            return TimeScale(1_000_000_000);
        };
        sink.warn(format!(
            "`{key}` read as a Unix time stamp in {unit} (its values are that large)"
        ));
        TimeScale(scale)
    }

    /// Integers exactly; a fraction without losing the whole part's precision.
    fn ns(self, n: &serde_json::Number) -> Option<i64> {
        if let Some(i) = n.as_i64() {
            return i.checked_mul(self.0);
        }
        let v = n.as_f64()?;
        let whole = v.trunc();
        if !whole.is_finite() || whole.abs() > 9.2e18 / self.0 as f64 {
            return None;
        }
        let frac = ((v - whole) * self.0 as f64).round() as i64;
        (whole as i64).checked_mul(self.0)?.checked_add(frac)
    }
}

/// `{sec, nanosec}` or `{secs, nsecs}` (ROS 2 and ROS 1 time in JSON) as ns.
fn time_object(v: &Value) -> Option<i64> {
    let o = v.as_object()?;
    let sec = o.get("sec").or_else(|| o.get("secs"))?.as_i64()?;
    let nsec = o
        .get("nanosec")
        .or_else(|| o.get("nsec"))
        .or_else(|| o.get("nsecs"))
        .and_then(Value::as_i64)
        .unwrap_or(0);
    sec.checked_mul(1_000_000_000)?.checked_add(nsec)
}

fn time_key(obj: &Map<String, Value>) -> Option<&'static str> {
    TIME_KEYS.into_iter().find(|k| obj.contains_key(*k))
}

/// Numeric leaves of a value, with their paths relative to `path`.
fn flatten(value: &Value, path: &mut String, out: &mut Vec<(String, f64)>) {
    match value {
        Value::Number(n) => {
            if let Some(v) = n.as_f64() {
                out.push((path.clone(), v));
            }
        }
        Value::Bool(b) => out.push((path.clone(), f64::from(u8::from(*b)))),
        Value::Object(o) => {
            if let Some(ns) = time_object(value)
                && o.len() <= 2
            {
                out.push((path.clone(), ns as f64 / 1e9));
                return;
            }
            for (k, v) in o {
                let mark = path.len();
                if !path.is_empty() {
                    path.push('/');
                }
                path.push_str(&clean(k, 100).replace('/', "_"));
                flatten(v, path, out);
                path.truncate(mark);
            }
        }
        Value::Array(a) if a.len() <= MAX_ARRAY_LEAVES => {
            for (i, v) in a.iter().enumerate() {
                let mark = path.len();
                path.push_str(&format!("[{i}]"));
                flatten(v, path, out);
                path.truncate(mark);
            }
        }
        _ => {}
    }
}

/// One MCAP JSON message: its leaves at its `header.stamp` if it has one, else `log_ns`.
pub(crate) fn emit_message(
    data: &[u8],
    sink: &mut Sink,
    topic: &str,
    log_ns: i64,
) -> Result<i64, String> {
    let value: Value = serde_json::from_slice(data)
        .map_err(|e| format!("not JSON ({})", clean(&e.to_string(), 80)))?;
    let t = value
        .get("header")
        .and_then(|h| h.get("stamp"))
        .and_then(time_object)
        .filter(|&s| s > 0)
        .unwrap_or(log_ns);
    let mut leaves = Vec::new();
    flatten(&value, &mut String::new(), &mut leaves);
    for (name, v) in &leaves {
        sink.push(topic, name, t, *v);
    }
    Ok(t)
}

/// Rows: each object's time key and leaves.
struct Rows {
    scale: Option<TimeScale>,
    key: Option<&'static str>,
    rows: u64,
    leaves: Vec<(String, f64)>,
}

impl Rows {
    fn new() -> Self {
        Rows {
            scale: None,
            key: None,
            rows: 0,
            leaves: Vec::new(),
        }
    }

    fn row(
        &mut self,
        mut obj: Map<String, Value>,
        where_: &str,
        sink: &mut Sink,
    ) -> Result<(), String> {
        let key = match self.key {
            Some(k) => k,
            None => {
                let k = time_key(&obj).ok_or_else(|| {
                    format!("{where_} has no time key (one of {})", TIME_KEYS.join(", "))
                })?;
                self.key = Some(k);
                k
            }
        };
        let Some(tv) = obj.remove(key) else {
            sink.warn(format!("rows without `{key}` were skipped"));
            return Ok(());
        };
        let t_ns = match &tv {
            Value::Number(n) => {
                let v = n.as_f64().unwrap_or(f64::NAN);
                let scale = *self
                    .scale
                    .get_or_insert_with(|| TimeScale::guess(key, v, sink));
                scale.ns(n)
            }
            other => time_object(other),
        };
        let Some(t_ns) = t_ns else {
            sink.warn(format!("rows whose `{key}` is not a number were skipped"));
            return Ok(());
        };
        let topic = match obj.remove("topic") {
            Some(Value::String(s)) => clean(&s, 200),
            _ => String::new(),
        };
        let (topic_index, prefix) = if topic.is_empty() {
            (sink.topic(TOPIC, "JSON"), String::new())
        } else {
            (sink.topic(&topic, "JSON"), topic)
        };
        sink.message(topic_index, t_ns);
        self.rows += 1;
        self.leaves.clear();
        flatten(&Value::Object(obj), &mut String::new(), &mut self.leaves);
        for (name, v) in &self.leaves {
            sink.push(&prefix, name, t_ns, *v);
        }
        Ok(())
    }
}

pub(crate) fn read_lines(bytes: &[u8], sink: &mut Sink) -> Result<(), String> {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let mut rows = Rows::new();
    let lines: Vec<&[u8]> = bytes.split(|&b| b == b'\n').collect();
    let last = lines
        .iter()
        .rposition(|l| !l.trim_ascii().is_empty())
        .unwrap_or(0);
    for (i, line) in lines.iter().enumerate() {
        let line = line.trim_ascii();
        if line.is_empty() {
            continue;
        }
        let where_ = format!("line {}", i + 1);
        match serde_json::from_slice::<Value>(line) {
            Ok(Value::Object(obj)) => rows.row(obj, &where_, sink)?,
            Ok(_) => return Err(format!("{where_} is not a JSON object")),
            Err(e) if i == last && rows.rows > 0 => {
                sink.warn(format!(
                    "the last line is not whole JSON ({}); skipped",
                    clean(&e.to_string(), 80)
                ));
            }
            Err(e) => {
                return Err(format!(
                    "{where_} is not JSON ({})",
                    clean(&e.to_string(), 80)
                ));
            }
        }
    }
    if rows.rows == 0 {
        return Err("no rows".into());
    }
    Ok(())
}

pub(crate) fn read_columns(bytes: &[u8], sink: &mut Sink) -> Result<(), String> {
    let value: Value = serde_json::from_slice(bytes)
        .map_err(|e| format!("not JSON ({})", clean(&e.to_string(), 80)))?;
    match value {
        Value::Array(items) => {
            let mut rows = Rows::new();
            for (i, item) in items.into_iter().enumerate() {
                match item {
                    Value::Object(obj) => rows.row(obj, &format!("row {}", i + 1), sink)?,
                    _ => return Err(format!("row {} is not an object", i + 1)),
                }
            }
            if rows.rows == 0 {
                return Err("no rows".into());
            }
            Ok(())
        }
        Value::Object(mut root) => {
            let columns = match root.remove("columns") {
                Some(Value::Object(c)) => c,
                Some(_) => return Err("`columns` is not an object".into()),
                None => root,
            };
            columns_of(columns, sink)
        }
        _ => Err("neither an object nor an array".into()),
    }
}

fn columns_of(mut columns: Map<String, Value>, sink: &mut Sink) -> Result<(), String> {
    let key = time_key(&columns)
        .ok_or_else(|| format!("no time column (one of {})", TIME_KEYS.join(", ")))?;
    let Some(Value::Array(times)) = columns.remove(key) else {
        return Err(format!("the time column `{key}` is not an array"));
    };
    let first = times.iter().find_map(Value::as_f64).unwrap_or(0.0);
    let scale = TimeScale::guess(key, first, sink);
    let t_ns: Vec<Option<i64>> = times
        .iter()
        .map(|v| match v {
            Value::Number(n) => scale.ns(n),
            other => time_object(other),
        })
        .collect();
    let topic = sink.topic(TOPIC, "JSON columns");
    for t in t_ns.iter().flatten() {
        sink.message(topic, *t);
    }
    let mut found = Vec::new();
    let columns = Value::Object(columns);
    collect_columns(&columns, &mut String::new(), &mut found);
    for (name, values) in found {
        if values.len() != t_ns.len() {
            sink.warn(format!(
                "column `{}` has {} values for {} times; skipped",
                clean(&name, 80),
                values.len(),
                t_ns.len()
            ));
            continue;
        }
        for (t, v) in t_ns.iter().zip(values) {
            let v = match v {
                Value::Number(n) => n.as_f64(),
                Value::Bool(b) => Some(f64::from(u8::from(*b))),
                _ => None,
            };
            if let (Some(t), Some(v)) = (t, v) {
                sink.push("", &name, *t, v);
            }
        }
    }
    Ok(())
}

/// Arrays of numbers (bools, nulls) under an object, by their `/`-joined path.
fn collect_columns<'v>(value: &'v Value, path: &mut String, out: &mut Vec<(String, &'v [Value])>) {
    match value {
        Value::Object(o) => {
            for (k, v) in o {
                let mark = path.len();
                if !path.is_empty() {
                    path.push('/');
                }
                path.push_str(&clean(k, 100).replace('/', "_"));
                collect_columns(v, path, out);
                path.truncate(mark);
            }
        }
        Value::Array(a)
            if a.iter()
                .all(|v| v.is_number() || v.is_boolean() || v.is_null()) =>
        {
            out.push((path.clone(), a));
        }
        _ => {}
    }
}
