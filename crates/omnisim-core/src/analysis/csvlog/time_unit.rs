//! Stage 6, the time unit, decided once (MODEL.md 7: a time column with no unit whose
//! steps look like milliseconds is flagged), and the gaps in the time stamps.

use super::header::Header;
use super::numbers::median;
use super::roles::Assigned;
use super::rows::Table;
use super::units::{UnitKind, Units, split_unit, time_unit_of_name};
use super::{LogOptions, Role, TimeUnit};

/// The unit of the time column, the factor from its cells to seconds, and what was
/// assumed.
pub(super) struct TimeDecision {
    pub unit: Option<TimeUnit>,
    pub factor: f64,
    pub warning: Option<String>,
}

/// The time unit: the option, else the unit written (units row, header), else the name
/// (`TimeUS`, `millis`); a time without one is read by its magnitude (Unix stamps in ms,
/// µs, ns lie past the year 5000 as seconds) or its steps (2 to 1000 over a long log are
/// milliseconds), else as seconds, each said so. A synthetic time (`sample_hz`) and
/// clock times are seconds already.
pub(super) fn decide_time_unit(
    header: &Header,
    units: &Units,
    assigned: &Assigned,
    options: &LogOptions,
    table: &Table,
) -> TimeDecision {
    let fixed = |unit: Option<TimeUnit>, factor: f64| TimeDecision {
        unit,
        factor,
        warning: None,
    };
    if assigned.synthetic_period_s.is_some() {
        return fixed(Some(TimeUnit::S), 1.0);
    }
    let index = assigned
        .roles
        .iter()
        .find(|(r, _)| *r == Role::Time)
        .map_or(0, |(_, k)| *k);
    let name = header.headers[index].as_str();
    let declared = options.time_unit.or_else(|| match units.kinds[index] {
        Some(UnitKind::Time(u)) => Some(u),
        _ => time_unit_of_name(&split_unit(name).0),
    });
    if table.clock {
        return fixed(declared, 1.0);
    }
    if let Some(u) = declared {
        return fixed(Some(u), u.to_seconds());
    }
    let t = table.time();
    let step = median(t.windows(2).map(|w| w[1] - w[0]).collect());
    let span = t[t.len() - 1] - t[0];
    let first = t[0];
    let epoch = match first.abs() {
        s if s >= 1e17 => Some((TimeUnit::Ns, "nanoseconds")),
        s if s >= 1e14 => Some((TimeUnit::Us, "microseconds")),
        s if s >= 1e11 => Some((TimeUnit::Ms, "milliseconds")),
        _ => None,
    };
    let assumed = |unit: TimeUnit, warning: String| TimeDecision {
        unit: Some(unit),
        factor: unit.to_seconds(),
        warning: Some(warning),
    };
    if let Some((unit, unit_name)) = epoch {
        return assumed(
            unit,
            format!(
                "the time column `{name}` gives no unit and starts at {first}: read as Unix time in {unit_name} (set time_unit to change)"
            ),
        );
    }
    if (2.0..=1000.0).contains(&step) && span >= 1000.0 {
        return assumed(
            TimeUnit::Ms,
            format!(
                "the time column `{name}` gives no unit and steps by {step} (median): read as milliseconds (set time_unit to `s` if it is seconds)"
            ),
        );
    }
    // Steps of 1 ms to 1 s in µs (PX4's `timestamp`, µs since boot: a short clip too).
    if step > 1000.0 && step <= 1e6 && (span >= 1e6 || name.trim() == "timestamp") {
        return assumed(
            TimeUnit::Us,
            format!(
                "the time column `{name}` gives no unit and steps by {step} (median): read as microseconds (set time_unit to `s` if it is seconds)"
            ),
        );
    }
    TimeDecision {
        unit: None,
        factor: 1.0,
        warning: Some(
            "the time column gives no unit: read as seconds (set time_unit to change)".into(),
        ),
    }
}

/// Gaps in the time stamps: a dropped sample when a step exceeds 1.5 × the median.
pub(super) fn warn_gaps(t: &[f64], warnings: &mut Vec<String>) {
    let step = median(t.windows(2).map(|w| w[1] - w[0]).collect());
    let gaps: Vec<usize> = t
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[1] - w[0] > 1.5 * step)
        .map(|(k, _)| k)
        .collect();
    if let Some(&first) = gaps.first() {
        warnings.push(format!(
            "{} gap(s) in the time stamps longer than 1.5 × the typical step (dropped samples?), first after t = {} s",
            gaps.len(),
            t[first]
        ));
    }
}
