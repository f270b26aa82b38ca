//! Where each column of a decoded series is lowest and highest, per block of
//! [`BLOCK`] rows, kept beside the decoded series ([`super::decoded::DecodedSeries`]) with
//! its derived `e_j` column: a zoom window's downsampling ([`super::downsample`]) asks for
//! the extremes of every column over the window and of the power over each bucket, which
//! on a 1 M-sample run's 500 000-row window was a scan of 7.5 M values per zoom (issue 29
//! item 7). With the blocks a range costs its two partial ends and one step per block
//! between them, and the answer is the scan's own, index for index ([`scan`]'s rule:
//! the first of equal extremes, NaN ignored unless every value is NaN).

use crate::db::codec::StoredSeries;

use super::energy;

/// Rows per block.
pub const BLOCK: usize = 64;

/// Indices of the smallest and the largest value in `col[start..end]` (NaN ignored; the
/// first of equal values; `(start, start)` for an empty range).
pub fn scan(col: &[f64], start: usize, end: usize) -> (usize, usize) {
    let (mut lo, mut hi) = (start, start);
    if start >= end {
        return (lo, hi);
    }
    let (mut lv, mut hv) = (col[start], col[start]);
    for (k, &v) in col.iter().enumerate().take(end).skip(start + 1) {
        if v < lv || lv.is_nan() {
            lo = k;
            lv = v;
        }
        if v > hv || hv.is_nan() {
            hi = k;
            hv = v;
        }
    }
    (lo, hi)
}

/// The scan of a range `a` then of the range `b` right after it, from their own scans.
fn combine(col: &[f64], a: (usize, usize), b: (usize, usize)) -> (usize, usize) {
    let lo = if col[a.0].is_nan() || col[b.0] < col[a.0] {
        b.0
    } else {
        a.0
    };
    let hi = if col[a.1].is_nan() || col[b.1] > col[a.1] {
        b.1
    } else {
        a.1
    };
    (lo, hi)
}

/// The extremes of one column's full blocks.
#[derive(Debug, Default)]
pub struct Blocks {
    lo: Vec<u32>,
    hi: Vec<u32>,
}

impl Blocks {
    /// One pass over `col` (None beyond 4 G rows).
    pub fn new(col: &[f64]) -> Option<Blocks> {
        u32::try_from(col.len()).ok()?;
        let full = col.len() / BLOCK;
        let (mut lo, mut hi) = (Vec::with_capacity(full), Vec::with_capacity(full));
        for b in 0..full {
            let (l, h) = scan(col, b * BLOCK, (b + 1) * BLOCK);
            lo.push(l as u32);
            hi.push(h as u32);
        }
        Some(Blocks { lo, hi })
    }

    /// [`scan`]`(col, start, end)`, `col` being the column these blocks are of.
    pub fn extremes(&self, col: &[f64], start: usize, end: usize) -> (usize, usize) {
        let first = start.div_ceil(BLOCK);
        let last = (end / BLOCK).min(self.lo.len());
        if end <= start || first >= last {
            return scan(col, start, end);
        }
        let mut r = (start < first * BLOCK).then(|| scan(col, start, first * BLOCK));
        for b in first..last {
            let block = (self.lo[b] as usize, self.hi[b] as usize);
            r = Some(r.map_or(block, |r| combine(col, r, block)));
        }
        let mut r = r.expect("at least one block");
        if last * BLOCK < end {
            r = combine(col, r, scan(col, last * BLOCK, end));
        }
        r
    }
}

/// What zoom windows of one decoded series read beside it: whether `t_s` is sorted, `e_j`
/// over every row ([`energy::cumulative_trapezoid`]: the windows' `e_j` rows are its rows
/// bit for bit), and the blocks of every column (stored ones in order, then `e_j`).
#[derive(Debug)]
pub struct Summary {
    pub sorted: bool,
    pub energy: Option<Vec<f64>>,
    /// Per stored column, then `e_j`; None when the columns differ in length.
    pub blocks: Option<Vec<Blocks>>,
}

impl Summary {
    pub fn new(series: &StoredSeries) -> Summary {
        let position = |name: &str| series.names.iter().position(|n| n == name);
        let t = position("t_s");
        let sorted = t.is_some_and(|t| series.columns[t].is_sorted());
        let energy = match (t, position("p_w")) {
            (Some(t), Some(p)) => Some(energy::cumulative_trapezoid(
                &series.columns[t],
                &series.columns[p],
            )),
            _ => None,
        };
        let n = series.columns.first().map_or(0, Vec::len);
        let same = series.columns.iter().all(|c| c.len() == n)
            && energy.as_ref().is_none_or(|e| e.len() == n);
        let blocks = same
            .then(|| {
                series
                    .columns
                    .iter()
                    .chain(energy.as_ref())
                    .map(|c| Blocks::new(c))
                    .collect::<Option<Vec<_>>>()
            })
            .flatten();
        Summary {
            sorted,
            energy,
            blocks,
        }
    }

    /// Bytes it holds (for the decoded series' budget).
    pub fn bytes(&self) -> usize {
        self.energy.as_ref().map_or(0, |e| e.len() * 8)
            + self
                .blocks
                .iter()
                .flatten()
                .map(|b| b.lo.len() * 8)
                .sum::<usize>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rule as `downsample` had it (indexing the current extreme at every step).
    fn naive(col: &[f64], start: usize, end: usize) -> (usize, usize) {
        let (mut lo, mut hi) = (start, start);
        for k in start..end {
            if col[k] < col[lo] || col[lo].is_nan() {
                lo = k;
            }
            if col[k] > col[hi] || col[hi].is_nan() {
                hi = k;
            }
        }
        (lo, hi)
    }

    #[test]
    fn block_extremes_are_the_scans_index_for_index_ties_and_nans_included() {
        // Ties (a plateau, repeated values), NaN runs at the start, inside and at the end.
        let n = 1000;
        let mut col: Vec<f64> = (0..n).map(|k| ((k * 37) % 11) as f64 - 5.0).collect();
        col[..70].fill(f64::NAN);
        col[300..420].fill(f64::NAN);
        col[640] = 5.0;
        col[641] = -5.0;
        col[990] = f64::NAN;
        let nans = vec![f64::NAN; 200];
        for c in [&col, &nans] {
            let blocks = Blocks::new(c).unwrap();
            for start in (0..c.len()).step_by(7) {
                for end in (start..=c.len()).step_by(13) {
                    let expected = naive(c, start, end);
                    assert_eq!(scan(c, start, end), expected, "{start}..{end}");
                    assert_eq!(blocks.extremes(c, start, end), expected, "{start}..{end}");
                }
            }
        }
    }

    #[test]
    fn the_scan_finds_the_first_of_equal_extremes_and_skips_nan() {
        let col = [f64::NAN, 2.0, 1.0, 3.0, 1.0, 3.0, f64::NAN];
        assert_eq!(scan(&col, 0, 7), (2, 3));
        assert_eq!(scan(&col, 6, 7), (6, 6));
        assert_eq!(scan(&col, 4, 4), (4, 4));
    }
}
