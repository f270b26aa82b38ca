//! A column's role from one of its names and its unit (MODEL.md 7: detection never lies;
//! a column whose unit is not a current, or whose name says set-point, speed, position,
//! ticks, …, is never a current).

use super::Role;
use super::units::{UnitKind, split_unit, unit_kind};
use super::words::{Side, Word, compact, segment, words};

/// Names of a time column, compacted (`Time (ms)` is `timems`, read by its start).
const TIME_NAMES: &[&str] = &[
    "t",
    "time",
    "times",
    "timestamp",
    "zeit",
    "tid",
    "czas",
    "tijd",
    "temps",
    "tiempo",
    "tempo",
    "sec",
    "seconds",
    "elapsed",
    "ms",
    "millis",
    "msec",
    "micros",
    "usec",
    // VESC Tool's logs: milliseconds since midnight.
    "mstoday",
    // LabVIEW's LVM files: the x column of a time signal, in seconds.
    "xvalue",
    "zeitstempel",
    "horodatage",
    "datetime",
    "datumzeit",
    "datumuhrzeit",
    "uhrzeit",
    "starttime",
    "stamp",
];

/// Names of a supply voltage column, compacted.
const VOLTAGE_NAMES: &[&str] = &[
    "v",
    "u",
    "voltage",
    "vbat",
    "vbus",
    "ubus",
    "ubat",
    "supplyv",
    "supply",
    "uv",
    "battery",
    "spannung",
    "tension",
    "vin",
    "vsupply",
    "batteryvoltage",
    "busvoltage",
    // ArduPilot's BAT `Volt`, a flight controller's `vbat`, a robot's `battery`.
    "volt",
    "volts",
    "vbatt",
    "vbattery",
    "bat",
    "batt",
    "batv",
    "battv",
    "batteryv",
    "batvolt",
    "battvolt",
];

/// A column's role from its name and unit; for a motor current named by side (`curL`,
/// `cur_left`), also that side's label.
pub(super) fn detect_role(name: &str, unit: Option<&str>) -> Option<(Role, Option<&'static str>)> {
    let kind = unit.map(unit_kind).unwrap_or(UnitKind::Unknown);
    // `rostopic echo -p` prefixes every message field with `field.`: the name is what
    // follows (`field.battery` is Kobuki's battery voltage, not a total current).
    let name = without_ros_prefix(name);
    let compact = compact(name);
    if compact.is_empty() {
        return None;
    }

    if matches!(kind, UnitKind::Time(_) | UnitKind::Unknown)
        && (TIME_NAMES.contains(&compact.as_str())
            || compact.starts_with("time")
            || compact.starts_with("timestamp")
            // HOBOware: `Date Time, GMT+01:00`.
            || compact.starts_with("datetime"))
        && !compact.contains("out")
    {
        return Some((Role::Time, None));
    }

    let parsed = words(name)
        .into_iter()
        .map(|w| {
            if w.chars().all(|c| c.is_ascii_digit()) {
                Ok(w.parse::<usize>().ok())
            } else {
                Err(segment(&w))
            }
        })
        .collect::<Vec<_>>();
    let mut numbers = Vec::new();
    let mut kinds = Vec::new();
    let mut unknown = false;
    for p in parsed {
        match p {
            Ok(Some(n)) => numbers.push(n),
            Ok(None) => unknown = true,
            Err(Some(ws)) => kinds.extend(ws),
            Err(None) => unknown = true,
        }
    }
    let has = |w: Word| kinds.contains(&w);
    let sides: Vec<Side> = kinds
        .iter()
        .filter_map(|w| match w {
            Word::Side(s) => Some(*s),
            _ => None,
        })
        .collect();
    let channel_named = !numbers.is_empty() || !sides.is_empty();
    if matches!(kind, UnitKind::Voltage(_) | UnitKind::Unknown)
        && (VOLTAGE_NAMES.contains(&compact.as_str())
            || compact.contains("voltage")
            || compact.contains("spannung")
            || (matches!(kind, UnitKind::Voltage(_)) && !channel_named))
    {
        return Some((Role::Voltage, None));
    }
    // ArduPilot's BAT `CurrTot` / `CTot`: the charge used, mAh, not a total current (its
    // camel case splits it into the words `curr` and `tot` before the vocabulary sees it).
    if ["currtot", "ctot"].contains(&compact.as_str()) {
        return None;
    }
    if unknown || has(Word::Exclude) || !matches!(kind, UnitKind::Current(_) | UnitKind::Unknown) {
        return None;
    }
    if has(Word::Total) && !channel_named {
        return Some((Role::Total, None));
    }
    let current_unit = matches!(kind, UnitKind::Current(_));
    let currentish = has(Word::Current)
        || has(Word::Motor)
        || (has(Word::WeakMotor) && current_unit)
        || (current_unit && !sides.is_empty());
    if !currentish || has(Word::Total) {
        return None;
    }
    match (numbers.as_slice(), sides.as_slice()) {
        // 0 too: a file numbering its motors from 0 has them all shifted by one after
        // detection (`current0, current1` → M1, M2).
        ([n], _) if (0..=64).contains(n) => Some((Role::Motor(*n), None)),
        ([], [s]) if has(Word::Current) || current_unit => {
            let (n, label) = side_channel(*s)?;
            Some((Role::Motor(n), Some(label)))
        }
        ([], [a, b]) if has(Word::Current) || current_unit => {
            let corner = match (a, b) {
                (Side::Front, Side::Left) | (Side::Left, Side::Front) => Side::FrontLeft,
                (Side::Front, Side::Right) | (Side::Right, Side::Front) => Side::FrontRight,
                (Side::Rear, Side::Left) | (Side::Left, Side::Rear) => Side::RearLeft,
                (Side::Rear, Side::Right) | (Side::Right, Side::Rear) => Side::RearRight,
                _ => return None,
            };
            let (n, label) = side_channel(corner)?;
            Some((Role::Motor(n), Some(label)))
        }
        _ => None,
    }
}

/// An oscilloscope's or a DAQ's channel by letter (PicoScope: `Channel A`, `Channel B`)
/// with a current unit: A = M1, B = M2, … The whole header is read (`Channel A` would
/// otherwise split as `Channel` in amperes).
pub(super) fn channel_letter(header: &str, unit: Option<&str>) -> Option<Role> {
    if !matches!(unit.map(unit_kind), Some(UnitKind::Current(_))) {
        return None;
    }
    let name = if header.contains(['(', '[', '{']) {
        split_unit(header).0
    } else {
        header.to_string()
    };
    let ws = words(&name);
    match ws.as_slice() {
        [channel, letter] if ["channel", "chan", "ch", "kanal"].contains(&channel.as_str()) => {
            match letter.as_bytes() {
                [c @ b'a'..=b'h'] => Some(Role::Motor(usize::from(c - b'a') + 1)),
                _ => None,
            }
        }
        _ => None,
    }
}

/// A current named by no motor, side or total (`current`, `current_a`, `I [A]`, `Strom`):
/// a log's only such column, when no other names a current, is its total (a battery
/// monitor's, a power module's: PX4's `battery_status` has `current_a`).
pub(super) fn is_generic_current(name: &str, unit: Option<&str>) -> bool {
    let name = without_ros_prefix(name);
    let kind = unit.map(unit_kind).unwrap_or(UnitKind::Unknown);
    if !matches!(kind, UnitKind::Current(_) | UnitKind::Unknown) {
        return false;
    }
    let mut current = false;
    for w in words(name) {
        if w.chars().any(|c| c.is_ascii_digit()) {
            return false;
        }
        match segment(&w) {
            Some(ws) => {
                for word in ws {
                    match word {
                        Word::Current => current = true,
                        Word::Filler => {}
                        _ => return false,
                    }
                }
            }
            None => return false,
        }
    }
    current
}

/// The motor number and name of a side: left = M1, right = M2 (a two-motor robot, one
/// motor group per side); corners in MODEL.md 1's order.
fn side_channel(side: Side) -> Option<(usize, &'static str)> {
    match side {
        Side::Left => Some((1, "left")),
        Side::Right => Some((2, "right")),
        Side::FrontLeft => Some((1, "front_left")),
        Side::FrontRight => Some((2, "front_right")),
        Side::RearLeft => Some((3, "rear_left")),
        Side::RearRight => Some((4, "rear_right")),
        Side::Front | Side::Rear => None,
    }
}

/// A header without `rostopic echo -p`'s `field.` before the message's field path.
fn without_ros_prefix(name: &str) -> &str {
    let t = name.trim();
    match t.get(..6) {
        Some(p) if p.eq_ignore_ascii_case("field.") && t.len() > 6 => &t[6..],
        _ => t,
    }
}

/// A motor controller's current that names no motor number (`SparkMax Current`, `VESC
/// Current`, `Drive Motor Current`): the words are motor or device words, a current
/// word, fillers; no side, number, total or excluded word. A log's only such column is
/// its one motor, M1 (said so by the caller).
pub(super) fn is_unnumbered_motor_current(name: &str, unit: Option<&str>) -> bool {
    let kind = unit.map(unit_kind).unwrap_or(UnitKind::Unknown);
    if !matches!(kind, UnitKind::Current(_) | UnitKind::Unknown) {
        return false;
    }
    let (mut current, mut motor) = (false, false);
    for w in words(without_ros_prefix(name)) {
        let Some(ws) = segment(&w) else {
            return false;
        };
        for word in ws {
            match word {
                Word::Current => current = true,
                Word::Motor => motor = true,
                Word::Filler => {}
                _ => return false,
            }
        }
    }
    current && motor
}
