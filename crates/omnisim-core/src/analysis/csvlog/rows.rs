//! Stage 5, rows: every data record's cells as numbers in the plan's columns, streamed.
//! The time is kept as written (its unit is decided after, by `time_unit`), currents and
//! voltage in A and V. A missing cell (empty or `NaN`) of a current is a missing sample
//! of that channel, kept as NaN for `missing`; a row with no time is skipped and counted.
//! Time must increase (a 32-bit counter's wrap is undone); a footer after the data is
//! skipped, a header repeated is two logs joined.

use std::io::BufRead;

use super::header::{Header, looks_like_data};
use super::numbers::{bad_date, is_missing, parse_clock, parse_number};
use super::read::{Head, Record, Source};
use super::roles::Assigned;
use super::units::{UnitKind, Units};
use super::{CsvError, LogOptions, ParsedLog, Role};

/// One column the log keeps under a role.
#[derive(Debug, Clone)]
pub(super) struct Column {
    pub role: Role,
    /// The column in the file (`usize::MAX` for a synthetic time).
    pub index: usize,
    pub header: String,
    /// Factor to A or V; 1 for the time (scaled after the time unit is decided).
    pub scale: f64,
    /// A time column without a time stamp per row: row k at k × this period, s.
    pub synthetic_period_s: Option<f64>,
}

/// What to read: the role columns and the extras.
pub(super) struct Plan {
    pub columns: Vec<Column>,
    pub extras: Vec<usize>,
}

impl Plan {
    pub fn new(header: &Header, units: &Units, assigned: &Assigned, options: &LogOptions) -> Plan {
        let mut columns: Vec<Column> = assigned
            .roles
            .iter()
            .map(|&(role, index)| {
                let kind = units.kinds[index];
                let scale = match role {
                    Role::Time => 1.0,
                    Role::Motor(_) | Role::Total => match (options.current_unit, kind) {
                        (Some(u), _) => u.amperes_per_count(),
                        (None, Some(UnitKind::Current(s))) => s,
                        (None, _) => 1.0,
                    },
                    Role::Voltage => match kind {
                        Some(UnitKind::Voltage(s)) => s,
                        _ => 1.0,
                    },
                };
                Column {
                    role,
                    index,
                    header: header.headers[index].clone(),
                    scale,
                    synthetic_period_s: None,
                }
            })
            .collect();
        if let Some(period) = assigned.synthetic_period_s {
            columns.insert(
                0,
                Column {
                    role: Role::Time,
                    index: usize::MAX,
                    header: String::new(),
                    scale: 1.0,
                    synthetic_period_s: Some(period),
                },
            );
        }
        let extras = (0..header.width)
            .filter(|k| !header.ignored.contains(k) && assigned.role_of(*k).is_none())
            .collect();
        Plan { columns, extras }
    }
}

/// Numbers for one kept column that is not a role; dropped at its first non-number.
pub(super) struct Extra {
    pub index: usize,
    pub values: Vec<f64>,
    pub bad: Option<(u64, String)>,
}

/// The columns as read.
pub(super) struct Table {
    pub columns: Vec<Column>,
    /// Values per column of `columns`, in order; NaN for a missing sample.
    pub data: Vec<Vec<f64>>,
    pub extras: Vec<Extra>,
    pub time_col: usize,
    /// The time column holds clock times or date-times (read as seconds).
    pub clock: bool,
    /// The line of each kept row.
    pub lines: Vec<u64>,
    time_missing: Vec<u64>,
    wrapped_lines: Vec<u64>,
    footer: Option<(u64, u64, CsvError)>,
    rows_seen: u64,
    width: usize,
    delimiter: u8,
    decimal_comma: bool,
    headers: Vec<String>,
}

/// Reads the head's data records and the rest of the file.
pub(super) fn read_all<R: BufRead>(
    source: &mut Source<R>,
    head: &Head,
    header: &Header,
    plan: Plan,
) -> Result<Table, CsvError> {
    let time_col = plan
        .columns
        .iter()
        .position(|c| c.role == Role::Time)
        .unwrap_or(0);
    let mut table = Table {
        data: vec![Vec::new(); plan.columns.len()],
        columns: plan.columns,
        extras: plan
            .extras
            .into_iter()
            .map(|index| Extra {
                index,
                values: Vec::new(),
                bad: None,
            })
            .collect(),
        time_col,
        clock: false,
        lines: Vec::new(),
        time_missing: Vec::new(),
        wrapped_lines: Vec::new(),
        footer: None,
        rows_seen: 0,
        width: header.width,
        delimiter: source.delimiter,
        decimal_comma: header.decimal_comma,
        headers: header.headers.clone(),
    };
    for record in &head.records[header.data_start.min(head.records.len())..] {
        table.handle(record, header)?;
    }
    while let Some((record, comment)) = source.next_record()? {
        if !comment {
            table.handle(&record, header)?;
        }
    }
    let first_data_line = header.last_line + 1;
    if table.data[time_col].is_empty() {
        return Err(CsvError {
            line: first_data_line,
            column: None,
            column_name: None,
            message: "the file has a header but no data rows".into(),
            expected: "at least two data rows".into(),
        });
    }
    if table.data[time_col].len() < 2 {
        return Err(CsvError {
            line: table.lines[0] + 1,
            column: None,
            column_name: None,
            message: "the file has only one data row".into(),
            expected: "at least two data rows".into(),
        });
    }
    Ok(table)
}

impl Table {
    /// A table of values already typed (a decoded bag's series on one time base): the
    /// plan's columns in A and V, NaN for a missing sample, the time in s; row k is on
    /// line k + 2 of the table as a CSV export writes it (the header is line 1). Rows
    /// must be in strictly increasing time, as the rows of a file.
    pub fn from_values(
        plan: Plan,
        header: &Header,
        time_s: &[f64],
        values: &[Vec<f64>],
    ) -> Result<Table, CsvError> {
        // Column 0 of the header is the time; value column k is header column k + 1.
        let value_of = |index: usize, row: usize| -> f64 {
            index
                .checked_sub(1)
                .and_then(|k| values.get(k))
                .and_then(|v| v.get(row))
                .copied()
                .filter(|v| v.is_finite())
                .unwrap_or(f64::NAN)
        };
        let time_col = plan
            .columns
            .iter()
            .position(|c| c.role == Role::Time)
            .unwrap_or(0);
        let mut data = Vec::with_capacity(plan.columns.len());
        for c in &plan.columns {
            data.push(match (c.role, c.synthetic_period_s) {
                (Role::Time, Some(period)) => {
                    (0..time_s.len()).map(|k| k as f64 * period).collect()
                }
                (Role::Time, None) if c.index == 0 => time_s.to_vec(),
                _ => (0..time_s.len())
                    .map(|k| value_of(c.index, k) * c.scale)
                    .collect(),
            });
        }
        let extras = plan
            .extras
            .into_iter()
            .map(|index| Extra {
                index,
                values: (0..time_s.len()).map(|k| value_of(index, k)).collect(),
                bad: None,
            })
            .collect();
        let lines: Vec<u64> = (0..time_s.len() as u64).map(|k| k + 2).collect();
        let t = &data[time_col];
        if let Some(k) = t
            .windows(2)
            .position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(CsvError {
                line: lines[k + 1],
                column: Some(1),
                column_name: header.headers.first().cloned(),
                message: format!("time {} does not increase from {}", t[k + 1], t[k]),
                expected: "strictly increasing time stamps".into(),
            });
        }
        if t.len() < 2 {
            return Err(CsvError {
                line: 2 + t.len() as u64,
                column: None,
                column_name: None,
                message: format!("the table has {} row(s)", t.len()),
                expected: "at least two data rows".into(),
            });
        }
        Ok(Table {
            columns: plan.columns,
            data,
            extras,
            time_col,
            clock: false,
            lines,
            time_missing: Vec::new(),
            wrapped_lines: Vec::new(),
            footer: None,
            rows_seen: time_s.len() as u64,
            width: header.width,
            delimiter: b',',
            decimal_comma: false,
            headers: header.headers.clone(),
        })
    }

    /// The time stamps (in seconds once `scale_time` ran).
    pub fn time(&self) -> &[f64] {
        &self.data[self.time_col]
    }

    pub fn scale_time(&mut self, factor: f64) {
        if factor != 1.0 {
            self.data[self.time_col]
                .iter_mut()
                .for_each(|v| *v *= factor);
        }
    }

    /// Keeps the rows in `range` only (of every column and extra).
    pub fn keep_rows(&mut self, range: std::ops::Range<usize>) {
        for column in self.data.iter_mut() {
            column.truncate(range.end);
            column.drain(..range.start);
        }
        for x in self.extras.iter_mut().filter(|x| x.bad.is_none()) {
            x.values.truncate(range.end);
            x.values.drain(..range.start);
        }
        self.lines.truncate(range.end);
        self.lines.drain(..range.start);
    }

    /// A record after the data that is not data starts a footer (`Mean,…`, `End of
    /// data`), skipped with a warning; a data record after a footer makes the footer's
    /// first line the error it was.
    fn handle(&mut self, record: &Record, header: &Header) -> Result<(), CsvError> {
        let is_data = looks_like_data(record, self.decimal_comma);
        if let Some((_, last, _)) = &mut self.footer {
            if is_data {
                return Err(self.footer.take().map(|(_, _, e)| e).expect("a footer"));
            }
            *last = record.line;
            return Ok(());
        }
        let before = self.data.first().map_or(0, Vec::len);
        match self.read_row(record) {
            Err(e) if before >= 2 && !is_data => {
                for column in self.data.iter_mut() {
                    column.truncate(before);
                }
                for x in self.extras.iter_mut() {
                    x.values.truncate(before);
                }
                self.lines.truncate(before);
                let e = if header.repeats(record) {
                    CsvError {
                        line: record.line,
                        column: None,
                        column_name: None,
                        message: "the header repeats here: two logs joined in one file?".into(),
                        expected: "one log per file (upload each alone)".into(),
                    }
                } else {
                    e
                };
                self.footer = Some((record.line, record.line, e));
                Ok(())
            }
            other => other,
        }
    }

    fn cell_error(
        &self,
        record: &Record,
        index: usize,
        message: String,
        expected: &str,
    ) -> CsvError {
        CsvError {
            line: record.line_of(index),
            column: Some(index + 1),
            column_name: self.headers.get(index).cloned().filter(|h| !h.is_empty()),
            message,
            expected: expected.into(),
        }
    }

    fn read_row(&mut self, record: &Record) -> Result<(), CsvError> {
        let mut n = record.fields.len();
        while n > self.width && record.fields[n - 1].is_empty() {
            n -= 1;
        }
        if n != self.width {
            return Err(CsvError {
                line: record.line,
                column: Some(n.min(self.width) + 1),
                column_name: None,
                message: format!("the row has {n} fields where the header has {}", self.width),
                expected: format!(
                    "{} fields separated by `{}`",
                    self.width, self.delimiter as char
                ),
            });
        }
        let row = &record.fields;
        // Every data row takes its time slot of a fixed-rate file, a skipped one too.
        let row_number = self.rows_seen;
        self.rows_seen += 1;
        let time = match self.columns[self.time_col].synthetic_period_s {
            Some(period) => row_number as f64 * period,
            None => {
                let index = self.columns[self.time_col].index;
                if is_missing(&row[index]) {
                    self.time_missing.push(record.line);
                    return Ok(());
                }
                self.time_of(record, index)?
            }
        };
        let mut values = Vec::with_capacity(self.columns.len());
        for (ci, c) in self.columns.iter().enumerate() {
            if ci == self.time_col {
                values.push(time);
                continue;
            }
            let cell = &row[c.index];
            if is_missing(cell) {
                values.push(f64::NAN);
                continue;
            }
            match parse_number(cell, self.decimal_comma) {
                Some(v) => values.push(v * c.scale),
                None => {
                    let what = if ["inf", "-inf", "+inf", "infinity", "-infinity"]
                        .contains(&cell.to_ascii_lowercase().as_str())
                    {
                        format!("`{cell}` is not a finite number")
                    } else {
                        format!("`{cell}` is not a number")
                    };
                    return Err(self.cell_error(
                        record,
                        c.index,
                        what,
                        "a finite number (or an empty or NaN cell for a missing sample)",
                    ));
                }
            }
        }
        let t = self.unwrapped(time, record.line);
        values[self.time_col] = t;
        if let Some(&prev) = self.data[self.time_col].last()
            && t <= prev
        {
            let index = self.columns[self.time_col].index.min(self.width - 1);
            return Err(self.cell_error(
                record,
                index,
                format!(
                    "time {t} {} the previous {prev}",
                    if t == prev {
                        "repeats"
                    } else {
                        "goes back from"
                    }
                ),
                "strictly increasing time stamps",
            ));
        }
        for (column, v) in self.data.iter_mut().zip(values) {
            column.push(v);
        }
        for x in self.extras.iter_mut().filter(|x| x.bad.is_none()) {
            let cell = &row[x.index];
            if is_missing(cell) {
                x.values.push(f64::NAN);
            } else if let Some(v) = parse_number(cell, self.decimal_comma) {
                x.values.push(v);
            } else {
                x.bad = Some((record.line_of(x.index), cell.clone()));
                x.values = Vec::new();
            }
        }
        self.lines.push(record.line);
        Ok(())
    }

    /// A time cell as a number as written, or a clock time / date-time in seconds.
    fn time_of(&mut self, record: &Record, index: usize) -> Result<f64, CsvError> {
        let cell = &record.fields[index];
        if !self.clock
            && let Some(v) = parse_number(cell, self.decimal_comma)
        {
            return Ok(v);
        }
        if let Some(v) = parse_clock(cell) {
            self.clock = true;
            return Ok(v);
        }
        let message = match bad_date(cell) {
            Some(why) => format!("`{cell}` is not a time: {why}"),
            None => format!("`{cell}` is not a time"),
        };
        Err(self.cell_error(
            record,
            index,
            message,
            "a finite number (or hh:mm:ss.fff, or an ISO 8601 date-time of a real date)",
        ))
    }

    /// A 32-bit counter that wrapped (an Arduino's `micros()` every 71.6 min, `millis()`
    /// every 49.7 days): from the top tenth of its range to the bottom tenth, in counts.
    fn unwrapped(&mut self, raw: f64, line: u64) -> f64 {
        let offset = self.wrapped_lines.len() as f64 * 4_294_967_296.0;
        let t = raw + offset;
        let wrap = 4_294_967_296.0;
        if let Some(&prev) = self.data[self.time_col].last()
            && t <= prev
            && !self.clock
            && prev - offset >= 0.9 * wrap
            && (0.0..0.1 * wrap).contains(&raw)
        {
            self.wrapped_lines.push(line);
            return t + wrap;
        }
        t
    }

    /// The warnings of this stage: wraps, a footer, rows without a time.
    pub fn warnings_into(&self, warnings: &mut Vec<String>) {
        if !self.wrapped_lines.is_empty() {
            warnings.push(format!(
                "the time counter wrapped around at 2^32 (a micros() or millis() overflow) {} time(s), first on line {}: unwrapped",
                self.wrapped_lines.len(),
                self.wrapped_lines[0]
            ));
        }
        if let Some((first, last, _)) = &self.footer {
            warnings.push(if first == last {
                format!("line {first} after the data is not data (a footer): skipped")
            } else {
                format!("lines {first}-{last} after the data are not data (a footer): skipped")
            });
        }
        if !self.time_missing.is_empty() {
            warnings.push(format!(
                "{} row(s) with no time (an empty or NaN cell) skipped: line {}",
                self.time_missing.len(),
                super::listed(&self.time_missing)
            ));
        }
    }

    /// The table into the log's series (the voltage's missing samples held).
    pub fn into_log(self, header: &Header, log: &mut ParsedLog, warnings: &mut Vec<String>) {
        for x in &self.extras {
            if let Some((line, cell)) = &x.bad {
                warnings.push(format!(
                    "column {} (`{}`) is not kept: `{cell}` on line {line} is not a number",
                    x.index + 1,
                    header.headers[x.index]
                ));
                log.column_info[x.index].role = None;
            }
        }
        log.extras = self
            .extras
            .into_iter()
            .filter(|x| x.bad.is_none())
            .map(|x| (header.headers[x.index].clone(), x.values))
            .collect();
        for (c, mut values) in self.columns.iter().zip(self.data) {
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
                        warnings.push(format!(
                            "{held} empty cell(s) of the voltage column `{}` held at the value before (the first ones at the first value): a voltage logged less often than the currents",
                            c.header
                        ));
                    }
                    if values.iter().all(|v| v.is_finite()) {
                        log.voltage_v = Some(values);
                    } else {
                        log.columns.remove("voltage");
                        warnings.push(format!(
                            "the voltage column `{}` has no value: not kept",
                            c.header
                        ));
                    }
                }
            }
        }
    }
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
