//! Units (MODEL.md 7, header rows): a unit cut from a header (`I1 [mA]`, `time_s`), a
//! units row (`ms;m/s;A`), and what each unit measures with its factor to SI.

use super::header::Header;
use super::numbers::{parse_clock, parse_number};
use super::words::compact;
use super::{CurrentUnit, Role, TimeUnit};

/// The header with its unit cut off, case kept: (`"I1 [mA]"` → (`"I1"`, Some("ma"))); the
/// unit is lowercase.
pub(super) fn split_unit(header: &str) -> (String, Option<String>) {
    let h = header.trim().trim_start_matches('\u{feff}');
    // The brackets that end the header first: in `[ID:001] Present Current(mA)`
    // (Dynamixel Wizard) the unit is `mA`, and `[ID:001]` a label.
    let pairs = [('[', ']'), ('(', ')'), ('{', '}')];
    let ending = pairs.iter().filter(|(_, close)| h.ends_with(*close));
    for &(open, close) in ending.chain(pairs.iter().filter(|(_, close)| !h.ends_with(*close))) {
        if let (Some(a), Some(b)) = (h.rfind(open), h.rfind(close))
            && a < b
        {
            let unit = h[a + 1..b].trim().to_lowercase();
            // An index (`esc[0].esc_current`, PX4) is no unit.
            if !unit.is_empty() && unit.bytes().all(|c| c.is_ascii_digit()) {
                continue;
            }
            let name = format!("{}{}", &h[..a], &h[b + 1..]);
            return (name.trim().to_string(), Some(unit));
        }
    }
    for sep in ['_', ' ', '/'] {
        if let Some(a) = h.rfind(sep) {
            let tail = h[a + 1..].to_lowercase();
            if [
                "s", "ms", "us", "µs", "ns", "a", "ma", "v", "mv", "sec", "msec",
            ]
            .contains(&tail.as_str())
                && a > 0
            {
                return (h[..a].trim().to_string(), Some(tail));
            }
        }
    }
    (h.to_string(), None)
}

/// What a unit measures, with the factor to SI for time, current and voltage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum UnitKind {
    Time(TimeUnit),
    Current(f64),
    Voltage(f64),
    /// A known unit of something that is not a time, a current or a voltage.
    Other,
    /// Not a unit this parser knows.
    Unknown,
}

/// A unit cell as written (`[A]`, `ms`, `m/s`) in the lowercase form without brackets.
pub(super) fn normalise_unit(cell: &str) -> String {
    let mut u = cell.trim();
    for (open, close) in [('[', ']'), ('(', ')'), ('{', '}')] {
        if u.starts_with(open) && u.ends_with(close) && u.len() >= 2 {
            u = u[open.len_utf8()..u.len() - close.len_utf8()].trim();
        }
    }
    u.to_lowercase()
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect()
}

pub(super) fn unit_kind(unit: &str) -> UnitKind {
    let u = normalise_unit(unit);
    match u.as_str() {
        "s" | "sec" | "secs" | "second" | "seconds" => UnitKind::Time(TimeUnit::S),
        "ms" | "msec" | "millis" | "milliseconds" => UnitKind::Time(TimeUnit::Ms),
        "us" | "µs" | "μs" | "usec" | "microseconds" => UnitKind::Time(TimeUnit::Us),
        "ns" | "nsec" | "nanos" | "nanoseconds" => UnitKind::Time(TimeUnit::Ns),
        "a" | "amp" | "amps" | "ampere" => UnitKind::Current(1.0),
        "ma" => UnitKind::Current(1e-3),
        "µa" | "μa" | "ua" => UnitKind::Current(1e-6),
        "v" | "volt" | "volts" => UnitKind::Voltage(1.0),
        "mv" => UnitKind::Voltage(1e-3),
        "m/s" | "mm/s" | "cm/s" | "km/h" | "m/s2" | "m/s^2" | "m/s²" | "rad" | "rad/s"
        | "rad/s2" | "rad/s^2" | "rad/s²" | "deg" | "°" | "deg/s" | "°/s" | "degree"
        | "degrees" | "rpm" | "1/min" | "rps" | "hz" | "khz" | "tick" | "ticks" | "count"
        | "counts" | "cnt" | "inc" | "pulses" | "pix" | "px" | "pixel" | "pixels" | "m" | "mm"
        | "cm" | "km" | "n" | "nm" | "n·m" | "n*m" | "n.m" | "mnm" | "w" | "mw" | "kw" | "kg"
        | "g" | "°c" | "degc" | "k" | "%" | "ah" | "mah" | "wh" | "j" | "pwm" | "bool" | "-"
        | "bit" | "bits" | "lsb" | "raw" | "adc" | "1" | "rev" | "revs" | "m/min" => {
            UnitKind::Other
        }
        _ => UnitKind::Unknown,
    }
}

/// A units row: every non-empty cell a known unit, at least one of them, no number.
pub(super) fn is_units_row(cells: &[String]) -> bool {
    let filled: Vec<&String> = cells.iter().filter(|c| !c.is_empty()).collect();
    !filled.is_empty()
        && filled.iter().all(|c| {
            unit_kind(c) != UnitKind::Unknown
                && (c.as_str() == "1" || parse_number(c, false).is_none())
        })
        && filled
            .iter()
            .any(|c| c.as_str() != "1" && c.as_str() != "-")
}

/// A further row of names: text in at least half the cells and no number at all.
pub(super) fn is_names_row(cells: &[String]) -> bool {
    let filled = cells.iter().filter(|c| !c.is_empty()).count();
    filled * 2 >= cells.len()
        && filled > 0
        && cells
            .iter()
            .filter(|c| !c.is_empty())
            .all(|c| parse_number(c, true).is_none() && parse_clock(c).is_none())
}

/// The unit a time column's name says (`ms`, `millis`, VESC's `ms_today`, ArduPilot's
/// `TimeUS`, `micros`), when no unit is written beside it.
pub(super) fn time_unit_of_name(name: &str) -> Option<TimeUnit> {
    match compact(name).as_str() {
        "ms" | "millis" | "msec" | "mstoday" | "timems" | "timestampms" => Some(TimeUnit::Ms),
        "us" | "micros" | "usec" | "timeus" | "timestampus" => Some(TimeUnit::Us),
        "ns" | "nanos" | "timens" | "timestampns" => Some(TimeUnit::Ns),
        _ => None,
    }
}

/// A unit as the answer shows it: `ma` → `mA`, `a` → `A`, `v` → `V`, others as they are.
pub(super) fn display_unit(u: &str) -> String {
    match u {
        "a" => "A".into(),
        "ma" => "mA".into(),
        "v" => "V".into(),
        "mv" => "mV".into(),
        "ua" | "µa" => "µA".into(),
        other => other.into(),
    }
}

/// Stage 3, units: each column's unit as the parser uses it (lowercase), as the answer
/// shows it, and what it measures.
pub(super) struct Units {
    pub units: Vec<Option<String>>,
    pub written: Vec<Option<String>>,
    pub kinds: Vec<Option<UnitKind>>,
}

/// The units of the columns: a units row first, then the header, then the further names.
pub(super) fn of_columns(header: &Header, warnings: &mut Vec<String>) -> Units {
    let width = header.width;
    let mut units: Vec<Option<String>> = Vec::with_capacity(width);
    let mut written: Vec<Option<String>> = Vec::with_capacity(width);
    for (k, h) in header.headers.iter().enumerate() {
        let from_row = header
            .units_row
            .and_then(|r| header.rows[r + 1].get(k))
            .filter(|c| !c.is_empty())
            .cloned();
        match from_row {
            Some(cell) => {
                units.push(Some(normalise_unit(&cell)));
                let plain = cell
                    .trim()
                    .trim_start_matches(['[', '(', '{'])
                    .trim_end_matches([']', ')', '}'])
                    .trim()
                    .to_string();
                written.push(Some(plain));
            }
            None => {
                let u = std::iter::once(h)
                    .chain(&header.aliases[k])
                    .find_map(|n| split_unit(n).1);
                written.push(u.as_deref().map(display_unit));
                units.push(u);
            }
        }
    }
    if let Some(r) = header.units_row {
        warnings.push(format!(
            "line {} read as the units row",
            header.row_lines[r + 1]
        ));
    }
    let kinds = units.iter().map(|u| u.as_deref().map(unit_kind)).collect();
    Units {
        units,
        written,
        kinds,
    }
}

/// The current unit the headers say, when no option does: the smallest scale among the
/// current columns' units.
pub(super) fn detected_current_unit(
    roles: &[(Role, usize)],
    kinds: &[Option<UnitKind>],
) -> Option<CurrentUnit> {
    let scales: Vec<f64> = roles
        .iter()
        .filter(|(r, _)| matches!(r, Role::Motor(_) | Role::Total))
        .filter_map(|(_, k)| match kinds[*k] {
            Some(UnitKind::Current(s)) => Some(s),
            _ => None,
        })
        .collect();
    let smallest = scales.iter().copied().reduce(f64::min)?;
    Some(if smallest <= 1e-6 {
        CurrentUnit::UA
    } else if smallest < 1.0 {
        CurrentUnit::MA
    } else {
        CurrentUnit::A
    })
}
