//! Reducing a long series to what a figure can show before plotters draws it: a time
//! series to its minimum and maximum per pixel column (the drawn line is the same as with
//! every sample), a path to the points that move at least a fraction of a pixel.

/// The envelope of `(xs, ys)` over `columns` equal-width columns of `[x0, x1]`: for each
/// run of samples in one column, its first, smallest, largest and last sample, in sample
/// order. Non-finite samples are dropped. Short series are returned as they are (finite).
pub fn envelope(xs: &[f64], ys: &[f64], x0: f64, x1: f64, columns: usize) -> Vec<(f64, f64)> {
    let n = xs.len().min(ys.len());
    let finite = |k: usize| xs[k].is_finite() && ys[k].is_finite();
    if n <= 4 * columns.max(1) || x1 <= x0 {
        return (0..n)
            .filter(|&k| finite(k))
            .map(|k| (xs[k], ys[k]))
            .collect();
    }
    let scale = columns as f64 / (x1 - x0);
    let column_of = |x: f64| ((x - x0) * scale).floor() as i64;
    let mut out = Vec::with_capacity(4 * columns + 4);
    let mut bucket: Option<Bucket> = None;
    for k in (0..n).filter(|&k| finite(k)) {
        let c = column_of(xs[k]);
        match &mut bucket {
            Some(b) if b.column == c => b.add(k, ys[k]),
            _ => {
                if let Some(b) = bucket.take() {
                    b.flush(xs, ys, &mut out);
                }
                bucket = Some(Bucket::new(c, k, ys[k]));
            }
        }
    }
    if let Some(b) = bucket {
        b.flush(xs, ys, &mut out);
    }
    out
}

struct Bucket {
    column: i64,
    first: usize,
    last: usize,
    lo: usize,
    hi: usize,
    lo_y: f64,
    hi_y: f64,
}

impl Bucket {
    fn new(column: i64, k: usize, y: f64) -> Bucket {
        Bucket {
            column,
            first: k,
            last: k,
            lo: k,
            hi: k,
            lo_y: y,
            hi_y: y,
        }
    }

    fn add(&mut self, k: usize, y: f64) {
        self.last = k;
        if y < self.lo_y {
            self.lo = k;
            self.lo_y = y;
        }
        if y > self.hi_y {
            self.hi = k;
            self.hi_y = y;
        }
    }

    fn flush(self, xs: &[f64], ys: &[f64], out: &mut Vec<(f64, f64)>) {
        let mut keep = [self.first, self.lo, self.hi, self.last];
        keep.sort_unstable();
        let mut previous = None;
        for k in keep {
            if previous != Some(k) {
                out.push((xs[k], ys[k]));
                previous = Some(k);
            }
        }
    }
}

/// The points of a path that lie at least `min_step` (in data units; both axes have the
/// same scale) from the previous kept point, plus the last point. Non-finite points are
/// dropped.
pub fn thin_path(xs: &[f64], ys: &[f64], min_step: f64) -> Vec<(f64, f64)> {
    let n = xs.len().min(ys.len());
    let mut out: Vec<(f64, f64)> = Vec::new();
    let min_sq = min_step * min_step;
    let mut last_seen = None;
    for k in 0..n {
        let p = (xs[k], ys[k]);
        if !(p.0.is_finite() && p.1.is_finite()) {
            continue;
        }
        last_seen = Some(p);
        match out.last() {
            Some(q) if (p.0 - q.0).powi(2) + (p.1 - q.1).powi(2) < min_sq => {}
            _ => out.push(p),
        }
    }
    if let (Some(p), Some(q)) = (last_seen, out.last())
        && p != *q
    {
        out.push(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_envelope_keeps_every_columns_extremes_and_the_ends() {
        let n = 600_000;
        let xs: Vec<f64> = (0..n).map(|k| k as f64 * 1e-3).collect();
        let mut ys: Vec<f64> = xs.iter().map(|t| (t * 3.0).sin()).collect();
        ys[123_457] = 50.0;
        ys[400_001] = -50.0;
        let out = envelope(&xs, &ys, 0.0, xs[n - 1], 1000);
        assert!(out.len() <= 4 * 1000 + 4, "{}", out.len());
        assert!(out.contains(&(xs[123_457], 50.0)));
        assert!(out.contains(&(xs[400_001], -50.0)));
        assert_eq!(out.first(), Some(&(0.0, 0.0)));
        assert_eq!(out.last(), Some(&(xs[n - 1], ys[n - 1])));
        assert!(out.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn a_thinned_path_keeps_its_ends_and_drops_nan() {
        let xs = [0.0, 0.001, 0.002, f64::NAN, 1.0, 1.0005];
        let ys = [0.0; 6];
        let out = thin_path(&xs, &ys, 0.01);
        assert_eq!(out, vec![(0.0, 0.0), (1.0, 0.0), (1.0005, 0.0)]);
    }
}
