//! Measured current logs (MODEL.md section 7): a streaming reader for the CSV files
//! people really have. Header names with units (`time_s`, `t [ms]`, `I1 [mA]`, `M3 (A)`,
//! `current_total`), comma, semicolon, tab or space delimiters, decimal commas, a UTF-8
//! BOM, CRLF, quoted fields (which may hold delimiters and line breaks), trailing empty
//! columns and trailing delimiters, comment lines (`#`, `//`, `% `), a preamble before
//! the header, numpy.savetxt's `# ` header line, `%` column legends, pandas' unnamed
//! index column, `hh:mm:ss.fff` time stamps and calendar dates, files without a header
//! row, several header rows (names, a units row such as `ms;m/s;A`, short names), and
//! asynchronous logs whose channels are sampled by turns (`NaN` or empty cells).
//!
//! Detection never lies (MODEL.md 7): a column whose unit is not a current, or whose name
//! says set-point, speed, position, ticks, …, is never a current; the other numeric columns
//! are kept as they are (`ParsedLog::extras`) so a run can take its motion from them.
//!
//! The stages, one module each: [`read`] (records by the `csv` crate, with the physical
//! line of every record, comments, blank lines, the delimiter), [`header`] (where the
//! header is, its rows, legends), [`units`], [`roles`] (detection by [`detect`] and
//! [`words`], then the `columns` mapping), [`rows`] (the cells as numbers, time order,
//! footers), [`time_unit`] (the one decision of the time unit, and the gaps),
//! [`missing`] (samples a channel lacks) and [`plausible`] (what a current cannot be).
//! Only the parsed columns are kept (8 bytes a cell).

mod detect;
mod header;
mod missing;
mod numbers;
mod plausible;
mod read;
mod roles;
mod rows;
mod time_unit;
mod typed;
mod types;
mod units;
mod words;

use std::io::BufRead;

pub use typed::{TypedTable, parse_table, preview_table};
pub use types::{ColumnInfo, CsvError, CurrentUnit, LogOptions, ParsedLog, Role, TimeUnit};

/// At most this many warnings are listed one by one; the rest are counted.
const MAX_LISTED_WARNINGS: usize = 20;
/// Most columns a log may have (a lab logger writes tens).
pub const MAX_COLUMNS: usize = 1024;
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

/// [`parse_records`], after a look at the line ends: a file whose first block has
/// carriage returns and no line feed ends its lines with CR alone (an old Mac's "CSV
/// (Macintosh)" from Excel), and is read with each CR as a line end.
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
        let mut log = parse_records(
            std::io::BufReader::new(read::CrAsLineFeed(reader)),
            options,
            lenient,
        )?;
        log.warnings.insert(
            0,
            "the lines end with CR alone (an old Mac's CSV): read as lines".into(),
        );
        return Ok(log);
    }
    parse_records(reader, options, lenient)
}

/// The stages in order; each adds its warnings.
fn parse_records(
    reader: impl BufRead,
    options: &LogOptions,
    lenient: bool,
) -> Result<ParsedLog, CsvError> {
    let mut source = read::Source::open(reader, options)?;
    let head = source.head(options)?;
    let mut warnings = Vec::new();
    let header = header::find(&head, &source, options, &mut warnings)?;
    let first_rows = header.first_rows(&head.records, FIRST_ROWS);
    let mapped = Mapped::new(
        header,
        options,
        source.delimiter as char,
        first_rows,
        warnings,
    )?;
    if let Some(e) = mapped.assigned.unmapped.clone() {
        return mapped.unmapped(e, lenient);
    }
    let plan = rows::Plan::new(&mapped.header, &mapped.units, &mapped.assigned, options);
    let table = rows::read_all(&mut source, &head, &mapped.header, plan)?;
    let mut mapped = mapped;
    source.finish_warnings(&mut mapped.warnings);
    mapped.finish(table, options)
}

/// A table with its header, units and roles: what every format's reader gives the
/// stages after the rows (CSV text here, a decoded bag's series in [`typed`]).
struct Mapped {
    header: header::Header,
    units: units::Units,
    assigned: roles::Assigned,
    column_info: Vec<ColumnInfo>,
    first_rows: Vec<Vec<String>>,
    delimiter: char,
    warnings: Vec<String>,
}

impl Mapped {
    /// Units and roles of the header's columns.
    fn new(
        header: header::Header,
        options: &LogOptions,
        delimiter: char,
        first_rows: Vec<Vec<String>>,
        mut warnings: Vec<String>,
    ) -> Result<Mapped, CsvError> {
        let units = units::of_columns(&header, &mut warnings);
        let assigned = roles::assign(&header, &units, options, &mut warnings)?;
        let column_info = roles::column_info(&header, &units, &assigned);
        Ok(Mapped {
            header,
            units,
            assigned,
            column_info,
            first_rows,
            delimiter,
            warnings,
        })
    }

    /// A log whose columns cannot be read (no time or no current): the error, or for a
    /// preview a log with no samples and the reason.
    fn unmapped(self, e: CsvError, lenient: bool) -> Result<ParsedLog, CsvError> {
        if !lenient {
            return Err(e);
        }
        Ok(ParsedLog {
            columns: self.assigned.column_map(&self.header),
            motor_labels: self.assigned.labels,
            delimiter: self.delimiter,
            decimal_comma: self.header.decimal_comma,
            warnings: self.warnings,
            header_rows: self.header.rows,
            column_info: self.column_info,
            first_rows: self.first_rows,
            unmapped: Some(e),
            ..ParsedLog::default()
        })
    }

    /// The stages after the rows: the time unit, missing samples, gaps, plausibility.
    fn finish(
        mut self,
        mut table: rows::Table,
        options: &LogOptions,
    ) -> Result<ParsedLog, CsvError> {
        let warnings = &mut self.warnings;
        table.warnings_into(warnings);
        let current_unit = options
            .current_unit
            .or_else(|| units::detected_current_unit(&self.assigned.roles, &self.units.kinds));
        let time =
            time_unit::decide_time_unit(&self.header, &self.units, &self.assigned, options, &table);
        table.scale_time(time.factor);
        warnings.extend(time.warning.clone());
        if table.clock {
            warnings.push("time stamps read as hh:mm:ss clock times or ISO 8601 date-times".into());
        }
        missing::fill(&mut table, &self.header, warnings)?;
        time_unit::warn_gaps(table.time(), warnings);
        if current_unit.is_none() {
            warnings.push(
                "the current columns give no unit: read as amperes (set current_unit to change)"
                    .into(),
            );
        }
        let mut log = ParsedLog {
            delimiter: self.delimiter,
            decimal_comma: self.header.decimal_comma,
            time_unit: time.unit,
            current_unit,
            header_rows: self.header.rows.clone(),
            column_info: self.column_info,
            motor_labels: self.assigned.labels,
            first_rows: self.first_rows,
            ..ParsedLog::default()
        };
        table.into_log(&self.header, &mut log, warnings);
        plausible::check(&mut log, &self.header, warnings)?;
        log.warnings = self.warnings;
        Ok(log)
    }
}

/// Line numbers as a warning lists them: the first few, then how many more.
fn listed(lines: &[u64]) -> String {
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
}
