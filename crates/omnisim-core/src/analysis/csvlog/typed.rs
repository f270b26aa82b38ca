//! A table already typed, for the formats that are not CSV text (issue 25 item 7): a
//! decoded ROS bag, MCAP, ULog or JSON log on one time base
//! (`logformats::bridge`) goes through the same stages as a CSV file after its rows
//! (units and roles from the series names, the `columns` mapping, missing samples,
//! plausibility), so a bag and its CSV export give the same experiment, without the
//! table being printed as text and parsed again.

use super::header::Header;
use super::{CsvError, FIRST_ROWS, LogOptions, Mapped, ParsedLog, rows};

/// Series on one time base: the time in s, each column's values (NaN for no sample).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TypedTable {
    /// The time column's name (the key of `columns["time"]`).
    pub time_header: String,
    pub time_s: Vec<f64>,
    /// Column names (a bag's series names), in table order.
    pub headers: Vec<String>,
    /// One vector per header, as long as `time_s`.
    pub columns: Vec<Vec<f64>>,
}

/// Reads a typed table as [`super::parse_log`] reads a CSV file.
pub fn parse_table(table: &TypedTable, options: &LogOptions) -> Result<ParsedLog, CsvError> {
    read(table, options, false)
}

/// [`parse_table`] for a preview (see [`super::preview_log`]).
pub fn preview_table(table: &TypedTable, options: &LogOptions) -> Result<ParsedLog, CsvError> {
    read(table, options, true)
}

fn read(table: &TypedTable, options: &LogOptions, lenient: bool) -> Result<ParsedLog, CsvError> {
    if let Some((k, _)) = table
        .columns
        .iter()
        .enumerate()
        .find(|(_, c)| c.len() != table.time_s.len())
    {
        return Err(CsvError {
            line: 1,
            column: Some(k + 2),
            column_name: table.headers.get(k).cloned(),
            message: "the column is not as long as the time column".into(),
            expected: "one value per time stamp".into(),
        });
    }
    let names: Vec<String> = std::iter::once(table.time_header.clone())
        .chain(table.headers.iter().cloned())
        .collect();
    let width = names.len();
    let header = Header {
        rows: vec![names.clone()],
        row_lines: vec![1],
        aliases: vec![Vec::new(); width],
        headers: names,
        data_start: 0,
        line: 1,
        last_line: 1,
        width,
        ..Header::default()
    };
    let cell = |v: f64| {
        if v.is_finite() {
            format!("{v}")
        } else {
            String::new()
        }
    };
    let first_rows = (0..table.time_s.len().min(FIRST_ROWS))
        .map(|k| {
            std::iter::once(cell(table.time_s[k]))
                .chain(table.columns.iter().map(|c| cell(c[k])))
                .collect()
        })
        .collect();
    let mapped = Mapped::new(header, options, ',', first_rows, Vec::new())?;
    if let Some(e) = mapped.assigned.unmapped.clone() {
        return mapped.unmapped(e, lenient);
    }
    let plan = rows::Plan::new(&mapped.header, &mapped.units, &mapped.assigned, options);
    let rows = rows::Table::from_values(plan, &mapped.header, &table.time_s, &table.columns)?;
    mapped.finish(rows, options)
}
