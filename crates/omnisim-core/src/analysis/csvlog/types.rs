//! The reader's public types: its options, its errors, and the log it gives.

use std::collections::BTreeMap;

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
    pub fn to_seconds(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        }
    }
}

/// The unit of a log's current cells: `A`, `mA`, `µA`, or a scale, amperes per count
/// (`"0.01 A"`: 10 mA counts, `"10 mA"` the same), as a string in JSON and queries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CurrentUnit {
    A,
    MA,
    UA,
    /// Amperes per count of the cell (0.01 for counts of 10 mA).
    Scale(f64),
}

impl CurrentUnit {
    /// The factor from a cell to amperes.
    pub fn amperes_per_count(self) -> f64 {
        match self {
            CurrentUnit::A => 1.0,
            CurrentUnit::MA => 1e-3,
            CurrentUnit::UA => 1e-6,
            CurrentUnit::Scale(s) => s,
        }
    }

    /// As the answer and the stored metadata write it: `A`, `mA`, `µA`, `0.01 A`.
    pub fn label(self) -> String {
        match self {
            CurrentUnit::A => "A".into(),
            CurrentUnit::MA => "mA".into(),
            CurrentUnit::UA => "µA".into(),
            CurrentUnit::Scale(s) => format!("{s} A"),
        }
    }

    /// A unit of a current from its text; None for anything else (a scale must be a
    /// finite number over 0).
    pub fn parse(text: &str) -> Option<CurrentUnit> {
        let t = text.trim();
        let unit = |u: &str| match u {
            "A" | "a" => Some(1.0),
            "mA" | "ma" => Some(1e-3),
            "µA" | "μA" | "uA" | "ua" => Some(1e-6),
            _ => None,
        };
        if let Some(f) = unit(t) {
            return Some(CurrentUnit::from_scale(f));
        }
        let split = t
            .find(|c: char| c.is_alphabetic() || c == 'µ' || c == 'μ')
            .filter(|&k| k > 0)?;
        let (number, u) = (t[..split].trim(), t[split..].trim());
        let count: f64 = number.parse().ok()?;
        let scale = count * unit(u)?;
        (scale.is_finite() && scale > 0.0).then(|| CurrentUnit::from_scale(scale))
    }

    fn from_scale(scale: f64) -> CurrentUnit {
        match scale {
            1.0 => CurrentUnit::A,
            1e-3 => CurrentUnit::MA,
            1e-6 => CurrentUnit::UA,
            s => CurrentUnit::Scale(s),
        }
    }
}

impl Serialize for CurrentUnit {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(&self.label())
    }
}

impl<'de> Deserialize<'de> for CurrentUnit {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        CurrentUnit::parse(&text).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "current_unit must be `A`, `mA`, `µA` or a scale such as `0.01 A` (amperes per count), got `{text}`"
            ))
        })
    }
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

    pub(super) fn parse(name: &str) -> Option<Role> {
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
