//! Stage 2, the header: which record holds the names (lines before it are a preamble),
//! how many header rows follow (a units row, short names), whether the file has none,
//! and then where its names come from: numpy.savetxt's `# ` header line or a `%` column
//! legend above headerless data. Decimal commas are decided here too.

use std::io::BufRead;

use super::detect::detect_role;
use super::numbers::{bad_date, parse_clock, parse_number};
use super::read::{Head, Record, Source, comment_text, modal};
use super::units::{is_names_row, is_units_row, split_unit};
use super::{CsvError, LogOptions, MAX_COLUMNS, Role};

/// The header as found.
#[derive(Debug, Clone, Default)]
pub(super) struct Header {
    /// The record of the names in the head (for headerless data: the first data record).
    pub pos: usize,
    /// Every header row as split (names, units, short names), in file order.
    pub rows: Vec<Vec<String>>,
    /// The name of each column (generated for a file without names).
    pub headers: Vec<String>,
    /// Names of the further header rows, by column.
    pub aliases: Vec<Vec<String>>,
    /// The line of each of `rows`.
    pub row_lines: Vec<u64>,
    /// The units row among `rows` after the names (0 = the second row), when there is one.
    pub units_row: Option<usize>,
    pub headerless: bool,
    /// The head record of the first data row.
    pub data_start: usize,
    /// The line of the names.
    pub line: u64,
    /// The line of the last header row (the names' line for a one-row header).
    pub last_line: u64,
    pub width: usize,
    pub decimal_comma: bool,
    /// Columns that are not data (pandas' unnamed index): not read.
    pub ignored: Vec<usize>,
}

impl Header {
    /// The first data records as text, for a preview.
    pub fn first_rows(&self, records: &[Record], n: usize) -> Vec<Vec<String>> {
        records[self.data_start.min(records.len())..]
            .iter()
            .take(n)
            .map(|r| {
                let mut f = r.fields.clone();
                f.truncate(self.width.max(1));
                f
            })
            .collect()
    }

    /// Whether `record` repeats the names (two logs joined in one file).
    pub fn repeats(&self, record: &Record) -> bool {
        !self.headerless
            && self
                .rows
                .first()
                .is_some_and(|names| record.trimmed() == *names)
    }
}

/// Whether a record reads as a data row: its first cell a number or a time stamp (a
/// date the calendar has not too, so that it is an error at its cell, not a footer).
pub(super) fn looks_like_data(record: &Record, decimal_comma: bool) -> bool {
    record.fields.first().is_some_and(|c| {
        parse_number(c, decimal_comma).is_some()
            || parse_clock(c).is_some()
            || bad_date(c).is_some()
    })
}

/// Finds the header among the head's records.
pub(super) fn find<R: BufRead>(
    head: &Head,
    source: &Source<R>,
    options: &LogOptions,
    warnings: &mut Vec<String>,
) -> Result<Header, CsvError> {
    let records = &head.records;
    let header_count = options.header_rows;
    // The data width is the most common among the first records; the header is the first
    // record of that width (records before it are a preamble). With `header_rows` given,
    // the header is the first record read.
    let pos = if header_count.is_some() || source.lvm_headers.is_some() {
        0
    } else {
        let widths: Vec<usize> = records.iter().map(Record::trimmed_width).collect();
        let data_width = modal(&widths).unwrap_or(0);
        let first = records
            .iter()
            .position(|r| r.trimmed_width() == data_width)
            .unwrap_or(0);
        names_above_a_mostly_empty_last_column(records, first, data_width)
    };
    if let Some((from, to)) = source.lvm_headers {
        warnings.push(format!(
            "lines {from}-{to}: the headers of a LabVIEW measurement file, skipped"
        ));
    }
    if pos > 0 {
        warnings.push(format!(
            "lines {}-{} before the header were skipped as a preamble",
            records[0].line,
            records[pos - 1].line
        ));
    }
    let mut first_row = records[pos].trimmed();
    // An LVM file's names end with `Comment`, a column the data rows leave out.
    if source.lvm_headers.is_some()
        && first_row.len() > 1
        && first_row
            .last()
            .is_some_and(|c| c.eq_ignore_ascii_case("Comment"))
    {
        first_row.pop();
    }
    // Decimal commas: a delimiter other than ',' and a comma in a data cell.
    let decimal_comma = source.delimiter != b','
        && records[pos..].iter().skip(1).any(|r| {
            r.fields
                .iter()
                .any(|c| c.contains(',') && parse_number(c, true).is_some())
        });
    let headerless = match header_count {
        Some(n) => n == 0,
        None => first_row
            .iter()
            .all(|c| parse_number(c, decimal_comma).is_some() || parse_clock(c).is_some()),
    };
    let mut header = Header {
        pos,
        headerless,
        decimal_comma,
        line: records[pos].line,
        last_line: records[pos].line,
        ..Header::default()
    };
    if headerless {
        names_of_headerless(&mut header, head, &first_row, options, warnings)?;
    } else {
        header_rows(&mut header, records, first_row, header_count)?;
    }
    header.width = header.headers.len();
    // Bounded work (issue 16): detection compares columns with each other, so its time
    // grows with the square of the column count (100 000 columns took 10 s).
    if header.width > MAX_COLUMNS {
        return Err(CsvError {
            line: header.line,
            column: Some(MAX_COLUMNS + 1),
            column_name: header
                .headers
                .get(MAX_COLUMNS)
                .cloned()
                .filter(|h| !h.is_empty()),
            message: format!(
                "the file has {} columns; at most {MAX_COLUMNS} are read",
                header.width
            ),
            expected: format!("at most {MAX_COLUMNS} columns"),
        });
    }
    pandas_index(&mut header, records, warnings);
    Ok(header)
}

/// The names, then (detected, or as many as `header_rows` says) a units row and rows of
/// further names.
fn header_rows(
    header: &mut Header,
    records: &[Record],
    first_row: Vec<String>,
    header_count: Option<usize>,
) -> Result<(), CsvError> {
    header.rows.push(first_row.clone());
    header.row_lines.push(header.line);
    let mut k = header.pos + 1;
    loop {
        let more = match header_count {
            Some(n) => header.rows.len() < n,
            None => header.rows.len() < 4,
        };
        if !more {
            break;
        }
        let Some(record) = records.get(k) else {
            if let Some(n) = header_count {
                return Err(CsvError {
                    line: records.last().map_or(1, |r| r.line),
                    column: None,
                    column_name: None,
                    message: format!(
                        "header_rows is {n} but the file has only {} line(s) before its end",
                        header.rows.len()
                    ),
                    expected: "header rows followed by data rows".into(),
                });
            }
            break;
        };
        let cells = record.trimmed();
        if header_count.is_none() && !(is_units_row(&cells) || is_names_row(&cells)) {
            break;
        }
        header.rows.push(cells);
        header.row_lines.push(record.line);
        header.last_line = record.line;
        k += 1;
    }
    header.data_start = header.pos + header.rows.len();
    header.headers = first_row;
    let width = header.headers.len();
    header.units_row = header.rows.iter().skip(1).position(|r| is_units_row(r));
    header.aliases = vec![Vec::new(); width];
    for (r, row) in header.rows.iter().enumerate().skip(1) {
        if Some(r - 1) == header.units_row {
            continue;
        }
        for (k, cell) in row.iter().enumerate().take(width) {
            if !cell.is_empty() && *cell != header.headers[k] {
                header.aliases[k].push(cell.clone());
            }
        }
    }
    Ok(())
}

/// A file whose first record is data: names from a comment above it (numpy.savetxt's
/// `# time m1 m2`, a `%` legend `% 1: time [s]` per column), else the assumed roles,
/// said so: column 1 the time in seconds, the others M1..Mn in amperes. A first column
/// that does not increase is no time: refused, with what to give instead.
fn names_of_headerless(
    header: &mut Header,
    head: &Head,
    first_row: &[String],
    options: &LogOptions,
    warnings: &mut Vec<String>,
) -> Result<(), CsvError> {
    header.data_start = header.pos;
    let width = first_row.len();
    let above: Vec<&Record> = head
        .comments
        .iter()
        .filter(|c| c.line < header.line)
        .collect();
    if options.header_rows.is_none()
        && let Some((names, from, to)) = names_from_comments(&above, width)
    {
        warnings.push(if from == to {
            format!("the column names are read from the comment on line {from} (numpy.savetxt's `# ` header)")
        } else {
            format!("the column names are read from the column legend in the comments, lines {from}-{to}")
        });
        header.headerless = false;
        header.rows.push(names.clone());
        header.row_lines.push(to);
        header.line = to;
        header.last_line = to;
        header.aliases = vec![Vec::new(); names.len()];
        header.headers = names;
        return Ok(());
    }
    let records = &head.records[header.pos..];
    let first_column: Vec<Option<f64>> = records
        .iter()
        .map(|r| {
            r.fields
                .first()
                .and_then(|c| parse_number(c, header.decimal_comma).or_else(|| parse_clock(c)))
        })
        .collect();
    let increasing = first_column
        .windows(2)
        .all(|w| matches!(w, [Some(a), Some(b)] if b > a));
    if !increasing && options.sample_hz.is_some() {
        warnings.push(format!(
            "the file has no header row: columns 1-{width} are read as M1..M{width} in amperes, at the rate sample_hz gives"
        ));
        header.headers = (1..=width).map(|k| format!("M{k}")).collect();
        header.aliases = vec![Vec::new(); width];
        return Ok(());
    }
    if !increasing {
        let at = first_column
            .windows(2)
            .position(|w| !matches!(w, [Some(a), Some(b)] if b > a))
            .map_or(header.line, |k| records[k + 1].line);
        return Err(CsvError {
            line: at,
            column: Some(1),
            column_name: None,
            message: "the file has no header row, and its column 1 does not increase: it is no time column".into(),
            expected: "a header row naming the columns (then `columns` maps roles to names), or `sample_hz` for a file whose columns are all currents".into(),
        });
    }
    warnings.push(format!(
        "the file has no header row: column 1 is read as time in seconds, {} (add a header row, or a `# ` comment line of names above the data, to say otherwise)",
        if width > 1 {
            format!("columns 2-{width} as M1..M{} in amperes", width - 1)
        } else {
            "and there is no other column".to_string()
        }
    ));
    header.headers = (0..width)
        .map(|k| {
            if k == 0 {
                "time".into()
            } else {
                format!("M{k}")
            }
        })
        .collect();
    header.aliases = vec![Vec::new(); width];
    Ok(())
}

/// Column names from comments above headerless data: the last comment split into
/// exactly `width` names, one of them a time (numpy.savetxt writes `# ` and the header
/// given), or a legend
/// of `width` comments numbered 1..width (`% 1: time [s]`, `# column 2 - I1 (A)`).
/// Returns the names and the lines they came from.
fn names_from_comments(comments: &[&Record], width: usize) -> Option<(Vec<String>, u64, u64)> {
    let strip = |r: &Record| -> Vec<String> {
        let mut fields = r.fields.clone();
        if let Some(rest) = comment_text(&r.fields) {
            fields[0] = rest.trim().to_string();
        }
        if fields.first().is_some_and(String::is_empty) {
            fields.remove(0);
        }
        while fields.last().is_some_and(String::is_empty) {
            fields.pop();
        }
        fields
    };
    let is_name = |c: &String| !c.is_empty() && parse_number(c, true).is_none();
    if let Some(last) = comments.last() {
        let names = strip(last);
        // One of them must name the time, or it is a remark that splits as wide as the data.
        let names_time = names.iter().any(|n| {
            let (name, unit) = split_unit(n);
            matches!(detect_role(&name, unit.as_deref()), Some((Role::Time, _)))
        });
        if names.len() == width && width >= 2 && names.iter().all(is_name) && names_time {
            return Some((names, last.line, last.line));
        }
    }
    // A legend: one numbered comment per column.
    let mut names: Vec<Option<String>> = vec![None; width];
    let mut lines = Vec::new();
    for c in comments {
        let text = strip(c).join(",");
        let t = text.trim();
        let t = t
            .strip_prefix("column")
            .or_else(|| t.strip_prefix("Column"))
            .or_else(|| t.strip_prefix("col"))
            .or_else(|| t.strip_prefix("Col"))
            .unwrap_or(t)
            .trim_start();
        let digits: String = t.chars().take_while(char::is_ascii_digit).collect();
        let Ok(n) = digits.parse::<usize>() else {
            continue;
        };
        let rest = t[digits.len()..].trim_start();
        let Some(rest) = rest.strip_prefix([':', '.', ')', '-', '=']) else {
            continue;
        };
        let name = rest.trim();
        if (1..=width).contains(&n) && names[n - 1].is_none() && !name.is_empty() {
            names[n - 1] = Some(name.to_string());
            lines.push(c.line);
        }
    }
    let names: Vec<String> = names.into_iter().collect::<Option<_>>()?;
    Some((names, *lines.iter().min()?, *lines.iter().max()?))
}

/// pandas' `to_csv` writes its index as a first column with an empty name and the values
/// 0, 1, 2, …: that column is no data, and is not read.
fn pandas_index(header: &mut Header, records: &[Record], warnings: &mut Vec<String>) {
    let name = header.headers.first().map(|h| h.trim()).unwrap_or("x");
    if header.headerless || !(name.is_empty() || name == "Unnamed: 0") || header.width < 2 {
        return;
    }
    let data = &records[header.data_start.min(records.len())..];
    let counts = !data.is_empty()
        && data.iter().enumerate().all(|(k, r)| {
            r.fields
                .first()
                .is_some_and(|c| c.parse::<u64>().ok() == Some(k as u64))
        });
    if counts {
        header.ignored.push(0);
        warnings.push("column 1 has no name and counts 0, 1, 2, …: pandas' index, not read".into());
    }
}

/// The header record when the data's last column is mostly empty (PlotJuggler's sparse
/// topics, a notes column filled once): the data rows then mostly end in an empty cell,
/// their width without it is the most common, and the header and the rows whose last cell
/// is filled are one wider. Walking back from `first` (the first record of the common
/// width) over data rows at most one wider, a names row exactly as wide as the rows are
/// written (empty cells included) is the header; otherwise `first` stays.
fn names_above_a_mostly_empty_last_column(
    records: &[Record],
    first: usize,
    data_width: usize,
) -> usize {
    let Some(first_record) = records.get(first) else {
        return first;
    };
    let full = first_record.fields.len();
    if full != data_width + 1 {
        return first;
    }
    let mut k = first;
    while k > 0 {
        let record = &records[k - 1];
        if record.fields.len() != full {
            break;
        }
        if !looks_like_data(record, false) {
            return if is_names_row(&record.fields) {
                k - 1
            } else {
                first
            };
        }
        k -= 1;
    }
    first
}
