//! Cells as numbers, clock times and date-times (MODEL.md 7: a log's time stamps only
//! count relative to each other). Dates are checked by the `time` crate's calendar, so
//! `2026-02-31` is no date.

use time::{Date, Month};

/// Parses a number as spreadsheets write it: `0.58`, `0,58`, `1.234,5`, `1,234.5`, `+1e-3`.
pub(super) fn parse_number(cell: &str, decimal_comma: bool) -> Option<f64> {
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

/// A cell that stands for a missing sample: empty, or `NaN` as numpy, pandas
/// (`na_rep`), MATLAB and ODrive's tools write it.
pub(super) fn is_missing(cell: &str) -> bool {
    let c = cell.trim();
    let c = c.strip_prefix(['-', '+']).unwrap_or(c);
    c.is_empty() || c.eq_ignore_ascii_case("nan")
}

/// `hh:mm:ss(.fff)` or `mm:ss(.fff)` to seconds (decimal comma allowed), or a date-time.
pub(super) fn parse_clock(cell: &str) -> Option<f64> {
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

/// Why a cell shaped like a date is no date of the calendar (`2026-02-31`), for the
/// error at its line and column; None when it is not shaped like a date at all.
pub(super) fn bad_date(cell: &str) -> Option<String> {
    let c = cell.trim();
    let date = c.get(..10)?;
    let d = date.as_bytes();
    if d[4] != b'-' || d[7] != b'-' {
        return None;
    }
    let year: i32 = date[..4].parse().ok()?;
    let month: u8 = date[5..7].parse().ok()?;
    let day: u8 = date[8..10].parse().ok()?;
    match calendar_day(i64::from(year), i64::from(month), i64::from(day)) {
        Some(_) => None,
        None => Some(format!("{date} is not a date of the calendar")),
    }
}

/// Days from 1970-01-01 to a date, None when the date does not exist (`time`'s
/// calendar: February 29 only in leap years, no 31st in a 30-day month).
fn calendar_day(year: i64, month: i64, day: i64) -> Option<i64> {
    let month = Month::try_from(u8::try_from(month).ok()?).ok()?;
    let date =
        Date::from_calendar_date(i32::try_from(year).ok()?, month, u8::try_from(day).ok()?).ok()?;
    const UNIX_EPOCH_JULIAN_DAY: i64 = 2_440_588;
    Some(i64::from(date.to_julian_day()) - UNIX_EPOCH_JULIAN_DAY)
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
    if !(1970..=9999).contains(&year) {
        return None;
    }
    let days = calendar_day(year, month, day)?;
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
    let days = calendar_day(year, month, day)?;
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
    Some(days as f64 * 86_400.0 + (h * 3600 + m * 60) as f64 + sec - offset_s)
}

/// The middle value (the upper one of an even count); 0 for none.
pub(super) fn median(mut steps: Vec<f64>) -> f64 {
    if steps.is_empty() {
        return 0.0;
    }
    let mid = steps.len() / 2;
    *steps.select_nth_unstable_by(mid, f64::total_cmp).1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_follow_the_calendar() {
        assert!(parse_date_time("2026-02-28 10:00:00").is_some());
        assert!(parse_date_time("2026-02-31 10:00:00").is_none());
        assert!(parse_date_time("2024-02-29T10:00:00Z").is_some());
        assert!(parse_date_time("2025-02-29T10:00:00Z").is_none());
        assert!(parse_local_date_time("31.04.2026 10:00:00").is_none());
        assert!(bad_date("2026-02-31 10:00:00").is_some());
        assert!(bad_date("2026-02-28 10:00:00").is_none());
        // The day count agrees with the epoch: 1970-01-02 is day 1.
        assert_eq!(parse_date_time("1970-01-02T00:00:00Z"), Some(86_400.0));
    }
}
