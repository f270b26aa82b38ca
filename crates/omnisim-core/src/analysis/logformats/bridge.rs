//! From a decoded binary or JSON log to the CSV reader's stages (issue 25): the
//! selected series on one time base (MODEL.md 7: the mapped current's stamps, else the
//! fastest topic's; linear interpolation within each series' own span) as the reader's
//! typed table (`csvlog::TypedTable`), whose headers are the series names, with a
//! `columns` map for the reader. Role detection, units, missing samples, the sign,
//! validation and calibration then see a bag exactly as they see its CSV export, and
//! the table is never printed as text to be parsed again.

use std::collections::BTreeMap;

use super::{DecodedLog, FormatError, info_text, suggest_roles, to_table};
use crate::analysis::csvlog::TypedTable;

/// At most this many series besides the mapped and recognised ones go into the table
/// (the others stay listed in the preview's topics).
pub const MAX_EXTRA_SERIES: usize = 200;

/// The table the CSV reader's stages take, and what was chosen.
pub struct Bridged {
    pub table: TypedTable,
    /// Role → header, for `LogOptions.columns` (`time` is `time_s`).
    pub columns: BTreeMap<String, String>,
    pub warnings: Vec<String>,
}

fn is_current_role(role: &str) -> bool {
    role == "total"
        || role == "voltage"
        || role
            .strip_prefix('M')
            .is_some_and(|n| n.parse::<usize>().is_ok_and(|k| k >= 1))
}

/// The typed table of `log`: the user's `columns` (role → series name) where given, else
/// the recognised roles of common message types; with neither, the CSV reader's own
/// detection reads the series names (a warning lists the topics, never the bytes).
pub fn bridge(
    log: &DecodedLog,
    user_columns: Option<&BTreeMap<String, String>>,
) -> Result<Bridged, FormatError> {
    let suggested = suggest_roles(log);
    let mut warnings = Vec::new();
    let mut columns: BTreeMap<String, String> = BTreeMap::new();
    match user_columns {
        Some(map) if !map.is_empty() => {
            for (role, name) in map {
                if role == "time" {
                    continue;
                }
                if !log.series.iter().any(|s| &s.name == name) {
                    return Err(FormatError::new(
                        log.format.clone(),
                        format!(
                            "columns.{role}: no series `{name}` in the file (names are the topic then the field path, e.g. /battery/current); {}",
                            info_text(log)
                        ),
                    ));
                }
                columns.insert(role.clone(), name.clone());
            }
        }
        _ => {
            for (role, name) in &suggested {
                if is_current_role(role) {
                    columns.insert(role.clone(), name.clone());
                }
            }
        }
    }
    if !columns.keys().any(|r| r != "voltage") {
        // No recognised message type holds a current: the CSV reader's own detection
        // then reads the series names as headers (`/battery/current`, `esc/1/amps`).
        warnings.push(format!(
            "no current among the recognised message types (sensor_msgs/BatteryState, PX4 battery_status, esc_status): the series names were read as column headers; map one with `columns` (role M1..Mn or total → series name) if that is wrong. {}",
            info_text(log)
        ));
    }
    // Recognised roles that are not currents (twists, odometry, wheel speeds, efforts):
    // their series go into the table first, for a trajectory from the log.
    let recognised: Vec<(String, String)> = suggested
        .iter()
        .filter(|(r, _)| !is_current_role(r))
        .cloned()
        .collect();
    // The table's series: the mapped ones, the recognised ones, then others up to a cap.
    let mut names: Vec<String> = columns.values().cloned().collect();
    for (_, n) in &recognised {
        if !names.contains(n) {
            names.push(n.clone());
        }
    }
    let mut extra = 0;
    for s in &log.series {
        if names.contains(&s.name) {
            continue;
        }
        if extra == MAX_EXTRA_SERIES {
            warnings.push(format!(
                "{} further series are not in the table (at most {MAX_EXTRA_SERIES} besides the mapped ones); map a series with `columns` to read it",
                log.series.len() - names.len()
            ));
            break;
        }
        names.push(s.name.clone());
        extra += 1;
    }
    // Only the selected series are copied (a bag's others may be many and long).
    let mut series: Vec<_> = log
        .series
        .iter()
        .filter(|s| names.contains(&s.name))
        .cloned()
        .collect();
    series.sort_by_key(|s| names.iter().position(|n| *n == s.name));
    let selected = DecodedLog {
        format: log.format.clone(),
        topics: log.topics.clone(),
        series,
        start_time_abs_s: log.start_time_abs_s,
        warnings: Vec::new(),
    };
    let base = columns
        .get("M1")
        .or_else(|| columns.get("total"))
        .or_else(|| columns.values().next())
        .cloned();
    let (headers, t_s, values) = to_table(&selected, base.as_deref());
    // Rows where every mapped channel has a sample (a series is NaN outside its span).
    let role_cols: Vec<usize> = headers
        .iter()
        .enumerate()
        .filter(|(_, h)| columns.values().any(|n| n == *h))
        .map(|(i, _)| i)
        .collect();
    let mut table = TypedTable {
        time_header: "time_s".into(),
        headers: headers.clone(),
        columns: vec![Vec::new(); values.len()],
        ..TypedTable::default()
    };
    let mut kept = 0usize;
    let mut last_t = f64::NEG_INFINITY;
    for (k, t) in t_s.iter().enumerate() {
        if role_cols.iter().any(|&c| !values[c][k].is_finite()) || *t <= last_t {
            continue;
        }
        last_t = *t;
        kept += 1;
        table.time_s.push(*t);
        for (column, col) in table.columns.iter_mut().zip(&values) {
            column.push(if col[k].is_finite() { col[k] } else { f64::NAN });
        }
    }
    let dropped = t_s.len() - kept;
    if dropped > 0 {
        warnings.push(format!(
            "{dropped} of {} time stamps dropped: outside a mapped current's own span, or repeated",
            t_s.len()
        ));
    }
    columns.insert("time".into(), "time_s".into());
    // Only the time when nothing is mapped: the CSV reader detects the rest.
    let columns = if columns.len() == 1 {
        BTreeMap::new()
    } else {
        columns
    };
    Ok(Bridged {
        table,
        columns,
        warnings,
    })
}
