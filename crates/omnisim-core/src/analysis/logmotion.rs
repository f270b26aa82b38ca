//! A log's own motion as a run's trajectory (MODEL.md 6 and 7): the commanded body twists a
//! lab recorded (`xsetspeed`, `ysetspeed`, `setvel`), or per-motor set-points or measured
//! speeds mapped to a body twist by the forward kinematics `q̇ = J φ̇` (MODEL.md 2), motor
//! side divided by the gear ratio. Pure: columns and units in, (t, vx, vy, ω) out.

/// One commanded sample: t (s), vx, vy (m/s), ω (rad/s).
pub type Twist = [f64; 4];

/// The factor from a speed unit as a units row writes it to m/s (no unit: m/s).
pub fn linear_scale(unit: Option<&str>) -> Result<f64, String> {
    let u = unit.map(normalise).unwrap_or_default();
    Ok(match u.as_str() {
        "" | "m/s" | "mps" => 1.0,
        "mm/s" => 1e-3,
        "cm/s" => 1e-2,
        "km/h" | "kph" => 1.0 / 3.6,
        other => {
            return Err(format!(
                "`{other}` is not a speed unit (m/s, mm/s, cm/s, km/h)"
            ));
        }
    })
}

/// The factor from an angular-rate unit to rad/s (no unit: rad/s).
pub fn angular_scale(unit: Option<&str>) -> Result<f64, String> {
    let u = unit.map(normalise).unwrap_or_default();
    Ok(match u.as_str() {
        "" | "rad/s" => 1.0,
        "deg/s" | "°/s" => std::f64::consts::PI / 180.0,
        "rpm" | "1/min" => 2.0 * std::f64::consts::PI / 60.0,
        "rps" | "hz" => 2.0 * std::f64::consts::PI,
        other => {
            return Err(format!(
                "`{other}` is not an angular rate unit (rad/s, deg/s, rpm, rps)"
            ));
        }
    })
}

fn normalise(u: &str) -> String {
    u.trim()
        .trim_start_matches(['[', '(', '{'])
        .trim_end_matches([']', ')', '}'])
        .to_lowercase()
        .chars()
        .filter(|c| !c.is_whitespace())
        .collect()
}

/// Samples where every column has a value (an empty cell is NaN): the others are dropped,
/// since a commanded series is interpolated between its samples.
fn complete(t: &[f64], columns: &[&[f64]]) -> Vec<usize> {
    (0..t.len())
        .filter(|&k| t[k].is_finite() && columns.iter().all(|c| c[k].is_finite()))
        .collect()
}

/// The commanded twist from body-speed columns, each in SI after its scale; a missing
/// column (`None`) is zero. The time is re-based to start at 0 (a run starts there), so
/// the run covers exactly the log's span.
pub fn commanded_twist(
    t_s: &[f64],
    vx: Option<(&[f64], f64)>,
    vy: Option<(&[f64], f64)>,
    omega: Option<(&[f64], f64)>,
) -> Result<Vec<Twist>, String> {
    let given: Vec<&[f64]> = [vx, vy, omega].iter().flatten().map(|(c, _)| *c).collect();
    if given.is_empty() {
        return Err("name at least one of vx, vy and omega".into());
    }
    if given.iter().any(|c| c.len() != t_s.len()) {
        return Err("every column must have one value per time stamp".into());
    }
    let keep = complete(t_s, &given);
    if keep.len() < 2 {
        return Err("fewer than two samples have a value in every column".into());
    }
    let t0 = t_s[keep[0]];
    let value = |c: Option<(&[f64], f64)>, k: usize| c.map_or(0.0, |(c, s)| c[k] * s);
    Ok(keep
        .into_iter()
        .map(|k| [t_s[k] - t0, value(vx, k), value(vy, k), value(omega, k)])
        .collect())
}

/// The body twist from per-motor speed columns (motor side, rad/s after `scale`), divided
/// by the gear ratio to wheel rates and mapped through `forward` (`q̇ = J φ̇`, MODEL.md 2).
pub fn twist_from_motor_speeds(
    t_s: &[f64],
    speeds: &[&[f64]],
    scale: f64,
    gear_ratio: f64,
    forward: impl Fn(&[f64]) -> [f64; 3],
) -> Result<Vec<Twist>, String> {
    if !(gear_ratio.is_finite() && gear_ratio > 0.0) {
        return Err(format!("gear_ratio must be > 0, got {gear_ratio}"));
    }
    if speeds.is_empty() || speeds.iter().any(|c| c.len() != t_s.len()) {
        return Err("give one speed column per motor, one value per time stamp".into());
    }
    let keep = complete(t_s, speeds);
    if keep.len() < 2 {
        return Err("fewer than two samples have a value in every column".into());
    }
    let t0 = t_s[keep[0]];
    let mut rates = vec![0.0; speeds.len()];
    Ok(keep
        .into_iter()
        .map(|k| {
            for (r, c) in rates.iter_mut().zip(speeds) {
                *r = c[k] * scale / gear_ratio;
            }
            let [vx, vy, w] = forward(&rates);
            [t_s[k] - t0, vx, vy, w]
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn units_scale_to_si_and_unknown_units_are_refused() {
        assert_eq!(linear_scale(Some("[mm/s]")).unwrap(), 1e-3);
        assert_eq!(linear_scale(None).unwrap(), 1.0);
        assert!(
            (angular_scale(Some("deg/s")).unwrap() * 180.0 - std::f64::consts::PI).abs() < 1e-15
        );
        assert!(
            (angular_scale(Some("rpm")).unwrap() * 60.0 - 2.0 * std::f64::consts::PI).abs() < 1e-12
        );
        assert!(linear_scale(Some("ticks")).is_err());
        assert!(angular_scale(Some("m/s")).is_err());
    }

    #[test]
    fn a_commanded_twist_is_rebased_scaled_and_skips_empty_cells() {
        let t = [10.0, 10.5, 11.0, 11.5];
        let vx = [100.0, f64::NAN, 300.0, 400.0];
        let w = [0.0, 90.0, 180.0, 0.0];
        let out = commanded_twist(
            &t,
            Some((&vx, 1e-3)),
            None,
            Some((&w, std::f64::consts::PI / 180.0)),
        )
        .unwrap();
        assert_eq!(out.len(), 3);
        assert_eq!(out[0], [0.0, 0.1, 0.0, 0.0]);
        assert_eq!(out[1][0], 1.0);
        assert!((out[1][3] - std::f64::consts::PI).abs() < 1e-12);
        assert!(commanded_twist(&t, None, None, None).is_err());
    }

    #[test]
    fn motor_speeds_map_back_to_the_twist_that_made_them() {
        // A Mecanum layout (MODEL.md 2): φ̇ = H q̇ with H = 1/r [1 -1 -(lx+ly); 1 1 (lx+ly);
        // 1 1 -(lx+ly); 1 -1 (lx+ly)], J = H⁺ (here written out: r/4 [...]).
        let (r, k) = (0.05, 0.39);
        let h = |q: [f64; 3]| -> [f64; 4] {
            [
                (q[0] - q[1] - k * q[2]) / r,
                (q[0] + q[1] + k * q[2]) / r,
                (q[0] + q[1] - k * q[2]) / r,
                (q[0] - q[1] + k * q[2]) / r,
            ]
        };
        let j = |p: &[f64]| -> [f64; 3] {
            [
                r / 4.0 * (p[0] + p[1] + p[2] + p[3]),
                r / 4.0 * (-p[0] + p[1] + p[2] - p[3]),
                r / (4.0 * k) * (-p[0] + p[1] - p[2] + p[3]),
            ]
        };
        let gear = 19.0;
        let twists = [[0.3, 0.0, 0.0], [0.0, -0.2, 0.0], [0.1, 0.2, 0.7]];
        let t: Vec<f64> = (0..3).map(|k| 5.0 + k as f64 * 0.1).collect();
        let columns: Vec<Vec<f64>> = (0..4)
            .map(|m| twists.iter().map(|q| h(*q)[m] * gear).collect())
            .collect();
        let refs: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
        let out = twist_from_motor_speeds(&t, &refs, 1.0, gear, j).unwrap();
        for (got, want) in out.iter().zip(&twists) {
            for a in 0..3 {
                assert!((got[a + 1] - want[a]).abs() < 1e-12, "{got:?} vs {want:?}");
            }
        }
        assert!((out[2][0] - 0.2).abs() < 1e-12);
        assert!(twist_from_motor_speeds(&t, &refs, 1.0, 0.0, j).is_err());
    }
}
