//! Stage 1, read: the file as records by the `csv` crate (RFC 4180 quoting: a quoted
//! field may hold delimiters and line breaks), each with the physical line it starts on,
//! so that every error names the line an editor shows. Skipped lines, a LabVIEW file
//! header, comment and blank lines are taken off here; the delimiter is sniffed from the
//! first lines.

use std::io::{BufRead, Chain, Cursor, Read};

use super::{CsvError, LogOptions};

/// One record of the file: its fields, trimmed, and where it is.
#[derive(Debug, Clone, Default)]
pub(super) struct Record {
    /// The physical line the record starts on, 1-based.
    pub line: u64,
    pub fields: Vec<String>,
    /// Line breaks inside each field (quoted); empty when the record is one line.
    pub breaks: Vec<u32>,
}

impl Record {
    /// The physical line field `k` starts on.
    pub fn line_of(&self, k: usize) -> u64 {
        self.line
            + self
                .breaks
                .iter()
                .take(k)
                .map(|&b| u64::from(b))
                .sum::<u64>()
    }

    /// Trailing empty fields dropped (a trailing delimiter, empty columns), one kept.
    pub fn trimmed_width(&self) -> usize {
        let mut n = self.fields.len();
        while n > 1 && self.fields[n - 1].is_empty() {
            n -= 1;
        }
        n
    }

    /// The fields without the trailing empty ones.
    pub fn trimmed(&self) -> Vec<String> {
        self.fields[..self.trimmed_width()].to_vec()
    }
}

/// A record as a comment (`#`, `//`, `% ` before the first field), or None. `%time` is
/// no comment: it is `rostopic echo -p`'s time header.
pub(super) fn comment_text(fields: &[String]) -> Option<&str> {
    let first = fields.first()?.as_str();
    if let Some(rest) = first.strip_prefix("//") {
        return Some(rest);
    }
    if let Some(rest) = first.strip_prefix('#') {
        return Some(rest);
    }
    let rest = first.strip_prefix('%')?;
    (rest.is_empty() || rest.starts_with(char::is_whitespace) || rest.starts_with('%'))
        .then_some(rest)
}

/// The records read before the data starts: enough for the header rows and ten data rows,
/// and the comment records among them (numpy's `# ` header, `%` legends).
pub(super) struct Head {
    pub records: Vec<Record>,
    pub comments: Vec<Record>,
    /// Comment and blank lines met (for the empty-file message).
    pub skipped: usize,
}

/// The file, record by record.
pub(super) struct Source<R: BufRead> {
    reader: csv::Reader<NoEmptyLines<Chain<Cursor<Vec<u8>>, R>>>,
    record: csv::ByteRecord,
    /// Lines taken off before the `csv` reader started (skip_rows, a LabVIEW header).
    line_offset: u64,
    /// The first line after the last record read.
    next_line: u64,
    seen_record: bool,
    pub delimiter: u8,
    pub skip: u64,
    pub blank_lines: Vec<u64>,
    pub first_windows_1252: Option<u64>,
    /// Lines of a LabVIEW measurement file's headers, skipped.
    pub lvm_headers: Option<(u64, u64)>,
}

/// Lines looked at to find the delimiter (and a LabVIEW header), at most this many bytes.
const PREFIX_LINES: usize = 64;
const PREFIX_BYTES: usize = 1 << 20;

fn io_error(e: std::io::Error, line: u64) -> CsvError {
    CsvError {
        line,
        column: None,
        column_name: None,
        message: format!("could not read the file: {e}"),
        expected: "a readable file".into(),
    }
}

impl<R: BufRead> Source<R> {
    /// Skips `skip_rows` lines and a LabVIEW header, sniffs the delimiter on the first
    /// lines, and starts the `csv` reader there.
    pub fn open(mut reader: R, options: &LogOptions) -> Result<Source<R>, CsvError> {
        let skip = options.skip_rows.unwrap_or(0) as u64;
        let mut line_offset = 0u64;
        let mut sink = Vec::new();
        while line_offset < skip {
            sink.clear();
            let n = reader
                .read_until(b'\n', &mut sink)
                .map_err(|e| io_error(e, line_offset + 1))?;
            if n == 0 {
                break;
            }
            line_offset += 1;
        }
        let wanted_lines = PREFIX_LINES + options.header_rows.unwrap_or(0).min(1000);
        let mut prefix = Vec::new();
        let mut lines = 0;
        while lines < wanted_lines && prefix.len() < PREFIX_BYTES {
            let n = reader
                .read_until(b'\n', &mut prefix)
                .map_err(|e| io_error(e, line_offset + lines as u64 + 1))?;
            if n == 0 {
                break;
            }
            lines += 1;
        }
        let mut lvm_headers = None;
        if options.header_rows.is_none()
            && let Some((cut, count)) = labview_header(&prefix)
        {
            lvm_headers = Some((line_offset + 1, line_offset + count));
            prefix.drain(..cut);
            line_offset += count;
        }
        let delimiter = sniff_delimiter(&prefix, options.header_rows.unwrap_or(0));
        let reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .delimiter(delimiter)
            .from_reader(NoEmptyLines::new(Cursor::new(prefix).chain(reader)));
        Ok(Source {
            reader,
            record: csv::ByteRecord::new(),
            line_offset,
            next_line: line_offset + 1,
            seen_record: false,
            delimiter,
            skip,
            blank_lines: Vec::new(),
            first_windows_1252: None,
            lvm_headers,
        })
    }

    /// The next record that is not blank, comments included (`Ok(Some((record, true)))`
    /// for a comment); None at the end.
    pub fn next_record(&mut self) -> Result<Option<(Record, bool)>, CsvError> {
        loop {
            let more = self
                .reader
                .read_byte_record(&mut self.record)
                .map_err(|e| match e.into_kind() {
                    csv::ErrorKind::Io(io) => io_error(io, self.next_line),
                    other => CsvError {
                        line: self.next_line,
                        column: None,
                        column_name: None,
                        message: format!("could not read the record: {other:?}"),
                        expected: "CSV records".into(),
                    },
                })?;
            let start = self
                .record
                .position()
                .map_or(self.next_line, |p| self.line_offset + p.line());
            self.next_line = self.line_offset + self.reader.position().line();
            if !more {
                return Ok(None);
            }
            let record = self.decode(start);
            if record.fields.iter().all(String::is_empty) {
                if self.seen_record {
                    self.blank_lines.push(start);
                }
                continue;
            }
            let comment = comment_text(&record.fields).is_some();
            if !comment {
                self.seen_record = true;
            }
            return Ok(Some((record, comment)));
        }
    }

    fn decode(&mut self, line: u64) -> Record {
        let mut fields = Vec::with_capacity(self.record.len());
        let mut breaks = Vec::new();
        for (k, raw) in self.record.iter().enumerate() {
            let n = raw.iter().filter(|&&b| b == b'\n').count() as u32;
            if n > 0 {
                breaks.resize(k, 0);
                breaks.push(n);
            }
            let mut text = match std::str::from_utf8(raw) {
                Ok(s) => s.to_string(),
                Err(_) => {
                    self.first_windows_1252.get_or_insert(line);
                    windows_1252(raw)
                }
            };
            if k == 0 && line == 1 && text.starts_with('\u{feff}') {
                text.drain(..'\u{feff}'.len_utf8());
            }
            let trimmed = text.trim();
            fields.push(if trimmed.len() == text.len() {
                text
            } else {
                trimmed.to_string()
            });
        }
        Record {
            line,
            fields,
            breaks,
        }
    }

    /// The first records: header rows and ten data rows (comments kept apart).
    pub fn head(&mut self, options: &LogOptions) -> Result<Head, CsvError> {
        let wanted = 12 + options.header_rows.unwrap_or(0).min(1000);
        let mut head = Head {
            records: Vec::new(),
            comments: Vec::new(),
            skipped: 0,
        };
        while head.records.len() < wanted {
            let Some((record, comment)) = self.next_record()? else {
                break;
            };
            if comment {
                head.skipped += 1;
                if head.comments.len() < 256 {
                    head.comments.push(record);
                }
                continue;
            }
            head.records.push(record);
        }
        head.skipped += self.blank_lines.len();
        if head.records.is_empty() {
            let last = self.next_line.saturating_sub(1).max(1);
            return Err(CsvError {
                line: (self.skip + 1).min(last),
                column: None,
                column_name: None,
                message: if head.skipped > 0
                    || self.skip > 0
                    || self.next_line > self.line_offset + 1
                {
                    "the file holds only blank, comment or skipped lines".into()
                } else {
                    "the file is empty".into()
                },
                expected: "a header row and data rows".into(),
            });
        }
        Ok(head)
    }

    /// The reader's own warnings: the skipped LabVIEW header, blank lines, the encoding.
    pub fn finish_warnings(&self, warnings: &mut Vec<String>) {
        if let Some(line) = self.first_windows_1252 {
            warnings.push(format!(
                "the file is not UTF-8 (line {line} is the first that is not): read as Windows-1252, as a European Excel saves CSV"
            ));
        }
        if !self.blank_lines.is_empty() {
            warnings.push(format!(
                "blank line(s) skipped: line {}",
                super::listed(&self.blank_lines)
            ));
        }
    }
}

/// A LabVIEW measurement file (`.lvm`) opens with a file header and a segment header,
/// each ended by `***End_of_Header***`; the column names follow (`X_Value`, the
/// channels, `Comment`). Returns the bytes and lines of both headers.
fn labview_header(prefix: &[u8]) -> Option<(usize, u64)> {
    let first_field = |line: &[u8]| {
        let text = String::from_utf8_lossy(line);
        text.split(['\t', ',', ';'])
            .next()
            .unwrap_or("")
            .trim()
            .to_string()
    };
    let mut lines = prefix.split_inclusive(|&b| b == b'\n');
    if first_field(lines.next()?) != "LabVIEW Measurement" {
        return None;
    }
    let mut cut = prefix.split_inclusive(|&b| b == b'\n').next()?.len();
    let mut count = 1;
    let mut markers = 0;
    for line in lines {
        let field = first_field(line);
        if field.eq_ignore_ascii_case("X_Value") || markers >= 2 {
            break;
        }
        if String::from_utf8_lossy(line)
            .trim_start()
            .starts_with("***End_of_Header***")
        {
            markers += 1;
        }
        cut += line.len();
        count += 1;
    }
    Some((cut, count))
}

/// Picks the delimiter that splits the first lines into the most consistent ≥ 2 fields
/// (a space only when no other splits them: numpy.savetxt's default).
fn sniff_delimiter(prefix: &[u8], header_rows: usize) -> u8 {
    let mut best = (b',', 0usize);
    for d in [b'\t', b';', b',', b' '] {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .delimiter(d)
            .from_reader(prefix);
        let mut counts = Vec::new();
        let mut record = csv::ByteRecord::new();
        while let Ok(true) = reader.read_byte_record(&mut record) {
            let fields: Vec<String> = record
                .iter()
                .map(|f| String::from_utf8_lossy(f).trim().to_string())
                .collect();
            if fields.iter().all(String::is_empty) || comment_text(&fields).is_some() {
                continue;
            }
            let mut n = fields.len();
            while n > 1 && fields[n - 1].is_empty() {
                n -= 1;
            }
            counts.push(n);
        }
        let counts = &counts[header_rows.min(counts.len().saturating_sub(1))..];
        let Some(width) = modal(counts) else {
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
pub(super) fn modal(counts: &[usize]) -> Option<usize> {
    counts
        .iter()
        .map(|&c| (counts.iter().filter(|&&d| d == c).count(), c))
        .max()
        .map(|(_, c)| c)
}

/// A reader that gives every carriage return as a line feed.
pub(super) struct CrAsLineFeed<R>(pub R);

impl<R: Read> Read for CrAsLineFeed<R> {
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

/// A reader that gives the `csv` reader lines it numbers as an editor does: CRLF as LF
/// (the `csv` reader would count the LF of a CRLF on the next record), and a space on
/// every empty line, so that it gives a (blank) record there instead of passing over the
/// line; every record's position is then the physical line it starts on.
pub(super) struct NoEmptyLines<R> {
    inner: R,
    at_line_start: bool,
    pending_cr: bool,
    pending: Vec<u8>,
    at: usize,
}

impl<R: Read> NoEmptyLines<R> {
    fn new(inner: R) -> Self {
        NoEmptyLines {
            inner,
            at_line_start: true,
            pending_cr: false,
            pending: Vec::new(),
            at: 0,
        }
    }

    fn push(&mut self, b: u8) {
        if self.pending_cr {
            self.pending_cr = false;
            if b == b'\n' {
                self.emit(b'\n');
                return;
            }
            self.emit(b'\r');
        }
        if b == b'\r' {
            self.pending_cr = true;
        } else {
            self.emit(b);
        }
    }

    /// Bytes that hold no line end.
    fn copy(&mut self, bytes: &[u8]) {
        if self.pending_cr {
            self.pending_cr = false;
            self.emit(b'\r');
        }
        self.pending.extend_from_slice(bytes);
        self.at_line_start = false;
    }

    fn emit(&mut self, b: u8) {
        if self.at_line_start && (b == b'\n' || b == b'\r') {
            self.pending.push(b' ');
        }
        self.pending.push(b);
        self.at_line_start = b == b'\n';
    }
}

impl<R: Read> Read for NoEmptyLines<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        while self.at == self.pending.len() {
            let mut chunk = vec![0u8; buf.len().clamp(1, 1 << 16)];
            let n = self.inner.read(&mut chunk)?;
            self.pending.clear();
            self.at = 0;
            if n == 0 {
                if !self.pending_cr {
                    return Ok(0);
                }
                self.pending_cr = false;
                self.emit(b'\r');
                break;
            }
            // Only line ends need a look; the bytes between are copied as they are.
            let mut from = 0;
            for (k, &b) in chunk[..n].iter().enumerate() {
                if b == b'\n' || b == b'\r' {
                    if k > from {
                        self.copy(&chunk[from..k]);
                    }
                    self.push(b);
                    from = k + 1;
                }
            }
            if n > from {
                self.copy(&chunk[from..n]);
            }
        }
        let n = buf.len().min(self.pending.len() - self.at);
        buf[..n].copy_from_slice(&self.pending[self.at..self.at + n]);
        self.at += n;
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines_of(text: &str) -> Vec<(u64, Vec<String>)> {
        let mut source = Source::open(text.as_bytes(), &LogOptions::default()).unwrap();
        let mut out = Vec::new();
        while let Some((r, _)) = source.next_record().unwrap() {
            out.push((r.line, r.fields));
        }
        out
    }

    #[test]
    fn records_start_on_their_physical_lines() {
        for text in ["# c\nh;x\n1;2\n\n3;4\n", "# c\r\nh;x\r\n1;2\r\n\r\n3;4\r\n"] {
            let lines: Vec<u64> = lines_of(text).iter().map(|(l, _)| *l).collect();
            assert_eq!(lines, [1, 2, 3, 5], "{text:?}");
        }
        let quoted = lines_of("\"a\nb\",c\nd,e\n");
        assert_eq!(quoted[1].0, 3);
    }
}
