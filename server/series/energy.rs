//! The energy drawn since t = 0, `e_j` = ∫ p_w dt (MODEL.md 4: E = ∫ P dt, by the
//! trapezoidal rule, the summary's own rule, so a quasi-static run's last value is its
//! `total.energy_j`; a dynamic run's `p_w` is the bus power, whose energy the model also
//! integrates over its own steps as `supply.bus_energy_j`):
//! a column derived from the stored `p_w`, for the energy figures and the series answers
//! that ask for it (`columns=t_s,e_j`). Computed over the whole series before any window
//! is cut, so a zoom window's energy does not restart at 0.

use crate::db::codec::StoredSeries;

/// The derived column's name.
pub const ENERGY_COLUMN: &str = "e_j";

/// Adds `e_j` after the stored columns (a series without `t_s` and `p_w` is returned as is).
pub fn with_energy(mut stored: StoredSeries) -> StoredSeries {
    let position = |name: &str| stored.names.iter().position(|n| n == name);
    let (Some(t), Some(p)) = (position("t_s"), position("p_w")) else {
        return stored;
    };
    if position(ENERGY_COLUMN).is_some() {
        return stored;
    }
    let energy = cumulative_trapezoid(&stored.columns[t], &stored.columns[p]);
    stored.names.push(ENERGY_COLUMN.into());
    stored.columns.push(energy);
    stored
}

/// `out[k] = Σ_{j<k} (y[j] + y[j+1]) / 2 · (t[j+1] − t[j])`, starting at 0.
pub fn cumulative_trapezoid(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len().min(y.len());
    let mut out = Vec::with_capacity(n);
    let mut sum = 0.0;
    for k in 0..n {
        if k > 0 {
            sum += 0.5 * (y[k - 1] + y[k]) * (t[k] - t[k - 1]);
        }
        out.push(sum);
    }
    out
}

/// `cumulative_trapezoid(t, y)[rows]`, bit for bit (the same additions in the same order),
/// without allocating the rows before the window: a zoom window of a long run needs its
/// own rows of `e_j` only (issue 29 item 7).
pub fn cumulative_trapezoid_rows(t: &[f64], y: &[f64], rows: std::ops::Range<usize>) -> Vec<f64> {
    let n = t.len().min(y.len());
    let (start, end) = (rows.start.min(n), rows.end.min(n));
    let mut out = Vec::with_capacity(end.saturating_sub(start));
    let mut sum = 0.0;
    for k in 1..start {
        sum += 0.5 * (y[k - 1] + y[k]) * (t[k] - t[k - 1]);
    }
    for k in start..end {
        if k > 0 {
            sum += 0.5 * (y[k - 1] + y[k]) * (t[k] - t[k - 1]);
        }
        out.push(sum);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rows_of_a_window_are_those_of_the_whole_curve_bit_for_bit() {
        let t: Vec<f64> = (0..1000)
            .map(|k| k as f64 * 0.001 + (k as f64).sin() * 1e-5)
            .collect();
        let y: Vec<f64> = (0..1000).map(|k| 3.0 + (k as f64 * 0.37).cos()).collect();
        let whole = cumulative_trapezoid(&t, &y);
        for rows in [0..0, 0..1, 0..1000, 1..2, 17..400, 999..1000, 500..2000] {
            let end = rows.end.min(1000);
            let start = rows.start.min(end);
            assert_eq!(
                cumulative_trapezoid_rows(&t, &y, rows.clone()),
                whole[start..end],
                "{rows:?}"
            );
        }
    }

    #[test]
    fn the_cumulative_trapezoid_integrates_a_constant_and_a_ramp() {
        let t = [0.0, 0.5, 1.0, 2.0];
        let e = cumulative_trapezoid(&t, &[10.0; 4]);
        assert_eq!(e, vec![0.0, 5.0, 10.0, 20.0]);
        let e = cumulative_trapezoid(&t, &t);
        assert!((e[3] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn energy_is_added_once_and_only_beside_a_power_column() {
        let series = StoredSeries {
            names: vec!["t_s".into(), "p_w".into()],
            columns: vec![vec![0.0, 1.0], vec![2.0, 4.0]],
        };
        let once = with_energy(with_energy(series));
        assert_eq!(once.names, ["t_s", "p_w", "e_j"]);
        assert_eq!(once.columns[2], [0.0, 3.0]);
        let no_power = StoredSeries {
            names: vec!["t_s".into()],
            columns: vec![vec![0.0]],
        };
        assert_eq!(with_energy(no_power).names, ["t_s"]);
    }
}
