//! Stage 7, missing samples. An asynchronous log (ODrive's tools polling one device per
//! row, a logger writing each channel when it changes) leaves most cells of a row empty
//! or `NaN`: such a cell is a missing sample of that channel, not a bad file. Each
//! current channel is put on the log's time base by the rule of MODEL.md 7 for series at
//! their own rates: linear interpolation between the channel's own samples, within its
//! own span only. Rows before the last channel's first sample or after the first
//! channel's last sample (outside a channel's span) are dropped, so that every current
//! is measured, not extrapolated, on every row kept. Each is said in a warning; only a
//! channel with no finite sample at all is refused. (The voltage, a slow channel, is held
//! at its last value instead, `rows::Table::into_log`.)

use super::header::Header;
use super::rows::Table;
use super::{CsvError, Role};

/// At most this many channels are named one by one in the warning.
const LISTED_CHANNELS: usize = 8;

pub(super) fn fill(
    table: &mut Table,
    header: &Header,
    warnings: &mut Vec<String>,
) -> Result<(), CsvError> {
    let currents: Vec<usize> = (0..table.columns.len())
        .filter(|&c| matches!(table.columns[c].role, Role::Motor(_) | Role::Total))
        .collect();
    let rows = table.time().len();
    let mut first_common = 0usize;
    let mut last_common = rows.saturating_sub(1);
    let mut missing: Vec<(usize, usize)> = Vec::new();
    for &c in &currents {
        let values = &table.data[c];
        let column = &table.columns[c];
        let (Some(first), Some(last)) = (
            values.iter().position(|v| v.is_finite()),
            values.iter().rposition(|v| v.is_finite()),
        ) else {
            return Err(CsvError {
                line: header.line,
                column: Some(column.index + 1),
                column_name: Some(column.header.clone()).filter(|h| !h.is_empty()),
                message: format!(
                    "column {} (`{}`), read as {}, has no sample: every cell is empty or NaN",
                    column.index + 1,
                    column.header,
                    column.role.name()
                ),
                expected: "at least one number in each current column (or a `columns` mapping without this one)".into(),
            });
        };
        first_common = first_common.max(first);
        last_common = last_common.min(last);
        if values.iter().any(|v| v.is_nan()) {
            missing.push((c, 0));
        }
    }
    if missing.is_empty() {
        return Ok(());
    }
    for (c, count) in missing.iter_mut() {
        *count = table.data[*c][first_common..=last_common.max(first_common)]
            .iter()
            .filter(|v| v.is_nan())
            .count();
    }
    if first_common >= last_common {
        let (c, _) = missing[0];
        return Err(CsvError {
            line: header.line,
            column: Some(table.columns[c].index + 1),
            column_name: Some(table.columns[c].header.clone()).filter(|h| !h.is_empty()),
            message: "the current channels' samples do not overlap in time: no two rows lie within every channel's span".into(),
            expected: "current channels logged over a common stretch of time".into(),
        });
    }
    let dropped = rows - (last_common - first_common + 1);
    let (first_line, last_line) = (table.lines[0], table.lines[rows - 1]);
    // Counted within the rows kept (those outside a span are dropped, not filled).
    let filled_total: usize = missing
        .iter()
        .map(|&(c, _)| {
            table.data[c][first_common..=last_common]
                .iter()
                .filter(|v| v.is_nan())
                .count()
        })
        .sum();
    let t = table.time().to_vec();
    for &(c, _) in &missing {
        interpolate(&t, &mut table.data[c]);
    }
    table.keep_rows(first_common..last_common + 1);
    missing.retain(|&(_, n)| n > 0);
    let named: Vec<String> = missing
        .iter()
        .take(LISTED_CHANNELS)
        .map(|&(c, n)| format!("`{}` {n}", table.columns[c].header))
        .collect();
    let more = missing.len().saturating_sub(LISTED_CHANNELS);
    warnings.push(format!(
        "missing samples (empty or NaN cells, an asynchronous log) in {} current column(s){}{}; {filled_total} filled by linear interpolation between each channel's own samples (MODEL.md 7){}",
        missing.len(),
        if named.is_empty() { String::new() } else { format!(": {}", named.join(", ")) },
        if more > 0 { format!(" and {more} more") } else { String::new() },
        if dropped > 0 {
            format!(
                "; {dropped} row(s) outside a channel's own span dropped (of lines {first_line}-{last_line})"
            )
        } else {
            String::new()
        }
    ));
    Ok(())
}

/// Fills the NaNs of `values` between finite ones linearly in `t`; those before the first
/// or after the last finite value stay (their rows are cut). Returns how many were filled.
fn interpolate(t: &[f64], values: &mut [f64]) -> usize {
    let mut filled = 0;
    let mut last_known: Option<usize> = None;
    let mut k = 0;
    while k < values.len() {
        if values[k].is_finite() {
            last_known = Some(k);
            k += 1;
            continue;
        }
        let next = (k..values.len()).find(|&j| values[j].is_finite());
        match (last_known, next) {
            (Some(a), Some(b)) => {
                for j in k..b {
                    let w = (t[j] - t[a]) / (t[b] - t[a]);
                    values[j] = values[a] + w * (values[b] - values[a]);
                    filled += 1;
                }
                k = b;
            }
            // Before the first sample or after the last: left for the cut to the span.
            (None, Some(b)) => k = b,
            (_, None) => break,
        }
    }
    filled
}

#[cfg(test)]
mod tests {
    use super::interpolate;

    #[test]
    fn interpolation_is_linear_in_time() {
        let t = [0.0, 1.0, 3.0, 4.0];
        let mut v = [0.0, f64::NAN, f64::NAN, 8.0];
        assert_eq!(interpolate(&t, &mut v), 2);
        assert_eq!(v, [0.0, 2.0, 6.0, 8.0]);
        let mut v = [f64::NAN, 1.0, f64::NAN, 3.0, f64::NAN];
        assert_eq!(interpolate(&[0.0, 1.0, 2.0, 3.0, 4.0], &mut v), 1);
        assert!(v[0].is_nan() && v[4].is_nan());
        assert_eq!(v[1..4], [1.0, 2.0, 3.0]);
    }
}
