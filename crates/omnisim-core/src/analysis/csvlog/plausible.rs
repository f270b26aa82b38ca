//! Stage 8, plausibility (issue 25): what a column read as a current cannot be, said.
//! - A current channel that is 0 on every row measured nothing (an ESC log with
//!   `esc_count` 0, a motor not wired): dropped with a warning, kept among the extras.
//! - A peak beyond [`MAX_PLAUSIBLE_CURRENT_A`] is beyond what a mobile robot's drive
//!   motors draw: the column is named in a warning (kept: a mapping may say so).
//! - A current that follows a set-point column (`DESIRED_SPEED`, `target_pos`) whose
//!   name is not a current's is likely the measured value of that set-point: warned.
//! - A voltage with no unit whose samples all lie within 100..300 is Kobuki's 0.1 V count
//!   (`field.battery` 165 = 16.5 V): no mobile robot battery is 100 V or more (a 72 V pack stays volts); read as
//!   0.1 V, said so.

use super::header::Header;
use super::words::{Word, segment, words};
use super::{CsvError, ParsedLog};

/// The largest current a mobile robot's drive motor channel plausibly draws, A (a 48 V
/// hub motor's peak is tens of amperes; 200 A is a car's starter motor).
pub const MAX_PLAUSIBLE_CURRENT_A: f64 = 200.0;
/// Pearson r from which a current is said to follow a set-point column.
const TRACKING_R: f64 = 0.99;
/// Decivolt counts: a battery voltage with no unit in this range, counts of 0.1 V.
const DECIVOLT_RANGE: std::ops::RangeInclusive<f64> = 100.0..=300.0;

/// Words of a set-point, demand or command column.
const SETPOINT_WORDS: &[&str] = &[
    "set",
    "setpoint",
    "sp",
    "soll",
    "target",
    "tgt",
    "goal",
    "cmd",
    "command",
    "commanded",
    "ref",
    "reference",
    "des",
    "desired",
    "demand",
    "req",
    "request",
];

pub(super) fn check(
    log: &mut ParsedLog,
    header: &Header,
    warnings: &mut Vec<String>,
) -> Result<(), CsvError> {
    drop_zero_channels(log, header, warnings)?;
    let currents: Vec<(String, Vec<f64>)> = current_channels(log);
    for (name, values) in &currents {
        let peak = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if peak > MAX_PLAUSIBLE_CURRENT_A {
            warnings.push(format!(
                "column `{name}` is read as a current but peaks at {peak} A, beyond the {MAX_PLAUSIBLE_CURRENT_A} A a mobile robot's drive motors draw: is it a current (or in mA, or counts: set current_unit), or map the columns with `columns`"
            ));
        }
        for (extra, xs) in &log.extras {
            if !is_setpoint(extra) {
                continue;
            }
            if let Some(r) = pearson(values, xs)
                && r >= TRACKING_R
            {
                warnings.push(format!(
                    "column `{name}` is read as a current but follows the set-point column `{extra}` (r = {r:.3}): it may be that set-point's measured value (a speed, a position), not a current; map the columns with `columns` if so"
                ));
            }
        }
    }
    decivolts(log, warnings);
    Ok(())
}

/// Role header and samples of every current channel.
fn current_channels(log: &ParsedLog) -> Vec<(String, Vec<f64>)> {
    let header = |role: String| log.columns.get(&role).cloned().unwrap_or(role);
    let mut out: Vec<(String, Vec<f64>)> = log
        .motors
        .iter()
        .map(|(n, v)| (header(format!("M{n}")), v.clone()))
        .collect();
    if let Some(v) = &log.total_a {
        out.push((header("total".into()), v.clone()));
    }
    out
}

fn drop_zero_channels(
    log: &mut ParsedLog,
    header: &Header,
    warnings: &mut Vec<String>,
) -> Result<(), CsvError> {
    let zero = |v: &[f64]| v.iter().all(|x| *x == 0.0);
    let mut dropped: Vec<String> = Vec::new();
    let mut moved: Vec<(String, String, Vec<f64>)> = Vec::new();
    let motors = std::mem::take(&mut log.motors);
    for (n, values) in motors {
        if zero(&values) {
            moved.push((format!("M{n}"), String::new(), values));
        } else {
            log.motors.push((n, values));
        }
    }
    if log.total_a.as_deref().is_some_and(zero) {
        let values = log.total_a.take().unwrap_or_default();
        moved.push(("total".into(), String::new(), values));
    }
    for (role, _, values) in moved {
        let name = log.columns.remove(&role).unwrap_or(role.clone());
        log.motor_labels.retain(|n, _| format!("M{n}") != role);
        for info in log.column_info.iter_mut().filter(|c| c.header == name) {
            info.role = None;
        }
        dropped.push(format!("`{name}` ({role})"));
        log.extras.push((name, values));
    }
    if dropped.is_empty() {
        return Ok(());
    }
    if log.motors.is_empty() && log.total_a.is_none() {
        return Err(CsvError {
            line: header.line,
            column: None,
            column_name: None,
            message: format!(
                "every current column is 0 on every row ({}): nothing was measured (an ESC log with esc_count 0?)",
                dropped.join(", ")
            ),
            expected: "a current column with measured values (or a `columns` mapping to one)"
                .into(),
        });
    }
    warnings.push(format!(
        "current column(s) {} are 0 on every row (no sensor, or an ESC log with esc_count 0): dropped, kept as plain columns",
        dropped.join(", ")
    ));
    Ok(())
}

/// A set-point column's name that is not a current's (a current set-point is followed by
/// a current loop, as it should be).
fn is_setpoint(name: &str) -> bool {
    let mut setpoint = false;
    for w in words(name) {
        if SETPOINT_WORDS.contains(&w.as_str())
            || w.starts_with("desired")
            || w.starts_with("setpoint")
        {
            setpoint = true;
            continue;
        }
        if segment(&w).is_some_and(|ws| ws.contains(&Word::Current)) {
            return false;
        }
    }
    setpoint
}

/// Pearson r of the rows where both are finite; None when either is constant there.
fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let pairs: Vec<(f64, f64)> = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(x, y)| (*x, *y))
        .collect();
    if pairs.len() < 3 {
        return None;
    }
    let n = pairs.len() as f64;
    let (ma, mb) = (
        pairs.iter().map(|p| p.0).sum::<f64>() / n,
        pairs.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in &pairs {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

fn decivolts(log: &mut ParsedLog, warnings: &mut Vec<String>) {
    let Some(name) = log.columns.get("voltage").cloned() else {
        return;
    };
    let unitless = log
        .column_info
        .iter()
        .any(|c| c.header == name && c.unit.is_none());
    let Some(values) = log.voltage_v.as_mut() else {
        return;
    };
    if unitless && !values.is_empty() && values.iter().all(|v| DECIVOLT_RANGE.contains(v)) {
        values.iter_mut().for_each(|v| *v *= 0.1);
        warnings.push(format!(
            "the voltage column `{name}` gives no unit and reads 100 to 300: read as counts of 0.1 V (Kobuki's `battery`), no mobile robot battery being 100 V or more"
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn setpoint_names() {
        assert!(is_setpoint("DESIRED_SPEED"));
        assert!(is_setpoint("target_pos"));
        assert!(!is_setpoint("DESIRED_CURRENT"));
        assert!(!is_setpoint("speed"));
    }
}
