//! Parameter paths and the bounds transform (MODEL.md 10): a fitted value is written into
//! the robot document at its dotted path. The optimiser of before issue 31 (kept for the
//! calibration bench, `Solver::SineMinpack`) works on an unbounded variable z with
//! `p = lo + (hi − lo)(1 + sin z)/2` (MINUIT's transform): smooth, within the bounds,
//! and, unlike a logistic map, never flat far from them; but flat at them, so a parameter
//! the data push to a bound crawls towards it (today's optimiser projects its steps
//! instead, `fit/solver.rs`).

use serde_json::Value;

/// `lag_s` (or `validation.lag_s`): the delay of the log behind the model.
pub fn is_lag_path(path: &str) -> bool {
    matches!(path, "lag_s" | "validation.lag_s")
}

/// `offset.M3` → Some(3): a sensor offset of a logged channel.
pub fn offset_motor(path: &str) -> Option<usize> {
    path.strip_prefix("offset.M")
        .and_then(|n| n.parse::<usize>().ok())
        .filter(|n| *n >= 1)
}

/// Writes `value` at the dotted `path` of a robot document, creating the objects on the
/// way (`friction` may be absent: its fields have defaults). Fails, with the reason,
/// when a part of the path is not an object.
pub fn apply_path(doc: &mut Value, path: &str, value: f64) -> Result<(), String> {
    let mut node = doc;
    let mut parts = path.split('.').peekable();
    while let Some(part) = parts.next() {
        if part.is_empty() {
            return Err(format!("`{path}` has an empty part"));
        }
        let Some(object) = node.as_object_mut() else {
            return Err(format!("`{path}`: `{part}` is not inside an object"));
        };
        if parts.peek().is_none() {
            if let Some(old) = object.get(part)
                && !(old.is_number() || old.is_null())
            {
                return Err(format!("`{path}` is not a number in the robot document"));
            }
            let number = serde_json::Number::from_f64(value)
                .ok_or_else(|| format!("`{path}`: {value} is not a finite number"))?;
            object.insert(part.to_string(), Value::Number(number));
            return Ok(());
        }
        node = object
            .entry(part.to_string())
            .or_insert_with(|| Value::Object(Default::default()));
    }
    Err("an empty path".into())
}

/// The number at a dotted path, if there is one.
pub fn read_path(doc: &Value, path: &str) -> Option<f64> {
    path.split('.')
        .try_fold(doc, |node, part| node.get(part))
        .and_then(Value::as_f64)
}

/// z → p within [lo, hi].
pub fn to_bounded(z: f64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * 0.5 * (1.0 + z.sin())
}

/// p → z in [−π/2, π/2]; a p beyond a bound maps onto it.
pub fn to_unbounded(p: f64, lo: f64, hi: f64) -> f64 {
    (2.0 * (p - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0).asin()
}

/// The physical floor of a robot path (MODEL.md 10, "Physical values"): friction
/// coefficients, the no-load current, resistance, inductance, motor constants, viscous
/// losses, masses and inertias cannot be negative. `None` for paths that can (a centre of
/// mass offset, the lag, a sensor offset).
pub fn physical_floor(path: &str) -> Option<f64> {
    let leaf = path.rsplit('.').next().unwrap_or(path);
    let positive = path.starts_with("friction.")
        || matches!(
            path,
            "motor.no_load_current_a"
                | "motor.resistance_ohm"
                | "motor.inductance_h"
                | "motor.kt_nm_per_a"
                | "motor.ke_v_s_per_rad"
                | "motor.viscous_nm_s_per_rad"
                | "motor.gear_ratio"
                | "motor.gear_efficiency"
                | "motor.rotor_inertia_kgm2"
        )
        || leaf.ends_with("_kg")
        || leaf.ends_with("_kgm2")
        || leaf.ends_with("radius_m");
    positive.then_some(0.0)
}

/// Within this fraction of the range from a bound, a fitted value has reached it.
pub const AT_BOUND_FRACTION: f64 = 1e-3;

pub fn at_bound(p: f64, lo: f64, hi: f64) -> bool {
    let s = (p - lo) / (hi - lo);
    !(AT_BOUND_FRACTION..=1.0 - AT_BOUND_FRACTION).contains(&s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_transform_is_inverted_and_stays_within_the_bounds() {
        for p in [0.0, 0.001, 0.02, 0.5, 0.999, 1.0] {
            let z = to_unbounded(p, 0.0, 1.0);
            assert!((to_bounded(z, 0.0, 1.0) - p).abs() < 1e-12, "{p}");
        }
        for z in [-800.0, -40.0, 0.0, 40.0, 800.0] {
            let p = to_bounded(z, -2.0, 3.0);
            assert!((-2.0..=3.0).contains(&p), "{p}");
        }
    }

    #[test]
    fn a_path_is_written_into_nested_objects_and_refused_through_a_number() {
        let mut doc = serde_json::json!({"motor": {"kt_nm_per_a": 0.5}, "mass_kg": 3});
        apply_path(&mut doc, "motor.kt_nm_per_a", 0.6).unwrap();
        apply_path(&mut doc, "friction.mu_roller", 0.02).unwrap();
        assert_eq!(read_path(&doc, "motor.kt_nm_per_a"), Some(0.6));
        assert_eq!(read_path(&doc, "friction.mu_roller"), Some(0.02));
        assert!(apply_path(&mut doc, "mass_kg.x", 1.0).is_err());
        assert_eq!(offset_motor("offset.M2"), Some(2));
        assert_eq!(offset_motor("offset.M0"), None);
    }
}
