//! Measured current logs (MODEL.md section 7): a streaming parser for the CSV files
//! people really have. Header names with units (`time_s`, `t [ms]`, `I1 [mA]`, `M3 (A)`,
//! `current_total`), comma, semicolon or tab delimiters, decimal commas, a UTF-8 BOM,
//! CRLF, quoted fields, trailing empty columns, comment lines (`#`, `//`), a preamble
//! before the header, `hh:mm:ss.fff` time stamps, and files without a header row.
//!
//! The file is read line by line and only the parsed columns are kept (8 bytes a cell).
//! Quoted fields may hold delimiters but not line breaks.

use std::collections::BTreeMap;
use std::io::BufRead;

use serde::{Deserialize, Serialize};

/// Where a file is bad, 1-based, and what was expected there.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[error("line {line}{}: {message}", .column.map(|c| format!(", column {c}")).unwrap_or_default())]
pub struct CsvError {
    pub line: u64,
    pub column: Option<usize>,
    /// The header of the column, when there is one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub column_name: Option<String>,
    pub message: String,
    pub expected: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeUnit {
    S,
    Ms,
    Us,
}

impl TimeUnit {
    fn to_seconds(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurrentUnit {
    A,
    #[serde(rename = "mA", alias = "ma")]
    MA,
}

/// How to read a log; everything is detected when absent.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LogOptions {
    /// Role → header name, e.g. {"time": "t", "M1": "left front"}; overrides detection.
    #[serde(default)]
    pub columns: Option<BTreeMap<String, String>>,
    #[serde(default)]
    pub time_unit: Option<TimeUnit>,
    #[serde(default)]
    pub current_unit: Option<CurrentUnit>,
}

/// What a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Role {
    Time,
    /// Motor current, 1-based motor number.
    Motor(usize),
    Total,
    Voltage,
}

impl Role {
    pub fn name(self) -> String {
        match self {
            Role::Time => "time".into(),
            Role::Motor(n) => format!("M{n}"),
            Role::Total => "total".into(),
            Role::Voltage => "voltage".into(),
        }
    }

    fn parse(name: &str) -> Option<Role> {
        let n = name.trim().to_ascii_lowercase();
        match n.as_str() {
            "time" | "t" => Some(Role::Time),
            "total" => Some(Role::Total),
            "voltage" | "u" | "v" => Some(Role::Voltage),
            _ => {
                let digits = n.trim_start_matches(|c: char| c.is_ascii_alphabetic());
                let prefix = &n[..n.len() - digits.len()];
                match (prefix, digits.parse::<usize>()) {
                    ("m" | "i" | "motor", Ok(k)) if k >= 1 => Some(Role::Motor(k)),
                    _ => None,
                }
            }
        }
    }
}

/// A parsed log in SI units.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ParsedLog {
    pub time_s: Vec<f64>,
    /// Motor currents M1..Mn, A (only the motors present, in motor order).
    pub motors: Vec<(usize, Vec<f64>)>,
    pub total_a: Option<Vec<f64>>,
    pub voltage_v: Option<Vec<f64>>,
    /// Role name → the header it was read from.
    pub columns: BTreeMap<String, String>,
    pub time_unit: Option<TimeUnit>,
    pub current_unit: Option<CurrentUnit>,
    pub delimiter: char,
    pub decimal_comma: bool,
    pub warnings: Vec<String>,
}

impl ParsedLog {
    pub fn samples(&self) -> usize {
        self.time_s.len()
    }

    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }
}

/// At most this many warnings are listed one by one; the rest are counted.
const MAX_LISTED_WARNINGS: usize = 20;

/// Splits a line into fields: delimiter-separated, `"quoted"` with `""` escapes.
fn split_fields(line: &str, delimiter: u8, out: &mut Vec<String>) {
    out.clear();
    let bytes = line.as_bytes();
    let mut field = String::new();
    let mut i = 0;
    let mut quoted = false;
    let mut start = 0;
    while i < bytes.len() {
        let b = bytes[i];
        if quoted {
            if b == b'"' {
                if bytes.get(i + 1) == Some(&b'"') {
                    field.push('"');
                    i += 2;
                    continue;
                }
                quoted = false;
                i += 1;
                start = i;
                continue;
            }
            let next = line[i..].chars().next().map(char::len_utf8).unwrap_or(1);
            field.push_str(&line[i..i + next]);
            i += next;
            continue;
        }
        if b == b'"' && line[start..i].trim().is_empty() {
            quoted = true;
            field.clear();
            i += 1;
            continue;
        }
        if b == delimiter {
            field.push_str(&line[start..i]);
            out.push(field.trim().to_string());
            field.clear();
            i += 1;
            start = i;
            continue;
        }
        i += 1;
    }
    field.push_str(&line[start.min(line.len())..]);
    out.push(field.trim().to_string());
}

fn is_comment(line: &str) -> bool {
    let t = line.trim_start();
    t.starts_with('#') || t.starts_with("//")
}

/// Picks the delimiter that splits the first lines into the most consistent ≥ 2 fields.
fn sniff_delimiter(lines: &[String]) -> u8 {
    let mut best = (b',', 0usize);
    let mut fields = Vec::new();
    for d in [b'\t', b';', b','] {
        let counts: Vec<usize> = lines
            .iter()
            .map(|l| {
                split_fields(l, d, &mut fields);
                fields.len()
            })
            .collect();
        let Some(width) = modal(&counts) else {
            continue;
        };
        // Lines agreeing with the most common width (the data, past any preamble).
        let agree = counts.iter().filter(|&&c| c == width).count();
        let score = if width >= 2 { agree * 100 + width } else { 0 };
        if score > best.1 {
            best = (d, score);
        }
    }
    best.0
}

/// The most common value (the larger on a tie).
fn modal(counts: &[usize]) -> Option<usize> {
    counts
        .iter()
        .map(|&c| (counts.iter().filter(|&&d| d == c).count(), c))
        .max()
        .map(|(_, c)| c)
}

/// Parses a number as spreadsheets write it: `0.58`, `0,58`, `1.234,5`, `1,234.5`, `+1e-3`.
fn parse_number(cell: &str, decimal_comma: bool) -> Option<f64> {
    let s = cell.trim();
    if s.is_empty() {
        return None;
    }
    let normalised: String;
    let text = if s.contains(',') {
        let has_dot = s.contains('.');
        normalised = if has_dot {
            // The later separator is the decimal one.
            if s.rfind(',') > s.rfind('.') {
                s.replace('.', "").replace(',', ".")
            } else {
                s.replace(',', "")
            }
        } else if decimal_comma || s.matches(',').count() == 1 {
            s.replace(',', ".")
        } else {
            return None;
        };
        normalised.as_str()
    } else {
        s
    };
    let v: f64 = text.parse().ok()?;
    v.is_finite().then_some(v)
}

/// `hh:mm:ss(.fff)` or `mm:ss(.fff)` to seconds (decimal comma allowed).
fn parse_clock(cell: &str) -> Option<f64> {
    let parts: Vec<&str> = cell.trim().split(':').collect();
    if parts.len() < 2 || parts.len() > 3 {
        return None;
    }
    let mut total = 0.0;
    for (k, p) in parts.iter().enumerate() {
        let v = parse_number(p, true)?;
        if v < 0.0 || (k + 1 < parts.len() && v.fract() != 0.0) {
            return None;
        }
        total = total * 60.0 + v;
    }
    Some(total)
}

/// Lowercase, the unit cut off: (`"I1 [mA]"` → (`"i1"`, Some("ma"))).
fn split_unit(header: &str) -> (String, Option<String>) {
    let h = header.trim().trim_start_matches('\u{feff}').to_lowercase();
    for (open, close) in [('[', ']'), ('(', ')'), ('{', '}')] {
        if let (Some(a), Some(b)) = (h.rfind(open), h.rfind(close))
            && a < b
        {
            let unit = h[a + 1..b].trim().to_string();
            let name = format!("{}{}", &h[..a], &h[b + 1..]);
            return (name.trim().to_string(), Some(unit));
        }
    }
    for sep in ['_', ' ', '/'] {
        if let Some(a) = h.rfind(sep) {
            let tail = &h[a + 1..];
            if ["s", "ms", "us", "µs", "a", "ma", "v", "mv", "sec", "msec"].contains(&tail) && a > 0
            {
                return (h[..a].trim().to_string(), Some(tail.to_string()));
            }
        }
    }
    (h, None)
}

/// Detects a column's role from its name (without unit).
fn detect_role(name: &str, unit: Option<&str>) -> Option<Role> {
    let compact: String = name.chars().filter(|c| c.is_alphanumeric()).collect();
    let time_names = [
        "t",
        "time",
        "times",
        "timestamp",
        "zeit",
        "tid",
        "czas",
        "tijd",
        "temps",
        "tiempo",
        "tempo",
        "sec",
        "seconds",
        "elapsed",
        "ms",
        "millis",
    ];
    if time_names.contains(&compact.as_str()) || compact.starts_with("time") {
        return Some(Role::Time);
    }
    if [
        "total",
        "sum",
        "itotal",
        "currenttotal",
        "totalcurrent",
        "isum",
        "ibus",
        "bus",
        "ibat",
        "supplycurrent",
        "robot",
    ]
    .contains(&compact.as_str())
        || (compact.contains("total") && !compact.contains("power"))
    {
        return Some(Role::Total);
    }
    if [
        "v", "u", "voltage", "vbat", "vbus", "ubus", "ubat", "supplyv", "supply", "uv", "battery",
        "spannung", "tension",
    ]
    .contains(&compact.as_str())
        || compact.contains("voltage")
        || matches!(unit, Some("v" | "mv"))
    {
        return Some(Role::Voltage);
    }
    // Motor n: a trailing number after a current-like or motor-like word.
    let digits: String = compact
        .chars()
        .rev()
        .take_while(|c| c.is_ascii_digit())
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    let word = &compact[..compact.len() - digits.len()];
    let motorish = [
        "m",
        "i",
        "motor",
        "mot",
        "current",
        "currentm",
        "im",
        "mi",
        "imotor",
        "motorcurrent",
        "cur",
        "ch",
        "channel",
        "wheel",
        "w",
        "a",
        "amp",
        "moteur",
        "motore",
    ];
    // "Strom M1", "corriente M2", "Motorstrom 3": a current word of another language
    // before or after the motor word.
    let current_words = [
        "current",
        "strom",
        "corriente",
        "courant",
        "corrente",
        "stroom",
        "prad",
        "prąd",
        "ampere",
        "amps",
    ];
    let local_current = current_words.iter().any(|c| {
        word == *c
            || word
                .strip_prefix(c)
                .is_some_and(|rest| motorish.contains(&rest))
            || word
                .strip_suffix(c)
                .is_some_and(|head| ["motor", "mot", "m", "moteur", "motore"].contains(&head))
    });
    if let Ok(n) = digits.parse::<usize>()
        && n >= 1
        && (motorish.contains(&word)
            || word.ends_with("motor")
            || word.ends_with("current")
            || local_current)
    {
        return Some(Role::Motor(n));
    }
    // "m1current", "motor1_a": a number inside.
    if let Some(pos) = compact.find(|c: char| c.is_ascii_digit()) {
        let head = &compact[..pos];
        let rest: String = compact[pos..]
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        if ["m", "i", "motor", "mot"].contains(&head)
            && let Ok(n) = rest.parse::<usize>()
            && n >= 1
        {
            return Some(Role::Motor(n));
        }
    }
    None
}

struct Column {
    role: Role,
    index: usize,
    header: String,
    scale: f64,
    clock: bool,
}

/// The numeric grades the parser needs for one line; an error names line and column.
struct Parser {
    delimiter: u8,
    decimal_comma: bool,
    columns: Vec<Column>,
    width: usize,
    headers: Vec<String>,
}

impl Parser {
    fn cell_error(&self, line: u64, index: usize, message: String, expected: &str) -> CsvError {
        CsvError {
            line,
            column: Some(index + 1),
            column_name: self.headers.get(index).cloned().filter(|h| !h.is_empty()),
            message,
            expected: expected.into(),
        }
    }
}

/// Parses a log from any reader, streaming.
pub fn parse_log(reader: impl BufRead, options: &LogOptions) -> Result<ParsedLog, CsvError> {
    let mut lines = reader.split(b'\n');
    let mut line_no: u64 = 0;
    // Read up to the first data lines to find the delimiter and the header.
    let mut head: Vec<(u64, String)> = Vec::new();
    let mut buffered_comment = 0usize;
    let mut blank_lines: Vec<u64> = Vec::new();
    let read_line = |bytes: Vec<u8>, line_no: u64| -> Result<String, CsvError> {
        let mut s = String::from_utf8(bytes).map_err(|_| CsvError {
            line: line_no,
            column: None,
            column_name: None,
            message: "the line is not valid UTF-8 text".into(),
            expected: "a UTF-8 (or ASCII) text file".into(),
        })?;
        if line_no == 1 && s.starts_with('\u{feff}') {
            s.drain(..'\u{feff}'.len_utf8());
        }
        if s.ends_with('\r') {
            s.pop();
        }
        Ok(s)
    };
    let io_error = |e: std::io::Error, line: u64| CsvError {
        line,
        column: None,
        column_name: None,
        message: format!("could not read the file: {e}"),
        expected: "a readable file".into(),
    };
    while head.len() < 12 {
        let Some(next) = lines.next() else { break };
        line_no += 1;
        let text = read_line(next.map_err(|e| io_error(e, line_no))?, line_no)?;
        if text.trim().is_empty() || is_comment(&text) {
            buffered_comment += 1;
            if text.trim().is_empty() && !head.is_empty() {
                blank_lines.push(line_no);
            }
            continue;
        }
        head.push((line_no, text));
    }
    if head.is_empty() {
        return Err(CsvError {
            line: 1,
            column: None,
            column_name: None,
            message: if buffered_comment > 0 {
                "the file holds only blank or comment lines".into()
            } else {
                "the file is empty".into()
            },
            expected: "a header row and data rows".into(),
        });
    }
    let texts: Vec<String> = head.iter().map(|(_, t)| t.clone()).collect();
    let delimiter = sniff_delimiter(&texts);
    let mut fields = Vec::new();
    let width_of = |t: &str, f: &mut Vec<String>| {
        split_fields(t, delimiter, f);
        while f.len() > 1 && f.last().is_some_and(|x| x.is_empty()) {
            f.pop();
        }
        f.len()
    };
    // The data width is the most common among the first lines; the header is the first
    // line of that width (lines before it are a preamble).
    let widths: Vec<usize> = head.iter().map(|(_, t)| width_of(t, &mut fields)).collect();
    let data_width = modal(&widths).unwrap_or(0);
    let header_pos = head
        .iter()
        .position(|(_, t)| width_of(t, &mut fields) == data_width)
        .unwrap_or(0);
    let mut warnings = Vec::new();
    if header_pos > 0 {
        warnings.push(format!(
            "lines {}-{} before the header were skipped as a preamble",
            head[0].0,
            head[header_pos - 1].0
        ));
    }
    width_of(&head[header_pos].1, &mut fields);
    let first_row = fields.clone();
    // Decimal commas: a delimiter other than ',' and a comma in a data cell.
    let decimal_comma = delimiter != b','
        && head[header_pos..].iter().skip(1).any(|(_, t)| {
            let mut f = Vec::new();
            split_fields(t, delimiter, &mut f);
            f.iter()
                .any(|c| c.contains(',') && parse_number(c, true).is_some())
        });
    let headerless = first_row
        .iter()
        .all(|c| parse_number(c, decimal_comma).is_some() || parse_clock(c).is_some());
    let headers: Vec<String> = if headerless {
        warnings.push("the file has no header row: column 1 is read as time in seconds, the others as M1..Mn in amperes".into());
        (0..first_row.len())
            .map(|k| {
                if k == 0 {
                    "time".into()
                } else {
                    format!("M{k}")
                }
            })
            .collect()
    } else {
        first_row.clone()
    };
    let header_line = head[header_pos].0;

    // Column roles: detected, then overridden by the options.
    let mut roles: Vec<(Role, usize)> = Vec::new();
    let mut units: Vec<Option<String>> = Vec::new();
    for (k, h) in headers.iter().enumerate() {
        let (name, unit) = split_unit(h);
        units.push(unit.clone());
        if let Some(role) = detect_role(&name, unit.as_deref())
            && !roles.iter().any(|(r, _)| *r == role)
        {
            roles.push((role, k));
        }
    }
    if let Some(map) = &options.columns {
        for (role_name, header) in map {
            let Some(role) = Role::parse(role_name) else {
                return Err(CsvError {
                    line: header_line,
                    column: None,
                    column_name: None,
                    message: format!("`{role_name}` is not a column role"),
                    expected: "time, M1..Mn (or I1..In), total or voltage".into(),
                });
            };
            let Some(k) = headers
                .iter()
                .position(|h| h == header || h.trim().eq_ignore_ascii_case(header.trim()))
            else {
                return Err(CsvError {
                    line: header_line,
                    column: None,
                    column_name: None,
                    message: format!(
                        "the mapping names a column `{header}` that the header does not have"
                    ),
                    expected: format!("one of: {}", headers.join(", ")),
                });
            };
            roles.retain(|(r, idx)| *r != role && *idx != k);
            roles.push((role, k));
        }
    }
    roles.sort();
    if !roles.iter().any(|(r, _)| *r == Role::Time) {
        return Err(CsvError {
            line: header_line,
            column: None,
            column_name: None,
            message: format!("no time column among the headers: {}", headers.join(", ")),
            expected: "a column named like time, t, time_s or t [ms] (or a `columns` mapping)"
                .into(),
        });
    }
    if !roles
        .iter()
        .any(|(r, _)| matches!(r, Role::Motor(_) | Role::Total))
    {
        return Err(CsvError {
            line: header_line,
            column: None,
            column_name: None,
            message: format!(
                "no current column among the headers: {}",
                headers.join(", ")
            ),
            expected: "columns named like M1..M4, I1 [mA], current_total (or a `columns` mapping)"
                .into(),
        });
    }

    let time_unit = options.time_unit.or_else(|| {
        let k = roles
            .iter()
            .find(|(r, _)| *r == Role::Time)
            .map(|(_, k)| *k)?;
        match units[k].as_deref() {
            Some("ms" | "msec") => Some(TimeUnit::Ms),
            Some("us" | "µs") => Some(TimeUnit::Us),
            Some("s" | "sec") => Some(TimeUnit::S),
            _ => {
                let (name, _) = split_unit(&headers[k]);
                (name == "ms" || name == "millis").then_some(TimeUnit::Ms)
            }
        }
    });
    let current_unit = options.current_unit.or_else(|| {
        let units_of_currents: Vec<Option<&str>> = roles
            .iter()
            .filter(|(r, _)| matches!(r, Role::Motor(_) | Role::Total))
            .map(|(_, k)| units[*k].as_deref())
            .collect();
        if units_of_currents.contains(&Some("ma")) {
            Some(CurrentUnit::MA)
        } else if units_of_currents.contains(&Some("a")) {
            Some(CurrentUnit::A)
        } else {
            None
        }
    });
    let columns: Vec<Column> = roles
        .iter()
        .map(|&(role, index)| {
            let unit = units[index].as_deref();
            let scale = match role {
                Role::Time => time_unit.unwrap_or(TimeUnit::S).to_seconds(),
                Role::Motor(_) | Role::Total => match options.current_unit {
                    Some(CurrentUnit::MA) => 1e-3,
                    Some(CurrentUnit::A) => 1.0,
                    None => {
                        if unit == Some("ma") {
                            1e-3
                        } else {
                            1.0
                        }
                    }
                },
                Role::Voltage => {
                    if unit == Some("mv") {
                        1e-3
                    } else {
                        1.0
                    }
                }
            };
            Column {
                role,
                index,
                header: headers[index].clone(),
                scale,
                clock: false,
            }
        })
        .collect();
    let mut parser = Parser {
        delimiter,
        decimal_comma,
        columns,
        width: headers.len(),
        headers: headers.clone(),
    };

    // Storage per role, in `parser.columns` order.
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); parser.columns.len()];
    let time_col = parser
        .columns
        .iter()
        .position(|c| c.role == Role::Time)
        .expect("a time column");
    let mut skipped_rows: Vec<u64> = Vec::new();
    let mut last_time: Option<f64> = None;
    let mut row = Vec::new();
    let mut handle = |parser: &mut Parser,
                      line: u64,
                      text: &str,
                      data: &mut Vec<Vec<f64>>|
     -> Result<(), CsvError> {
        split_fields(text, parser.delimiter, &mut row);
        while row.len() > parser.width && row.last().is_some_and(|x| x.is_empty()) {
            row.pop();
        }
        if row.len() != parser.width {
            return Err(CsvError {
                line,
                column: Some(row.len().min(parser.width) + 1),
                column_name: None,
                message: format!(
                    "the row has {} fields where the header has {}",
                    row.len(),
                    parser.width
                ),
                expected: format!(
                    "{} fields separated by `{}`",
                    parser.width, parser.delimiter as char
                ),
            });
        }
        // A row with an empty cell in a used column is a dropped sample: skip, warn.
        if parser.columns.iter().any(|c| row[c.index].is_empty()) {
            skipped_rows.push(line);
            return Ok(());
        }
        for (ci, c) in parser.columns.iter_mut().enumerate() {
            let cell = &row[c.index];
            let value = if c.role == Role::Time {
                match parse_number(cell, parser.decimal_comma) {
                    Some(v) if !c.clock => v * c.scale,
                    _ => match parse_clock(cell) {
                        Some(v) => {
                            c.clock = true;
                            v
                        }
                        None => {
                            return Err(CsvError {
                                line,
                                column: Some(c.index + 1),
                                column_name: Some(c.header.clone()),
                                message: format!("`{cell}` is not a time"),
                                expected: "a finite number (or hh:mm:ss.fff)".into(),
                            });
                        }
                    },
                }
            } else {
                match parse_number(cell, parser.decimal_comma) {
                    Some(v) => v * c.scale,
                    None => {
                        let what = if ["nan", "inf", "-inf", "+inf", "infinity", "-infinity"]
                            .contains(&cell.to_ascii_lowercase().as_str())
                        {
                            format!("`{cell}` is not a finite number")
                        } else {
                            format!("`{cell}` is not a number")
                        };
                        return Err(CsvError {
                            line,
                            column: Some(c.index + 1),
                            column_name: Some(c.header.clone()),
                            message: what,
                            expected: "a finite number".into(),
                        });
                    }
                }
            };
            data[ci].push(value);
        }
        let t = data[time_col][data[time_col].len() - 1];
        if let Some(prev) = last_time
            && t <= prev
        {
            let c = &parser.columns[time_col];
            return Err(parser.cell_error(
                line,
                c.index,
                format!(
                    "time {} s {} the previous {} s",
                    t,
                    if t == prev {
                        "repeats"
                    } else {
                        "goes back from"
                    },
                    prev
                ),
                "strictly increasing time stamps",
            ));
        }
        last_time = Some(t);
        Ok(())
    };
    let data_start = if headerless {
        header_pos
    } else {
        header_pos + 1
    };
    for (line, text) in &head[data_start..] {
        handle(&mut parser, *line, text, &mut data)?;
    }
    for next in lines {
        line_no += 1;
        let bytes = next.map_err(|e| io_error(e, line_no))?;
        let text = read_line(bytes, line_no)?;
        if text.trim().is_empty() {
            blank_lines.push(line_no);
            continue;
        }
        if is_comment(&text) {
            continue;
        }
        // A blank line followed by data is a real gap in the file: it is still skipped.
        handle(&mut parser, line_no, &text, &mut data)?;
    }
    if data[time_col].is_empty() {
        return Err(CsvError {
            line: header_line + 1,
            column: None,
            column_name: None,
            message: "the file has a header but no data rows".into(),
            expected: "at least two data rows".into(),
        });
    }
    if data[time_col].len() < 2 {
        return Err(CsvError {
            line: header_line + 2,
            column: None,
            column_name: None,
            message: "the file has only one data row".into(),
            expected: "at least two data rows".into(),
        });
    }
    let listed = |lines: &[u64]| {
        let shown: Vec<String> = lines
            .iter()
            .take(MAX_LISTED_WARNINGS)
            .map(u64::to_string)
            .collect();
        let more = lines.len().saturating_sub(MAX_LISTED_WARNINGS);
        format!(
            "{}{}",
            shown.join(", "),
            if more > 0 {
                format!(" and {more} more")
            } else {
                String::new()
            }
        )
    };
    if !blank_lines.is_empty() {
        warnings.push(format!(
            "blank line(s) skipped: line {}",
            listed(&blank_lines)
        ));
    }
    if !skipped_rows.is_empty() {
        warnings.push(format!(
            "{} row(s) with an empty cell skipped (dropped samples): line {}",
            skipped_rows.len(),
            listed(&skipped_rows)
        ));
    }
    if parser.columns[time_col].clock {
        warnings.push("time stamps read as hh:mm:ss clock times".into());
    }
    // Gaps in the time stamps: a dropped sample when a step exceeds 1.5 × the median.
    let t = &data[time_col];
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let gaps_found: Vec<usize> = {
        let mid = steps.len() / 2;
        steps.select_nth_unstable_by(mid, f64::total_cmp);
        let median = steps[mid];
        t.windows(2)
            .enumerate()
            .filter(|(_, w)| w[1] - w[0] > 1.5 * median)
            .map(|(k, _)| k)
            .collect()
    };
    if !gaps_found.is_empty() {
        warnings.push(format!(
            "{} gap(s) in the time stamps longer than 1.5 × the typical step (dropped samples?), first after t = {} s",
            gaps_found.len(),
            t[gaps_found[0]]
        ));
    }
    if time_unit.is_none() && !parser.columns[time_col].clock {
        warnings.push(
            "the time column gives no unit: read as seconds (set time_unit to change)".into(),
        );
    }
    if current_unit.is_none() {
        warnings.push(
            "the current columns give no unit: read as amperes (set current_unit to change)".into(),
        );
    }

    let mut log = ParsedLog {
        delimiter: parser.delimiter as char,
        decimal_comma: parser.decimal_comma,
        time_unit,
        current_unit,
        warnings,
        ..ParsedLog::default()
    };
    for (c, values) in parser.columns.iter().zip(data) {
        log.columns.insert(c.role.name(), c.header.clone());
        match c.role {
            Role::Time => log.time_s = values,
            Role::Motor(n) => log.motors.push((n, values)),
            Role::Total => log.total_a = Some(values),
            Role::Voltage => log.voltage_v = Some(values),
        }
    }
    Ok(log)
}
