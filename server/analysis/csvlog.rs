//! Measured current logs (MODEL.md section 7): a streaming parser for the CSV files
//! people really have. Header names with units (`time_s`, `t [ms]`, `I1 [mA]`, `M3 (A)`,
//! `current_total`), comma, semicolon or tab delimiters, decimal commas, a UTF-8 BOM,
//! CRLF, quoted fields, trailing empty columns and trailing delimiters, comment lines
//! (`#`, `//`), a preamble before the header, `hh:mm:ss.fff` time stamps, files without a
//! header row, and several header rows (names, a units row such as `ms;m/s;A`, short names).
//!
//! Detection never lies (MODEL.md 7): a column whose unit is not a current, or whose name
//! says set-point, speed, position, ticks, …, is never a current; the other numeric columns
//! are kept as they are (`ParsedLog::extras`) so a run can take its motion from them.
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
    Ns,
}

impl TimeUnit {
    fn to_seconds(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CurrentUnit {
    #[serde(rename = "A", alias = "a")]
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
    /// How many rows make the header (names, then a units row and/or more names);
    /// default: detected. 0 = no header row.
    #[serde(default)]
    pub header_rows: Option<usize>,
    /// Lines at the top of the file to skip before anything else (a preamble).
    #[serde(default)]
    pub skip_rows: Option<usize>,
    /// Samples per second of a file without a time column (an Arduino's serial dump, a
    /// DAQ's fixed-rate export): data row k is at t = k / sample_hz, s. Ignored when the
    /// file has a time column.
    #[serde(default)]
    pub sample_hz: Option<f64>,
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

/// One column of the file as read: its names in every header row, its unit, its role.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ColumnInfo {
    /// The name in the first header row (the key of `columns` and `extras`).
    pub header: String,
    /// Names of the further header rows (short names), when any.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub aliases: Vec<String>,
    /// The unit as written (units row first, then the header), e.g. `ms`, `A`, `rad/s`.
    pub unit: Option<String>,
    /// `time`, `M1`.., `total`, `voltage`, or null for a column kept as it is.
    pub role: Option<String>,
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
    /// Every header row as split (names, units, short names), in file order.
    pub header_rows: Vec<Vec<String>>,
    /// Every column of the file, in file order.
    pub column_info: Vec<ColumnInfo>,
    /// Motor number → the side it was named by (`left`, `right`, `front_left`, …).
    pub motor_labels: BTreeMap<usize, String>,
    /// The numeric columns that are not a role, by header, in the file's own unit
    /// (NaN for an empty cell).
    pub extras: Vec<(String, Vec<f64>)>,
    /// The first data rows as text, for a preview.
    pub first_rows: Vec<Vec<String>>,
    /// Set by [`preview_log`] when the columns could not be mapped (no time or no
    /// current column): the log has no samples, the rest is filled.
    pub unmapped: Option<CsvError>,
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
/// Most columns a log may have (a lab logger writes tens).
pub const MAX_COLUMNS: usize = 1024;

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
    if let Some(t) = parse_date_time(cell).or_else(|| parse_local_date_time(cell)) {
        return Some(t);
    }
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

/// A date-time as a spreadsheet or a data logger writes it in its locale, as seconds since
/// 1970-01-01 (read as UTC; only differences count):
/// - `16.12.2026 10:00:00,020` (day first: the dotted form is European),
/// - `12/16/2026 11:59:30 AM` or `12/16/26 10:00` (month first, as a US Excel writes it,
///   unless the first field is over 12: `16/12/2026 10:00:00` is day first),
/// - the fraction after `.`, `,` or a fourth `:` (BenchLink's `10:00:00:346`), seconds
///   optional, `AM`/`PM` optional (12 AM is 0 h, 12 PM is 12 h).
fn parse_local_date_time(cell: &str) -> Option<f64> {
    let mut parts = cell.split_whitespace();
    let (date, clock) = (parts.next()?, parts.next()?);
    let meridiem = match parts.next().map(|m| m.to_ascii_uppercase()) {
        None => None,
        Some(m) if m == "AM" || m == "PM" => Some(m == "PM"),
        Some(_) => return None,
    };
    if parts.next().is_some() {
        return None;
    }
    let sep = if date.contains('.') { '.' } else { '/' };
    let fields: Vec<i64> = date
        .split(sep)
        .map(|f| {
            (!f.is_empty() && f.len() <= 4 && f.bytes().all(|b| b.is_ascii_digit()))
                .then(|| f.parse().ok())
                .flatten()
        })
        .collect::<Option<_>>()?;
    let [a, b, year] = fields[..] else {
        return None;
    };
    let year = if year < 100 { 2000 + year } else { year };
    let (day, month) = if sep == '.' || a > 12 { (a, b) } else { (b, a) };
    if !(1..=12).contains(&month) || !(1..=31).contains(&day) || !(1970..=9999).contains(&year) {
        return None;
    }
    let pieces: Vec<&str> = clock.split(':').collect();
    if !(2..=4).contains(&pieces.len()) {
        return None;
    }
    let whole = |p: &str| {
        (!p.is_empty() && p.len() <= 2 && p.bytes().all(|b| b.is_ascii_digit()))
            .then(|| p.parse::<i64>().ok())
            .flatten()
    };
    let mut hour = whole(pieces[0])?;
    let minute = whole(pieces[1])?;
    let second = match pieces.get(2) {
        None => 0.0,
        Some(p) => {
            let v = parse_number(p, true)?;
            if !(0.0..61.0).contains(&v) {
                return None;
            }
            v
        }
    };
    let fraction = match pieces.get(3) {
        None => 0.0,
        Some(p) if !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()) => {
            p.parse::<f64>().ok()? / 10f64.powi(p.len() as i32)
        }
        Some(_) => return None,
    };
    if pieces.len() == 4 && second.fract() != 0.0 {
        return None;
    }
    if let Some(pm) = meridiem {
        if !(1..=12).contains(&hour) {
            return None;
        }
        hour = hour % 12 + if pm { 12 } else { 0 };
    }
    if hour > 23 || minute > 59 {
        return None;
    }
    let days = days_from_civil(year, month, day);
    Some(days as f64 * 86_400.0 + (hour * 3600 + minute * 60) as f64 + second + fraction)
}

/// An ISO 8601 date-time as loggers and pandas write it, `YYYY-MM-DD[T ]hh:mm:ss[.fff]`
/// with an optional zone (`Z`, `±hh`, `±hh:mm`, `±hhmm`), as seconds since 1970-01-01
/// UTC. One without a zone is read as UTC: a log's times only count relative to each
/// other.
fn parse_date_time(cell: &str) -> Option<f64> {
    let c = cell.trim();
    let (date, rest) = (c.get(..10)?, c.get(10..)?);
    let d = date.as_bytes();
    if d[4] != b'-' || d[7] != b'-' {
        return None;
    }
    let digits = |s: &str| -> Option<i64> {
        s.bytes()
            .all(|b| b.is_ascii_digit())
            .then(|| s.parse().ok())?
    };
    let (year, month, day) = (
        digits(&date[..4])?,
        digits(&date[5..7])?,
        digits(&date[8..10])?,
    );
    if !(1..=12).contains(&month) || !(1..=31).contains(&day) {
        return None;
    }
    let mut clock = rest.strip_prefix(['T', 't', ' '])?;
    let mut offset_s = 0.0;
    if let Some(t) = clock.strip_suffix(['Z', 'z']) {
        clock = t;
    } else if let Some(at) = clock.rfind(['+', '-'])
        && at >= 5
    {
        let zone = clock[at + 1..].replace(':', "");
        let (h, m) = match zone.len() {
            2 => (digits(&zone)?, 0),
            4 => (digits(&zone[..2])?, digits(&zone[2..])?),
            _ => return None,
        };
        let sign = if clock.as_bytes()[at] == b'-' {
            -1.0
        } else {
            1.0
        };
        offset_s = sign * (h * 3600 + m * 60) as f64;
        clock = &clock[..at];
    }
    let parts: Vec<&str> = clock.split(':').collect();
    if parts.len() != 3 {
        return None;
    }
    let (h, m) = (digits(parts[0])?, digits(parts[1])?);
    let sec = parts[2].replace(',', ".");
    if !sec.starts_with(|c: char| c.is_ascii_digit()) {
        return None;
    }
    let sec: f64 = sec.parse().ok()?;
    if h > 24 || m > 59 || !(0.0..61.0).contains(&sec) {
        return None;
    }
    let days = days_from_civil(year, month, day);
    Some(days as f64 * 86_400.0 + (h * 3600 + m * 60) as f64 + sec - offset_s)
}

/// Days from 1970-01-01 to a date of the proleptic Gregorian calendar (H. Hinnant's
/// `days_from_civil`).
fn days_from_civil(year: i64, month: i64, day: i64) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (month + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The header with its unit cut off, case kept: (`"I1 [mA]"` → (`"I1"`, Some("ma"))); the
/// unit is lowercase.
fn split_unit(header: &str) -> (String, Option<String>) {
    let h = header.trim().trim_start_matches('\u{feff}');
    // The brackets that end the header first: in `[ID:001] Present Current(mA)`
    // (Dynamixel Wizard) the unit is `mA`, and `[ID:001]` a label.
    let pairs = [('[', ']'), ('(', ')'), ('{', '}')];
    let ending = pairs.iter().filter(|(_, close)| h.ends_with(*close));
    for &(open, close) in ending.chain(pairs.iter().filter(|(_, close)| !h.ends_with(*close))) {
        if let (Some(a), Some(b)) = (h.rfind(open), h.rfind(close))
            && a < b
        {
            let unit = h[a + 1..b].trim().to_lowercase();
            // An index (`esc[0].esc_current`, PX4) is no unit.
            if !unit.is_empty() && unit.bytes().all(|c| c.is_ascii_digit()) {
                continue;
            }
            let name = format!("{}{}", &h[..a], &h[b + 1..]);
            return (name.trim().to_string(), Some(unit));
        }
    }
    for sep in ['_', ' ', '/'] {
        if let Some(a) = h.rfind(sep) {
            let tail = h[a + 1..].to_lowercase();
            if [
                "s", "ms", "us", "µs", "ns", "a", "ma", "v", "mv", "sec", "msec",
            ]
            .contains(&tail.as_str())
                && a > 0
            {
                return (h[..a].trim().to_string(), Some(tail));
            }
        }
    }
    (h.to_string(), None)
}

/// What a unit measures, with the factor to SI for time, current and voltage.
#[derive(Debug, Clone, Copy, PartialEq)]
enum UnitKind {
    Time(TimeUnit),
    Current(f64),
    Voltage(f64),
    /// A known unit of something that is not a time, a current or a voltage.
    Other,
    /// Not a unit this parser knows.
    Unknown,
}

/// A unit cell as written (`[A]`, `ms`, `m/s`) in the lowercase form without brackets.
fn normalise_unit(cell: &str) -> String {
    let mut u = cell.trim();
    for (open, close) in [('[', ']'), ('(', ')'), ('{', '}')] {
        if u.starts_with(open) && u.ends_with(close) && u.len() >= 2 {
            u = u[open.len_utf8()..u.len() - close.len_utf8()].trim();
        }
    }
    u.to_lowercase()
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect()
}

fn unit_kind(unit: &str) -> UnitKind {
    let u = normalise_unit(unit);
    match u.as_str() {
        "s" | "sec" | "secs" | "second" | "seconds" => UnitKind::Time(TimeUnit::S),
        "ms" | "msec" | "millis" | "milliseconds" => UnitKind::Time(TimeUnit::Ms),
        "us" | "µs" | "μs" | "usec" | "microseconds" => UnitKind::Time(TimeUnit::Us),
        "ns" | "nsec" | "nanos" | "nanoseconds" => UnitKind::Time(TimeUnit::Ns),
        "a" | "amp" | "amps" | "ampere" => UnitKind::Current(1.0),
        "ma" => UnitKind::Current(1e-3),
        "µa" | "μa" | "ua" => UnitKind::Current(1e-6),
        "v" | "volt" | "volts" => UnitKind::Voltage(1.0),
        "mv" => UnitKind::Voltage(1e-3),
        "m/s" | "mm/s" | "cm/s" | "km/h" | "m/s2" | "m/s^2" | "m/s²" | "rad" | "rad/s"
        | "rad/s2" | "rad/s^2" | "rad/s²" | "deg" | "°" | "deg/s" | "°/s" | "degree"
        | "degrees" | "rpm" | "1/min" | "rps" | "hz" | "khz" | "tick" | "ticks" | "count"
        | "counts" | "cnt" | "inc" | "pulses" | "pix" | "px" | "pixel" | "pixels" | "m" | "mm"
        | "cm" | "km" | "n" | "nm" | "n·m" | "n*m" | "n.m" | "mnm" | "w" | "mw" | "kw" | "kg"
        | "g" | "°c" | "degc" | "k" | "%" | "ah" | "mah" | "wh" | "j" | "pwm" | "bool" | "-"
        | "bit" | "bits" | "lsb" | "raw" | "adc" | "1" | "rev" | "revs" | "m/min" => {
            UnitKind::Other
        }
        _ => UnitKind::Unknown,
    }
}

/// A units row: every non-empty cell a known unit, at least one of them, no number.
fn is_units_row(cells: &[String]) -> bool {
    let filled: Vec<&String> = cells.iter().filter(|c| !c.is_empty()).collect();
    !filled.is_empty()
        && filled.iter().all(|c| {
            unit_kind(c) != UnitKind::Unknown
                && (c.as_str() == "1" || parse_number(c, false).is_none())
        })
        && filled
            .iter()
            .any(|c| c.as_str() != "1" && c.as_str() != "-")
}

/// A further row of names: text in at least half the cells and no number at all.
fn is_names_row(cells: &[String]) -> bool {
    let filled = cells.iter().filter(|c| !c.is_empty()).count();
    filled * 2 >= cells.len()
        && filled > 0
        && cells
            .iter()
            .filter(|c| !c.is_empty())
            .all(|c| parse_number(c, true).is_none() && parse_clock(c).is_none())
}

/// Words of a header: split on punctuation, camelCase and letter/digit boundaries,
/// lowercase (`curL` → cur, l; `1st motor current` → 1, st, motor, current).
fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut word = String::new();
    let mut prev: Option<char> = None;
    for c in name.chars() {
        if !c.is_alphanumeric() {
            if !word.is_empty() {
                out.push(std::mem::take(&mut word));
            }
            prev = None;
            continue;
        }
        if let Some(p) = prev {
            let boundary = (p.is_lowercase() && c.is_uppercase())
                || (p.is_ascii_digit() != c.is_ascii_digit());
            if boundary && !word.is_empty() {
                out.push(std::mem::take(&mut word));
            }
        }
        word.extend(c.to_lowercase());
        prev = Some(c);
    }
    if !word.is_empty() {
        out.push(word);
    }
    out
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Word {
    Current,
    Motor,
    /// A motor-like word that names a current only with a current unit (`ch1`, `wheel 2`).
    WeakMotor,
    Side(Side),
    Total,
    Filler,
    Ordinal,
    /// A word of something that is not a measured current (set-point, speed, position, …).
    Exclude,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
    Front,
    Rear,
    FrontLeft,
    FrontRight,
    RearLeft,
    RearRight,
}

const VOCABULARY: &[(&str, Word)] = &[
    ("cur", Word::Current),
    ("curr", Word::Current),
    ("current", Word::Current),
    ("currents", Word::Current),
    ("i", Word::Current),
    ("amp", Word::Current),
    ("amps", Word::Current),
    ("ampere", Word::Current),
    ("strom", Word::Current),
    ("corriente", Word::Current),
    ("courant", Word::Current),
    ("intensité", Word::Current),
    ("intensite", Word::Current),
    ("corrente", Word::Current),
    ("stroom", Word::Current),
    ("prad", Word::Current),
    ("prąd", Word::Current),
    ("a", Word::WeakMotor),
    ("m", Word::Motor),
    ("mot", Word::Motor),
    ("motor", Word::Motor),
    ("mtr", Word::Motor),
    ("moteur", Word::Motor),
    ("motore", Word::Motor),
    ("drive", Word::Motor),
    ("ch", Word::WeakMotor),
    ("chan", Word::WeakMotor),
    ("channel", Word::WeakMotor),
    ("kanal", Word::WeakMotor),
    ("wheel", Word::WeakMotor),
    ("w", Word::WeakMotor),
    ("l", Word::Side(Side::Left)),
    ("r", Word::Side(Side::Right)),
    ("left", Word::Side(Side::Left)),
    ("right", Word::Side(Side::Right)),
    ("links", Word::Side(Side::Left)),
    ("rechts", Word::Side(Side::Right)),
    ("front", Word::Side(Side::Front)),
    ("rear", Word::Side(Side::Rear)),
    ("back", Word::Side(Side::Rear)),
    ("fl", Word::Side(Side::FrontLeft)),
    ("lf", Word::Side(Side::FrontLeft)),
    ("fr", Word::Side(Side::FrontRight)),
    ("rf", Word::Side(Side::FrontRight)),
    ("rl", Word::Side(Side::RearLeft)),
    ("bl", Word::Side(Side::RearLeft)),
    ("lr", Word::Side(Side::RearLeft)),
    ("lb", Word::Side(Side::RearLeft)),
    ("rr", Word::Side(Side::RearRight)),
    ("br", Word::Side(Side::RearRight)),
    ("rb", Word::Side(Side::RearRight)),
    ("total", Word::Total),
    ("tot", Word::Total),
    ("sum", Word::Total),
    ("bus", Word::Total),
    ("bat", Word::Total),
    ("batt", Word::Total),
    ("battery", Word::Total),
    ("supply", Word::Total),
    ("overall", Word::Total),
    ("robot", Word::Total),
    ("all", Word::Total),
    ("st", Word::Ordinal),
    ("nd", Word::Ordinal),
    ("rd", Word::Ordinal),
    ("th", Word::Ordinal),
    ("of", Word::Filler),
    ("no", Word::Filler),
    ("nr", Word::Filler),
    ("num", Word::Filler),
    ("number", Word::Filler),
    ("the", Word::Filler),
    ("measured", Word::Filler),
    ("meas", Word::Filler),
    ("actual", Word::Filler),
    ("act", Word::Filler),
    ("ist", Word::Filler),
    ("filtered", Word::Filler),
    ("filt", Word::Filler),
    ("sensor", Word::Filler),
    ("hall", Word::Filler),
    ("value", Word::Filler),
    ("val", Word::Filler),
    ("de", Word::Filler),
    // `rostopic echo -p` prefixes every message field: `field.current_m1`.
    ("field", Word::Filler),
    ("data", Word::Filler),
    ("del", Word::Filler),
    ("set", Word::Exclude),
    ("setpoint", Word::Exclude),
    ("sp", Word::Exclude),
    ("soll", Word::Exclude),
    ("target", Word::Exclude),
    ("tgt", Word::Exclude),
    ("goal", Word::Exclude),
    ("cmd", Word::Exclude),
    ("command", Word::Exclude),
    ("commanded", Word::Exclude),
    ("ref", Word::Exclude),
    ("reference", Word::Exclude),
    ("des", Word::Exclude),
    ("desired", Word::Exclude),
    ("demand", Word::Exclude),
    ("req", Word::Exclude),
    ("request", Word::Exclude),
    ("limit", Word::Exclude),
    ("lim", Word::Exclude),
    ("max", Word::Exclude),
    ("min", Word::Exclude),
    ("vel", Word::Exclude),
    ("velocity", Word::Exclude),
    ("speed", Word::Exclude),
    ("spd", Word::Exclude),
    ("rpm", Word::Exclude),
    ("omega", Word::Exclude),
    ("pos", Word::Exclude),
    ("position", Word::Exclude),
    ("enc", Word::Exclude),
    ("encoder", Word::Exclude),
    ("tick", Word::Exclude),
    ("ticks", Word::Exclude),
    ("count", Word::Exclude),
    ("counts", Word::Exclude),
    ("angle", Word::Exclude),
    ("ang", Word::Exclude),
    ("theta", Word::Exclude),
    ("yaw", Word::Exclude),
    ("heading", Word::Exclude),
    ("pwm", Word::Exclude),
    ("duty", Word::Exclude),
    ("volt", Word::Exclude),
    ("voltage", Word::Exclude),
    ("power", Word::Exclude),
    ("pow", Word::Exclude),
    ("temp", Word::Exclude),
    ("temperature", Word::Exclude),
    ("torque", Word::Exclude),
    ("trq", Word::Exclude),
    ("err", Word::Exclude),
    ("error", Word::Exclude),
    ("offset", Word::Exclude),
    ("pix", Word::Exclude),
    ("cam", Word::Exclude),
    ("camera", Word::Exclude),
    ("gyro", Word::Exclude),
    ("acc", Word::Exclude),
    ("accel", Word::Exclude),
    ("odom", Word::Exclude),
    ("x", Word::Exclude),
    ("y", Word::Exclude),
    ("z", Word::Exclude),
    ("time", Word::Exclude),
    // A charge drawn so far is no current (ArduPilot's `CurrTot` and PX4's
    // `discharged_mah` are mAh used).
    ("mah", Word::Exclude),
    ("ah", Word::Exclude),
    ("charge", Word::Exclude),
    ("discharged", Word::Exclude),
    ("consumed", Word::Exclude),
    ("used", Word::Exclude),
    ("motors", Word::Motor),
    ("dc", Word::Filler),
    ("present", Word::Filler),
    ("id", Word::Filler),
    ("iq", Word::Current),
    // PX4's `esc[0].esc_current`, ODrive's `axis0.motor.foc.Iq_measured`, a Teensy's
    // `ina1_mA` (an INA219 per motor), VESC's `current_in` (the controller's input).
    ("esc", Word::Motor),
    ("axis", Word::WeakMotor),
    ("foc", Word::Filler),
    ("ina", Word::WeakMotor),
    ("in", Word::Total),
    ("input", Word::Total),
    // ArduPilot's `Inst`: which battery or ESC a row is of (not `in` + `st`).
    ("inst", Word::Exclude),
    ("instance", Word::Exclude),
];

fn vocabulary(word: &str) -> Option<Word> {
    VOCABULARY.iter().find(|(w, _)| *w == word).map(|&(_, k)| k)
}

/// A run of letters as vocabulary words (`motorstrom` → motor, strom; `xsetspeed` → x,
/// set, speed), the split with the fewest words; None when it does not split.
fn segment(text: &str) -> Option<Vec<Word>> {
    let chars: Vec<(usize, char)> = text.char_indices().collect();
    let n = chars.len();
    let at = |k: usize| chars.get(k).map(|(b, _)| *b).unwrap_or(text.len());
    // best[k]: the fewest words covering text[..k], and the previous cut.
    let mut best: Vec<Option<(usize, usize, Word)>> = vec![None; n + 1];
    best[0] = Some((0, 0, Word::Filler));
    for end in 1..=n {
        for start in 0..end {
            let Some((count, _, _)) = best[start] else {
                continue;
            };
            if let Some(w) = vocabulary(&text[at(start)..at(end)])
                && best[end].is_none_or(|(c, _, _)| count + 1 < c)
            {
                best[end] = Some((count + 1, start, w));
            }
        }
    }
    let mut out = Vec::new();
    let mut k = n;
    while k > 0 {
        let (_, start, w) = best[k]?;
        out.push(w);
        k = start;
    }
    out.reverse();
    Some(out)
}

/// A column's role from its name and unit; for a motor current named by side (`curL`,
/// `cur_left`), also that side's label.
fn detect_role(name: &str, unit: Option<&str>) -> Option<(Role, Option<&'static str>)> {
    let kind = unit.map(unit_kind).unwrap_or(UnitKind::Unknown);
    let compact = compact(name);
    if compact.is_empty() {
        return None;
    }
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
        "msec",
        "micros",
        "usec",
        // VESC Tool's logs: milliseconds since midnight.
        "mstoday",
        // LabVIEW's LVM files: the x column of a time signal, in seconds.
        "xvalue",
        "zeitstempel",
        "horodatage",
        "datetime",
        "datumzeit",
        "datumuhrzeit",
        "uhrzeit",
        "starttime",
        "stamp",
    ];
    if matches!(kind, UnitKind::Time(_) | UnitKind::Unknown)
        && (time_names.contains(&compact.as_str())
            || compact.starts_with("time")
            || compact.starts_with("timestamp")
            // HOBOware: `Date Time, GMT+01:00`.
            || compact.starts_with("datetime"))
        && !compact.contains("out")
    {
        return Some((Role::Time, None));
    }
    let voltage_names = [
        "v",
        "u",
        "voltage",
        "vbat",
        "vbus",
        "ubus",
        "ubat",
        "supplyv",
        "supply",
        "uv",
        "battery",
        "spannung",
        "tension",
        "vin",
        "vsupply",
        "batteryvoltage",
        "busvoltage",
    ];
    let parsed = words(name)
        .into_iter()
        .map(|w| {
            if w.chars().all(|c| c.is_ascii_digit()) {
                Ok(w.parse::<usize>().ok())
            } else {
                Err(segment(&w))
            }
        })
        .collect::<Vec<_>>();
    let mut numbers = Vec::new();
    let mut kinds = Vec::new();
    let mut unknown = false;
    for p in parsed {
        match p {
            Ok(Some(n)) => numbers.push(n),
            Ok(None) => unknown = true,
            Err(Some(ws)) => kinds.extend(ws),
            Err(None) => unknown = true,
        }
    }
    let has = |w: Word| kinds.contains(&w);
    let sides: Vec<Side> = kinds
        .iter()
        .filter_map(|w| match w {
            Word::Side(s) => Some(*s),
            _ => None,
        })
        .collect();
    let channel_named = !numbers.is_empty() || !sides.is_empty();
    if matches!(kind, UnitKind::Voltage(_) | UnitKind::Unknown)
        && (voltage_names.contains(&compact.as_str())
            || compact.contains("voltage")
            || compact.contains("spannung")
            || (matches!(kind, UnitKind::Voltage(_)) && !channel_named))
    {
        return Some((Role::Voltage, None));
    }
    // ArduPilot's BAT `CurrTot` / `CTot`: the charge used, mAh, not a total current (its
    // camel case splits it into the words `curr` and `tot` before the vocabulary sees it).
    if ["currtot", "ctot"].contains(&compact.as_str()) {
        return None;
    }
    if unknown || has(Word::Exclude) || !matches!(kind, UnitKind::Current(_) | UnitKind::Unknown) {
        return None;
    }
    if has(Word::Total) && !channel_named {
        return Some((Role::Total, None));
    }
    let current_unit = matches!(kind, UnitKind::Current(_));
    let currentish = has(Word::Current)
        || has(Word::Motor)
        || (has(Word::WeakMotor) && current_unit)
        || (current_unit && !sides.is_empty());
    if !currentish || has(Word::Total) {
        return None;
    }
    match (numbers.as_slice(), sides.as_slice()) {
        // 0 too: a file numbering its motors from 0 has them all shifted by one after
        // detection (`current0, current1` → M1, M2).
        ([n], _) if (0..=64).contains(n) => Some((Role::Motor(*n), None)),
        ([], [s]) if has(Word::Current) || current_unit => {
            let (n, label) = side_channel(*s)?;
            Some((Role::Motor(n), Some(label)))
        }
        ([], [a, b]) if has(Word::Current) || current_unit => {
            let corner = match (a, b) {
                (Side::Front, Side::Left) | (Side::Left, Side::Front) => Side::FrontLeft,
                (Side::Front, Side::Right) | (Side::Right, Side::Front) => Side::FrontRight,
                (Side::Rear, Side::Left) | (Side::Left, Side::Rear) => Side::RearLeft,
                (Side::Rear, Side::Right) | (Side::Right, Side::Rear) => Side::RearRight,
                _ => return None,
            };
            let (n, label) = side_channel(corner)?;
            Some((Role::Motor(n), Some(label)))
        }
        _ => None,
    }
}

/// An oscilloscope's or a DAQ's channel by letter (PicoScope: `Channel A`, `Channel B`)
/// with a current unit: A = M1, B = M2, … The whole header is read (`Channel A` would
/// otherwise split as `Channel` in amperes).
fn channel_letter(header: &str, unit: Option<&str>) -> Option<Role> {
    if !matches!(unit.map(unit_kind), Some(UnitKind::Current(_))) {
        return None;
    }
    let name = if header.contains(['(', '[', '{']) {
        split_unit(header).0
    } else {
        header.to_string()
    };
    let ws = words(&name);
    match ws.as_slice() {
        [channel, letter] if ["channel", "chan", "ch", "kanal"].contains(&channel.as_str()) => {
            match letter.as_bytes() {
                [c @ b'a'..=b'h'] => Some(Role::Motor(usize::from(c - b'a') + 1)),
                _ => None,
            }
        }
        _ => None,
    }
}

/// A current named by no motor, side or total (`current`, `current_a`, `I [A]`, `Strom`):
/// a log's only such column, when no other names a current, is its total (a battery
/// monitor's, a power module's: PX4's `battery_status` has `current_a`).
fn is_generic_current(name: &str, unit: Option<&str>) -> bool {
    let kind = unit.map(unit_kind).unwrap_or(UnitKind::Unknown);
    if !matches!(kind, UnitKind::Current(_) | UnitKind::Unknown) {
        return false;
    }
    let mut current = false;
    for w in words(name) {
        if w.chars().any(|c| c.is_ascii_digit()) {
            return false;
        }
        match segment(&w) {
            Some(ws) => {
                for word in ws {
                    match word {
                        Word::Current => current = true,
                        Word::Filler => {}
                        _ => return false,
                    }
                }
            }
            None => return false,
        }
    }
    current
}

/// A name in lowercase letters and digits only (`Time (ms)` → `timems`).
fn compact(name: &str) -> String {
    name.to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric())
        .collect()
}

/// The unit a time column's name says (`ms`, `millis`, VESC's `ms_today`, ArduPilot's
/// `TimeUS`, `micros`), when no unit is written beside it.
fn time_unit_of_name(name: &str) -> Option<TimeUnit> {
    match compact(name).as_str() {
        "ms" | "millis" | "msec" | "mstoday" | "timems" | "timestampms" => Some(TimeUnit::Ms),
        "us" | "micros" | "usec" | "timeus" | "timestampus" => Some(TimeUnit::Us),
        "ns" | "nanos" | "timens" | "timestampns" => Some(TimeUnit::Ns),
        _ => None,
    }
}

/// The motor number and name of a side: left = M1, right = M2 (a two-motor robot, one
/// motor group per side); corners in MODEL.md 1's order.
fn side_channel(side: Side) -> Option<(usize, &'static str)> {
    match side {
        Side::Left => Some((1, "left")),
        Side::Right => Some((2, "right")),
        Side::FrontLeft => Some((1, "front_left")),
        Side::FrontRight => Some((2, "front_right")),
        Side::RearLeft => Some((3, "rear_left")),
        Side::RearRight => Some((4, "rear_right")),
        Side::Front | Side::Rear => None,
    }
}

struct Column {
    role: Role,
    index: usize,
    header: String,
    scale: f64,
    clock: bool,
    /// A time column the file does not have: row k at k × this period, s (`sample_hz`).
    synthetic_period_s: Option<f64>,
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

/// The header line when the data's last column is mostly empty (PlotJuggler's sparse
/// topics, a notes column filled once): the data rows then mostly end in an empty cell,
/// their width without it is the most common, and the header and the rows whose last cell
/// is filled are one wider. Walking back from `first` (the first line of the common
/// width) over data rows at most one wider, a names row exactly as wide as the rows are
/// written (empty cells included) is the header; otherwise `first` stays.
fn names_above_a_mostly_empty_last_column(
    head: &[(u64, String)],
    first: usize,
    data_width: usize,
    delimiter: u8,
) -> usize {
    let mut cells = Vec::new();
    let mut written_width = |t: &str| {
        split_fields(t, delimiter, &mut cells);
        cells.len()
    };
    let Some((_, first_text)) = head.get(first) else {
        return first;
    };
    let full = written_width(first_text);
    if full != data_width + 1 {
        return first;
    }
    let mut k = first;
    while k > 0 {
        let text = &head[k - 1].1;
        if written_width(text) != full {
            break;
        }
        if !looks_like_data(text, delimiter, false) {
            return if is_names_row(&cells) { k - 1 } else { first };
        }
        k -= 1;
    }
    first
}

/// Rows of text a preview shows.
const FIRST_ROWS: usize = 10;

/// Parses a log from any reader, streaming.
pub fn parse_log(reader: impl BufRead, options: &LogOptions) -> Result<ParsedLog, CsvError> {
    parse(reader, options, false)
}

/// [`parse_log`] for a preview: a file whose columns cannot be mapped (no time or no
/// current column) is not an error but a log with no samples, its headers, units and
/// first rows, and the reason in `unmapped`. A bad cell is still an error.
pub fn preview_log(reader: impl BufRead, options: &LogOptions) -> Result<ParsedLog, CsvError> {
    parse(reader, options, true)
}

/// Whether a line reads as a data row: its first cell a number or a time stamp.
fn looks_like_data(text: &str, delimiter: u8, decimal_comma: bool) -> bool {
    let mut cells = Vec::new();
    split_fields(text, delimiter, &mut cells);
    cells
        .first()
        .is_some_and(|c| parse_number(c, decimal_comma).is_some() || parse_clock(c).is_some())
}

/// Windows-1252 bytes as text (the WHATWG table: 0x80-0x9F as printed there, the five
/// unassigned ones as the C1 controls, the rest as Latin-1).
fn windows_1252(bytes: &[u8]) -> String {
    const HIGH: [char; 32] = [
        '€', '\u{81}', '‚', 'ƒ', '„', '…', '†', '‡', 'ˆ', '‰', 'Š', '‹', 'Œ', '\u{8d}', 'Ž',
        '\u{8f}', '\u{90}', '‘', '’', '“', '”', '•', '–', '—', '˜', '™', 'š', '›', 'œ', '\u{9d}',
        'ž', 'Ÿ',
    ];
    bytes
        .iter()
        .map(|&b| match b {
            0x80..=0x9f => HIGH[usize::from(b - 0x80)],
            _ => char::from(b),
        })
        .collect()
}

/// Numbers for one kept column that is not a role; dropped at its first non-number.
struct Extra {
    index: usize,
    values: Vec<f64>,
    bad: Option<(u64, String)>,
}

/// [`parse_lines`], after a look at the line ends: a file whose first block has carriage
/// returns and no line feed ends its lines with CR alone (an old Mac's "CSV (Macintosh)"
/// from Excel), and is read with each CR as a line end.
fn parse(
    mut reader: impl BufRead,
    options: &LogOptions,
    lenient: bool,
) -> Result<ParsedLog, CsvError> {
    let cr_only = match reader.fill_buf() {
        Ok(head) => head.contains(&b'\r') && !head.contains(&b'\n'),
        Err(_) => false, // the read error is met again, and reported at its line, below
    };
    if cr_only {
        let mut log = parse_lines(
            std::io::BufReader::new(CrAsLineFeed(reader)),
            options,
            lenient,
        )?;
        log.warnings.insert(
            0,
            "the lines end with CR alone (an old Mac's CSV): read as lines".into(),
        );
        return Ok(log);
    }
    parse_lines(reader, options, lenient)
}

/// A reader that gives every carriage return as a line feed.
struct CrAsLineFeed<R>(R);

impl<R: std::io::Read> std::io::Read for CrAsLineFeed<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.0.read(buf)?;
        for b in &mut buf[..n] {
            if *b == b'\r' {
                *b = b'\n';
            }
        }
        Ok(n)
    }
}

fn parse_lines(
    reader: impl BufRead,
    options: &LogOptions,
    lenient: bool,
) -> Result<ParsedLog, CsvError> {
    let mut lines = reader.split(b'\n');
    let mut line_no: u64 = 0;
    // Read up to the first data lines to find the delimiter and the header.
    let mut head: Vec<(u64, String)> = Vec::new();
    let mut buffered_comment = 0usize;
    let mut blank_lines: Vec<u64> = Vec::new();
    // Lines that are not UTF-8 are read as Windows-1252, what a European Excel saves
    // "CSV (semicolon separated)" in (`Intensité`, `µA`); the first such line is warned of.
    let first_windows_1252 = std::cell::Cell::new(None::<u64>);
    let read_line = |bytes: Vec<u8>, line_no: u64| -> Result<String, CsvError> {
        let mut s = String::from_utf8(bytes).unwrap_or_else(|e| {
            if first_windows_1252.get().is_none() {
                first_windows_1252.set(Some(line_no));
            }
            windows_1252(e.as_bytes())
        });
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
    let skip = options.skip_rows.unwrap_or(0) as u64;
    let header_count = options.header_rows;
    // Enough lines for the header rows and ten data rows.
    let wanted = 12 + header_count.unwrap_or(0).min(1000);
    // A LabVIEW measurement file (`.lvm`) opens with a file header and a segment header,
    // each ended by `***End_of_Header***`; the column names follow (`X_Value`, the
    // channels, `Comment`). Both headers are skipped, and the names are the header row.
    let mut lvm_headers: Option<(u64, u64)> = None;
    let mut in_lvm_header = false;
    let mut lvm_markers = 0;
    while head.len() < wanted {
        let Some(next) = lines.next() else { break };
        line_no += 1;
        let bytes = next.map_err(|e| io_error(e, line_no))?;
        if line_no <= skip {
            continue;
        }
        let mut text = read_line(bytes, line_no)?;
        let first_field = text.split(['\t', ',', ';']).next().unwrap_or("").trim();
        if line_no == skip + 1 && header_count.is_none() && first_field == "LabVIEW Measurement" {
            in_lvm_header = true;
        }
        if in_lvm_header {
            if first_field.eq_ignore_ascii_case("X_Value") {
                in_lvm_header = false;
            } else {
                if text.trim_start().starts_with("***End_of_Header***") {
                    lvm_markers += 1;
                }
                in_lvm_header = lvm_markers < 2;
                lvm_headers = Some((skip + 1, line_no));
                continue;
            }
        }
        // An LVM file's names end with `Comment`, a column the data rows leave out.
        if lvm_headers.is_some()
            && head.is_empty()
            && let Some(cut) = text.rfind(['\t', ',', ';'])
            && text[cut + 1..].trim().eq_ignore_ascii_case("Comment")
        {
            text.truncate(cut);
        }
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
            line: (skip + 1).min(line_no.max(1)),
            column: None,
            column_name: None,
            message: if buffered_comment > 0 || skip > 0 {
                "the file holds only blank, comment or skipped lines".into()
            } else {
                "the file is empty".into()
            },
            expected: "a header row and data rows".into(),
        });
    }
    let data_probe: Vec<String> = head
        .iter()
        .skip(header_count.unwrap_or(0).min(head.len().saturating_sub(1)))
        .map(|(_, t)| t.clone())
        .collect();
    let delimiter = sniff_delimiter(&data_probe);
    let mut fields = Vec::new();
    let width_of = |t: &str, f: &mut Vec<String>| {
        split_fields(t, delimiter, f);
        while f.len() > 1 && f.last().is_some_and(|x| x.is_empty()) {
            f.pop();
        }
        f.len()
    };
    let mut warnings = Vec::new();
    // The data width is the most common among the first lines; the header is the first
    // line of that width (lines before it are a preamble). With `header_rows` given, the
    // header is the first line read.
    let header_pos = if header_count.is_some() || lvm_headers.is_some() {
        0
    } else {
        let widths: Vec<usize> = head.iter().map(|(_, t)| width_of(t, &mut fields)).collect();
        let data_width = modal(&widths).unwrap_or(0);
        let first = head
            .iter()
            .position(|(_, t)| width_of(t, &mut fields) == data_width)
            .unwrap_or(0);
        names_above_a_mostly_empty_last_column(&head, first, data_width, delimiter)
    };
    if let Some((from, to)) = lvm_headers {
        warnings.push(format!(
            "lines {from}-{to}: the headers of a LabVIEW measurement file, skipped"
        ));
    }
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
    let headerless = match header_count {
        Some(n) => n == 0,
        None => first_row
            .iter()
            .all(|c| parse_number(c, decimal_comma).is_some() || parse_clock(c).is_some()),
    };
    // The header rows: the names, then (detected, or as many as `header_rows` says) a
    // units row and rows of further names.
    let mut header_rows: Vec<Vec<String>> = Vec::new();
    if !headerless {
        header_rows.push(first_row.clone());
        let mut k = header_pos + 1;
        loop {
            let more = match header_count {
                Some(n) => header_rows.len() < n,
                None => header_rows.len() < 4,
            };
            if !more {
                break;
            }
            let Some((_, text)) = head.get(k) else {
                if header_count.is_some() {
                    return Err(CsvError {
                        line: *line_no_of(&head, k),
                        column: None,
                        column_name: None,
                        message: format!(
                            "header_rows is {} but the file has only {} line(s) before its end",
                            header_count.unwrap_or(0),
                            header_rows.len()
                        ),
                        expected: "header rows followed by data rows".into(),
                    });
                }
                break;
            };
            let mut cells = Vec::new();
            width_of(text, &mut cells);
            if header_count.is_none() && !(is_units_row(&cells) || is_names_row(&cells)) {
                break;
            }
            header_rows.push(cells);
            k += 1;
        }
    }
    let data_start = if headerless {
        header_pos
    } else {
        header_pos + header_rows.len()
    };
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
    let width = headers.len();
    // Bounded work (issue 16): detection compares columns with each other, so its time
    // grows with the square of the column count (100 000 columns took 10 s).
    if width > MAX_COLUMNS {
        return Err(CsvError {
            line: header_line,
            column: Some(MAX_COLUMNS + 1),
            column_name: headers.get(MAX_COLUMNS).cloned().filter(|h| !h.is_empty()),
            message: format!("the file has {width} columns; at most {MAX_COLUMNS} are read"),
            expected: format!("at most {MAX_COLUMNS} columns"),
        });
    }
    // Units: a units row first, then the header, then the further names.
    let units_row = header_rows.iter().skip(1).position(|r| is_units_row(r));
    let mut aliases: Vec<Vec<String>> = vec![Vec::new(); width];
    for (r, row) in header_rows.iter().enumerate().skip(1) {
        if Some(r - 1) == units_row {
            continue;
        }
        for (k, cell) in row.iter().enumerate().take(width) {
            if !cell.is_empty() && *cell != headers[k] {
                aliases[k].push(cell.clone());
            }
        }
    }
    let mut units: Vec<Option<String>> = Vec::with_capacity(width);
    let mut units_written: Vec<Option<String>> = Vec::with_capacity(width);
    for (k, h) in headers.iter().enumerate() {
        let from_row = units_row
            .and_then(|r| header_rows[r + 1].get(k))
            .filter(|c| !c.is_empty())
            .cloned();
        let from_names = || {
            std::iter::once(h)
                .chain(&aliases[k])
                .find_map(|n| split_unit(n).1)
        };
        match from_row {
            Some(cell) => {
                units.push(Some(normalise_unit(&cell)));
                let plain = cell
                    .trim()
                    .trim_start_matches(['[', '(', '{'])
                    .trim_end_matches([']', ')', '}'])
                    .trim()
                    .to_string();
                units_written.push(Some(plain));
            }
            None => {
                let u = from_names();
                units_written.push(u.as_deref().map(display_unit));
                units.push(u);
            }
        }
    }
    if units_row.is_some() {
        warnings.push(format!(
            "line {} read as the units row",
            head[header_pos + 1 + units_row.unwrap_or(0)].0
        ));
    }

    // Column roles: detected from every name of a column, then the mapping.
    let mut roles: Vec<(Role, usize)> = Vec::new();
    let mut labels: BTreeMap<usize, String> = BTreeMap::new();
    for k in 0..width {
        let names = std::iter::once(&headers[k]).chain(&aliases[k]);
        for n in names {
            let (name, own_unit) = split_unit(n);
            let unit = units[k].clone().or(own_unit);
            let detected = detect_role(&name, unit.as_deref())
                .or_else(|| channel_letter(n, units[k].as_deref()).map(|r| (r, None)));
            if let Some((role, label)) = detected {
                if !roles.iter().any(|(r, _)| *r == role) {
                    roles.push((role, k));
                    if let (Role::Motor(m), Some(l)) = (role, label) {
                        labels.insert(m, l.to_string());
                    }
                }
                break;
            }
        }
    }
    if roles.iter().any(|(r, _)| *r == Role::Motor(0)) {
        for (r, _) in roles.iter_mut() {
            if let Role::Motor(n) = r {
                *n += 1;
            }
        }
        labels = labels.into_iter().map(|(n, l)| (n + 1, l)).collect();
        warnings.push(
            "the current columns are numbered from 0: read as M1, M2, … in that order".into(),
        );
    }
    if !roles
        .iter()
        .any(|(r, _)| matches!(r, Role::Motor(_) | Role::Total))
    {
        let generic: Vec<usize> = (0..width)
            .filter(|&k| !roles.iter().any(|(_, i)| *i == k))
            .filter(|&k| {
                std::iter::once(&headers[k]).chain(&aliases[k]).any(|n| {
                    let (name, own_unit) = split_unit(n);
                    is_generic_current(&name, units[k].clone().or(own_unit).as_deref())
                })
            })
            .collect();
        // Several with one and the same name (`Current [A]` four times): the motors in
        // column order, said so.
        let same_name = generic.len() >= 2
            && generic
                .iter()
                .all(|&k| headers[k].trim() == headers[generic[0]].trim());
        if same_name {
            for (n, &k) in generic.iter().enumerate() {
                roles.push((Role::Motor(n + 1), k));
            }
            warnings.push(format!(
                "{} current columns are all named `{}`: read as M1..M{} in column order",
                generic.len(),
                headers[generic[0]].trim(),
                generic.len()
            ));
        }
        // Several: the plainest name (`current_a` beside `current_filtered_a`), if one
        // has fewer words than every other.
        let word_count = |k: usize| words(&split_unit(&headers[k]).0).len();
        let plainest = generic.iter().copied().min_by_key(|&k| word_count(k));
        let unique = plainest.filter(|&p| {
            generic
                .iter()
                .all(|&k| k == p || word_count(k) > word_count(p))
        });
        if let Some(k) = unique
            && !same_name
        {
            roles.push((Role::Total, k));
            warnings.push(if generic.len() == 1 {
                format!(
                    "column {} (`{}`) is the only current and names no motor: read as the total current",
                    k + 1,
                    headers[k]
                )
            } else {
                format!(
                    "column {} (`{}`) names no motor and is the plainest of the currents {}: read as the total current",
                    k + 1,
                    headers[k],
                    generic
                        .iter()
                        .map(|&g| format!("`{}`", headers[g]))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            });
        }
    }
    if let Some(map) = &options.columns {
        // A mapping that names a current is the whole list of currents.
        if map
            .keys()
            .any(|r| matches!(Role::parse(r), Some(Role::Motor(_) | Role::Total)))
        {
            roles.retain(|(r, _)| !matches!(r, Role::Motor(_) | Role::Total));
            labels.clear();
        }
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
            let wanted = header.trim();
            let matches = |k: usize| {
                std::iter::once(&headers[k])
                    .chain(&aliases[k])
                    .any(|h| h == header || h.trim().eq_ignore_ascii_case(wanted))
            };
            let Some(k) = (0..width).find(|&k| matches(k)) else {
                let mut known: Vec<String> = headers.clone();
                known.extend(aliases.iter().flatten().cloned());
                return Err(CsvError {
                    line: header_line,
                    column: None,
                    column_name: None,
                    message: format!(
                        "the mapping names a column `{header}` that the header does not have"
                    ),
                    expected: format!("one of: {}", known.join(", ")),
                });
            };
            roles.retain(|(r, idx)| *r != role && *idx != k);
            if let Role::Motor(m) = role {
                labels.remove(&m);
            }
            roles.push((role, k));
        }
    }
    roles.sort();
    let has_time = roles.iter().any(|(r, _)| *r == Role::Time);
    // A file without a time column, read at the rate the user gives.
    let synthetic_period_s = match options.sample_hz {
        Some(hz) if !has_time && hz.is_finite() && hz > 0.0 => {
            warnings.push(format!(
                "no time column: data row k is read at t = k / {hz} Hz (sample_hz)"
            ));
            Some(1.0 / hz)
        }
        _ => None,
    };
    let mut unmapped = None;
    if !has_time && synthetic_period_s.is_none() {
        unmapped = Some(CsvError {
            line: header_line,
            column: None,
            column_name: None,
            message: format!("no time column among the headers: {}", headers.join(", ")),
            expected: "a column named like time, t, time_s or t [ms] (or a `columns` mapping, or `sample_hz` for a file without time stamps)"
                .into(),
        });
    } else if !roles
        .iter()
        .any(|(r, _)| matches!(r, Role::Motor(_) | Role::Total))
    {
        unmapped = Some(CsvError {
            line: header_line,
            column: None,
            column_name: None,
            message: format!(
                "no current column among the headers: {}",
                headers.join(", ")
            ),
            expected: "columns named like M1..M4, I1 [mA], curL, m1cur, current_total with a current unit or none (or a `columns` mapping)"
                .into(),
        });
    }
    let role_of = |k: usize| roles.iter().find(|(_, i)| *i == k).map(|(r, _)| r.name());
    let column_info: Vec<ColumnInfo> = (0..width)
        .map(|k| ColumnInfo {
            header: headers[k].clone(),
            aliases: aliases[k].clone(),
            unit: units_written[k].clone(),
            role: role_of(k),
        })
        .collect();
    let first_rows: Vec<Vec<String>> = head[data_start.min(head.len())..]
        .iter()
        .take(FIRST_ROWS)
        .map(|(_, t)| {
            let mut f = Vec::new();
            split_fields(t, delimiter, &mut f);
            f.truncate(width.max(1));
            f
        })
        .collect();
    if let Some(e) = unmapped {
        if !lenient {
            return Err(e);
        }
        return Ok(ParsedLog {
            columns: roles
                .iter()
                .map(|(r, k)| (r.name(), headers[*k].clone()))
                .collect(),
            motor_labels: labels,
            delimiter: delimiter as char,
            decimal_comma,
            warnings,
            header_rows,
            column_info,
            first_rows,
            unmapped: Some(e),
            ..ParsedLog::default()
        });
    }
    let time_index = roles
        .iter()
        .find(|(r, _)| *r == Role::Time)
        .map(|(_, k)| *k)
        .unwrap_or(0);
    let time_unit =
        options
            .time_unit
            .or_else(|| match units[time_index].as_deref().map(unit_kind) {
                Some(UnitKind::Time(u)) => Some(u),
                _ => {
                    let (name, _) = split_unit(&headers[time_index]);
                    time_unit_of_name(&name)
                }
            });
    // A synthetic time is in seconds already.
    let time_unit = if synthetic_period_s.is_some() {
        Some(TimeUnit::S)
    } else {
        time_unit
    };
    let current_unit = options.current_unit.or_else(|| {
        let scales: Vec<Option<f64>> = roles
            .iter()
            .filter(|(r, _)| matches!(r, Role::Motor(_) | Role::Total))
            .map(|(_, k)| match units[*k].as_deref().map(unit_kind) {
                Some(UnitKind::Current(s)) => Some(s),
                _ => None,
            })
            .collect();
        if scales.iter().any(|s| s.is_some_and(|s| s < 1.0)) {
            Some(CurrentUnit::MA)
        } else if scales.contains(&Some(1.0)) {
            Some(CurrentUnit::A)
        } else {
            None
        }
    });
    let columns: Vec<Column> = roles
        .iter()
        .map(|&(role, index)| {
            let kind = units[index].as_deref().map(unit_kind);
            let scale = match role {
                Role::Time => time_unit.unwrap_or(TimeUnit::S).to_seconds(),
                Role::Motor(_) | Role::Total => match options.current_unit {
                    Some(CurrentUnit::MA) => 1e-3,
                    Some(CurrentUnit::A) => 1.0,
                    None => match kind {
                        Some(UnitKind::Current(s)) => s,
                        _ => 1.0,
                    },
                },
                Role::Voltage => match kind {
                    Some(UnitKind::Voltage(s)) => s,
                    _ => 1.0,
                },
            };
            Column {
                role,
                index,
                header: headers[index].clone(),
                scale,
                clock: false,
                synthetic_period_s: None,
            }
        })
        .collect();
    let mut columns = columns;
    if let Some(period) = synthetic_period_s {
        columns.insert(
            0,
            Column {
                role: Role::Time,
                index: usize::MAX,
                header: String::new(),
                scale: 1.0,
                clock: false,
                synthetic_period_s: Some(period),
            },
        );
    }
    let mut extras: Vec<Extra> = (0..width)
        .filter(|k| !roles.iter().any(|(_, i)| i == k))
        .map(|index| Extra {
            index,
            values: Vec::new(),
            bad: None,
        })
        .collect();
    let mut parser = Parser {
        delimiter,
        decimal_comma,
        columns,
        width,
        headers: headers.clone(),
    };

    // Storage per role, in `parser.columns` order.
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); parser.columns.len()];
    let time_col = parser
        .columns
        .iter()
        .position(|c| c.role == Role::Time)
        .unwrap_or(0);
    let mut skipped_rows: Vec<u64> = Vec::new();
    let mut rows_seen: u64 = 0;
    let mut wrap_offset = 0.0;
    let mut wrapped_lines: Vec<u64> = Vec::new();
    let mut last_time: Option<f64> = None;
    let mut row = Vec::new();
    let mut read_row = |parser: &mut Parser,
                        line: u64,
                        text: &str,
                        data: &mut Vec<Vec<f64>>,
                        extras: &mut Vec<Extra>|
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
        // Every data row takes its time slot of a fixed-rate file, a skipped one too.
        let row_number = rows_seen;
        rows_seen += 1;
        // A row with an empty cell in a used column is a dropped sample: skip, warn.
        // An empty voltage cell is held at the value before (below), not a dropped sample.
        if parser.columns.iter().any(|c| {
            c.synthetic_period_s.is_none() && c.role != Role::Voltage && row[c.index].is_empty()
        }) {
            skipped_rows.push(line);
            return Ok(());
        }
        for (ci, c) in parser.columns.iter_mut().enumerate() {
            if let Some(period) = c.synthetic_period_s {
                data[ci].push(row_number as f64 * period);
                continue;
            }
            let cell = &row[c.index];
            if c.role == Role::Voltage && cell.is_empty() {
                data[ci].push(f64::NAN);
                continue;
            }
            let value = if c.role == Role::Time {
                match parse_number(cell, parser.decimal_comma) {
                    Some(v) if !c.clock => v * c.scale,
                    _ => {
                        match parse_clock(cell) {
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
                                expected: "a finite number (or hh:mm:ss.fff, or an ISO 8601 date-time)".into(),
                            });
                            }
                        }
                    }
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
        for x in extras.iter_mut().filter(|x| x.bad.is_none()) {
            let cell = &row[x.index];
            if cell.is_empty() {
                x.values.push(f64::NAN);
            } else if let Some(v) = parse_number(cell, parser.decimal_comma) {
                x.values.push(v);
            } else {
                x.bad = Some((line, cell.clone()));
                x.values = Vec::new();
            }
        }
        let last = data[time_col].len() - 1;
        let raw = data[time_col][last];
        let mut t = raw + wrap_offset;
        // A 32-bit counter that wrapped (an Arduino's `micros()` every 71.6 min, `millis()`
        // every 49.7 days): from the top tenth of its range to the bottom tenth.
        let wrap = 4_294_967_296.0 * parser.columns[time_col].scale;
        if let Some(prev) = last_time
            && t <= prev
            && !parser.columns[time_col].clock
            && prev - wrap_offset >= 0.9 * wrap
            && (0.0..0.1 * wrap).contains(&raw)
        {
            wrap_offset += wrap;
            t += wrap;
            wrapped_lines.push(line);
        }
        data[time_col][last] = t;
        if let Some(prev) = last_time
            && t <= prev
        {
            let c = &parser.columns[time_col];
            return Err(parser.cell_error(
                line,
                c.index,
                format!(
                    "time {} {} the previous {}",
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
    // Lines after the data that are not data (a footer: `Mean,…`, `End of data`) are
    // skipped with a warning. A line that is not data with data after it stays an error;
    // the header repeated (two logs joined) says so.
    let header_text = head
        .get(header_pos)
        .map(|(_, t)| t.trim().to_string())
        .unwrap_or_default();
    let mut footer: Option<(u64, u64, CsvError)> = None;
    let mut handle = |parser: &mut Parser,
                      line: u64,
                      text: &str,
                      data: &mut Vec<Vec<f64>>,
                      extras: &mut Vec<Extra>|
     -> Result<(), CsvError> {
        let is_data = looks_like_data(text, parser.delimiter, parser.decimal_comma);
        if let Some((_, last, _)) = &mut footer {
            if is_data {
                return Err(footer.take().map(|(_, _, e)| e).expect("a footer"));
            }
            *last = line;
            return Ok(());
        }
        let before = data.first().map_or(0, Vec::len);
        match read_row(parser, line, text, data, extras) {
            Err(e) if before >= 2 && !is_data => {
                for column in data.iter_mut() {
                    column.truncate(before);
                }
                for x in extras.iter_mut() {
                    x.values.truncate(before);
                }
                let e = if text.trim() == header_text {
                    CsvError {
                        line,
                        column: None,
                        column_name: None,
                        message: "the header repeats here: two logs joined in one file?".into(),
                        expected: "one log per file (upload each alone)".into(),
                    }
                } else {
                    e
                };
                footer = Some((line, line, e));
                Ok(())
            }
            other => other,
        }
    };
    for (line, text) in &head[data_start.min(head.len())..] {
        handle(&mut parser, *line, text, &mut data, &mut extras)?;
    }
    for next in lines {
        line_no += 1;
        let bytes = next.map_err(|e| io_error(e, line_no))?;
        if line_no <= skip {
            continue;
        }
        let text = read_line(bytes, line_no)?;
        if text.trim().is_empty() {
            blank_lines.push(line_no);
            continue;
        }
        if is_comment(&text) {
            continue;
        }
        // A blank line followed by data is a real gap in the file: it is still skipped.
        handle(&mut parser, line_no, &text, &mut data, &mut extras)?;
    }
    if !wrapped_lines.is_empty() {
        warnings.push(format!(
            "the time counter wrapped around at 2^32 (a micros() or millis() overflow) {} time(s), first on line {}: unwrapped",
            wrapped_lines.len(),
            wrapped_lines[0]
        ));
    }
    if let Some((first, last, _)) = footer {
        warnings.push(if first == last {
            format!("line {first} after the data is not data (a footer): skipped")
        } else {
            format!("lines {first}-{last} after the data are not data (a footer): skipped")
        });
    }
    let last_header_line = head
        .get(data_start.saturating_sub(1))
        .map(|(l, _)| *l)
        .unwrap_or(header_line);
    if data[time_col].is_empty() {
        return Err(CsvError {
            line: last_header_line + 1,
            column: None,
            column_name: None,
            message: "the file has a header but no data rows".into(),
            expected: "at least two data rows".into(),
        });
    }
    if data[time_col].len() < 2 {
        return Err(CsvError {
            line: last_header_line + 2,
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
    if let Some(line) = first_windows_1252.get() {
        warnings.push(format!(
            "the file is not UTF-8 (line {line} is the first that is not): read as Windows-1252, as a European Excel saves CSV"
        ));
    }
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
    let clock = parser.columns[time_col].clock;
    if clock {
        warnings.push("time stamps read as hh:mm:ss clock times or ISO 8601 date-times".into());
    }
    let mut time_unit = time_unit;
    // A time column with no unit whose steps look like milliseconds (33.4, 65.4, …: a
    // step of 2 s to 1000 s is not a current logger's) is read as ms, and said so.
    if time_unit.is_none() && !clock {
        let t = &data[time_col];
        let step = median(t.windows(2).map(|w| w[1] - w[0]).collect());
        // Unix time stamps in ms, µs or ns (a ROS `%time` column is ns): as seconds they
        // would lie past the year 5000, so the magnitude tells the unit.
        let first = t[0];
        let epoch = match first.abs() {
            s if s >= 1e17 => Some((TimeUnit::Ns, "nanoseconds")),
            s if s >= 1e14 => Some((TimeUnit::Us, "microseconds")),
            s if s >= 1e11 => Some((TimeUnit::Ms, "milliseconds")),
            _ => None,
        };
        if let Some((unit, name)) = epoch {
            let scale = unit.to_seconds();
            data[time_col].iter_mut().for_each(|v| *v *= scale);
            time_unit = Some(unit);
            warnings.push(format!(
                "the time column `{}` gives no unit and starts at {first}: read as Unix time in {name} (set time_unit to change)",
                headers[time_index]
            ));
        } else if (2.0..=1000.0).contains(&step) && t[t.len() - 1] - t[0] >= 1000.0 {
            data[time_col].iter_mut().for_each(|v| *v *= 1e-3);
            time_unit = Some(TimeUnit::Ms);
            warnings.push(format!(
                "the time column `{}` gives no unit and steps by {step} (median): read as milliseconds (set time_unit to `s` if it is seconds)",
                headers[time_index]
            ));
        } else if step > 1000.0
            && step <= 1e6
            && (t[t.len() - 1] - t[0] >= 1e6 || headers[time_index].trim() == "timestamp")
        {
            // Steps of 1 ms to 1 s in µs (PX4's `timestamp`, µs since boot: a short clip
            // of it too).
            data[time_col].iter_mut().for_each(|v| *v *= 1e-6);
            time_unit = Some(TimeUnit::Us);
            warnings.push(format!(
                "the time column `{}` gives no unit and steps by {step} (median): read as microseconds (set time_unit to `s` if it is seconds)",
                headers[time_index]
            ));
        } else {
            warnings.push(
                "the time column gives no unit: read as seconds (set time_unit to change)".into(),
            );
        }
    }
    // Gaps in the time stamps: a dropped sample when a step exceeds 1.5 × the median.
    let t = &data[time_col];
    let step = median(t.windows(2).map(|w| w[1] - w[0]).collect());
    let gaps_found: Vec<usize> = t
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[1] - w[0] > 1.5 * step)
        .map(|(k, _)| k)
        .collect();
    if !gaps_found.is_empty() {
        warnings.push(format!(
            "{} gap(s) in the time stamps longer than 1.5 × the typical step (dropped samples?), first after t = {} s",
            gaps_found.len(),
            t[gaps_found[0]]
        ));
    }
    if current_unit.is_none() {
        warnings.push(
            "the current columns give no unit: read as amperes (set current_unit to change)".into(),
        );
    }
    let mut column_info = column_info;
    for x in &extras {
        if let Some((line, cell)) = &x.bad {
            warnings.push(format!(
                "column {} (`{}`) is not kept: `{cell}` on line {line} is not a number",
                x.index + 1,
                headers[x.index]
            ));
            column_info[x.index].role = None;
        }
    }

    let mut log = ParsedLog {
        delimiter: parser.delimiter as char,
        decimal_comma: parser.decimal_comma,
        time_unit,
        current_unit,
        warnings,
        header_rows,
        column_info,
        motor_labels: labels,
        first_rows,
        ..ParsedLog::default()
    };
    log.extras = extras
        .into_iter()
        .filter(|x| x.bad.is_none())
        .map(|x| (headers[x.index].clone(), x.values))
        .collect();
    for (c, mut values) in parser.columns.iter().zip(data) {
        if c.synthetic_period_s.is_none() {
            log.columns.insert(c.role.name(), c.header.clone());
        }
        match c.role {
            Role::Time => log.time_s = values,
            Role::Motor(n) => log.motors.push((n, values)),
            Role::Total => log.total_a = Some(values),
            Role::Voltage => {
                let held = hold_empty_cells(&mut values);
                if held > 0 {
                    log.warnings.push(format!(
                        "{held} empty cell(s) of the voltage column `{}` held at the value before (the first ones at the first value): a voltage logged less often than the currents",
                        c.header
                    ));
                }
                if values.iter().all(|v| v.is_finite()) {
                    log.voltage_v = Some(values);
                } else {
                    log.columns.remove("voltage");
                    log.warnings.push(format!(
                        "the voltage column `{}` has no value: not kept",
                        c.header
                    ));
                }
            }
        }
    }
    Ok(log)
}

/// Fills the NaNs (empty cells) of a column with the value before them, and the leading
/// ones with the first value (sample and hold); returns how many were filled.
fn hold_empty_cells(values: &mut [f64]) -> usize {
    let Some(first) = values.iter().copied().find(|v| v.is_finite()) else {
        return 0;
    };
    let mut held = 0;
    let mut last = first;
    for v in values.iter_mut() {
        if v.is_nan() {
            *v = last;
            held += 1;
        } else {
            last = *v;
        }
    }
    held
}

fn line_no_of(head: &[(u64, String)], k: usize) -> &u64 {
    head.get(k).or(head.last()).map(|(l, _)| l).unwrap_or(&1)
}

fn median(mut steps: Vec<f64>) -> f64 {
    if steps.is_empty() {
        return 0.0;
    }
    let mid = steps.len() / 2;
    *steps.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// A unit as the answer shows it: `ma` → `mA`, `a` → `A`, `v` → `V`, others as they are.
fn display_unit(u: &str) -> String {
    match u {
        "a" => "A".into(),
        "ma" => "mA".into(),
        "v" => "V".into(),
        "mv" => "mV".into(),
        "ua" | "µa" => "µA".into(),
        other => other.into(),
    }
}
