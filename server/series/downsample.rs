//! `max_points` downsampling of a series for plotting that keeps the peaks: the first and
//! last samples, every column's global minimum and maximum, and, in equal-width buckets of
//! the rest of the budget, the samples where the total power `p_w` (the last base column)
//! is lowest and highest. Returns sorted sample indices.

use super::extremes::scan;

/// The rows of an answer asked for at most `max_points` rows: `None` (all of them) when
/// there is no limit or every row fits, else [`pick`]'s.
pub fn within<C: AsRef<[f64]>>(
    columns: &[C],
    key_column: usize,
    max_points: Option<usize>,
) -> Option<Vec<usize>> {
    let total = columns.first().map_or(0, |c| c.as_ref().len());
    max_points
        .filter(|&m| m < total)
        .map(|m| pick(columns, key_column, m))
}

/// Picks at most `max(max_points, forced)` row indices of `columns` (column 0 is time),
/// where `forced` is the number of distinct extreme rows (at most 2 per column + 2).
/// Columns are owned or borrowed (a zoom window's rows of a decoded series, not copied).
pub fn pick<C: AsRef<[f64]>>(columns: &[C], key_column: usize, max_points: usize) -> Vec<usize> {
    let n = columns.first().map_or(0, |c| c.as_ref().len());
    pick_with(n, columns.len(), key_column, max_points, |c, start, end| {
        scan(columns[c].as_ref(), start, end)
    })
}

/// [`pick`] of `count` columns of `n` rows whose extremes over a range of rows
/// (`extremes(column, start, end)`: the indices of its smallest and largest value, the
/// first of equal ones, NaN ignored) come from elsewhere: the blocks kept beside a
/// decoded series ([`super::extremes::Blocks`]) instead of a scan of the window.
pub fn pick_with(
    n: usize,
    count: usize,
    key_column: usize,
    max_points: usize,
    extremes: impl Fn(usize, usize, usize) -> (usize, usize),
) -> Vec<usize> {
    if n <= max_points.max(2) {
        return (0..n).collect();
    }
    let mut keep = vec![0, n - 1];
    for c in 1..count {
        let (lo, hi) = extremes(c, 0, n);
        keep.push(lo);
        keep.push(hi);
    }
    keep.sort_unstable();
    keep.dedup();
    let budget = max_points.saturating_sub(keep.len());
    let buckets = budget / 2;
    if buckets > 0 {
        let key = key_column.min(count - 1);
        for b in 0..buckets {
            let start = b * n / buckets;
            let end = ((b + 1) * n / buckets).max(start + 1).min(n);
            let (lo, hi) = extremes(key, start, end);
            keep.push(lo);
            keep.push(hi);
        }
        keep.sort_unstable();
        keep.dedup();
    }
    keep
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(n: usize) -> Vec<Vec<f64>> {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let a: Vec<f64> = t.iter().map(|t| (t * 7.0).sin()).collect();
        let mut p: Vec<f64> = t.iter().map(|t| 10.0 + (t * 3.0).cos()).collect();
        p[n / 8] = 99.0; // one-sample spikes
        p[n / 3] = -5.0;
        vec![t, a, p]
    }

    #[test]
    fn downsampling_keeps_every_columns_peaks_and_the_ends() {
        let cols = series(10_000);
        let keep = pick(&cols, 2, 200);
        assert!(keep.len() <= 200, "{}", keep.len());
        assert!(keep.windows(2).all(|w| w[0] < w[1]));
        for required in [0, 9_999, 10_000 / 8, 10_000 / 3] {
            assert!(keep.contains(&required), "missing {required}");
        }
        let max_a = cols[1].iter().cloned().fold(f64::MIN, f64::max);
        assert!(keep.iter().any(|&k| cols[1][k] == max_a));
    }

    #[test]
    fn a_short_series_is_returned_whole() {
        let cols = series(50);
        assert_eq!(pick(&cols, 2, 100), (0..50).collect::<Vec<_>>());
    }

    #[test]
    fn a_tiny_budget_still_keeps_the_extremes() {
        let cols = series(1000);
        let keep = pick(&cols, 2, 1);
        assert!(keep.contains(&(1000 / 8)) && keep.contains(&0) && keep.contains(&999));
        assert!(keep.len() <= 6);
    }
}
