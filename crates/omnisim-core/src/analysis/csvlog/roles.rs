//! Stage 4, roles: which column is the time, each motor's current, the total and the
//! voltage (MODEL.md 7: channels are matched to motors by name or number; an unmatched
//! channel is kept as it is, never guessed). Detected from every name of a column, then
//! the user's `columns` mapping overrides.

use std::collections::BTreeMap;

use super::detect::{channel_letter, detect_role, is_generic_current, is_unnumbered_motor_current};
use super::header::Header;
use super::units::{Units, split_unit};
use super::words::words;
use super::{ColumnInfo, CsvError, LogOptions, Role};

/// The roles as assigned.
#[derive(Debug, Clone, Default)]
pub(super) struct Assigned {
    /// Role and column, sorted by role.
    pub roles: Vec<(Role, usize)>,
    /// Motor number → the side it was named by.
    pub labels: BTreeMap<usize, String>,
    /// A time period of a file without a time column (`sample_hz`), s.
    pub synthetic_period_s: Option<f64>,
    /// Why the columns cannot be read as a log (no time, no current), for a preview.
    pub unmapped: Option<CsvError>,
}

impl Assigned {
    /// Role name → header.
    pub fn column_map(&self, header: &Header) -> BTreeMap<String, String> {
        self.roles
            .iter()
            .map(|(r, k)| (r.name(), header.headers[*k].clone()))
            .collect()
    }

    pub fn role_of(&self, k: usize) -> Option<Role> {
        self.roles.iter().find(|(_, i)| *i == k).map(|(r, _)| *r)
    }

    fn has_current(&self) -> bool {
        self.roles
            .iter()
            .any(|(r, _)| matches!(r, Role::Motor(_) | Role::Total))
    }
}

/// Every column's names, unit and role, for the answer.
pub(super) fn column_info(header: &Header, units: &Units, assigned: &Assigned) -> Vec<ColumnInfo> {
    (0..header.width)
        .map(|k| ColumnInfo {
            header: header.headers[k].clone(),
            aliases: header.aliases[k].clone(),
            unit: units.written[k].clone(),
            role: assigned.role_of(k).map(Role::name),
        })
        .collect()
}

/// The names of column `k` with the unit each gives (the units row's first).
fn names_of<'a>(
    header: &'a Header,
    units: &'a Units,
    k: usize,
) -> impl Iterator<Item = (&'a String, String, Option<String>)> + 'a {
    std::iter::once(&header.headers[k])
        .chain(&header.aliases[k])
        .map(move |n| {
            let (name, own_unit) = split_unit(n);
            (n, name, units.units[k].clone().or(own_unit))
        })
}

pub(super) fn assign(
    header: &Header,
    units: &Units,
    options: &LogOptions,
    warnings: &mut Vec<String>,
) -> Result<Assigned, CsvError> {
    let mut assigned = detect_all(header, units, warnings);
    if !assigned.has_current() {
        generic_currents(&mut assigned, header, units, warnings);
    }
    if !assigned.has_current() {
        unnumbered_motor(&mut assigned, header, units, warnings);
    }
    if let Some(map) = &options.columns {
        apply_mapping(&mut assigned, header, map)?;
    }
    assigned.roles.sort();
    let has_time = assigned.roles.iter().any(|(r, _)| *r == Role::Time);
    // A file without a time column, read at the rate the user gives.
    assigned.synthetic_period_s = match options.sample_hz {
        Some(hz) if !has_time && hz.is_finite() && hz > 0.0 => {
            warnings.push(format!(
                "no time column: data row k is read at t = k / {hz} Hz (sample_hz)"
            ));
            Some(1.0 / hz)
        }
        _ => None,
    };
    let names = header.headers.join(", ");
    if !has_time && assigned.synthetic_period_s.is_none() {
        assigned.unmapped = Some(CsvError {
            line: header.line,
            column: None,
            column_name: None,
            message: format!("no time column among the headers: {names}"),
            expected: "a column named like time, t, time_s or t [ms] (or a `columns` mapping, or `sample_hz` for a file without time stamps)"
                .into(),
        });
    } else if !assigned.has_current() {
        assigned.unmapped = Some(CsvError {
            line: header.line,
            column: None,
            column_name: None,
            message: format!("no current column among the headers: {names}"),
            expected: "columns named like M1..M4, I1 [mA], curL, m1cur, current_total, ODrive 0 Current with a current unit or none (or a `columns` mapping)"
                .into(),
        });
    }
    Ok(assigned)
}

/// Each column's role from the first of its names that tells one; a role taken once.
fn detect_all(header: &Header, units: &Units, warnings: &mut Vec<String>) -> Assigned {
    let mut assigned = Assigned::default();
    for k in (0..header.width).filter(|k| !header.ignored.contains(k)) {
        for (written, name, unit) in names_of(header, units, k) {
            let detected = detect_role(&name, unit.as_deref())
                .or_else(|| channel_letter(written, units.units[k].as_deref()).map(|r| (r, None)));
            if let Some((role, label)) = detected {
                if !assigned.roles.iter().any(|(r, _)| *r == role) {
                    assigned.roles.push((role, k));
                    if let (Role::Motor(m), Some(l)) = (role, label) {
                        assigned.labels.insert(m, l.to_string());
                    }
                }
                break;
            }
        }
    }
    if assigned.roles.iter().any(|(r, _)| *r == Role::Motor(0)) {
        for (r, _) in assigned.roles.iter_mut() {
            if let Role::Motor(n) = r {
                *n += 1;
            }
        }
        assigned.labels = std::mem::take(&mut assigned.labels)
            .into_iter()
            .map(|(n, l)| (n + 1, l))
            .collect();
        warnings.push(
            "the current columns are numbered from 0: read as M1, M2, … in that order".into(),
        );
    }
    assigned
}

/// No column names a motor or a total: the currents that name nothing (`current`,
/// `I [A]`). Several with one name are the motors in column order; else the plainest
/// name (`current_a` beside `current_filtered_a`) is the total.
fn generic_currents(
    assigned: &mut Assigned,
    header: &Header,
    units: &Units,
    warnings: &mut Vec<String>,
) {
    let headers = &header.headers;
    let generic: Vec<usize> = (0..header.width)
        .filter(|k| !header.ignored.contains(k) && assigned.role_of(*k).is_none())
        .filter(|&k| {
            names_of(header, units, k)
                .any(|(_, name, unit)| is_generic_current(&name, unit.as_deref()))
        })
        .collect();
    let same_name = generic.len() >= 2
        && generic
            .iter()
            .all(|&k| headers[k].trim() == headers[generic[0]].trim());
    if same_name {
        for (n, &k) in generic.iter().enumerate() {
            assigned.roles.push((Role::Motor(n + 1), k));
        }
        warnings.push(format!(
            "{} current columns are all named `{}`: read as M1..M{} in column order",
            generic.len(),
            headers[generic[0]].trim(),
            generic.len()
        ));
        return;
    }
    let word_count = |k: usize| words(&split_unit(&headers[k]).0).len();
    let plainest = generic.iter().copied().min_by_key(|&k| word_count(k));
    let unique = plainest.filter(|&p| {
        generic
            .iter()
            .all(|&k| k == p || word_count(k) > word_count(p))
    });
    if let Some(k) = unique {
        assigned.roles.push((Role::Total, k));
        warnings.push(if generic.len() == 1 {
            format!(
                "column {} (`{}`) is the only current and names no motor: read as the total current",
                k + 1,
                headers[k]
            )
        } else {
            format!(
                "column {} (`{}`) names no motor and is the plainest of the currents {}: read as the total current",
                k + 1,
                headers[k],
                generic
                    .iter()
                    .map(|&g| format!("`{}`", headers[g]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        });
    }
}

/// Still no current: a motor controller's current naming no number (`SparkMax Current`,
/// `VESC Current`, `Drive Motor Current`), when it is the only one, is M1.
fn unnumbered_motor(
    assigned: &mut Assigned,
    header: &Header,
    units: &Units,
    warnings: &mut Vec<String>,
) {
    let found: Vec<usize> = (0..header.width)
        .filter(|k| !header.ignored.contains(k) && assigned.role_of(*k).is_none())
        .filter(|&k| {
            names_of(header, units, k)
                .any(|(_, name, unit)| is_unnumbered_motor_current(&name, unit.as_deref()))
        })
        .collect();
    if let [k] = found[..] {
        assigned.roles.push((Role::Motor(1), k));
        warnings.push(format!(
            "column {} (`{}`) is the only motor current and names no motor number: read as M1 (map it with `columns` if it is another motor or the total)",
            k + 1,
            header.headers[k]
        ));
    }
}

/// The user's mapping, role → header. A mapping that names a current is the whole list
/// of currents.
fn apply_mapping(
    assigned: &mut Assigned,
    header: &Header,
    map: &BTreeMap<String, String>,
) -> Result<(), CsvError> {
    if map
        .keys()
        .any(|r| matches!(Role::parse(r), Some(Role::Motor(_) | Role::Total)))
    {
        assigned
            .roles
            .retain(|(r, _)| !matches!(r, Role::Motor(_) | Role::Total));
        assigned.labels.clear();
    }
    for (role_name, wanted_header) in map {
        let Some(role) = Role::parse(role_name) else {
            return Err(CsvError {
                line: header.line,
                column: None,
                column_name: None,
                message: format!("`{role_name}` is not a column role"),
                expected: "time, M1..Mn (or I1..In), total or voltage".into(),
            });
        };
        let wanted = wanted_header.trim();
        let matches = |k: usize| {
            std::iter::once(&header.headers[k])
                .chain(&header.aliases[k])
                .any(|h| h == wanted_header || h.trim().eq_ignore_ascii_case(wanted))
        };
        let Some(k) = (0..header.width).find(|&k| matches(k)) else {
            let mut known: Vec<String> = header.headers.clone();
            known.extend(header.aliases.iter().flatten().cloned());
            return Err(CsvError {
                line: header.line,
                column: None,
                column_name: None,
                message: format!(
                    "the mapping names a column `{wanted_header}` that the header does not have"
                ),
                expected: format!("one of: {}", known.join(", ")),
            });
        };
        assigned.roles.retain(|(r, idx)| *r != role && *idx != k);
        if let Role::Motor(m) = role {
            assigned.labels.remove(&m);
        }
        assigned.roles.push((role, k));
    }
    Ok(())
}
